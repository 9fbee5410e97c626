"""``rvhmpc camera calibrate``: the camera matrix recovered from synthetic chessboard views (issue 20).

The views are rendered here, independently of the package: a chessboard bitmap warped by the homography
K [r1 r2 t] of a known camera matrix K (fx != fy, the principal point off the centre) and known board
poses. The calibration must recover fx, fy within FOCAL_TOL (relative) and cx, cy within CENTRE_TOL px,
and the file it writes must be what the flight camera reads.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("cv2")

import cv2  # noqa: E402

from rvhmpc.rotations import euler_to_matrix  # noqa: E402

K_TRUE = np.array([[520.0, 0.0, 318.2], [0.0, 515.0, 241.7], [0.0, 0.0, 1.0]])
SIZE = (640, 480)
PATTERN, SQUARE = (9, 6), 0.03  # inner corners; 10 x 7 squares of 3 cm
#: Stated accuracy: focal lengths within 0.5 %, principal point within 2 px.
FOCAL_TOL, CENTRE_TOL = 0.005, 2.0
PX_PER_SQUARE = 60


def _board_bitmap():
    cols, rows = PATTERN[0] + 1, PATTERN[1] + 1
    img = np.zeros((rows * PX_PER_SQUARE, cols * PX_PER_SQUARE), np.uint8)
    for r in range(rows):
        for c in range(cols):
            if (r + c) % 2 == 0:
                img[
                    r * PX_PER_SQUARE : (r + 1) * PX_PER_SQUARE, c * PX_PER_SQUARE : (c + 1) * PX_PER_SQUARE
                ] = 255
    # a white margin of one square: findChessboardCorners needs the outer squares' edges
    return cv2.copyMakeBorder(img, *(PX_PER_SQUARE,) * 4, cv2.BORDER_CONSTANT, value=255)


def _view(euler_deg, distance, shift=(0.0, 0.0)):
    """The board (its first inner corner at the board origin) seen from ``distance`` [m], tilted."""
    R = euler_to_matrix(np.radians(euler_deg))
    centre = np.array([PATTERN[0] - 1, PATTERN[1] - 1, 0.0]) * SQUARE / 2
    t = np.array([shift[0], shift[1], distance]) - R @ centre
    # bitmap pixel (x, y) -> board metres: the first inner corner is at bitmap pixel 2 squares in
    m = SQUARE / PX_PER_SQUARE
    S = np.array([[m, 0.0, -2 * SQUARE + 0.5 * m], [0.0, m, -2 * SQUARE + 0.5 * m], [0.0, 0.0, 1.0]])
    H = K_TRUE @ np.column_stack([R[:, 0], R[:, 1], t]) @ S
    img = cv2.warpPerspective(_board_bitmap(), H, SIZE, flags=cv2.INTER_AREA, borderValue=90)
    rng = np.random.default_rng(abs(int(distance * 1000 + 7 * sum(euler_deg))))
    return np.clip(img + rng.normal(0, 2.0, img.shape), 0, 255).astype(np.uint8)


VIEWS = [
    ((0, 0, 0), 0.55, (0.0, 0.0)),
    ((25, 0, 0), 0.6, (0.02, 0.0)),
    ((-25, 0, 5), 0.6, (0.0, 0.03)),
    ((0, 25, 0), 0.6, (-0.03, 0.0)),
    ((0, -25, -5), 0.6, (0.0, -0.02)),
    ((15, 20, 10), 0.5, (0.05, 0.03)),
    ((-20, 15, -10), 0.7, (-0.06, -0.04)),
    ((10, -20, 30), 0.65, (0.04, -0.05)),
    # steeper and closer, the board in the image's corners: they separate the focal length from the
    # distortion (with the eight views above alone fx is 0.7 % off, k2 and k3 absorbing it)
    ((40, 0, 0), 0.55, (0.05, 0.05)),
    ((-40, 0, 20), 0.55, (-0.05, 0.05)),
    ((0, 40, -20), 0.55, (0.05, -0.05)),
    ((0, -40, 45), 0.55, (-0.05, -0.05)),
    ((30, 30, 0), 0.45, (0.1, 0.07)),
    ((-30, 30, 0), 0.45, (-0.1, 0.07)),
    ((30, -30, 0), 0.45, (0.1, -0.07)),
    ((-30, -30, 0), 0.45, (-0.1, -0.07)),
]


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("chessboard")
    for i, v in enumerate(VIEWS):
        cv2.imwrite(str(d / f"view_{i:02d}.png"), _view(*v))
    cv2.imwrite(str(d / "blank.png"), np.full(SIZE[::-1], 128, np.uint8))  # no chessboard: skipped
    return d


def test_calibration_recovers_the_camera_matrix(folder):
    from rvhmpc.platform.camera.calibrate import calibrate_folder

    cal = calibrate_folder(folder, PATTERN, SQUARE)
    K = cal.intrinsics.K
    assert cal.skipped == ("blank.png",) and len(cal.used) == len(VIEWS)
    assert abs(K[0, 0] / K_TRUE[0, 0] - 1) <= FOCAL_TOL and abs(K[1, 1] / K_TRUE[1, 1] - 1) <= FOCAL_TOL, K
    assert np.all(np.abs(K[:2, 2] - K_TRUE[:2, 2]) <= CENTRE_TOL), K
    assert cal.rms < 0.5 and (cal.intrinsics.width, cal.intrinsics.height) == SIZE


def test_the_cli_writes_the_file_the_flight_camera_reads(folder, tmp_path, capsys):
    from rvhmpc.cli import main
    from rvhmpc.platform.camera import Intrinsics

    out = tmp_path / "cal" / "cam.yaml"
    assert (
        main(["camera", "calibrate", str(folder), "--pattern", "9x6", "--square", "0.03", "--out", str(out)])
        == 0
    )
    assert "fx" in capsys.readouterr().out
    intr = Intrinsics.from_file(out, 1, 1)
    assert (intr.width, intr.height) == SIZE and intr.dist.size == 5
    assert abs(intr.K[0, 0] / K_TRUE[0, 0] - 1) <= FOCAL_TOL


def test_too_few_views_or_a_wrong_pattern_is_a_named_error(folder, tmp_path, capsys):
    from rvhmpc.cli import main

    assert (
        main(["camera", "calibrate", str(folder), "--pattern", "7x5", "--out", str(tmp_path / "c.yaml")]) == 2
    )
    assert "inner corners" in capsys.readouterr().err
    assert main(["camera", "calibrate", str(tmp_path / "none"), "--out", str(tmp_path / "c.yaml")]) == 2
    assert "not a folder" in capsys.readouterr().err
    assert main(["camera", "calibrate", str(folder), "--pattern", "9by6"]) == 2
    assert "--pattern" in capsys.readouterr().err
