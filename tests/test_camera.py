"""The onboard camera: rendering, detection and pose against the truth (issue 20).

The truth here is closed form: a deck-frame corner X maps to the camera frame by the known pose and to the
image by the pinhole u = fx X/Z + cx, v = fy Y/Z + cy (written out below, not the package's projection).
The detected corners must land on it; the PnP pose must match the pose the frame was rendered with.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("cv2")

from rvhmpc.config import load_config  # noqa: E402
from rvhmpc.platform.camera import (  # noqa: E402
    DOWN,
    BoardDetector,
    CalibrationError,
    FiducialBoard,
    Intrinsics,
    noise_bank,
    render_frame,
)
from rvhmpc.rotations import euler_to_matrix  # noqa: E402

CAM = load_config().camera
DECK_SIZE = (1.0, 1.0)
#: Stated accuracy of the rendered-then-detected pose with the default pixel noise (3 grey levels):
#: position error <= POSITION_TOL_REL * distance + 2 mm, attitude error <= ANGLE_TOL [rad].
POSITION_TOL_REL, ANGLE_TOL = 0.01, math.radians(1.5)
#: Detected corners against their closed-form projection (no pixel noise), in pixels of the image the
#: detector searched: mean offset (a pixel-convention error would show as 0.5), rms, largest.
CORNER_BIAS_TOL, CORNER_RMS_TOL, CORNER_MAX_TOL = 0.15, 0.6, 2.0


@pytest.fixture(scope="module")
def setup():
    board = FiducialBoard.from_config(CAM)
    intr = Intrinsics.from_fov(*CAM.resolution, CAM.fov_deg)
    det = BoardDetector(board, intr.K, intr.dist, CAM.corner_std, CAM.min_marker_pixels)
    return board, intr, det


def _pose(height: float, tilt_deg: float, lateral: float = 0.05):
    """Camera-from-deck (R, t) of a camera at ``height`` above a level deck, the camera pitched by
    ``tilt_deg`` about the body y axis and looking at the deck centre's neighbourhood."""
    R_wc = euler_to_matrix(np.radians([0.3 * tilt_deg, tilt_deg, 10.0])) @ DOWN
    # place the camera so the deck point (lateral, 0, 0) lies on the optical axis at this height
    axis = R_wc[:, 2]
    p_wc = np.array([lateral, 0.0, 0.0]) - axis * (height / -axis[2])
    return R_wc.T, -R_wc.T @ p_wc, float(np.linalg.norm(p_wc))


def _closed_form(K, R_cd, t_cd, X):
    Xc = X @ R_cd.T + t_cd
    return np.stack(
        [K[0, 0] * Xc[:, 0] / Xc[:, 2] + K[0, 2], K[1, 1] * Xc[:, 1] / Xc[:, 2] + K[1, 2]], axis=1
    )


CASES = [(h, tilt) for h in (3.0, 2.0, 1.0, 0.5, 0.3) for tilt in (0.0, 15.0, 30.0)]


@pytest.mark.parametrize("height,tilt", CASES)
def test_detected_corners_match_the_pinhole_projection(setup, height, tilt):
    board, intr, det = setup
    R_cd, t_cd, _ = _pose(height, tilt)
    f = render_frame(
        board, intr.K, CAM.resolution, R_cd, t_cd, DECK_SIZE, min_marker_pixels=CAM.min_marker_pixels
    )
    ids, corners = det.find_markers(f.image, f.offset)
    assert ids.size >= 1, f"no marker found at {height} m, {tilt} deg"
    truth = np.stack([_closed_form(intr.K, R_cd, t_cd, board.corners[i]) for i in ids])
    err = (corners + 0.5) - (truth + 0.5) * f.scale  # in the searched image's pixels
    assert np.all(np.abs(err.reshape(-1, 2).mean(axis=0)) <= CORNER_BIAS_TOL), err.reshape(-1, 2).mean(axis=0)
    assert np.sqrt(np.mean(err**2)) <= CORNER_RMS_TOL
    assert np.max(np.abs(err)) <= CORNER_MAX_TOL


@pytest.mark.parametrize("height,tilt", CASES)
def test_rendered_then_detected_pose_matches_the_truth(setup, height, tilt):
    board, intr, det = setup
    rng = np.random.default_rng(int(10 * height + tilt))
    R_cd, t_cd, dist = _pose(height, tilt)
    bank = noise_bank(CAM.resolution, rng)
    for _ in range(3):
        f = render_frame(
            board,
            intr.K,
            CAM.resolution,
            R_cd,
            t_cd,
            DECK_SIZE,
            rng=rng,
            pixel_noise=CAM.pixel_noise,
            min_marker_pixels=CAM.min_marker_pixels,
            noise_bank=bank,
        )
        pose = det.detect(f.image, f.offset, f.scale)
        assert pose is not None, f"dropout at {height} m, {tilt} deg"
        e_pos = float(np.linalg.norm(pose.t_cd - t_cd))
        dR = pose.R_cd @ R_cd.T
        e_ang = math.acos(min(1.0, (np.trace(dR) - 1) / 2))
        assert e_pos <= POSITION_TOL_REL * dist + 2e-3, (height, tilt, e_pos)
        assert e_ang <= ANGLE_TOL, (height, tilt, math.degrees(e_ang))
        # the covariance follows the detection: the error is within 6 sigma of it
        sigma = np.sqrt(np.trace(pose.covariance[3:, 3:]))
        assert e_pos <= 6 * sigma + 1e-4, (e_pos, sigma)


def test_covariance_grows_with_distance(setup):
    board, intr, det = setup
    stds = []
    for h in (3.0, 1.5, 0.6):
        R_cd, t_cd, _ = _pose(h, 0.0)
        f = render_frame(
            board, intr.K, CAM.resolution, R_cd, t_cd, DECK_SIZE, min_marker_pixels=CAM.min_marker_pixels
        )
        stds.append(np.sqrt(np.trace(det.detect(f.image, f.offset, f.scale).covariance[3:, 3:])))
    assert stds[0] > stds[1] > stds[2], stds


def test_a_frame_without_a_marker_is_a_dropout(setup):
    board, intr, det = setup
    blank = np.full((CAM.resolution[1], CAM.resolution[0]), 120, np.uint8)
    assert det.detect(blank) is None
    # the camera looking up, away from the deck: nothing drawn, nothing detected, no exception
    R_cd, t_cd, _ = _pose(1.0, 0.0)
    flip = np.diag([1.0, -1.0, -1.0])  # the camera turned upside down: the deck is behind it
    f = render_frame(board, intr.K, CAM.resolution, flip @ R_cd, flip @ t_cd, DECK_SIZE, roi=False)
    assert not f.corners and det.detect(f.image, f.offset, f.scale) is None
    # far beyond the range of the largest marker
    R_cd, t_cd, _ = _pose(40.0, 0.0)
    f = render_frame(
        board, intr.K, CAM.resolution, R_cd, t_cd, DECK_SIZE, min_marker_pixels=CAM.min_marker_pixels
    )
    assert det.detect(f.image, f.offset, f.scale) is None


def _write_calibration(path, K=None, dist=None, *, width=None):
    import cv2

    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    if width is not None:
        fs.write("image_width", width)
    if K is not None:
        fs.write("camera_matrix", np.asarray(K, dtype=float))
    if dist is not None:
        fs.write("distortion_coefficients", np.asarray(dist, dtype=float))
    fs.release()


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_a_good_calibration_file_is_read(tmp_path, suffix):
    K = [[600.0, 0, 320], [0, 610.0, 240], [0, 0, 1]]
    p = tmp_path / f"cam{suffix}"
    _write_calibration(p, K, [0.1, -0.05, 0, 0, 0.01], width=640)
    intr = Intrinsics.from_file(p, 1280, 480)
    assert np.allclose(intr.K, K) and intr.dist.size == 5 and (intr.width, intr.height) == (640, 480)


def test_a_bad_calibration_file_is_a_named_error(tmp_path):
    with pytest.raises(CalibrationError, match="does not exist"):
        Intrinsics.from_file(tmp_path / "missing.yaml", 640, 480)
    garbage = tmp_path / "garbage.yaml"
    garbage.write_text("this: [is not: {opencv\n")
    with pytest.raises(CalibrationError, match="camera.calibration"):
        Intrinsics.from_file(garbage, 640, 480)
    no_k = tmp_path / "no_k.yaml"
    _write_calibration(no_k, None, [0, 0, 0, 0, 0])
    with pytest.raises(CalibrationError, match="camera_matrix"):
        Intrinsics.from_file(no_k, 640, 480)
    bad_shape = tmp_path / "bad_shape.json"
    _write_calibration(bad_shape, np.eye(2), [0, 0, 0, 0, 0])
    with pytest.raises(CalibrationError, match="3x3"):
        Intrinsics.from_file(bad_shape, 640, 480)
    bad_dist = tmp_path / "bad_dist.yaml"
    _write_calibration(bad_dist, [[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]], [0.1, 0.2, 0.3])
    with pytest.raises(CalibrationError, match="distortion_coefficients"):
        Intrinsics.from_file(bad_dist, 640, 480)
