"""Markers found in an image and the board pose they give, with the pose's covariance.

1. ``cv2.aruco.ArucoDetector`` finds the markers (sub-pixel corner refinement); ids not on the board are
   ignored.
2. ``cv2.solvePnPGeneric`` with IPPE (the planar-target solver; both of its solutions are scored) gives
   the camera-from-deck pose from every detected corner, refined by Levenberg-Marquardt.
3. The covariance of (rvec, tvec) is the Gauss-Newton one, sigma^2 (J^T J)^-1, with J the Jacobian of the
   projected corners (``cv2.projectPoints``) and sigma the corner noise: the reprojection RMS (corrected
   for the 6 fitted parameters), at least ``camera.corner_std``. It therefore grows with the distance
   (fewer pixels per metre), shrinks with the number and spread of the markers, and grows with the
   reprojection error.

No marker (or too few corners) is a dropout: :meth:`BoardDetector.detect` returns None, never raises.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rvhmpc.platform.camera._cv import cv2
from rvhmpc.platform.camera.board import FiducialBoard

__all__ = ["BoardDetector", "BoardPose"]

#: Fewest corners for a pose (one marker).
MIN_CORNERS = 4
#: Sub-pixel corner refinement: half-window [px], and its largest fraction of a marker cell. Measured on
#: rendered frames (tests/test_camera.py): corners within 0.5 px rms of the exact projection, no bias.
#: (OpenCV's AprilTag refinement reaches 0.1 px but costs 20-60 ms per noisy frame.)
SUBPIX_WINDOW, SUBPIX_RELATIVE_WINDOW = 3, 0.5


@dataclass(frozen=True, eq=False)
class BoardPose:
    """The camera-from-deck pose of one image.

    Attributes
    ----------
    R_cd : (3, 3) ndarray
        Camera-from-deck rotation.
    t_cd : (3,) ndarray  [m]
        Deck origin in the camera frame.
    rvec : (3,) ndarray  [rad]
        Rodrigues vector of ``R_cd``.
    covariance : (6, 6) ndarray
        Covariance of (rvec, tvec) [rad^2, rad m, m^2].
    ids : (n,) int ndarray
        Detected board markers.
    corners : (n, 4, 2) ndarray  [px]
        Their detected corners (full-frame pixels).
    reprojection_rms : float  [px]
    """

    R_cd: NDArray[np.float64]
    t_cd: NDArray[np.float64]
    rvec: NDArray[np.float64]
    covariance: NDArray[np.float64]
    ids: NDArray[np.int_]
    corners: NDArray[np.float64]
    reprojection_rms: float

    @property
    def n_markers(self) -> int:
        return int(self.ids.size)


class BoardDetector:
    """Detects the board's markers and solves the board pose.

    Parameters
    ----------
    board : FiducialBoard
    K : (3, 3) ndarray  [px]
    dist : (n,) ndarray
        OpenCV distortion coefficients.
    corner_std : float  [px]
        Smallest corner noise the covariance assumes.
    min_marker_pixels : float  [px]
        Smallest marker side searched for.
    """

    def __init__(self, board: FiducialBoard, K, dist, corner_std: float, min_marker_pixels: float) -> None:
        cv = cv2()
        self.board = board
        self.K = np.asarray(K, dtype=float)
        self.dist = np.asarray(dist, dtype=float)
        self.corner_std = float(corner_std)
        self.min_marker_pixels = float(min_marker_pixels)
        self.params = cv.aruco.DetectorParameters()
        self.params.cornerRefinementMethod = cv.aruco.CORNER_REFINE_SUBPIX
        # a window of at most half a cell: the corner's neighbourhood without the data cells next to it
        self.params.cornerRefinementWinSize = SUBPIX_WINDOW
        self.params.relativeCornerRefinmentWinSize = SUBPIX_RELATIVE_WINDOW
        self.detector = cv.aruco.ArucoDetector(board.dictionary, self.params)

    def find_markers(self, image: NDArray[np.uint8], offset=(0, 0)) -> tuple[NDArray[np.int_], NDArray]:
        """(ids, (n, 4, 2) corners [px]) of the board's markers in ``image`` (a region of interest whose
        top-left pixel is ``offset``; the corners are in the frame of ``offset``)."""
        if image.size == 0 or min(image.shape) < 8:
            return np.zeros(0, int), np.zeros((0, 4, 2))
        # the smallest marker perimeter, as a fraction of the image's larger side (OpenCV's convention)
        self.params.minMarkerPerimeterRate = min(1.0, 4.0 * self.min_marker_pixels / max(image.shape))
        self.detector.setDetectorParameters(self.params)
        corners, ids, _ = self.detector.detectMarkers(image)
        if ids is None or len(ids) == 0:
            return np.zeros(0, int), np.zeros((0, 4, 2))
        ids = ids.ravel().astype(int)
        c = np.array(corners, dtype=float).reshape(-1, 4, 2) + np.asarray(offset, dtype=float)
        keep = ids < self.board.n_markers
        return ids[keep], c[keep]

    def detect(self, image: NDArray[np.uint8], offset=(0, 0), scale: float = 1.0) -> BoardPose | None:
        """The board pose in ``image``, or None when no marker of the board is found (a dropout).

        ``image`` is a region of interest whose top-left pixel is ``offset`` in the frame decimated by
        ``scale`` (a :class:`~rvhmpc.platform.camera.render.Frame`'s fields); poses use full-frame pixels.
        """
        ids, corners = self.find_markers(image, offset)
        corners = (corners + 0.5) / scale - 0.5
        if 4 * ids.size < MIN_CORNERS:
            return None
        return self.solve(ids, corners)

    def solve(self, ids: NDArray[np.int_], corners: NDArray[np.float64]) -> BoardPose | None:
        """PnP of detected corners (module docstring, steps 2 and 3); None if OpenCV finds no pose."""
        cv = cv2()
        obj = self.board.object_points(ids)
        img = corners.reshape(-1, 2)
        try:
            n, rvecs, tvecs, errs = cv.solvePnPGeneric(obj, img, self.K, self.dist, flags=cv.SOLVEPNP_IPPE)
        except cv.error:
            return None
        if n == 0:
            return None
        best = int(np.argmin(np.ravel(errs)))
        rvec, tvec = cv.solvePnPRefineLM(obj, img, self.K, self.dist, rvecs[best].copy(), tvecs[best].copy())
        proj, jac = cv.projectPoints(obj, rvec, tvec, self.K, self.dist)
        res = proj.reshape(-1, 2) - img
        m = res.size
        rms = float(np.sqrt(np.sum(res**2) / max(m - 6, 1)))
        sigma = max(self.corner_std, rms)
        J = jac[:, :6]
        try:
            cov = sigma**2 * np.linalg.inv(J.T @ J)
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(cov)) or tvec.ravel()[2] <= 0:
            return None
        R, _ = cv.Rodrigues(rvec)
        return BoardPose(
            R,
            tvec.ravel().copy(),
            rvec.ravel().copy(),
            0.5 * (cov + cov.T),
            ids,
            corners,
            float(np.sqrt(np.mean(res**2))),
        )
