"""The camera as the deck sensor: frame rate, latency, the world pose, dropouts, the EKF's per-measurement
noise, and the ``camera`` extra being optional (issue 20)."""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np
import pytest

from rvhmpc.config import load_config
from rvhmpc.errors import ConfigError
from rvhmpc.platform.deck import static_deck, table_iii_deck
from rvhmpc.platform.ekf import DeckEKF
from rvhmpc.types import VehicleState

CFG = load_config()


def _sensor(cfg=CFG, deck=None, seed=0):
    pytest.importorskip("cv2")
    from rvhmpc.platform.camera import CameraDeckSensor

    deck = static_deck(np.zeros(3)) if deck is None else deck
    return CameraDeckSensor.from_config(cfg, deck, np.random.default_rng(seed))


def _hover(t, position, euler=(0.0, 0.0, 0.0)):
    return VehicleState.from_euler(t, position, np.zeros(3), euler)


def test_frames_at_the_frame_rate_stamped_at_exposure_after_the_latency():
    cam = CFG.camera
    s = _sensor()
    got, dt = [], 0.05
    for k in range(41):  # 2 s at the 20 Hz control rate
        t = k * dt
        for m in s.measure(t, _hover(t, (0.3, 0.1, 1.5))):
            got.append((t, m.t))
    t_exp = np.array([e for _, e in got])
    t_got = np.array([d for d, _ in got])
    # every frame exposed in [0, 2 - latency] (from the first call on) arrives, once, on the 30 Hz grid
    assert np.allclose(t_exp * cam.frame_rate, np.round(t_exp * cam.frame_rate))
    assert np.allclose(np.diff(t_exp), 1.0 / cam.frame_rate)
    assert len(got) == math.floor((2.0 - cam.latency) * cam.frame_rate) + 1
    # delivered at the first control step at least `latency` after the exposure
    assert np.all(t_got - t_exp >= cam.latency - 1e-9)
    assert np.all(t_got - t_exp < cam.latency + dt + 1e-9)


@pytest.mark.parametrize(
    "height,euler", [(2.5, (0.0, 0.0, 0.3)), (1.2, (0.1, -0.15, 1.0)), (0.45, (0.0, 0.05, 0.0))]
)
def test_the_world_pose_of_a_moving_deck_matches_the_truth(height, euler):
    deck = table_iii_deck(phase=np.linspace(0, 3, 6))
    s = _sensor(deck=deck)
    errs = []
    for k in range(12):
        t = 0.05 * k
        d = deck.state(t)
        pos = np.asarray(d.position) + np.array([0.15, 0.0, height])
        for m in s.measure(t, _hover(t, pos, euler)):
            truth = deck.state(m.t)
            errs.append(np.r_[m.position - truth.position, np.angle(np.exp(1j * (m.euler - truth.euler)))])
            sd = np.sqrt(np.diag(m.covariance))
            assert np.all(np.abs(errs[-1]) <= 6 * sd + 1e-3), (errs[-1], sd)
    e = np.abs(np.array(errs))
    assert e.shape[0] >= 5
    assert e[:, :3].max() <= 0.01 * height + 0.005 and e[:, 3:].max() <= math.radians(1.5)


def test_a_deck_out_of_view_is_a_dropout_the_ekf_predicts_through():
    s = _sensor()
    ekf = DeckEKF.from_config(CFG)
    for k in range(10):  # above the deck: measurements
        t = 0.05 * k
        for m in s.measure(t, _hover(t, (0.0, 0.0, 1.0))):
            ekf.update(m.t, m.position, m.euler, np.sqrt(np.diag(m.covariance)))
    n_before = len(s.samples)
    late = []
    for k in range(10, 30):  # 6 m to the side: the deck is out of view, no measurement, no exception
        t = 0.05 * k
        late += [(t, m.t) for m in s.measure(t, _hover(t, (6.0, 0.0, 1.0)))]
    # only the frames exposed before the move (still in the pipeline) arrive after it
    assert all(t_exp < 0.5 and t <= 0.5 + 2 * CFG.camera.latency for t, t_exp in late), late
    assert len(s.samples) > n_before + 20 and all(x.n_markers == 0 for x in s.samples[-20:])
    pred = ekf.predict_at(np.array([0.0, 1.0]), t0=1.5)  # the EKF still predicts the static deck
    assert np.allclose(pred[1].position, 0.0, atol=0.02)


def test_the_ekf_takes_each_measurements_own_noise():
    """A scalar Kalman update: the gain is P / (P + r), so a 10x larger std moves the estimate less."""
    base = DeckEKF.from_config(CFG)
    moves = []
    for std in (0.01, 0.1):
        ekf = DeckEKF.from_config(CFG)
        for k in range(30):
            ekf.update(0.05 * k, np.zeros(3), np.zeros(3))
        before = ekf.estimate().position[0]
        upd = ekf.update(
            1.5, np.array([0.05, 0.0, 0.0]), np.zeros(3), np.r_[np.full(3, std), np.full(3, 0.01)]
        )
        assert upd.accepted
        moves.append(ekf.estimate().position[0] - before)
    assert moves[0] > 2 * moves[1] > 0
    with pytest.raises(ValueError, match="std"):
        base.update(0.0, np.zeros(3), np.zeros(3), np.zeros(6))


def test_deck_sensor_is_validated_and_selects_the_sensor(tmp_path):
    from rvhmpc.platform.sensing import DeckSensor, make_deck_sensor

    bad = tmp_path / "bad.toml"
    bad.write_text('[deck]\nsensor = "lidar"\n')
    with pytest.raises(ConfigError, match="deck.sensor"):
        load_config(bad)
    overlap = tmp_path / "overlap.toml"
    overlap.write_text("[camera]\nmarker_sizes = [0.2, 0.2]\nmarker_centers = [[0.0, 0.0], [0.22, 0.0]]\n")
    with pytest.raises(ConfigError, match="camera.marker_centers: markers 0 and 1 overlap"):
        load_config(overlap)
    deck = static_deck(np.zeros(3))
    assert isinstance(make_deck_sensor(CFG, deck, np.random.default_rng(0)), DeckSensor)
    pytest.importorskip("cv2")
    cam = dataclasses.replace(CFG, deck=dataclasses.replace(CFG.deck, sensor="camera"))
    assert type(make_deck_sensor(cam, deck, np.random.default_rng(0))).__name__ == "CameraDeckSensor"


def test_without_opencv_the_camera_is_a_named_error_and_mocap_runs(monkeypatch):
    from rvhmpc.platform.camera import _cv
    from rvhmpc.platform.camera._cv import CameraUnavailableError

    monkeypatch.setattr(_cv, "_CV2", None)
    monkeypatch.setitem(sys.modules, "cv2", None)  # import cv2 -> ImportError
    with pytest.raises(CameraUnavailableError, match=r"rvhmpc\[camera\]"):
        _cv.cv2()
    from rvhmpc.platform.sensing import make_deck_sensor

    cam = dataclasses.replace(CFG, deck=dataclasses.replace(CFG.deck, sensor="camera"))
    with pytest.raises(CameraUnavailableError):
        make_deck_sensor(cam, static_deck(np.zeros(3)), np.random.default_rng(0))
    m = make_deck_sensor(CFG, static_deck(np.zeros(3)), np.random.default_rng(0)).measure(0.0)
    assert m.covariance is None


def test_nothing_but_the_camera_needs_opencv():
    """``pip install ".[sim]"`` (no OpenCV): every module imports, the camera package included."""
    import subprocess

    code = (
        "import sys; sys.modules['cv2'] = None\n"
        "import rvhmpc.cli, rvhmpc.experiments.landing, rvhmpc.experiments.envelope\n"
        "import rvhmpc.report.landing_report\n"
        "from rvhmpc.platform.camera import CameraDeckSensor\n"
        "assert sys.modules['cv2'] is None\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_the_world_transform_uses_the_estimated_vehicle_state():
    """With a biased state estimate the camera's deck position is off by that bias (the image is the
    truth's; the transform takes the estimator's camera position): closed form, p_wd = p_wc_seen + R t_cd."""
    bias = (0.05, -0.03, 0.02)
    se = dataclasses.replace(CFG.state_estimate, position_bias=bias)
    cfg = dataclasses.replace(CFG, state_estimate=se)
    errs = {}
    for name, c in (("exact", CFG), ("biased", cfg)):
        s = _sensor(c)
        e = []
        for k in range(12):
            t = 0.05 * k
            for m in s.measure(t, _hover(t, (0.2, 0.1, 1.2))):
                e.append(m.position)  # the static deck is at the origin
        errs[name] = np.mean(e, axis=0)
    assert np.linalg.norm(errs["exact"]) < 0.005
    assert np.allclose(errs["biased"] - errs["exact"], bias, atol=1e-6)
    # attitude noise of the estimate spreads the camera's deck position (0.5 deg at 1.2 m: ~1 cm)
    se = dataclasses.replace(CFG.state_estimate, attitude_std_deg=0.5)
    s = _sensor(dataclasses.replace(CFG, state_estimate=se))
    e = [m.position for k in range(30) for m in s.measure(0.05 * k, _hover(0.05 * k, (0.2, 0.1, 1.2)))]
    assert 0.003 < np.std(np.asarray(e)[:, 0]) < 0.03
