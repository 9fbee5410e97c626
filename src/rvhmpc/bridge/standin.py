"""``rvhmpc vehicle``: a loopback stand-in for PX4 with the simulated X500 and the moving deck.

It is not PX4 (``docs/px4-standin.md`` lists what it emulates and what it does not). It speaks the
subset of PX4's MAVLink behaviour the bridge relies on: HEARTBEAT with PX4 custom modes, COMMAND_LONG
mode changes and arming answered by COMMAND_ACK, PX4's offboard rules (:mod:`~rvhmpc.bridge.px4_emulation`),
SET_ATTITUDE_TARGET body rates (or an attitude) + normalised thrust, ODOMETRY (NED; the velocity in
LOCAL_NED as PX4 >= 1.14 streams it, or in FRD body axes as older PX4 did: ``standin.odometry_velocity``),
PARAM_REQUEST_READ answered by PARAM_VALUE (:func:`~rvhmpc.bridge.px4_emulation.px4_params`),
EXTENDED_SYS_STATE landed state and
STATUSTEXT. The world is ``rvhmpc land``'s (:func:`~rvhmpc.bridge.standin_setup.build_world`): the
vehicle is :class:`RotorPyPlant` of ``[vehicle]`` in the wind of ``[wind]``, the deck is ``[deck]`` and
its pose, with the noise of ``deck.noise_position`` and
``deck.noise_angle``, is published as motion capture would: ATT_POS_MOCAP or LANDING_TARGET from MAVLink
system ``standin.deck_system`` on the same link, or ``udp-json`` lines.

The vehicle starts at ``scenario.initial_offset`` above the deck centre, disarmed and held there (the
stand-in does not simulate a take-off; physics starts when it is armed, rotors at hover speed), or armed
in Hold with ``standin.start_armed``. Normalised thrust u maps to ``u * max_thrust`` (a linear thrust
curve). After touchdown the vehicle stays attached to the deck (no contact dynamics).

Time runs in real time (100 Hz physics, ODOMETRY and deck pose at ``state_rate``/``deck_rate``), or in
lockstep with the bridge (:mod:`~rvhmpc.bridge.clock`): one control period per tick, SYSTEM_TIME ticks
exempt from the simulated link faults. If the bridge stops answering for ``lockstep_timeout`` wall
seconds the stand-in runs on without waiting, so PX4's offboard-loss rule can be exercised.

Faults for tests: :mod:`~rvhmpc.bridge.standin_setup`.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import socket
import time
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from rvhmpc.bridge import frames
from rvhmpc.bridge.clock import freeze_heap
from rvhmpc.bridge.link import MavlinkLink
from rvhmpc.bridge.px4 import Px4Mode, TypeMask, encode_custom_mode
from rvhmpc.bridge.px4_emulation import ModeMachine, PositionController, attitude_rates, px4_params
from rvhmpc.bridge.sources import deck_json_line
from rvhmpc.bridge.standin_setup import (
    STATE_JUMP,
    DeckOutput,
    FaultKind,
    VehicleFault,
    build_world,
    touchdown_dict,
)
from rvhmpc.bridge.telemetry import param_to_wire
from rvhmpc.config import Config
from rvhmpc.mission.touchdown import TouchdownDetector, TouchdownReport, deck_angular_velocity
from rvhmpc.types import Command, DeckState, VehicleState

__all__ = ["StandIn"]

logger = logging.getLogger(__name__)

_NAN_COV = [math.nan] + [0.0] * 20
_LANDED_ON_GROUND, _LANDED_IN_AIR = 1, 2
_MAV_FRAME_LOCAL_NED, _MAV_FRAME_BODY_FRD = 1, 12
_RATES_NEEDED = TypeMask.BODY_ROLL_RATE_IGNORE | TypeMask.BODY_PITCH_RATE_IGNORE | TypeMask.THROTTLE_IGNORE


class StandIn:
    """The loopback vehicle (module docstring).

    Parameters
    ----------
    cfg : Config
        ``[standin]``; the vehicle, wind, deck, scenario, touchdown and ``mpc.dt`` of the world.
    link : MavlinkLink
    deck_out : DeckOutput
    lockstep : bool
    faults : sequence of VehicleFault
    """

    def __init__(
        self,
        cfg: Config,
        link: MavlinkLink,
        deck_out: DeckOutput | None = None,
        *,
        lockstep: bool = False,
        faults: tuple[VehicleFault, ...] = (),
    ) -> None:
        self.cfg, self.s = cfg, cfg.standin
        self.link, self.lockstep, self.faults = link, lockstep, tuple(faults)
        self.deck_out = deck_out if deck_out is not None else DeckOutput()
        self.vehicle = cfg.vehicle
        world = build_world(cfg)
        self.deck, self.sensor, self.plant = world.deck, world.sensor, world.plant
        start = self.state = world.start
        self.detector = TouchdownDetector.from_config(cfg)
        self.modes = ModeMachine(self.s, armed=self.s.start_armed)
        self.position_loop = PositionController(
            self.vehicle.mass, self.vehicle.max_thrust, self.vehicle.max_body_rates
        )
        self._loop_mode: Px4Mode | None = None
        self.flying = self.s.start_armed
        self.tick_dt = self.cfg.mpc.dt if lockstep else self.s.physics_dt
        self.deck_enc = link.encoder(self.s.deck_system, 1)
        self._json_sock = (
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) if self.deck_out.kind == "udp-json" else None
        )
        self.setpoint: tuple[float, np.ndarray, np.ndarray | None] | None = None
        """(normalised thrust, FRD rates, target attitude matrix FLU -> ENU or None for rates)."""
        self.sp_stats = {
            "received": 0,
            "invalid": 0,
            "invalid_examples": [],
            "max_thrust": 0.0,
            "max_abs_rates_frd": [0.0, 0.0, 0.0],
        }
        self.touchdown: TouchdownReport | None = None
        self.params = px4_params(cfg)
        self.track: list[list[float]] = []
        """Per tick: [t, height of the centre of mass above the deck centre, least foot clearance, speed]."""
        self.min_clearance_since_setpoint = math.inf
        self._attached: tuple[np.ndarray, np.ndarray] | None = None
        self._hold_sp: tuple[np.ndarray, float] | None = (
            (start.position.copy(), start.yaw) if self.flying else None
        )
        self._texts: list[str] = []
        self._last_pub: dict[str, float] = {}
        self._hb_armed: bool | None = None
        self._landed_reported: int | None = None
        self._fired: set[int] = set()
        self._replied: float | None = None
        self.partner_lost_t: float | None = None
        self._waiting = True
        self._disarmed_t: float | None = None
        self.camera: Any = None  # the camera's frame server (rvhmpc.bridge.camera_stream.StandInCamera)

    # ------------------------------------------------------------------ faults and timing
    def _t_rel(self, t: float) -> float | None:
        t0 = self.modes.offboard_entered_t
        return None if t0 is None else t - t0

    def _fault(self, kind: FaultKind, t: float, consume: bool = False) -> bool:
        for i, f in enumerate(self.faults):
            if f.kind is kind and f.active(self._t_rel(t), i in self._fired):
                if consume and f.duration == 0:
                    self._fired.add(i)
                return True
        return False

    def _due(self, name: str, t: float, rate: float | None) -> bool:
        last = self._last_pub.get(name)
        if last is not None and rate is not None and t - last < 1.0 / rate - 1e-9:
            return False
        self._last_pub[name] = t
        return True

    # ------------------------------------------------------------------ input
    def _drain(self, t: float) -> None:
        dropped = self._fault(FaultKind.LINK_DROP, t)
        for msg in self.link.messages():
            kind = msg.get_type()
            if kind == "SYSTEM_TIME":
                self._replied = msg.time_boot_ms * 1e-3
                continue
            if dropped:
                continue
            if kind == "SET_ATTITUDE_TARGET":
                self._on_setpoint(msg, t)
            elif kind == "PARAM_REQUEST_READ" and msg.target_system in (0, 1):
                self._answer_param(msg)
            elif kind == "COMMAND_LONG" and msg.target_system in (0, 1):
                params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
                result = self.modes.command(t, msg.command, params)
                self.link.mav.command_ack_send(
                    msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
                )
                self._after_command(t)

    def _answer_param(self, msg: Any) -> None:
        name = (
            msg.param_id if isinstance(msg.param_id, str) else bytes(msg.param_id).decode("ascii", "replace")
        )
        name = name.rstrip("\x00")
        names = list(self.params)
        if name not in self.params:
            logger.info("stand-in: PARAM_REQUEST_READ of %r, a parameter it does not emulate", name)
            return
        value, ptype = self.params[name]
        self.link.mav.param_value_send(
            name.encode(), param_to_wire(value, ptype), ptype, len(names), names.index(name)
        )

    def _after_command(self, t: float) -> None:
        if self.modes.armed and not self.flying and not self.modes.landed:
            self.flying = True
            self.plant.reset(dataclasses.replace(self.state, t=t))
            self._texts.append("Armed")
        if self.modes.mode in (Px4Mode.HOLD, Px4Mode.LAND) and self._hold_sp is None:
            self._hold_sp = (np.asarray(self.state.position, float).copy(), self.state.yaw)
        if self.modes.mode is Px4Mode.OFFBOARD:
            self._hold_sp = None

    def _on_setpoint(self, msg: Any, t: float) -> None:
        if msg.target_system not in (0, 1):
            return
        u = float(msg.thrust)
        rates = np.array([msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate], dtype=float)
        attitude = not msg.type_mask & TypeMask.ATTITUDE_IGNORE
        q = np.asarray(msg.q, dtype=float) if attitude else None
        problem = None
        if msg.type_mask & TypeMask.THROTTLE_IGNORE or (not attitude and msg.type_mask & _RATES_NEEDED):
            problem = f"type_mask {msg.type_mask}: expected body rates or an attitude, with the thrust"
        elif not (math.isfinite(u) and np.all(np.isfinite(rates)) and (q is None or np.all(np.isfinite(q)))):
            problem = f"non-finite setpoint (thrust {u}, rates {rates.tolist()}, q {q})"
        elif q is not None and abs(float(np.linalg.norm(q)) - 1.0) > 1e-3:
            problem = f"attitude q {q.tolist()} is not a unit quaternion"
        elif not 0.0 <= u <= 1.0:
            problem = f"thrust {u} outside [0, 1]"
        st = self.sp_stats
        st["received"] += 1
        if problem is not None:
            st["invalid"] += 1
            if len(st["invalid_examples"]) < 5:
                st["invalid_examples"].append(f"t={t:.2f}: {problem}")
            logger.warning("stand-in: invalid setpoint ignored: %s", problem)
            return
        st["attitude"] = st.get("attitude", 0) + int(attitude)
        st["max_thrust"] = max(st["max_thrust"], u)
        if not attitude:
            st["max_abs_rates_frd"] = np.maximum(st["max_abs_rates_frd"], np.abs(rates)).tolist()
        target = None if q is None else Rotation.from_quat(frames.attitude_from_mavlink(q)).as_matrix()
        self.setpoint = (u, rates, target)
        self.modes.setpoint_received(t)
        self.min_clearance_since_setpoint = math.inf

    # ------------------------------------------------------------------ physics
    def _command(self, h: float) -> Command:
        mode, v = self.modes.mode, self.vehicle
        if mode is Px4Mode.OFFBOARD and self.setpoint is not None:
            self._loop_mode = None
            u, rates, target = self.setpoint
            body = frames.body_from_frd(rates) if target is None else attitude_rates(self.state, target)
            return Command(u * v.max_thrust, np.clip(body, -v.max_body_rates, v.max_body_rates), np.zeros(3))
        if self._hold_sp is None:
            self._hold_sp = (np.asarray(self.state.position, float).copy(), self.state.yaw)
        if mode is not self._loop_mode:
            self.position_loop.reset()
            self._loop_mode = mode
        v_z = -self.s.land_speed if mode is Px4Mode.LAND else None
        return self.position_loop.command(self.state, self._hold_sp[0], self._hold_sp[1], h, v_z_sp=v_z)

    def _advance(self, t: float) -> None:
        """Physics from ``t`` to ``t + tick_dt`` (sub-steps of ``physics_dt`` with touchdown checks)."""
        if self._attached is not None:  # on the deck: no dynamics to integrate
            self.state = self._attached_state(t + self.tick_dt)
            return
        if not self.flying:  # held at the start point
            self.state = dataclasses.replace(self.state, t=t + self.tick_dt)
            return
        n = max(1, round(self.tick_dt / self.s.physics_dt))
        h = self.tick_dt / n
        for i in range(n):
            if self._attached is not None:
                self.state = self._attached_state(t + (i + 1) * h)
                continue
            cmd = self._command(h) if self.modes.armed else Command(0.0, np.zeros(3), np.zeros(3))
            self.state = self.plant.step(cmd, h)
            deck = self.deck.state(self.state.t)
            clearance = float(np.min(self.detector.clearances(self.state, deck)))
            self.min_clearance_since_setpoint = min(self.min_clearance_since_setpoint, clearance)
            td = self.detector.check(self.state, deck) if clearance <= 0.0 else None
            if td is not None:
                self._on_touchdown(td, deck)

    def _on_touchdown(self, td: TouchdownReport, deck: DeckState) -> None:
        self.touchdown = td
        self.modes.on_touchdown(td.time)
        r_d = deck.rotation
        self._attached = (
            r_d.T @ self.state.rotation,
            r_d.T @ (np.asarray(self.state.position) - deck.position),
        )
        self.state = self._attached_state(td.time)
        failed = [c.value for c in td.reasons(self.cfg.touchdown)]
        text = self.modes.update(td.time)  # COM_DISARM_LAND = 0: disarmed at the touchdown itself
        if text is not None:
            self._texts.append(text)
        self._texts.append(f"Touchdown: err {td.position_error:.2f} m, vn {td.normal_speed:.2f} m/s")
        logger.info(
            "stand-in: touchdown at t=%.2f s, position error %.3f m, normal speed %.2f m/s%s",
            td.time,
            td.position_error,
            td.normal_speed,
            f", failed: {failed}" if failed else "",
        )

    def _attached_state(self, t: float) -> VehicleState:
        r_rel, p_rel = self._attached
        d = self.deck.state(t)
        r = d.rotation @ r_rel
        offset = d.rotation @ p_rel
        omega = deck_angular_velocity(d)
        return VehicleState.from_quaternion(
            t,
            d.position + offset,
            d.velocity + np.cross(omega, offset),
            Rotation.from_matrix(r).as_quat(),
            r.T @ omega,
        )

    # ------------------------------------------------------------------ output
    def _publish(self, t: float) -> None:
        if self._fault(FaultKind.LINK_DROP, t):
            return
        mav, lock = self.link.mav, self.lockstep
        if self._due("heartbeat", t, 1.0) or self.modes.armed != self._hb_armed:
            self._last_pub["heartbeat"], self._hb_armed = t, self.modes.armed  # at once on (dis)arming
            base = 1 | (128 if self.modes.armed else 0)
            mav.heartbeat_send(2, 12, base, encode_custom_mode(self.modes.mode), 4 if self.modes.armed else 3)
        if not self._fault(FaultKind.STATE_STOP, t) and self._due(
            "state", t, None if lock else self.s.state_rate
        ):
            self._send_odometry(t)
        landed = _LANDED_IN_AIR if self.flying and not self.modes.landed else _LANDED_ON_GROUND
        if landed != self._landed_reported or self._due("ess", t, 5.0):
            mav.extended_sys_state_send(0, landed)
            self._landed_reported = landed
        if not self._fault(FaultKind.DECK_STOP, t) and self._due(
            "deck", t, None if lock else self.s.deck_rate
        ):
            self._send_deck(t)
        for text in self._texts:
            mav.statustext_send(6, text.encode()[:50])
        self._texts.clear()
        if self.camera is not None:
            self.camera.publish(t, self.state)

    def _send_odometry(self, t: float) -> None:
        state = self.state
        if self._fault(FaultKind.STATE_JUMP, t):
            state = dataclasses.replace(state, position=state.position + np.asarray(STATE_JUMP))
        p, v, q, w = frames.vehicle_state_to_ned(state)
        child = _MAV_FRAME_LOCAL_NED  # PX4 >= 1.14: the velocity in LOCAL_NED
        if self.s.odometry_velocity == "body":  # older PX4: in FRD body axes
            v, child = Rotation.from_quat(frames.quat_wxyz_to_xyzw(q)).as_matrix().T @ v, _MAV_FRAME_BODY_FRD
        self.link.mav.odometry_send(round(t * 1e6), 1, child, *p, q, *v, *w, _NAN_COV, _NAN_COV, 0, 8, 100)

    def _send_deck(self, t: float) -> None:
        m = self.sensor.measure(t)
        p, q_enu = m.position, Rotation.from_euler("xyz", m.euler).as_quat()
        if self._fault(FaultKind.DECK_NAN, t, consume=True):
            p, q_enu = np.full(3, math.nan), np.full(4, math.nan)
        q_ned = frames.attitude_to_mavlink(q_enu) if np.all(np.isfinite(q_enu)) else q_enu[[3, 0, 1, 2]]
        p_ned = frames.world_to_ned(p)
        if self.deck_out.kind == "udp-json":
            frame = self.deck_out.frame
            ned = frame is not None and frame.startswith("NED")
            label = frame if frame in ("ENU", "NED") else None  # "NED-unlabelled": NED without the key
            line = deck_json_line(t, p_ned if ned else p, q_ned if ned else q_enu, label)
            self._json_sock.sendto(line.encode(), (self.deck_out.host, self.deck_out.port))
            return
        usec = round(t * 1e6)
        if self.deck_out.kind == "landing-target":
            self.deck_enc.landing_target_send(usec, 0, 1, 0.0, 0.0, 0.0, 0.0, 0.0, *p_ned, q_ned, 0, 1)
        else:
            self.deck_enc.att_pos_mocap_send(usec, q_ned, *p_ned, _NAN_COV)

    # ------------------------------------------------------------------ main loop
    def _wait_partner(self) -> bool:
        """Wait (wall clock) for the first message of a bridge; True when one arrived."""
        t_end = time.perf_counter() + self.s.connect_timeout
        while time.perf_counter() < t_end:
            if self.link.wait(0.2) and any(True for _ in self.link.messages()):
                return True
        return False

    def _wait_reply(self, t: float) -> None:
        """Lockstep: wait for the bridge's echo of the tick of time ``t`` (module docstring)."""
        want = round(t * 1000) * 1e-3
        t_end = time.perf_counter() + self.s.lockstep_timeout
        while True:
            self._drain(t)
            if self._replied is not None and abs(self._replied - want) < 5e-4:
                if self.partner_lost_t is not None:
                    logger.info("stand-in: the bridge answers again at t=%.2f s", t)
                self.partner_lost_t = None
                return
            if not self._waiting or self.partner_lost_t is not None:
                return
            remaining = t_end - time.perf_counter()
            if remaining <= 0:
                self.partner_lost_t = t
                logger.warning(
                    "stand-in: no lockstep reply for %g s at t=%.2f s; running on without waiting",
                    self.s.lockstep_timeout,
                    t,
                )
                return
            self.link.wait(min(remaining, 0.1))

    def _idle_until(self, wall: float, t: float) -> None:
        while (remaining := wall - time.perf_counter()) > 0:
            if self.link.wait(remaining):
                self._drain(t)

    def _finished(self, t: float) -> bool:
        if self.modes.landed and not self.modes.armed:
            if self._disarmed_t is None:
                self._disarmed_t = t
                self._waiting = False  # nothing left to wait for: the bridge may go
            return t - self._disarmed_t >= self.s.linger_after_disarm
        return False

    def run(self) -> dict[str, Any]:
        """Simulate until ``standin.duration`` or the end of a landing; returns :meth:`result`."""
        wall0 = time.perf_counter()
        if not self._wait_partner():
            logger.error("stand-in: no bridge connected within %g s", self.s.connect_timeout)
            return self.result(0.0, time.perf_counter() - wall0, connected=False)
        freeze_heap()
        k, t = 0, 0.0
        wall_start = time.perf_counter()
        while t < self.s.duration - 1e-9 and not self._finished(t):
            self._publish(t)
            if self.lockstep:
                self.link.mav.system_time_send(0, round(t * 1000))
                self._wait_reply(t)
            else:
                self._drain(t)
            text = self.modes.update(t)
            if text is not None:
                self._texts.append(text)
            self._after_command(t)
            self._advance(t)
            self._record_track()
            k += 1
            t = k * self.tick_dt
            if not self.lockstep:
                self._idle_until(wall_start + t, t)
        return self.result(t, time.perf_counter() - wall0)

    def _record_track(self) -> None:
        st = self.state
        deck = self.deck.state(st.t)
        clearance = float(np.min(self.detector.clearances(st, deck)))
        height = float(st.position[2] - deck.position[2])
        self.track.append([round(st.t, 6), height, clearance, float(np.linalg.norm(st.velocity))])

    def result(self, t: float, wall: float, connected: bool = True) -> dict[str, Any]:
        """JSON-ready result: outcome, touchdown (and the [touchdown] verdict), modes, setpoint figures,
        the track of the vehicle over the deck."""
        td = self.touchdown
        failed = [] if td is None else [c.value for c in td.reasons(self.cfg.touchdown)]
        if not connected:
            outcome = "no-bridge"
        elif td is not None:
            outcome = (
                "missed-deck" if not td.on_deck else ("touchdown-out-of-tolerance" if failed else "landed")
            )
        else:
            outcome = "airborne" if self.flying else "never-armed"
        st = self.state
        deck = self.deck.state(st.t)
        lost = next((h.t for h in self.modes.history if h.why.startswith("offboard lost")), None)
        return {
            "outcome": outcome,
            "touchdown": touchdown_dict(td),
            "failed_criteria": failed,
            "modes": [dataclasses.asdict(h) for h in self.modes.history],
            "offboard_entered_t": self.modes.offboard_entered_t,
            "offboard_lost_t": lost,
            "last_setpoint_t": self.modes.last_setpoint_t
            if math.isfinite(self.modes.last_setpoint_t)
            else None,
            "setpoints": dict(self.sp_stats),
            "rejected_packets": self.link.rejected,
            "partner_lost_t": self.partner_lost_t,
            "final": {
                "t": st.t,
                "mode": self.modes.mode.name,
                "armed": self.modes.armed,
                "landed": self.modes.landed,
                "position": st.position.tolist(),
                "velocity": st.velocity.tolist(),
                "speed": float(np.linalg.norm(st.velocity)),
                "clearance_m": float(np.min(self.detector.clearances(st, deck))),
                "min_clearance_since_last_setpoint_m": self.min_clearance_since_setpoint,
            },
            "sim_time": t,
            "wall_time": wall,
            "track": self.track,
            "lockstep": self.lockstep,
        }
