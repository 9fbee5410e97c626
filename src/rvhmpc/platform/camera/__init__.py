"""The onboard camera that measures the deck: a fiducial board rendered, detected and solved for.

Data flow (one frame): the vehicle's and the deck's poses at the exposure time ->
:func:`~rvhmpc.platform.camera.render.render_frame` (each marker of the :class:`FiducialBoard` warped by
its homography into a pinhole image, motion blur, pixel noise) -> :class:`BoardDetector` (OpenCV's
ArUco/AprilTag detector, IPPE PnP, the pose covariance) -> :func:`deck_measurement` (world frame, with the
vehicle's state at the exposure) -> the deck EKF. :class:`CameraDeckSensor` runs this at the frame rate
with the exposure latency inside a simulation (``deck.sensor = "camera"``).

OpenCV is imported on first use (the ``camera`` extra: ``pip install "rvhmpc[camera]"``); importing this
package does not need it, and a missing OpenCV is a :class:`CameraUnavailableError` naming the extra.
"""

from rvhmpc.platform.camera._cv import CameraUnavailableError
from rvhmpc.platform.camera.board import FiducialBoard
from rvhmpc.platform.camera.detect import BoardDetector, BoardPose
from rvhmpc.platform.camera.geometry import DOWN, matrix_to_euler, mount_rotation, project
from rvhmpc.platform.camera.intrinsics import CalibrationError, Intrinsics
from rvhmpc.platform.camera.render import Frame, noise_bank, render_frame
from rvhmpc.platform.camera.sensor import CameraDeckSensor, CameraSample, deck_measurement

__all__ = [
    "DOWN",
    "BoardDetector",
    "BoardPose",
    "CalibrationError",
    "CameraDeckSensor",
    "CameraSample",
    "CameraUnavailableError",
    "FiducialBoard",
    "Frame",
    "Intrinsics",
    "deck_measurement",
    "matrix_to_euler",
    "mount_rotation",
    "noise_bank",
    "project",
    "render_frame",
]
