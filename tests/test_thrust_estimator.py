"""The in-flight thrust-gain estimate (issue 22): converges to the known gain, stays within its bounds,
and is off (k = 1, the landing unchanged) when switched off."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rvhmpc.config import load_config
from rvhmpc.constants import GRAVITY
from rvhmpc.control.thrust_estimator import ThrustEstimator

MASS, DT = 2.0, 0.05


def _hover_measurements(k_true: float, thrust: float, n: int, b3_z: float = 1.0):
    """(v_z, b3_z, thrust) of n periods of a vehicle whose thrust gain is k_true (exact kinematics)."""
    v, out = 0.0, [(0.0, b3_z, thrust)]
    for _ in range(n):
        v += DT * (k_true * thrust / MASS * b3_z - GRAVITY)
        out.append((v, b3_z, thrust))
    return out


@pytest.mark.parametrize("k_true", [0.75, 0.9, 1.0, 1.2])
def test_converges_geometrically_to_the_true_gain(k_true):
    tau = 0.8
    est = ThrustEstimator(DT, tau, MASS, 0.0, (0.5, 2.0), rate_max=1e9)
    alpha = DT / tau
    for i, (v, b3, t) in enumerate(_hover_measurements(k_true, MASS * GRAVITY, 60, b3_z=0.95)):
        k = est.update(v, b3, t)
        expect = k_true + (1.0 - k_true) * (1.0 - alpha) ** i  # no measurement at the first call
        assert k == pytest.approx(expect, abs=1e-12)


def test_the_known_vertical_drag_is_no_thrust_error():
    c_z, k_true, thrust = 0.3, 0.85, 24.0
    est = ThrustEstimator(DT, 0.5, MASS, c_z, (0.5, 2.0), rate_max=1e9)
    v_prev = 0.0
    est.update(v_prev, 1.0, thrust)
    for _ in range(200):  # trapezoidal drag, solved for v exactly
        v = (v_prev + DT * (k_true * thrust / MASS - GRAVITY - 0.5 * c_z * v_prev)) / (1 + 0.5 * DT * c_z)
        est.update(v, 1.0, thrust)
        v_prev = v
    assert est.gain == pytest.approx(k_true, abs=1e-9)


def test_bounds_and_rate_limit_hold():
    est = ThrustEstimator(DT, 0.2, MASS, 0.0, (0.6, 1.5), rate_max=0.5)
    gains = [est.update(v, b, t) for v, b, t in _hover_measurements(0.4, MASS * GRAVITY, 100)]
    assert min(gains) == pytest.approx(0.6) and all(0.6 <= g <= 1.5 for g in gains)
    assert np.max(np.abs(np.diff([1.0, *gains]))) <= 0.5 * DT + 1e-12
    est = ThrustEstimator(DT, 0.2, MASS, 0.0, (0.6, 1.5), rate_max=0.5)
    assert max(est.update(v, b, t) for v, b, t in _hover_measurements(2.5, MASS * GRAVITY, 100)) == 1.5


def test_no_measurement_at_low_thrust_and_off_means_one():
    est = ThrustEstimator(DT, 0.2, MASS, 0.0, (0.6, 1.5), rate_max=10.0)
    for v, b, t in _hover_measurements(0.8, 0.1 * MASS * GRAVITY, 20):
        assert est.update(v, b, t) == 1.0
    off = ThrustEstimator(DT, 0.2, MASS, 0.0, (0.6, 1.5), rate_max=10.0, enabled=False)
    assert all(off.update(v, b, t) == 1.0 for v, b, t in _hover_measurements(0.8, MASS * GRAVITY, 20))


def _short(**control):
    pytest.importorskip("rotorpy")
    cfg = load_config()
    return dataclasses.replace(
        cfg,
        plant=dataclasses.replace(cfg.plant, thrust_scale=0.9, mass_scale=1.1),
        control=dataclasses.replace(cfg.control, **control),
        mission=dataclasses.replace(cfg.mission, hover_time=4.0, observe_time=1.0, t_max=0.05),
    )


def test_the_estimate_finds_the_simulated_vehicles_thrust_to_weight_in_a_hover():
    """RotorPy hover with thrust x0.9 and mass x1.1: the gain is 0.9 / 1.1 = 0.818."""
    from rvhmpc.experiments.landing import run_landing

    res = run_landing(_short(thrust_estimate=True))
    hold = [r for r in res.records if r.phase == "hold"]
    assert hold[-1].thrust_gain == pytest.approx(0.9 / 1.1, abs=0.01)
    assert all(r.d_hat[2] == 0.0 for r in res.records)
    from rvhmpc.mission.records import StepRecord

    assert StepRecord.from_dict(hold[-1].to_dict()).thrust_gain == hold[-1].thrust_gain


def test_switched_off_the_landing_ignores_the_estimators_settings():
    from rvhmpc.experiments.landing import run_landing

    a = run_landing(_short(thrust_estimate=False))
    b = run_landing(_short(thrust_estimate=False, thrust_estimate_tau=0.2, thrust_gain_bounds=(0.9, 1.1)))
    assert all(r.thrust_gain == 1.0 for r in a.records)
    assert np.array_equal(a.trajectory, b.trajectory)
    assert [r.thrust for r in a.records] == [r.thrust for r in b.records]
    assert a.records[-1].d_hat[2] < -0.5  # the vertical residual stays the disturbance estimate's
