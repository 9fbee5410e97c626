"""Configuration of the onboard camera that measures the deck (``[camera]``, used when ``deck.sensor =
"camera"``): the pinhole camera, its mounting on the body, its timing and noise, and the fiducial board."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from rvhmpc.errors import ConfigError

__all__ = ["CAMERA_DICTIONARIES", "DECK_SENSORS", "CameraConfig"]

#: Deck pose sources of the simulation (``deck.sensor``).
DECK_SENSORS = ("mocap", "camera")
#: White margin around each marker, as a fraction of its side (one cell of an 8-cell AprilTag 36h11).
QUIET_ZONE = 1.0 / 8.0
#: Numbers of distortion coefficients OpenCV's lens models take.
DISTORTION_SIZES = (4, 5, 8)
#: Marker dictionaries of ``camera.dictionary`` (OpenCV's ``cv2.aruco.DICT_*`` of the same name).
CAMERA_DICTIONARIES = ("apriltag_36h11", "apriltag_25h9", "4x4_50", "5x5_100", "6x6_250")


def _finite_tuple(name: str, values: tuple[float, ...], low: float, high: float) -> None:
    if not all(math.isfinite(v) and low <= v <= high for v in values):
        raise ConfigError(f"{name}: every entry must lie in [{low}, {high}], got {list(values)}")


@dataclass(frozen=True)
class CameraConfig:
    """A downward camera on the vehicle and the fiducial board on the deck it looks at.

    The camera is an ideal pinhole (square pixels, principal point at the image centre) of
    ``resolution`` and horizontal field of view ``fov_deg``, or the intrinsics of an OpenCV calibration
    file. Its frame (OpenCV: x right, y down, z along the optical axis) is, with ``mount_euler_deg`` zero,
    looking straight down with the image top towards the body's front; ``mount_euler_deg`` rotates it in
    the body frame (FLU).
    """

    resolution: tuple[int, int]
    """Image width and height [px]."""
    fov_deg: float
    """Horizontal field of view [deg] of the ideal pinhole (ignored with a ``calibration`` file)."""
    calibration: str | None = field(metadata={"none": "none"})
    """OpenCV FileStorage file (YAML/JSON with ``camera_matrix`` and ``distortion_coefficients``) whose
    intrinsics the detector uses, or "none" for the ideal pinhole of ``fov_deg``."""
    distortion: tuple[float, ...]
    """OpenCV distortion coefficients (k1, k2, p1, p2[, k3[, k4, k5, k6]]) of the ``fov_deg`` camera: the
    simulation renders through them and the detector's PnP undistorts with them (a calibration file
    brings its own)."""
    mount_offset: tuple[float, float, float]
    """Camera centre in the body frame (FLU) [m]."""
    mount_euler_deg: tuple[float, float, float]
    """(roll, pitch, yaw) [deg] of the camera mount in the body frame, applied to the straight-down
    camera: a positive pitch tilts the optical axis towards the body's -x (behind the vehicle)."""
    frame_rate: float
    """Frames per second [Hz]."""
    latency: float
    """Exposure-to-measurement latency [s] (image transfer, detection, pose): a frame exposed at t is
    delivered, stamped t, at t + latency."""
    exposure: float
    """Exposure time [s]: the image smears along the image motion over it (0 = no motion blur)."""
    pixel_noise: float
    """Standard deviation of the Gaussian pixel noise [grey levels of 255]."""
    dictionary: str
    """Marker family (``cv2.aruco.DICT_*`` of the same name, lower case)."""
    marker_sizes: tuple[float, ...]
    """Side of each marker's black square [m]; the marker ids are 0, 1, ... in this order."""
    marker_centers: tuple[tuple[float, ...], ...]
    """(x, y) of each marker's centre in the deck frame [m] (on the deck plane, deck x right in the
    marker's image)."""
    corner_std: float
    """Smallest corner noise [px] the pose covariance assumes (the reprojection RMS when larger)."""
    min_marker_pixels: float
    """Markers whose projected side is shorter than this [px] are not rendered (too small to decode)."""

    def _check_overlap(self) -> None:
        """Markers with their white quiet zones (QUIET_ZONE of their side around them) must not overlap."""
        n = len(self.marker_sizes)
        for i in range(n):
            for j in range(i + 1, n):
                reach = (1 + 2 * QUIET_ZONE) * (self.marker_sizes[i] + self.marker_sizes[j]) / 2
                (xi, yi), (xj, yj) = self.marker_centers[i], self.marker_centers[j]
                if abs(xi - xj) < reach and abs(yi - yj) < reach:
                    raise ConfigError(
                        f"marker_centers: markers {i} and {j} overlap (with their quiet zones of "
                        f"{QUIET_ZONE:g} of their side); move them apart or shrink marker_sizes"
                    )

    def __post_init__(self) -> None:
        w, h = self.resolution
        if not all(isinstance(v, int) and not isinstance(v, bool) and 16 <= v <= 8192 for v in (w, h)):
            raise ConfigError(f"resolution: width and height must be integers in [16, 8192] px, got {[w, h]}")
        if not (10 <= self.fov_deg <= 170):
            raise ConfigError(f"fov_deg: must be in [10, 170] deg (a pinhole), got {self.fov_deg}")
        if len(self.distortion) not in DISTORTION_SIZES:
            raise ConfigError(
                f"distortion: needs one of {DISTORTION_SIZES} coefficients (OpenCV's k1, k2, p1, p2, k3...), "
                f"got {len(self.distortion)}"
            )
        _finite_tuple("distortion", self.distortion, -10.0, 10.0)
        _finite_tuple("mount_offset", self.mount_offset, -2.0, 2.0)
        _finite_tuple("mount_euler_deg", self.mount_euler_deg, -180.0, 180.0)
        if not (0 < self.frame_rate <= 1000):
            raise ConfigError(f"frame_rate: must be in (0, 1000] Hz, got {self.frame_rate}")
        if not (0 <= self.latency <= 1.0):
            raise ConfigError(f"latency: must be in [0, 1] s, got {self.latency}")
        if not (0 <= self.exposure <= 1.0 / self.frame_rate):
            raise ConfigError(f"exposure: must be in [0, 1 / frame_rate] s, got {self.exposure}")
        if not (0 <= self.pixel_noise <= 100):
            raise ConfigError(f"pixel_noise: must be in [0, 100] grey levels, got {self.pixel_noise}")
        if self.dictionary not in CAMERA_DICTIONARIES:
            raise ConfigError(f"dictionary: must be one of {CAMERA_DICTIONARIES}, got {self.dictionary!r}")
        if not self.marker_sizes:
            raise ConfigError("marker_sizes: the board needs at least one marker")
        _finite_tuple("marker_sizes", self.marker_sizes, 0.005, 10.0)
        if len(self.marker_centers) != len(self.marker_sizes) or any(
            len(c) != 2 for c in self.marker_centers
        ):
            raise ConfigError(
                f"marker_centers: one [x, y] per marker size ({len(self.marker_sizes)}), "
                f"got {[list(c) for c in self.marker_centers]}"
            )
        for c in self.marker_centers:
            _finite_tuple("marker_centers", tuple(c), -100.0, 100.0)
        self._check_overlap()
        if not (0 < self.corner_std <= 10):
            raise ConfigError(f"corner_std: must be in (0, 10] px, got {self.corner_std}")
        if not (4 <= self.min_marker_pixels <= 1000):
            raise ConfigError(f"min_marker_pixels: must be in [4, 1000] px, got {self.min_marker_pixels}")
