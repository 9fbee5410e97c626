"""Every ``[camera]`` field reaches the camera deck sensor: changed, the measurements of the same flight
differ (the probes of tests/test_config_reach.py's BEHAVIOUR table)."""

from __future__ import annotations

import dataclasses
from dataclasses import fields

import numpy as np
import pytest

from rvhmpc.config import CameraConfig, load_config
from rvhmpc.platform.deck import table_iii_deck
from rvhmpc.types import VehicleState

pytest.importorskip("cv2")

CFG = load_config()

#: field -> perturbed value ("FILE": a calibration file written by the test).
CHANGES = {
    "resolution": (640, 480),
    "fov_deg": 70.0,
    "calibration": "FILE",
    "distortion": (-0.1, 0.02, 0.0, 0.0, 0.0),
    "mount_offset": (0.05, 0.0, -0.05),
    "mount_euler_deg": (0.0, 10.0, 0.0),
    "frame_rate": 15.0,
    "latency": 0.1,
    "exposure": 0.03,
    "pixel_noise": 8.0,
    "dictionary": "apriltag_25h9",
    "marker_sizes": tuple(0.9 * s for s in CFG.camera.marker_sizes),
    "marker_centers": tuple((x + 0.01, y) for x, y in CFG.camera.marker_centers),
    "corner_std": 3.0,
    "min_marker_pixels": 60.0,
}


def _fingerprint(cfg) -> np.ndarray:
    from rvhmpc.platform.camera import CameraDeckSensor

    deck = table_iii_deck(phase=np.linspace(0, 2, 6))
    s = CameraDeckSensor.from_config(cfg, deck, np.random.default_rng(1))
    rows = []
    for k in range(16):
        t = 0.05 * k
        p = np.asarray(deck.state(t).position) + np.array([0.4 - 0.3 * t, 0.1, 1.0])
        v = VehicleState.from_euler(t, p, (-0.3, 0.0, 0.0), (0.05, -0.1, 0.2), body_rates=(0.5, 1.0, 0.2))
        rows += [np.r_[m.t, m.position, m.euler, np.diag(m.covariance)] for m in s.measure(t, v)]
    return np.concatenate([np.ravel(rows), [len(rows)]])


def test_every_camera_field_has_a_probe():
    assert set(CHANGES) == {f.name for f in fields(CameraConfig)}


@pytest.mark.parametrize("name", sorted(CHANGES))
def test_camera_field_reaches_the_sensor(name, tmp_path):
    value = CHANGES[name]
    if value == "FILE":
        import cv2

        value = str(tmp_path / "cam.yaml")
        fs = cv2.FileStorage(value, cv2.FILE_STORAGE_WRITE)
        fs.write("camera_matrix", np.array([[700.0, 0, 639.5], [0, 700.0, 479.5], [0, 0, 1]]))
        fs.write("distortion_coefficients", np.zeros((1, 5)))
        fs.release()
    cfg2 = dataclasses.replace(CFG, camera=dataclasses.replace(CFG.camera, **{name: value}))
    a, b = _fingerprint(CFG), _fingerprint(cfg2)
    assert a.shape != b.shape or not np.allclose(a, b, rtol=0, atol=1e-12), f"camera.{name} changed nothing"
