"""``rvhmpc fly --deck camera:SOURCE``: the deck measured in flight by the vehicle's own camera.

``SOURCE`` is

``INDEX``
    a camera device (``cv2.VideoCapture(INDEX)``: ``camera:0`` is /dev/video0);
``FILE``
    a video file or an image sequence (``frames/img_%04d.png``), replayed at its frame rate;
``URL``
    a network stream OpenCV's FFmpeg reads (``rtsp://``, ``http://``, ``udp://``, ...);
``standin://HOST:PORT``
    the frames of the loopback stand-in (``rvhmpc vehicle --camera tcp:HOST:PORT``,
    :mod:`~rvhmpc.bridge.camera_stream`).

Each frame, as in the simulation (:mod:`rvhmpc.platform.camera`): the ``[camera]`` board's markers
found by :class:`~rvhmpc.platform.camera.BoardDetector` with the intrinsics and distortion of the
calibration file (``--calibration`` or ``camera.calibration``, OpenCV's FileStorage format; a missing or
bad one is a :class:`~rvhmpc.platform.camera.CalibrationError` before anything is flown), the PnP pose and
its covariance, moved to the world frame with the vehicle's own state at the exposure time (the ODOMETRY
history the bridge receives, interpolated; the camera mount of ``[camera]``), then the pilot's deck EKF.
A frame without the board is a dropout: nothing is fused and the EKF predicts through it.

Time: a frame grabbed at t on the bridge's clock was exposed at t - ``camera.latency`` (in flight the
latency is the part of the pipeline before the grab: exposure, read-out, transfer; the detection's own
time passes on the bridge's clock before the measurement reaches the EKF). In lockstep the stand-in's
frames carry their exposure time, used as is; other sources cannot run in lockstep.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rvhmpc.bridge.camera_stream import CaptureFrames, RawFrame, StandInFrames, is_loopback
from rvhmpc.config import Config
from rvhmpc.errors import ConfigError
from rvhmpc.types import DeckMeasurement, VehicleState

__all__ = [
    "CameraDeckSource",
    "CameraSpec",
    "camera_intrinsics",
    "camera_sources",
    "check_camera_source",
    "open_camera_deck",
    "parse_camera_source",
]

logger = logging.getLogger(__name__)

#: Vehicle states kept for the interpolation at the exposure times (ODOMETRY at 50 Hz: 2 s).
STATE_HISTORY = 100
#: Tracking: the next frame is searched first around the last detection's corners, their bounding box
#: grown by this fraction of its size on each side plus TRACK_PAD px (the whole frame when nothing is
#: found there): what an onboard pipeline does to stay within its budget on a full frame.
TRACK_MARGIN, TRACK_PAD = 0.5, 16
#: A frame exposed longer than this before the oldest kept state, or after the newest, is not measured [s].
STATE_REACH = 0.1


@dataclass(frozen=True)
class CameraSpec:
    """A parsed ``camera:SOURCE``."""

    kind: str
    """"device", "file", "url" or "standin"."""
    source: str
    """The text after ``camera:``."""
    index: int | None = None
    host: str | None = None
    port: int | None = None


def parse_camera_source(text: str, allow_remote: bool = False) -> CameraSpec:
    """Parse the ``SOURCE`` of ``--deck camera:SOURCE`` (module docstring).

    Raises
    ------
    ConfigError
        Naming ``--deck``: an empty source, a missing file, a malformed ``standin://`` address.
    """
    forms = "camera:INDEX, camera:FILE, camera:URL or camera:standin://HOST:PORT"
    if not text:
        raise ConfigError(f"--deck: 'camera:' needs a source: {forms}")
    if text.isdigit():
        return CameraSpec("device", text, index=int(text))
    if text.startswith("standin://"):
        host, _, port = text[len("standin://") :].rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ConfigError(f"--deck: camera:{text!r} needs standin://HOST:PORT ({forms})")
        if not allow_remote and not is_loopback(host):
            raise ConfigError(
                f"--deck: camera:{text}: {host} is not this machine; set bridge.allow_remote = true"
            )
        return CameraSpec("standin", text, host=host, port=int(port))
    if "://" in text:
        return CameraSpec("url", text)
    if "%" not in text and not Path(text).is_file():
        raise ConfigError(f"--deck: camera:{text}: no such video file ({forms})")
    return CameraSpec("file", text)


class CameraDeckSource:
    """Deck measurements from camera frames (module docstring); the bridge's deck-source interface
    (``fileno``, ``poll``, ``take_non_finite``, ``close``).

    Parameters
    ----------
    frames : CaptureFrames or StandInFrames
        Where the images come from (``read() -> list[RawFrame]``, ``fileno()``, ``close()``).
    cam : CameraConfig
        The board, the mount, ``latency``, ``corner_std``, ``min_marker_pixels``.
    intrinsics : Intrinsics
        From the calibration file.
    telemetry : Telemetry
        The vehicle link's decoder: its ``state`` (ODOMETRY) is recorded at every poll.
    lockstep : bool
        Use the stand-in's exposure times as they are.
    """

    def __init__(self, frames: Any, cam: Any, intrinsics: Any, telemetry: Any, lockstep: bool) -> None:
        from rvhmpc.platform.camera import BoardDetector, FiducialBoard, mount_rotation

        self.frames, self.cam, self.intrinsics, self.tel = frames, cam, intrinsics, telemetry
        self.lockstep = lockstep
        self.board = FiducialBoard.from_config(cam)
        self.detector = BoardDetector(
            self.board, intrinsics.K, intrinsics.dist, cam.corner_std, cam.min_marker_pixels
        )
        self.R_bc = mount_rotation(cam.mount_euler_deg)
        self.t_bc = np.asarray(cam.mount_offset, dtype=float)
        self.history: deque[tuple[float, VehicleState]] = deque(maxlen=STATE_HISTORY)
        self.stats = {
            "frames": 0,
            "detected": 0,
            "tracked": 0,
            "no_state": 0,
            "wrong_size": 0,
            "detect_s": 0.0,
        }
        self._roi: tuple[int, int, int, int] | None = None
        self.non_finite: list[str] = []

    def fileno(self) -> int:
        return self.frames.fileno()

    def record_state(self) -> None:
        """Keep the telemetry's latest vehicle state (if new) for the exposure-time interpolation."""
        st = self.tel.state
        if st is not None and (not self.history or st.t > self.history[-1][0]):
            self.history.append((float(st.t), st))

    def poll(self) -> list[DeckMeasurement]:
        """The measurements of the frames received since the last call (dropouts give none)."""
        self.record_state()
        out = []
        for f in self.frames.read():
            m = self.measure(f.image, self.exposure_time(f))
            if m is not None:
                out.append(m)
        return out

    def exposure_time(self, frame: RawFrame) -> float:
        """[s] on the bridge's clock (module docstring, Time)."""
        if self.lockstep and frame.sender_time is not None:
            return float(frame.sender_time)
        return frame.arrival - self.cam.latency

    def camera_pose(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(R_wc, p_wc) at ``t`` from the vehicle history; None when ``t`` is out of its reach."""
        from rvhmpc.platform.camera.sensor import camera_world_pose, interpolate_state

        h = self.history
        if not h or t < h[0][0] - STATE_REACH or t > h[-1][0] + STATE_REACH:
            return None
        pairs = list(zip(h, list(h)[1:])) or [(h[0], h[0])]
        a, b = next(((a, b) for a, b in pairs if t <= b[0]), pairs[-1])
        p, _, q, _ = interpolate_state(a, b, t)
        return camera_world_pose(p, q, self.R_bc, self.t_bc)

    def measure(self, image: np.ndarray, t: float) -> DeckMeasurement | None:
        """The world-frame deck measurement of ``image`` exposed at ``t`` [s]; None for a dropout (no
        board, no vehicle state then, or an image that is not the calibrated size)."""
        from rvhmpc.platform.camera.sensor import deck_measurement

        self.stats["frames"] += 1
        h, w = image.shape[:2]
        if (w, h) != (self.intrinsics.width, self.intrinsics.height):
            if not self.stats["wrong_size"]:
                logger.error(
                    "camera: a %dx%d frame, but the calibration is for %dx%d: frames ignored",
                    w,
                    h,
                    self.intrinsics.width,
                    self.intrinsics.height,
                )
            self.stats["wrong_size"] += 1
            return None
        pose_wc = self.camera_pose(t)
        if pose_wc is None:
            self.stats["no_state"] += 1
            return None
        t0 = time.perf_counter()
        pose = self.detect(image if image.ndim == 2 else image[..., 0])
        self.stats["detect_s"] += time.perf_counter() - t0
        if pose is None:
            return None
        self.stats["detected"] += 1
        return deck_measurement(pose, *pose_wc, t)

    def detect(self, image: np.ndarray) -> Any:
        """The board pose in ``image`` (a :class:`~rvhmpc.platform.camera.BoardPose`, or None), searched
        first in the region of the last detection (:data:`TRACK_MARGIN`)."""
        if self._roi is not None:
            u0, v0, u1, v1 = self._roi
            pose = self.detector.detect(image[v0:v1, u0:u1], offset=(u0, v0))
            if pose is not None:
                self.stats["tracked"] += 1
                self._roi = _track(pose.corners, image.shape)
                return pose
        pose = self.detector.detect(image)
        self._roi = None if pose is None else _track(pose.corners, image.shape)
        return pose

    def take_non_finite(self) -> tuple[str, ...]:
        out, self.non_finite = tuple(self.non_finite), []
        return out

    def close(self) -> None:
        s = self.stats
        n = max(s["frames"], 1)
        logger.info(
            "camera: %d frames, %d with the board (%d found in the tracked region), %d without a vehicle "
            "state, %d of the wrong size; detection %.1f ms per frame",
            s["frames"],
            s["detected"],
            s["tracked"],
            s["no_state"],
            s["wrong_size"],
            1e3 * s["detect_s"] / n,
        )
        self.frames.close()


def _track(corners: np.ndarray, shape: tuple[int, ...]) -> tuple[int, int, int, int]:
    """(u0, v0, u1, v1) [px]: the region searched first in the next frame (:data:`TRACK_MARGIN`)."""
    c = corners.reshape(-1, 2)
    lo, hi = c.min(axis=0), c.max(axis=0)
    grow = TRACK_MARGIN * (hi - lo) + TRACK_PAD
    lo, hi = np.floor(lo - grow), np.ceil(hi + grow) + 1
    h, w = shape[:2]
    return int(max(lo[0], 0)), int(max(lo[1], 0)), int(min(hi[0], w)), int(min(hi[1], h))


def camera_intrinsics(cfg: Config, text: str, lockstep: bool) -> Any:
    """The :class:`~rvhmpc.platform.camera.Intrinsics` of ``camera.calibration`` for ``--deck camera:TEXT``
    (checked before the bridge's slow set-up).

    Raises
    ------
    ConfigError
        No calibration file, or a source that cannot run in lockstep.
    CalibrationError
        A missing or malformed calibration file.
    """
    from rvhmpc.platform.camera import Intrinsics

    cam = cfg.camera
    if cam.calibration is None:
        raise ConfigError(
            "camera.calibration: --deck camera: needs the camera's calibration file (OpenCV FileStorage "
            "with camera_matrix and distortion_coefficients): pass --calibration FILE or set "
            "camera.calibration (rvhmpc camera calibrate writes one)"
        )
    if lockstep and parse_camera_source(text, cfg.bridge.allow_remote).kind != "standin":
        raise ConfigError(f"--lockstep: camera:{text} has no simulated clock; only camera:standin:// does")
    return Intrinsics.from_file(cam.calibration, *cam.resolution)


def open_camera_deck(
    text: str,
    cfg: Config,
    telemetry: Any,
    stamp: Callable[[float | None], float],
    lockstep: bool,
) -> CameraDeckSource:
    """The deck source of ``--deck camera:TEXT`` with ``camera.calibration``'s intrinsics.

    Raises
    ------
    ConfigError
        No calibration file, or a source that cannot run in lockstep.
    CalibrationError
        A missing or malformed calibration file.
    CameraSourceError
        OpenCV cannot open the source, or its frame size is not the calibration's.
    """
    from rvhmpc.bridge.camera_stream import CameraSourceError

    spec = parse_camera_source(text, cfg.bridge.allow_remote)
    cam = cfg.camera
    intrinsics = camera_intrinsics(cfg, text, lockstep)
    if spec.kind == "standin":
        frames: Any = StandInFrames(spec.host, spec.port, stamp)
    else:
        frames = CaptureFrames(
            spec.index if spec.kind == "device" else spec.source, stamp, realtime_file=True
        )
        size = frames.size
        if size[0] > 0 and size != (intrinsics.width, intrinsics.height):
            frames.close()
            raise CameraSourceError(
                f"--deck: camera:{text} delivers {size[0]}x{size[1]} frames, the calibration "
                f"{cam.calibration} is for {intrinsics.width}x{intrinsics.height}"
            )
    return CameraDeckSource(frames, cam, intrinsics, telemetry, lockstep)


def check_camera_source(spec: Any, cfg: Config, lockstep: bool) -> None:
    """:func:`camera_intrinsics` of a parsed ``--deck`` (a :class:`~rvhmpc.bridge.sources.DeckSourceSpec`)
    of kind "camera"; nothing for the other kinds."""
    if spec.kind == "camera":
        camera_intrinsics(cfg, spec.url, lockstep)


def camera_sources(
    spec: Any, cfg: Config, telemetry: Any, stamp: Callable[[float | None], float], lockstep: bool
) -> list[CameraDeckSource]:
    """``[open_camera_deck(...)]`` for a parsed ``--deck`` of kind "camera", else ``[]``."""
    if spec.kind != "camera":
        return []
    return [open_camera_deck(spec.url, cfg, telemetry, stamp, lockstep)]
