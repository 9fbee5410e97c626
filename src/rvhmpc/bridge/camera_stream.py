"""Where the flight camera's frames come from, and the loopback stand-in's camera that serves them.

:class:`CaptureFrames`
    ``cv2.VideoCapture`` of a device index, a video file (or an image sequence such as ``img_%04d.png``) or
    a network stream URL. A reader thread grabs the frames (a device blocks until its next one; a file is
    replayed at its frame rate) and stamps each with the bridge's clock when it was grabbed; the newest
    :data:`QUEUE_FRAMES` wait for the bridge (older ones are dropped: a late frame is worth less than the
    next one). A pipe makes the queue waitable (:meth:`fileno`), so the bridge's ``select`` wakes on a
    frame.
:class:`StandInFrames`
    The stand-in's frame stream (``standin://HOST:PORT``): TCP, each frame a header
    (:data:`HEADER`: magic, exposure time [s, the stand-in's clock], width, height) and width x height
    grey bytes. Read without a thread: in lockstep the frames of a tick are processed in that tick.
:class:`StandInCamera`
    ``rvhmpc vehicle --camera tcp:HOST:PORT``: renders what the vehicle's camera sees of the deck board
    (:class:`~rvhmpc.platform.camera.CameraDeckSensor`'s rendering: the whole frame, the true vehicle
    state and deck pose at each exposure, pixel noise, motion blur, lens distortion) at
    ``camera.frame_rate``, each sent ``camera.latency`` after its exposure, to every connected client.
"""

from __future__ import annotations

import ipaddress
import logging
import os
import socket
import struct
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rvhmpc.errors import ConfigError, RvhmpcError

__all__ = [
    "HEADER",
    "CameraSourceError",
    "CaptureFrames",
    "RawFrame",
    "StandInCamera",
    "StandInFrames",
    "is_loopback",
    "parse_camera_output",
]

logger = logging.getLogger(__name__)

#: Frame header of the stand-in's stream: magic, exposure time [s], width, height [px] (little endian).
HEADER = struct.Struct("<4sdHH")
MAGIC = b"RVHF"
#: Frames waiting for the bridge (the newest kept).
QUEUE_FRAMES = 2
#: Seconds the bridge keeps trying to connect to the stand-in's frame server.
CONNECT_TIMEOUT = 10.0


class CameraSourceError(RvhmpcError, RuntimeError):
    """The camera cannot be opened or stopped delivering frames (the message names ``--deck``)."""


@dataclass(frozen=True, eq=False)
class RawFrame:
    """One grabbed image.

    Attributes
    ----------
    image : (h, w) uint8 ndarray
        Grey levels.
    arrival : float  [s]
        When it was grabbed / received, on the bridge's clock.
    sender_time : float or None  [s]
        Its exposure time on the sender's clock (the stand-in's), when the transport carries one.
    """

    image: NDArray[np.uint8]
    arrival: float
    sender_time: float | None = None


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _grey(image: NDArray[np.uint8]) -> NDArray[np.uint8]:
    from rvhmpc.platform.camera._cv import cv2

    if image.ndim == 3:
        return cv2().cvtColor(image, cv2().COLOR_BGR2GRAY)
    return image


class CaptureFrames:
    """Frames of ``cv2.VideoCapture(source)`` (module docstring).

    Parameters
    ----------
    source : int or str
        Device index, file path or stream URL.
    stamp : callable
        ``stamp(None) -> float`` [s]: the bridge's clock now.
    realtime_file : bool
        Replay a file at its frame rate (``CAP_PROP_FPS``); otherwise every frame, as fast as they are taken.

    Raises
    ------
    CameraSourceError
        OpenCV cannot open ``source``.
    """

    def __init__(
        self, source: int | str, stamp: Callable[[float | None], float], realtime_file: bool
    ) -> None:
        from rvhmpc.platform.camera._cv import cv2

        cv = cv2()
        self.source, self.stamp = source, stamp
        self.cap = cv.VideoCapture(source)
        if not self.cap.isOpened():
            raise CameraSourceError(f"--deck: camera:{source}: OpenCV cannot open it (VideoCapture)")
        self.size = (int(self.cap.get(cv.CAP_PROP_FRAME_WIDTH)), int(self.cap.get(cv.CAP_PROP_FRAME_HEIGHT)))
        fps = float(self.cap.get(cv.CAP_PROP_FPS) or 0.0)
        self.is_file = isinstance(source, str) and "://" not in source
        self.period = 1.0 / fps if (realtime_file and self.is_file and fps > 0) else 0.0
        self.lossless = self.is_file and not realtime_file  # a file read as fast as it is taken: no drops
        self.queue: deque[RawFrame] = deque(maxlen=QUEUE_FRAMES)
        self.lock = threading.Lock()
        self.ended = False
        self.grabbed = self.dropped = 0
        self._r, self._w = os.pipe()
        os.set_blocking(self._r, False)
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, name="camera-capture", daemon=True)
        self.thread.start()

    def _run(self) -> None:
        t0 = time.perf_counter()
        k = 0
        while not self._stop.is_set():
            ok, image = self.cap.read()
            if not ok:
                self.ended = True
                logger.info("camera:%s: no more frames after %d", self.source, self.grabbed)
                break
            if self.period > 0:
                wait = t0 + k * self.period - time.perf_counter()
                if wait > 0:
                    self._stop.wait(wait)
            k += 1
            while self.lossless and len(self.queue) == QUEUE_FRAMES and not self._stop.is_set():
                time.sleep(1e-3)
            frame = RawFrame(_grey(image), self.stamp(None))
            with self.lock:
                if len(self.queue) == self.queue.maxlen:
                    self.dropped += 1
                self.queue.append(frame)
                self.grabbed += 1
            try:
                os.write(self._w, b"f")
            except OSError:  # pragma: no cover - closed while writing
                break

    def fileno(self) -> int:
        return self._r

    def read(self) -> list[RawFrame]:
        """The frames grabbed since the last call (at most :data:`QUEUE_FRAMES`), oldest first."""
        try:
            while os.read(self._r, 4096):
                pass
        except BlockingIOError:
            pass
        with self.lock:
            out = list(self.queue)
            self.queue.clear()
        return out

    def close(self) -> None:
        self._stop.set()
        self.thread.join(timeout=2.0)
        self.cap.release()
        for fd in (self._r, self._w):
            os.close(fd)


class StandInFrames:
    """The stand-in's frame stream on TCP ``host:port`` (module docstring), connected within ``timeout``.

    Raises
    ------
    CameraSourceError
        Nothing accepts the connection within ``timeout`` [s, wall].
    """

    def __init__(
        self, host: str, port: int, stamp: Callable[[float | None], float], timeout: float = CONNECT_TIMEOUT
    ) -> None:
        self.stamp = stamp
        deadline = time.perf_counter() + timeout
        while True:
            try:
                self.sock = socket.create_connection((host, port), timeout=1.0)
                break
            except OSError as exc:
                if time.perf_counter() > deadline:
                    raise CameraSourceError(
                        f"--deck: camera:standin://{host}:{port}: no frame server ({exc}); start "
                        f"rvhmpc vehicle --camera tcp:{host}:{port}"
                    ) from None
                time.sleep(0.1)
        self.sock.setblocking(False)
        self.buffer = bytearray()
        self.ended = False

    def fileno(self) -> int:
        return self.sock.fileno()

    def read(self) -> list[RawFrame]:
        """Every complete frame received since the last call, oldest first."""
        while True:
            try:
                data = self.sock.recv(1 << 20)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                data = b""
            if not data:
                self.ended = True
                break
            self.buffer += data
        out = []
        while len(self.buffer) >= HEADER.size:
            magic, t, w, h = HEADER.unpack_from(self.buffer)
            if magic != MAGIC:
                raise CameraSourceError("--deck: camera:standin://: not a stand-in frame stream (bad magic)")
            n = HEADER.size + w * h
            if len(self.buffer) < n:
                break
            image = np.frombuffer(bytes(self.buffer[HEADER.size : n]), np.uint8).reshape(h, w)
            del self.buffer[:n]
            out.append(RawFrame(image, self.stamp(None), float(t)))
        return out

    def close(self) -> None:
        self.sock.close()


class StandInCamera:
    """The stand-in's camera and frame server (module docstring).

    Parameters
    ----------
    cfg : Config
        ``[camera]``, ``deck.size``, ``scenario.seed``.
    deck : DeckMotion
        The stand-in's deck (its clock).
    host, port : str, int
        Where to listen (loopback unless ``bridge.allow_remote``).
    """

    def __init__(self, cfg: Any, deck: Any, host: str, port: int) -> None:
        from rvhmpc.platform.camera.sensor import CameraDeckSensor

        if not is_loopback(host) and not cfg.bridge.allow_remote:
            raise ConfigError(
                f"--camera: tcp:{host}:{port} would listen on the network; use 127.0.0.1 or set "
                "bridge.allow_remote = true"
            )
        rng = np.random.default_rng(np.random.SeedSequence(cfg.scenario.seed).spawn(4)[3])
        self.sensor = CameraDeckSensor(cfg.camera, deck, cfg.deck.size, rng, roi=False)
        self.server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.server.bind((host, port))
        except OSError as exc:
            self.server.close()
            raise ConfigError(f"--camera: cannot listen on tcp:{host}:{port}: {exc}") from None
        self.server.listen(2)
        self.server.setblocking(False)
        self.clients: list[socket.socket] = []
        self.sent = 0

    def _accept(self) -> None:
        while True:
            try:
                conn, _ = self.server.accept()
            except (BlockingIOError, InterruptedError):
                return
            conn.setblocking(True)
            conn.settimeout(5.0)
            self.clients.append(conn)

    def publish(self, t: float, state: Any) -> None:
        """Record the vehicle's true state at ``t`` [s]; send every frame due by then."""
        self._accept()
        for t_exp in self.sensor.due(t, state):
            if not self.clients:
                continue  # nobody watches: no need to render
            image = self.sensor.render(t_exp, roi=False).image
            h, w = image.shape
            msg = HEADER.pack(MAGIC, t_exp, w, h) + np.ascontiguousarray(image).tobytes()
            for c in list(self.clients):
                try:
                    c.sendall(msg)
                except OSError as exc:
                    logger.warning("stand-in camera: client dropped (%s)", exc)
                    self.clients.remove(c)
                    c.close()
            self.sent += 1

    def close(self) -> None:
        for c in self.clients:
            c.close()
        self.server.close()


def parse_camera_output(spec: str) -> tuple[str, int]:
    """``tcp:HOST:PORT`` (``rvhmpc vehicle --camera``) -> (host, port)."""
    host, _, port = spec.removeprefix("tcp:").rpartition(":")
    if not spec.startswith("tcp:") or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError(f"--camera: {spec!r}; use tcp:HOST:PORT, e.g. tcp:127.0.0.1:14670")
    return host, int(port)
