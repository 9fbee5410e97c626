"""Composition of the bridge and of the stand-in from typed arguments (the CLI's ``fly`` and ``vehicle``)."""

from __future__ import annotations

import json
import logging
import select
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rvhmpc.bridge.camera_deck import camera_sources, check_camera_source
from rvhmpc.bridge.clock import LockstepClock, RealTimeClock
from rvhmpc.bridge.flightlog import FlightLogWriter
from rvhmpc.bridge.fly import Bridge
from rvhmpc.bridge.handshake import deck_is_vehicle_error
from rvhmpc.bridge.link import check_listen_url, open_link, read_signing_key
from rvhmpc.bridge.sources import JsonUdpDeckSource, MavlinkDeckSource, parse_deck_source
from rvhmpc.bridge.standin import StandIn
from rvhmpc.bridge.standin_setup import VehicleFault, parse_deck_output
from rvhmpc.bridge.telemetry import Telemetry
from rvhmpc.config import Config, config_to_dict
from rvhmpc.errors import ConfigError
from rvhmpc.mission import LandingPilot, LandingResult
from rvhmpc.tube.design import AxisTube
from rvhmpc.types import DeckMeasurement, VehicleState

__all__ = ["run_fly", "run_vehicle", "warm_up"]

logger = logging.getLogger(__name__)


class _Pump:
    """Waits on the vehicle link and the deck sources together, then drains the link."""

    def __init__(self, bridge: Bridge, sources: Sequence[Any]) -> None:
        self.bridge, self.sources = bridge, list(sources)

    def __call__(self, timeout: float) -> None:
        if timeout > 0:
            fds = [self.bridge.link.conn.fd, *(s.fileno() for s in self.sources)]
            try:
                select.select(fds, [], [], timeout)
            except (OSError, ValueError):  # pragma: no cover - a closed descriptor
                pass
        self.bridge.pump(0.0)
        for s in self.sources:
            self.bridge.pending_deck.extend(s.poll())
            self.bridge.pending_notes.extend(s.take_non_finite())


def warm_up(pilot: LandingPilot) -> float:
    """Run the pilot once through a hold and a landing step on a synthetic level deck, then reset it.

    The first MPC step compiles the solver kernels (seconds on a cold numba cache); a flight must not pay
    that in its first landing step. The reset pilot is the same as a new one (:meth:`LandingPilot.reset`).

    Returns
    -------
    float  [s]
        Wall time it took.
    """
    t0 = time.perf_counter()
    dt = pilot.cfg.mpc.dt
    for k in range(5):
        pilot.observe(DeckMeasurement(k * dt, np.zeros(3), np.zeros(3)))
    vehicle = VehicleState.hover([0.5, 0.0, 1.2], t=4 * dt)
    pilot.step(4 * dt, vehicle)
    pilot.engage(4 * dt)
    pilot.step(4 * dt, vehicle)
    pilot.reset()
    return time.perf_counter() - t0


def run_fly(
    cfg: Config,
    connect: str,
    deck: str = "mavlink:2",
    *,
    arm: bool = False,
    log_path: str | Path | None = None,
    lockstep: bool = False,
    tubes: Mapping[str, AxisTube] | None = None,
) -> LandingResult:
    """Fly one landing through the vehicle at ``connect`` (see :mod:`rvhmpc.bridge.fly`).

    Parameters
    ----------
    cfg : Config
        The whole configuration: ``[bridge]``, ``[supervisor]``, the pilot's and the vehicle's.
    connect : str
        MAVLink URL of the vehicle (``--connect``).
    deck : str
        Deck source (``--deck``, :mod:`rvhmpc.bridge.sources`).
    arm : bool
        Arm the vehicle if needed (``--arm``).
    log_path : str or Path, optional
        Flight log (JSON lines, docs/flight-log.md); None keeps it in memory only.
    lockstep : bool
        Step with the loopback stand-in's simulated clock instead of the wall clock.
    tubes : mapping, optional
        Pre-designed tubes (default: the cache of ``cfg``).

    Raises
    ------
    ConfigError, BridgeInputError
        Bad options or a vehicle that cannot be flown (the CLI's exit code 2).
    """
    bs = cfg.bridge
    spec, key = _checked_input(cfg, connect, deck, lockstep)  # bad input fails before the slow set-up
    pilot = LandingPilot.from_config(cfg, tubes)
    warm = warm_up(pilot)
    logger.info("controller ready (first step %.2f s)", warm)
    link = open_link(
        connect,
        bs.source_system,
        bs.source_component,
        option="--connect",
        allow_remote=bs.allow_remote,
        signing_key=key,
    )
    holder: dict[str, Any] = {}

    def stamp(msg_time: float | None) -> float:
        return holder["clock"].stamp(msg_time)

    same_link = spec.kind == "mavlink" and spec.url is None
    tel = Telemetry(stamp, deck_system=spec.system if same_link else None, lockstep=lockstep)
    header = {
        "url": connect,
        "deck_source": deck,
        "lockstep": lockstep,
        "arm": arm,
        "warm_up_s": warm,
        "config": config_to_dict(cfg),
    }
    sources: list[Any] = []
    try:
        sources.extend(_deck_sources(spec, stamp, bs, same_link, key))
        sources.extend(camera_sources(spec, cfg, tel, stamp, lockstep))  # the onboard camera (issue 20)
        with FlightLogWriter(log_path, header) as log:
            bridge = Bridge(cfg, pilot, link, tel, None, log, arm, camera=spec.kind == "camera")
            holder["clock"] = bridge.clock = _clock(cfg, link, tel, _Pump(bridge, sources), lockstep)
            result = bridge.run()
    finally:
        for s in sources:
            s.close()
        link.close()
    logger.info("%s: %s", result.outcome.value, result.message)
    return result


def _checked_input(cfg: Config, connect: str, deck: str, lockstep: bool) -> tuple[Any, bytes | None]:
    """The parsed ``--deck`` and the signing key, or the named error of a bad option or field."""
    bs = cfg.bridge
    spec = parse_deck_source(deck, bs.allow_remote)
    if spec.kind == "mavlink" and spec.system == bs.source_system:
        raise deck_is_vehicle_error(
            spec.system, f"bridge.source_system = {bs.source_system}: a companion shares its vehicle's id"
        )
    check_camera_source(spec, cfg, lockstep)  # the onboard camera (issue 20)
    check_listen_url(connect, "--connect", bs.allow_remote)
    key = None if bs.signing_key is None else read_signing_key(bs.signing_key, "bridge.signing_key")
    if not cfg.deck.use_ekf:
        raise ConfigError("deck.use_ekf: a flight has no true deck motion to read; set deck.use_ekf = true")
    return spec, key


def _deck_sources(spec: Any, stamp: Any, bs: Any, same_link: bool, key: bytes | None) -> list[Any]:
    if spec.kind == "camera":
        return []  # built with the telemetry: rvhmpc.bridge.camera_deck.open_camera_deck
    if spec.kind == "udp-json":
        return [JsonUdpDeckSource(spec.host, spec.port, stamp)]
    if not same_link:
        return [MavlinkDeckSource(spec, stamp, bs.source_system, bs.source_component, bs.allow_remote, key)]
    return []


def _clock(cfg: Config, link: Any, tel: Telemetry, pump: _Pump, lockstep: bool) -> Any:
    if not lockstep:
        return RealTimeClock(cfg.mpc.dt, pump)

    def reply(t: float) -> None:
        link.mav.system_time_send(0, round(t * 1000))

    return LockstepClock(tel.ticks, pump, reply, cfg.bridge.lockstep_timeout)


def run_vehicle(
    cfg: Config,
    listen: str,
    deck: str = "mocap",
    *,
    lockstep: bool = False,
    faults: Sequence[VehicleFault] = (),
    result_path: str | Path | None = None,
    camera: str | None = None,
) -> dict[str, Any]:
    """Run the loopback PX4 stand-in on ``listen`` until the flight ends (see :mod:`rvhmpc.bridge.standin`);
    ``camera`` (``tcp:HOST:PORT``) serves its camera's frames
    (:class:`~rvhmpc.bridge.camera_stream.StandInCamera`).

    Returns
    -------
    dict
        :meth:`StandIn.result`, also written to ``result_path`` as JSON when given.
    """
    out = parse_deck_output(deck)
    s = cfg.standin
    key = None if s.signing_key is None else read_signing_key(s.signing_key, "standin.signing_key")
    link = open_link(listen, 1, 1, option="--listen", allow_remote=cfg.bridge.allow_remote, signing_key=key)
    standin = None
    try:
        standin = StandIn(cfg, link, out, lockstep=lockstep, faults=tuple(faults))
        if camera is not None:  # the stand-in's camera (issue 20)
            from rvhmpc.bridge.camera_stream import StandInCamera, parse_camera_output

            standin.camera = StandInCamera(cfg, standin.deck, *parse_camera_output(camera))
        result = standin.run()
    finally:
        if standin is not None and standin.camera is not None:
            standin.camera.close()
        link.close()
    if result_path is not None:
        p = Path(result_path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(result, indent=1, default=float))
    logger.info(
        "stand-in: %s after %.1f s simulated (%.1f s wall)",
        result["outcome"],
        result["sim_time"],
        result["wall_time"],
    )
    return result
