"""Where the deck pose comes from: ``--deck SOURCE`` of ``rvhmpc fly``.

``mavlink:SYSID``
    ATT_POS_MOCAP (or LANDING_TARGET with a valid LOCAL_NED position) from MAVLink system SYSID on the
    vehicle's link, e.g. a motion-capture bridge that routes through the autopilot's network. Frames:
    NED world, FRD deck body, quaternion ``[w, x, y, z]`` (converted, :mod:`~rvhmpc.bridge.frames`).
``mavlink:SYSID@URL``
    The same messages on a separate MAVLink link ``URL`` (e.g. ``mavlink:2@udpin:127.0.0.1:14600``).
``camera:SOURCE``
    The vehicle's own camera looking at the deck's fiducial board (:mod:`~rvhmpc.bridge.camera_deck`).
``udp-json:HOST:PORT``
    UDP datagrams on HOST:PORT, each one or more lines ``{"t": s, "p": [x, y, z], "q": [...]}``, with an
    optional ``"frame"``: ``"ENU"`` (the default: ENU world, FLU deck body, ``q`` scalar-last
    ``[x, y, z, w]``) or ``"NED"`` (NED world, FRD deck body, ``q`` scalar-first ``[w, x, y, z]`` as
    MAVLink's); an optional ``"q_order"`` (``"xyzw"`` or ``"wxyz"``) overrides the frame's order. ``t``
    is the sender's time [s]; it orders the samples and, in lockstep, stamps them.

A malformed JSON line (or an unknown frame or order) counts as a non-finite deck pose: the supervisor
aborts on it, as on a NaN. A well-formed pose in the wrong frame is caught by the bridge's deck pose
sanity check (:func:`rvhmpc.bridge.supervisor.deck_pose_problem`).
"""

from __future__ import annotations

import json
import logging
import math
import socket
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from rvhmpc.bridge.frames import (
    attitude_from_mavlink,
    deck_measurement,
    measurement_finite,
    quat_wxyz_to_xyzw,
    quat_xyzw_to_wxyz,
    world_from_ned,
)
from rvhmpc.bridge.link import MavlinkLink, check_listen_url, open_link
from rvhmpc.errors import ConfigError
from rvhmpc.types import DeckMeasurement

__all__ = [
    "JSON_FRAMES",
    "DeckSourceSpec",
    "JsonUdpDeckSource",
    "MavlinkDeckSource",
    "deck_json_line",
    "parse_deck_source",
]

logger = logging.getLogger(__name__)

UDP_MAX = 65535


@dataclass(frozen=True)
class DeckSourceSpec:
    """A parsed ``--deck`` value."""

    kind: str
    """"mavlink" or "udp-json"."""
    system: int | None = None
    """MAVLink system id of the deck (kind "mavlink")."""
    url: str | None = None
    """Separate MAVLink URL (kind "mavlink"; None = the vehicle's link)."""
    host: str | None = None
    port: int | None = None


def parse_deck_source(spec: str, allow_remote: bool = False) -> DeckSourceSpec:
    """Parse ``--deck`` (see the module docstring).

    Raises
    ------
    ConfigError
        Naming ``--deck`` and the accepted forms.
    """
    forms = "mavlink:SYSID, mavlink:SYSID@URL, udp-json:HOST:PORT or camera:SOURCE"
    if spec.startswith("camera:"):  # the onboard camera: rvhmpc.bridge.camera_deck (issue 20)
        from rvhmpc.bridge.camera_deck import parse_camera_source

        return DeckSourceSpec("camera", url=parse_camera_source(spec[len("camera:") :], allow_remote).source)
    if spec.startswith("mavlink:"):
        sysid, _, url = spec[len("mavlink:") :].partition("@")
        if not sysid.isdigit() or not 1 <= int(sysid) <= 255:
            raise ConfigError(f"--deck: {spec!r}: the system id must be in 1-255 ({forms})")
        if url:
            check_listen_url(url, "--deck", allow_remote)
        return DeckSourceSpec("mavlink", system=int(sysid), url=url or None)
    if spec.startswith("udp-json:"):
        host, _, port = spec[len("udp-json:") :].rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ConfigError(f"--deck: {spec!r} needs HOST:PORT, e.g. udp-json:127.0.0.1:14660")
        check_listen_url(f"udpin:{host}:{port}", "--deck", allow_remote)
        return DeckSourceSpec("udp-json", host=host, port=int(port))
    raise ConfigError(f"--deck: {spec!r} is not a deck source; use {forms}")


#: ``"frame"`` of the udp-json format -> its default quaternion order.
JSON_FRAMES = {"ENU": "xyzw", "NED": "wxyz"}
JSON_Q_ORDERS = ("xyzw", "wxyz")


def deck_json_line(t: float, position: Any, q: Any, frame: str | None = None) -> str:
    """One line of the ``udp-json`` format (non-finite values as JSON's NaN token, which the reader takes).

    ``position`` and ``q`` are in ``frame``'s axes and order (module docstring); ``frame`` None writes no
    ``"frame"`` key (read as ENU).
    """
    obj: dict[str, Any] = {"t": float(t), "p": [float(v) for v in position], "q": [float(v) for v in q]}
    if frame is not None:
        obj["frame"] = frame
    return json.dumps(obj) + "\n"


def _json_pose(obj: dict) -> tuple[np.ndarray, np.ndarray]:
    """Position (ENU) and quaternion (FLU -> ENU, xyzw) of a parsed udp-json object."""
    p, q = np.asarray(obj["p"], float), np.asarray(obj["q"], float)
    if p.shape != (3,) or q.shape != (4,):
        raise ValueError("p needs 3 numbers and q 4")
    frame = str(obj.get("frame", "ENU")).upper()
    if frame not in JSON_FRAMES:
        raise ValueError(f"frame {obj.get('frame')!r} is not one of {sorted(JSON_FRAMES)}")
    order = str(obj.get("q_order", JSON_FRAMES[frame])).lower()
    if order not in JSON_Q_ORDERS:
        raise ValueError(f"q_order {obj.get('q_order')!r} is not one of {list(JSON_Q_ORDERS)}")
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q)) and np.linalg.norm(q) > 1e-9):
        return p, q  # the non-finite sample is the supervisor's (in either frame)
    if frame == "ENU":
        return p, (q if order == "xyzw" else quat_wxyz_to_xyzw(q))
    q_wxyz = q if order == "wxyz" else quat_xyzw_to_wxyz(q)
    return world_from_ned(p), attitude_from_mavlink(q_wxyz)


class JsonUdpDeckSource:
    """Listens for ``udp-json`` deck poses.

    Parameters
    ----------
    host, port : str, int
    stamp : callable
        ``stamp(sender_time) -> float`` [s], as for :class:`~rvhmpc.bridge.telemetry.Telemetry`.
    """

    def __init__(self, host: str, port: int, stamp: Callable[[float | None], float]) -> None:
        self.stamp = stamp
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.sock.bind((host, port))
        except OSError as exc:
            self.sock.close()
            raise ConfigError(f"--deck: cannot listen on {host}:{port}: {exc}") from None
        self.sock.setblocking(False)
        self.non_finite: list[str] = []
        self._last_t = -math.inf

    def fileno(self) -> int:
        return self.sock.fileno()

    def poll(self) -> list[DeckMeasurement]:
        """Every deck pose received since the last call."""
        out: list[DeckMeasurement] = []
        while True:
            try:
                data = self.sock.recv(UDP_MAX)
            except (BlockingIOError, InterruptedError):
                break
            for line in data.decode("utf-8", "replace").splitlines():
                if line.strip():
                    m = self._parse(line)
                    if m is not None:
                        out.append(m)
        return out

    def _parse(self, line: str) -> DeckMeasurement | None:
        try:
            obj = json.loads(line)
            t = float(obj["t"])
            p, q = _json_pose(obj)
        except (ValueError, KeyError, TypeError) as exc:
            self.non_finite.append(f"deck pose (malformed udp-json line: {exc})")
            return None
        if math.isfinite(t) and t < self._last_t:
            logger.debug("deck sample at t=%.3f older than %.3f: dropped", t, self._last_t)
            return None
        self._last_t = t if math.isfinite(t) else self._last_t
        m = deck_measurement(self.stamp(t), p, q)
        if not measurement_finite(m):
            self.non_finite.append("deck pose (udp-json sample has NaN/inf)")
        return m

    def take_non_finite(self) -> tuple[str, ...]:
        out, self.non_finite = tuple(self.non_finite), []
        return out

    def close(self) -> None:
        self.sock.close()


class MavlinkDeckSource:
    """Deck poses from a separate MAVLink link (``mavlink:SYSID@URL``); decoding as on the vehicle link,
    signed with ``bridge.signing_key`` when one is set (unsigned poses then dropped, counted in
    ``link.rejected``)."""

    def __init__(
        self,
        spec: DeckSourceSpec,
        stamp: Callable[[float | None], float],
        source_system: int,
        source_component: int,
        allow_remote: bool,
        signing_key: bytes | None = None,
    ) -> None:
        from rvhmpc.bridge.telemetry import Telemetry

        assert spec.url is not None and spec.system is not None
        self.link: MavlinkLink = open_link(
            spec.url,
            source_system,
            source_component,
            option="--deck",
            allow_remote=allow_remote,
            signing_key=signing_key,
        )
        self.telemetry = Telemetry(stamp, deck_system=spec.system)

    def fileno(self) -> int:
        return self.link.conn.fd

    def poll(self) -> list[DeckMeasurement]:
        for msg in self.link.messages():
            self.telemetry.handle(msg)
        out = list(self.telemetry.deck)
        self.telemetry.deck.clear()
        return out

    def take_non_finite(self) -> tuple[str, ...]:
        return self.telemetry.take_non_finite()

    def close(self) -> None:
        self.link.close()
