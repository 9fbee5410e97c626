"""Camera calibration from chessboard images: the OpenCV-format file the flight camera reads.

Every image of a folder (PNG, JPEG, BMP, TIFF) is searched for the chessboard's ``pattern`` of inner
corners (``cv2.findChessboardCorners``, refined to sub-pixel by ``cv2.cornerSubPix``); the views where it
is found give ``cv2.calibrateCamera`` (Zhang's method: the camera matrix and the five distortion
coefficients k1, k2, p1, p2, k3). The result is written with :meth:`Intrinsics.write` (``camera_matrix``,
``distortion_coefficients``, ``image_width``, ``image_height``, and the RMS reprojection error), which
:meth:`Intrinsics.from_file` reads back (``camera.calibration``, ``rvhmpc fly --calibration``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rvhmpc.platform.camera._cv import cv2
from rvhmpc.platform.camera.intrinsics import CalibrationError, Intrinsics

__all__ = ["IMAGE_SUFFIXES", "MIN_VIEWS", "Calibration", "calibrate_chessboard", "calibrate_folder"]

logger = logging.getLogger(__name__)

#: Image files read from a calibration folder.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
#: Fewest views with the whole chessboard found (Zhang's method needs 3; more constrain the distortion).
MIN_VIEWS = 3
#: cv2.cornerSubPix half-window [px] and its stopping rule.
SUBPIX_WINDOW = 5
_SUBPIX_CRITERIA = (3, 50, 1e-4)  # cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, iterations, eps


@dataclass(frozen=True, eq=False)
class Calibration:
    """A camera calibrated from chessboard views.

    Attributes
    ----------
    intrinsics : Intrinsics
    rms : float  [px]
        RMS reprojection error of every corner of every used view.
    used : tuple of str
        The views where the chessboard was found.
    skipped : tuple of str
        The views where it was not.
    """

    intrinsics: Intrinsics
    rms: float
    used: tuple[str, ...]
    skipped: tuple[str, ...]


def _board_points(pattern: tuple[int, int], square: float) -> NDArray[np.float32]:
    cols, rows = pattern
    obj = np.zeros((rows * cols, 3), np.float32)
    obj[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square
    return obj


def calibrate_chessboard(
    images: list[NDArray[np.uint8]], pattern: tuple[int, int], square: float, names: list[str] | None = None
) -> Calibration:
    """Calibrate from grey (or BGR) images of a chessboard.

    Parameters
    ----------
    images : list of (h, w) or (h, w, 3) uint8 ndarray
        Views of the same camera (one size).
    pattern : (int, int)
        Inner corners per row and per column (a 10 x 7 squares board has 9 x 6).
    square : float  [m]
        Side of a square (scales only the board poses, not the intrinsics).
    names : list of str, optional
        Names of the views in messages.

    Raises
    ------
    CalibrationError
        Views of different sizes, or fewer than :data:`MIN_VIEWS` with the chessboard found.
    """
    cv = cv2()
    names = names or [f"image {i}" for i in range(len(images))]
    obj = _board_points(pattern, square)
    size = None
    obj_pts, img_pts, used, skipped = [], [], [], []
    for img, name in zip(images, names):
        grey = cv.cvtColor(img, cv.COLOR_BGR2GRAY) if img.ndim == 3 else img
        if size is None:
            size = grey.shape[::-1]
        elif grey.shape[::-1] != size:
            raise CalibrationError(f"camera calibrate: {name} is {grey.shape[::-1]}, the first view {size}")
        found, corners = cv.findChessboardCorners(
            grey, tuple(pattern), flags=cv.CALIB_CB_ADAPTIVE_THRESH | cv.CALIB_CB_NORMALIZE_IMAGE
        )
        if not found:
            skipped.append(name)
            continue
        win = (SUBPIX_WINDOW, SUBPIX_WINDOW)
        corners = cv.cornerSubPix(grey, corners, win, (-1, -1), _SUBPIX_CRITERIA)
        obj_pts.append(obj)
        img_pts.append(corners)
        used.append(name)
    if len(used) < MIN_VIEWS:
        raise CalibrationError(
            f"camera calibrate: the {pattern[0]}x{pattern[1]} chessboard (inner corners) was found in "
            f"{len(used)} of {len(names)} views; at least {MIN_VIEWS} are needed (check --pattern: inner "
            "corners, one less than the squares, per row and column)"
        )
    rms, K, dist, _, _ = cv.calibrateCamera(obj_pts, img_pts, size, None, None)
    logger.info("calibrated from %d views (%d skipped): rms %.3f px", len(used), len(skipped), rms)
    intr = Intrinsics(np.asarray(K, float), np.asarray(dist, float).ravel(), int(size[0]), int(size[1]))
    return Calibration(intr, float(rms), tuple(used), tuple(skipped))


def calibrate_folder(folder: str | Path, pattern: tuple[int, int], square: float) -> Calibration:
    """:func:`calibrate_chessboard` of every image in ``folder`` (:data:`IMAGE_SUFFIXES`, sorted by name).

    Raises
    ------
    CalibrationError
        No such folder, no image in it, an unreadable image, or too few views with the chessboard.
    """
    cv = cv2()
    d = Path(folder)
    if not d.is_dir():
        raise CalibrationError(f"camera calibrate: {str(d)!r} is not a folder of chessboard images")
    files = sorted(p for p in d.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise CalibrationError(f"camera calibrate: no image ({', '.join(IMAGE_SUFFIXES)}) in {str(d)!r}")
    images = []
    for p in files:
        img = cv.imread(str(p), cv.IMREAD_GRAYSCALE)
        if img is None:
            raise CalibrationError(f"camera calibrate: OpenCV cannot read {str(p)!r}")
        images.append(img)
    return calibrate_chessboard(images, pattern, square, [p.name for p in files])
