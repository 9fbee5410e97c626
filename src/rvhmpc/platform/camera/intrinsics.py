"""Camera intrinsics: the ideal pinhole of a field of view, or an OpenCV calibration file.

A calibration file is OpenCV's FileStorage format (YAML, XML or JSON, as written by ``cv2.FileStorage`` or
OpenCV's ``calibrateCamera`` samples) holding ``camera_matrix`` (3 x 3) and ``distortion_coefficients``
(4, 5, 8, 12 or 14 values); ``image_width`` and ``image_height`` are optional. Anything else is a
:class:`CalibrationError` naming the file, the node and the fix.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rvhmpc.errors import RvhmpcError
from rvhmpc.platform.camera._cv import cv2

__all__ = ["CalibrationError", "Intrinsics"]

#: Numbers of distortion coefficients OpenCV's models accept.
DISTORTION_SIZES = (4, 5, 8, 12, 14)


class CalibrationError(RvhmpcError, ValueError):
    """A camera calibration file is missing, unreadable or malformed (the message names the node)."""


@dataclass(frozen=True, eq=False)
class Intrinsics:
    """A calibrated camera.

    Attributes
    ----------
    K : (3, 3) ndarray  [px]
        Camera matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]].
    dist : (n,) ndarray
        OpenCV distortion coefficients (zeros: an ideal pinhole).
    width, height : int  [px]
    """

    K: NDArray[np.float64]
    dist: NDArray[np.float64]
    width: int
    height: int

    @classmethod
    def from_fov(cls, width: int, height: int, fov_deg: float, dist=None) -> Intrinsics:
        """Square pixels, principal point at the image centre, horizontal field of view ``fov_deg``, the
        distortion coefficients ``dist`` (default none)."""
        f = 0.5 * width / math.tan(math.radians(fov_deg) / 2.0)
        K = np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])
        d = np.zeros(5) if dist is None else np.asarray(dist, dtype=float).ravel()
        return cls(K, d, int(width), int(height))

    @classmethod
    def from_config(cls, cam) -> Intrinsics:
        """The camera of ``[camera]`` (a :class:`~rvhmpc.config.camera.CameraConfig`): its calibration file,
        or the pinhole of ``fov_deg`` with ``distortion``."""
        w, h = cam.resolution
        if cam.calibration is None:
            return cls.from_fov(w, h, cam.fov_deg, cam.distortion)
        return cls.from_file(cam.calibration, w, h)

    def write(self, path: str | Path) -> None:
        """Write OpenCV's FileStorage calibration file (YAML, or XML/JSON by the suffix) that
        :meth:`from_file` reads."""
        cv = cv2()
        fs = cv.FileStorage(str(path), cv.FILE_STORAGE_WRITE)
        try:
            fs.write("image_width", int(self.width))
            fs.write("image_height", int(self.height))
            fs.write("camera_matrix", np.asarray(self.K, dtype=float))
            fs.write("distortion_coefficients", np.asarray(self.dist, dtype=float).reshape(1, -1))
        finally:
            fs.release()

    @classmethod
    def from_file(cls, path: str | Path, width: int, height: int) -> Intrinsics:
        """Read an OpenCV FileStorage calibration (module docstring); ``width``/``height`` [px] are used
        when the file does not give ``image_width``/``image_height``.

        Raises
        ------
        CalibrationError
            Missing or unreadable file, a missing node, a wrong shape, non-finite or non-positive focal
            lengths.
        """
        p = Path(path)
        fix = "write it with cv2.FileStorage (camera_matrix: 3x3, distortion_coefficients: 1x5)"
        if not p.is_file():
            raise CalibrationError(f"camera.calibration: file {str(p)!r} does not exist; {fix}")
        cv = cv2()
        try:
            fs = cv.FileStorage(str(p), cv.FILE_STORAGE_READ)
            ok = fs.isOpened()
        except (cv.error, SystemError) as exc:  # OpenCV's parser error (SystemError on some builds)
            raise CalibrationError(
                f"camera.calibration: {str(p)!r} is not an OpenCV FileStorage file "
                f"({str(exc).strip().splitlines()[-1]}); {fix}"
            ) from None
        if not ok:
            raise CalibrationError(f"camera.calibration: cannot open {str(p)!r} as OpenCV FileStorage; {fix}")
        try:
            K = _matrix(fs, "camera_matrix", p, fix)
            dist = _matrix(fs, "distortion_coefficients", p, fix).ravel()
            w, h = (
                _integer(fs, name, default, p)
                for name, default in (("image_width", width), ("image_height", height))
            )
        finally:
            fs.release()
        if K.shape != (3, 3):
            raise CalibrationError(f"camera.calibration: {str(p)!r} camera_matrix must be 3x3, got {K.shape}")
        if not (K[0, 0] > 0 and K[1, 1] > 0 and np.allclose(K[2], [0, 0, 1])):
            raise CalibrationError(
                f"camera.calibration: {str(p)!r} camera_matrix needs fx, fy > 0 and a last "
                f"row [0, 0, 1], got {K.tolist()}"
            )
        if dist.size not in DISTORTION_SIZES:
            raise CalibrationError(
                f"camera.calibration: {str(p)!r} distortion_coefficients needs one of "
                f"{DISTORTION_SIZES} values, got {dist.size}"
            )
        return cls(K, dist, w, h)


def _matrix(fs, name: str, path: Path, fix: str) -> NDArray[np.float64]:
    node = fs.getNode(name)
    m = None if node.empty() else node.mat()
    if m is None:
        raise CalibrationError(f"camera.calibration: {str(path)!r} has no matrix node {name!r}; {fix}")
    m = np.asarray(m, dtype=float)
    if not np.all(np.isfinite(m)):
        raise CalibrationError(f"camera.calibration: {str(path)!r} {name} has non-finite entries")
    return m


def _integer(fs, name: str, default: int, path: Path) -> int:
    node = fs.getNode(name)
    if node.empty():
        return int(default)
    v = node.real()
    if not (v >= 16 and float(v).is_integer()):
        raise CalibrationError(f"camera.calibration: {str(path)!r} {name} must be an integer >= 16, got {v}")
    return int(v)
