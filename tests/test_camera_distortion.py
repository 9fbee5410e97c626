"""Lens distortion: rendered through OpenCV's lens model, undone by the detector's PnP (issue 20).

The truth is OpenCV's own distortion model written out (the Brown-Conrady polynomial, not the package's
projection): a distorted marker corner must land on it, and the PnP with the coefficients must recover the
rendered pose while the PnP that ignores them must not.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

pytest.importorskip("cv2")

from rvhmpc.config import load_config  # noqa: E402
from rvhmpc.errors import ConfigError  # noqa: E402
from rvhmpc.platform.camera import BoardDetector, FiducialBoard, Intrinsics, render_frame  # noqa: E402
from rvhmpc.rotations import euler_to_matrix  # noqa: E402

CAM = load_config().camera
#: A strong barrel lens (k1, k2, p1, p2, k3): 10 % at the image's side edge.
DIST = np.array([-0.25, 0.08, 0.001, -0.001, 0.0])
#: Stated accuracy with the coefficients (pixel noise 3): position <= 1 % of the distance + 2 mm, 1 deg.
POSITION_TOL_REL, ANGLE_TOL = 0.01, math.radians(1.0)


def _brown(K, dist, Xc):
    """Distorted pixels of camera-frame points: OpenCV's model with k1, k2, p1, p2, k3."""
    k1, k2, p1, p2, k3 = dist
    x, y = Xc[:, 0] / Xc[:, 2], Xc[:, 1] / Xc[:, 2]
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([K[0, 0] * xd + K[0, 2], K[1, 1] * yd + K[1, 2]], axis=1)


def _pose(height, tilt_deg, side):
    R_cd = np.diag([1.0, -1.0, -1.0]) @ euler_to_matrix(np.radians([tilt_deg, 0.0, 0.0]))
    return R_cd, np.array([side * height, -0.2 * height, height])


@pytest.fixture(scope="module")
def setup():
    board = FiducialBoard.from_config(CAM)
    intr = Intrinsics.from_fov(*CAM.resolution, CAM.fov_deg, DIST)
    return board, intr


CASES = [(2.0, 0.0, 0.5), (1.0, 25.0, 0.3), (0.5, 10.0, 0.0)]


@pytest.mark.parametrize("height,tilt,side", CASES)
def test_distorted_corners_match_the_lens_model(setup, height, tilt, side):
    board, intr = setup
    R_cd, t_cd = _pose(height, tilt, side)
    f = render_frame(board, intr.K, CAM.resolution, R_cd, t_cd, (1.0, 1.0), min_marker_pixels=12, dist=DIST)
    det = BoardDetector(board, intr.K, DIST, CAM.corner_std, CAM.min_marker_pixels)
    ids, corners = det.find_markers(f.image, f.offset)
    assert ids.size >= 4
    truth = np.stack([_brown(intr.K, DIST, board.corners[i] @ R_cd.T + t_cd) for i in ids])
    err = (corners + 0.5) - (truth + 0.5) * f.scale
    assert np.sqrt(np.mean(err**2)) <= 0.6 and np.max(np.abs(err)) <= 2.0
    # the pinhole projection is far off: the lens moved the corners
    ideal = np.stack([(board.corners[i] @ R_cd.T + t_cd) for i in ids])
    uv = ideal[..., :2] / ideal[..., 2:] * intr.K[0, 0] + intr.K[:2, 2]
    assert np.max(np.abs((corners + 0.5) - (uv + 0.5) * f.scale)) > 5.0


@pytest.mark.parametrize("height,tilt,side", CASES)
def test_the_pnp_undoes_the_distortion(setup, height, tilt, side):
    board, intr = setup
    R_cd, t_cd = _pose(height, tilt, side)
    rng = np.random.default_rng(3)
    f = render_frame(
        board, intr.K, CAM.resolution, R_cd, t_cd, (1.0, 1.0), rng=rng, pixel_noise=3.0, dist=DIST
    )
    errors = []
    for dist in (DIST, np.zeros(5)):
        pose = BoardDetector(board, intr.K, dist, CAM.corner_std, 12).detect(f.image, f.offset, f.scale)
        dR = pose.R_cd @ R_cd.T
        errors.append((np.linalg.norm(pose.t_cd - t_cd), math.acos(min(1.0, (np.trace(dR) - 1) / 2))))
    d = float(np.linalg.norm(t_cd))
    assert errors[0][0] <= POSITION_TOL_REL * d + 2e-3 and errors[0][1] <= ANGLE_TOL, errors[0]
    assert errors[1][0] > 3 * (POSITION_TOL_REL * d + 2e-3), errors[1]  # ignoring the lens is wrong


def test_the_whole_frame_and_the_region_of_interest_agree(setup):
    board, intr = setup
    R_cd, t_cd = _pose(1.5, 5.0, 0.2)
    a = render_frame(
        board, intr.K, CAM.resolution, R_cd, t_cd, (1.0, 1.0), roi=False, dist=DIST, max_roi=4096
    )
    b = render_frame(board, intr.K, CAM.resolution, R_cd, t_cd, (1.0, 1.0), roi=True, dist=DIST, max_roi=4096)
    (u0, v0), (h, w) = b.offset, b.image.shape
    assert b.scale == 1.0 and h * w < a.image.size
    diff = np.abs(a.image[v0 : v0 + h, u0 : u0 + w].astype(int) - b.image)
    assert np.mean(diff) < 0.05 and np.percentile(diff, 99.9) <= 2, (np.mean(diff), diff.max())


def test_distortion_is_a_checked_config_field():
    with pytest.raises(ConfigError, match="distortion"):
        dataclasses.replace(CAM, distortion=(0.1, 0.2, 0.3))
    with pytest.raises(ConfigError, match="distortion"):
        dataclasses.replace(CAM, distortion=(math.nan, 0, 0, 0, 0))
    assert Intrinsics.from_config(dataclasses.replace(CAM, distortion=tuple(DIST))).dist.tolist() == list(
        DIST
    )
