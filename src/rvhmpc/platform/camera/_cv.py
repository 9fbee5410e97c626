"""The lazy import of OpenCV: the camera lives in the ``camera`` extra; nothing else needs it."""

from __future__ import annotations

from types import ModuleType

from rvhmpc.errors import RvhmpcError

__all__ = ["CameraUnavailableError", "cv2"]

_CV2: ModuleType | None = None


class CameraUnavailableError(RvhmpcError, ImportError):
    """OpenCV (with ``cv2.aruco``) is missing: the camera deck sensor needs the ``camera`` extra."""


def cv2() -> ModuleType:
    """The ``cv2`` module, imported on first use and set to one thread (the camera's budget is one core).

    Raises
    ------
    CameraUnavailableError
        OpenCV >= 4.7 (``cv2.aruco.ArucoDetector``) is not installed.
    """
    global _CV2
    if _CV2 is None:
        try:
            import cv2 as mod
        except ImportError as exc:
            raise CameraUnavailableError(
                "deck.sensor = 'camera' needs OpenCV: pip install 'rvhmpc[camera]' "
                f"(opencv-python-headless >= 4.7); the import failed: {exc}"
            ) from None
        if not hasattr(getattr(mod, "aruco", None), "ArucoDetector"):
            raise CameraUnavailableError(
                f"OpenCV {mod.__version__} has no cv2.aruco.ArucoDetector: pip install 'rvhmpc[camera]' "
                "(opencv-python-headless >= 4.7)"
            )
        mod.setNumThreads(1)
        _CV2 = mod
    return _CV2
