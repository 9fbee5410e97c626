"""Tests of the deck EKF against the true (simulated) deck motion."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rvhmpc.config import load_config
from rvhmpc.platform.deck import PeriodicDeck, table_iii_deck
from rvhmpc.platform.ekf import DeckEKF, EKFConfig, UpdateStatus, wrap_angle

BASE = dataclasses.replace(load_config().ekf, position_std=0.01, angle_std=0.01)  # [ekf], noise resolved


def _ekf(config: EKFConfig = BASE) -> DeckEKF:
    return DeckEKF(config, dt=0.05, horizon=30)


DT = 0.05
POS_STD = 0.01  # [m] simulated measurement noise (the EKFConfig default)
ANG_STD = 0.01  # [rad]

FREQ_REL_TOL = 0.03  # frequency estimate within 3 % after 20 s
ESTIMATE_TOL = 0.01  # [m or rad] filtered pose error after 20 s (1 sigma of the measurement noise)
RATE_TOL = 0.02  # [m/s or rad/s] filtered rate error after 20 s


def prediction_error_bound(k: np.ndarray) -> np.ndarray:
    """Stated bound on the k-step prediction error [m or rad], k = 0..30 (measured worst ~0.6 of it)."""
    return 0.02 + 0.001 * np.asarray(k, dtype=float)


# Heave 0.3 m at 0.9 rad/s around z = 0.5 m and the Stewart pitch (15 deg, 7 s): a case where a single
# EKF started at 0.5 rad/s locks onto omega -> 0 (the mean absorbs the first measurement).
HEAVE_PITCH = PeriodicDeck(
    amplitude=[0.0, 0.0, 0.3, 0.0, np.deg2rad(15.0), 0.0],
    frequency=[0.0, 0.0, 0.9, 0.0, 2 * np.pi / 7.0, 0.0],
    phase=[0.0, 0.0, 1.0, 0.0, 0.3, 0.0],
    offset=[1.0, 2.0, 0.5],
)


def _measure(deck, t, rng):
    s = deck.state(t)
    return s.position + POS_STD * rng.standard_normal(3), s.euler + ANG_STD * rng.standard_normal(3)


def _run(ekf, deck, rng, k0, k1):
    """Feed noisy measurements at steps k0..k1-1; return the statuses."""
    out = []
    for k in range(k0, k1):
        t = k * DT
        out.append(ekf.update(t, *_measure(deck, t, rng)).status)
    return out


def _pose_error(state, truth):
    return np.r_[state.position - truth.position, wrap_angle(state.euler - truth.euler)]


def _rate_error(state, truth):
    return np.r_[state.velocity - truth.velocity, state.euler_rate - truth.euler_rate]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_converges_and_predicts_heave_pitch(seed):
    rng = np.random.default_rng(seed)
    ekf = _ekf()
    n = 400  # 20 s
    statuses = _run(ekf, HEAVE_PITCH, rng, 0, n)
    assert statuses[0] == UpdateStatus.INITIALIZED
    assert all(s == UpdateStatus.ACCEPTED for s in statuses[1:])
    np.testing.assert_allclose(ekf.frequency[[2, 4]], HEAVE_PITCH.frequency[[2, 4]], rtol=FREQ_REL_TOL)
    est, truth = ekf.estimate(), HEAVE_PITCH.state(ekf.time)
    assert np.max(np.abs(_pose_error(est, truth))) < ESTIMATE_TOL
    assert np.max(np.abs(_rate_error(est, truth))) < RATE_TOL

    # k-step prediction error over the next 2.5 s of updates, k = 0..30.
    worst = np.zeros(31)
    hold = np.zeros(31)
    for k in range(n, n + 50):
        t = k * DT
        ekf.update(t, *_measure(HEAVE_PITCH, t, rng))
        pred = ekf.predict(30)
        assert len(pred) == 31
        errs = np.array([np.max(np.abs(_pose_error(p, HEAVE_PITCH.state(p.t)))) for p in pred])
        worst = np.maximum(worst, errs)
        now = HEAVE_PITCH.state(t)
        hold = np.maximum(hold, [np.max(np.abs(_pose_error(now, HEAVE_PITCH.state(p.t)))) for p in pred])
    assert np.all(worst <= prediction_error_bound(np.arange(31)))
    # Much better than holding the current pose (zero-order hold) at the end of the horizon.
    assert worst[30] < 0.2 * hold[30]


def test_table_iii_prediction_bounded():
    deck = table_iii_deck(phase=[0.3, 1.2, 2.0, 4.0, 5.0, 0.7])
    rng = np.random.default_rng(11)
    ekf = _ekf()
    _run(ekf, deck, rng, 0, 400)
    # The DOFs completing at least one cycle in 20 s (x, y, z, roll) have converged frequencies.
    np.testing.assert_allclose(ekf.frequency[:4], deck.frequency[:4], rtol=FREQ_REL_TOL)
    worst = np.zeros(31)
    for k in range(400, 440):
        t = k * DT
        ekf.update(t, *_measure(deck, t, rng))
        errs = [np.max(np.abs(_pose_error(p, deck.state(p.t)))) for p in ekf.predict()]
        worst = np.maximum(worst, errs)
    assert np.all(worst <= prediction_error_bound(np.arange(31)))


def test_prediction_grid_and_closed_form_consistency():
    rng = np.random.default_rng(3)
    ekf = _ekf()
    _run(ekf, HEAVE_PITCH, rng, 0, 100)
    pred = ekf.predict(30)
    np.testing.assert_allclose([p.t for p in pred], ekf.time + DT * np.arange(31), atol=1e-12)
    est = ekf.estimate()
    np.testing.assert_allclose(pred[0].position, est.position)
    np.testing.assert_allclose(pred[0].euler, est.euler)
    # The predicted rates are the derivatives of the predicted pose (central differences, O(dt^2)).
    pos = np.array([p.position for p in pred])
    vel = np.array([p.velocity for p in pred])
    fd = (pos[2:] - pos[:-2]) / (2 * DT)
    np.testing.assert_allclose(vel[1:-1], fd, atol=2e-3)
    assert len(ekf.predict(0)) == 1
    with pytest.raises(ValueError, match="n_steps"):
        ekf.predict(-1)


def test_nan_measurement_rejected_and_state_stays_finite():
    rng = np.random.default_rng(4)
    ekf = _ekf()
    _run(ekf, HEAVE_PITCH, rng, 0, 200)
    twin = _ekf()
    _run(twin, HEAVE_PITCH, np.random.default_rng(4), 0, 200)
    trace_before = np.trace(ekf.covariance, axis1=1, axis2=2)
    t = 200 * DT
    pos, eul = _measure(HEAVE_PITCH, t, rng)
    pos[1] = np.nan
    upd = ekf.update(t, pos, eul)
    assert upd.status == UpdateStatus.NAN and upd.status == "nan"
    assert not upd.accepted and upd.reason == "nan"
    est = ekf.estimate()
    for arr in (est.position, est.velocity, est.euler, est.euler_rate):
        assert np.all(np.isfinite(arr))
    assert np.all(np.isfinite(ekf.covariance))
    assert ekf.time == pytest.approx(t)
    # Pure prediction: the covariance grows; an inf in the angles is rejected the same way.
    assert np.all(np.trace(ekf.covariance, axis1=1, axis2=2) > trace_before)
    assert ekf.update(t + DT, [0.0, 0.0, 0.5], [0.0, np.inf, 0.0]).reason == "nan"
    # After a NaN gap of 10 samples the filter still tracks the deck.
    for k in range(202, 212):
        ekf.update(k * DT, np.full(3, np.nan), np.full(3, np.nan))
    statuses = _run(ekf, HEAVE_PITCH, rng, 212, 232)
    assert all(s == UpdateStatus.ACCEPTED for s in statuses)
    assert np.max(np.abs(_pose_error(ekf.estimate(), HEAVE_PITCH.state(ekf.time)))) < 2 * ESTIMATE_TOL


def test_nan_before_initialisation():
    ekf = _ekf()
    upd = ekf.update(0.0, [np.nan, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert upd.reason == "nan"
    assert not ekf.initialized
    with pytest.raises(RuntimeError):
        ekf.estimate()
    with pytest.raises(RuntimeError):
        ekf.predict()
    assert ekf.update(0.05, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]).status == UpdateStatus.INITIALIZED
    assert ekf.initialized


def test_outlier_gated_like_a_pure_prediction():
    rng = np.random.default_rng(5)
    ekf, twin = _ekf(), _ekf()
    for k in range(200):
        t = k * DT
        meas = _measure(HEAVE_PITCH, t, rng)
        ekf.update(t, *meas)
        twin.update(t, *meas)
    t = 200 * DT
    pos, eul = _measure(HEAVE_PITCH, t, rng)
    pos[2] += 1.0  # 1 m = 100 sigma off in heave
    upd = ekf.update(t, pos, eul)
    assert upd.status == UpdateStatus.OUTLIER and upd.reason == "outlier"
    assert upd.mahalanobis2 > ekf.config.gate_chi2
    twin.update(t, np.full(3, np.nan), np.full(3, np.nan))  # the twin only predicts
    np.testing.assert_allclose(ekf.state_vector, twin.state_vector, atol=1e-12)
    np.testing.assert_allclose(ekf.covariance, twin.covariance, atol=1e-12)
    # An ordinary measurement afterwards is accepted again.
    assert _run(ekf, HEAVE_PITCH, rng, 201, 202) == [UpdateStatus.ACCEPTED]


def test_persistent_jump_reinitialises():
    cfg = dataclasses.replace(BASE, max_consecutive_outliers=5)
    rng = np.random.default_rng(6)
    ekf = _ekf(cfg)
    _run(ekf, HEAVE_PITCH, rng, 0, 100)
    jumped = dataclasses.replace(HEAVE_PITCH, offset=HEAVE_PITCH.offset + np.array([2.0, 0.0, 0.0]))
    statuses = _run(ekf, jumped, rng, 100, 110)
    assert statuses[:5] == [UpdateStatus.OUTLIER] * 5
    assert statuses[5] == UpdateStatus.REINITIALIZED
    assert all(s == UpdateStatus.ACCEPTED for s in statuses[6:])
    assert ekf.estimate().position[0] == pytest.approx(jumped.offset[0], abs=0.05)


def test_yaw_wrap_around():
    # Yaw oscillates +-0.1 rad around pi - 0.02: the measurements jump between +pi and -pi.
    deck = PeriodicDeck(
        amplitude=[0.0, 0.0, 0.0, 0.0, 0.0, 0.1],
        frequency=[0.0, 0.0, 0.0, 0.0, 0.0, 0.8],
        attitude_offset=[0.0, 0.0, np.pi - 0.02],
    )
    rng = np.random.default_rng(8)
    ekf = _ekf()
    statuses = []
    for k in range(300):
        t = k * DT
        pos, eul = _measure(deck, t, rng)
        eul = wrap_angle(eul)
        statuses.append(ekf.update(t, pos, eul).status)
    assert all(s in (UpdateStatus.INITIALIZED, UpdateStatus.ACCEPTED) for s in statuses)
    est = ekf.estimate()
    assert -np.pi < est.euler[2] <= np.pi
    assert abs(wrap_angle(est.euler[2] - deck.state(ekf.time).euler[2])) < ESTIMATE_TOL
    assert ekf.frequency[5] == pytest.approx(0.8, rel=FREQ_REL_TOL)
    for p in ekf.predict(30):
        assert -np.pi < p.euler[2] <= np.pi
        assert abs(wrap_angle(p.euler[2] - deck.state(p.t).euler[2])) < prediction_error_bound(30)


def test_stale_measurement_ignored():
    ekf = _ekf()
    ekf.update(1.0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    before = ekf.state_vector
    upd = ekf.update(0.5, [1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert upd.reason == "stale"
    np.testing.assert_array_equal(ekf.state_vector, before)
    assert ekf.time == 1.0


def test_static_deck_exact():
    # Noise-free static pose: the estimate is the pose and the prediction stays there.
    ekf = _ekf()
    for k in range(100):
        ekf.update(k * DT, [0.3, -0.2, 1.0], [0.05, -0.1, 2.0])
    for p in ekf.predict(30):
        np.testing.assert_allclose(p.position, [0.3, -0.2, 1.0], atol=1e-3)
        np.testing.assert_allclose(p.euler, [0.05, -0.1, 2.0], atol=1e-3)


def test_input_shapes_and_config_validation():
    ekf = _ekf()
    with pytest.raises(ValueError, match="position"):
        ekf.update(0.0, [0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="euler"):
        ekf.update(0.0, [0.0, 0.0, 0.0], [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="position_std"):
        dataclasses.replace(BASE, position_std=0.0)
    with pytest.raises(ValueError, match="frequency_psd"):
        dataclasses.replace(BASE, frequency_psd=-1.0)
    with pytest.raises(ValueError, match="initial_frequencies"):
        dataclasses.replace(BASE, initial_frequencies=(10.0,))
    with pytest.raises(ValueError, match="max_frequency"):
        dataclasses.replace(BASE, min_frequency=1.0, max_frequency=0.5, initial_frequencies=(0.7,))
    with pytest.raises(ValueError, match="gate_warmup"):
        dataclasses.replace(BASE, gate_warmup=-1)
    single = _ekf(dataclasses.replace(BASE, initial_frequencies=(0.5,)))
    assert single.n_models == 1
    assert _ekf().n_models == 11


def test_oscillator_jacobian_matches_finite_differences():
    from rvhmpc.platform.ekf import _oscillator

    y, yd, h, eps = 0.3, -0.2, 0.05, 1e-7
    for w in (1e-9, 0.01, 0.7, 4.0):
        y1, yd1, cwh, s_over_w, m_wswh, dy_dw, dyd_dw = _oscillator(y, yd, w, h)
        # Closed form of the harmonic oscillator.
        assert y1 == pytest.approx(y * np.cos(w * h) + yd * np.sinc(w * h / np.pi) * h, abs=1e-15)
        up, dn = _oscillator(y, yd, w + eps, h), _oscillator(y, yd, w - eps, h)
        assert dy_dw == pytest.approx((up[0] - dn[0]) / (2 * eps), abs=1e-8)
        assert dyd_dw == pytest.approx((up[1] - dn[1]) / (2 * eps), abs=1e-8)
        for i, (col_y, col_yd) in enumerate(((cwh, s_over_w), (m_wswh, cwh))):
            fy = (_oscillator(y + eps, yd, w, h)[i] - _oscillator(y - eps, yd, w, h)[i]) / (2 * eps)
            fyd = (_oscillator(y, yd + eps, w, h)[i] - _oscillator(y, yd - eps, w, h)[i]) / (2 * eps)
            assert col_y == pytest.approx(fy, abs=1e-8)
            assert col_yd == pytest.approx(fyd, abs=1e-8)
