"""``rvhmpc fly``: the PX4 offboard bridge.

The sequence (one phase per row; every step is checked by the supervisor before anything is sent):

=============  =================================================================================
phase          what the bridge does
=============  =================================================================================
``observe``    receive the vehicle state and the deck pose; feed the deck EKF for ``observe_time``
``stream``     stream setpoints (a position hold where the vehicle is) for ``stream_lead_time``:
               PX4 refuses OFFBOARD without a recent setpoint
``offboard``   keep streaming; request OFFBOARD (MAV_CMD_DO_SET_MODE) until its COMMAND_ACK
``arm``        only with ``--arm``: request arming (MAV_CMD_COMPONENT_ARM_DISARM), keep streaming
``fly``        the pilot has the vehicle: hold ``hover_time``, then robust VH-MPC landing steps
``touchdown``  the vehicle reports it landed (or a foot reached the deck estimate): zero thrust for
               ``touchdown_idle_time``, then a disarm request
``abort``      a supervisor rule broke: no more setpoints; command ``abort_mode`` (Hold or Land)
               until the vehicle's HEARTBEAT shows it, for at most ``abort_timeout``
=============  =================================================================================

If the vehicle leaves OFFBOARD or disarms on its own during ``fly`` (a pilot took over, a PX4
failsafe), the bridge stops streaming and does not command anything: the operator has the vehicle.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from typing import Any

import numpy as np

from rvhmpc.bridge.abort import SafeModeRequest, mode_request
from rvhmpc.bridge.clock import LinkTimeout, Tick, TimingStats, freeze_heap
from rvhmpc.bridge.commands import MAV_CMD_COMPONENT_ARM_DISARM, CommandRequest, RequestStatus
from rvhmpc.bridge.handshake import connect_vehicle, send_heartbeat
from rvhmpc.bridge.outcome import BridgeInputError, FlyOutcome, FlyResult, Phase
from rvhmpc.bridge.pilot import ControllerPilot, PilotPhase
from rvhmpc.bridge.px4 import Px4Mode
from rvhmpc.bridge.setpoint import RateSetpoint, rate_setpoint
from rvhmpc.bridge.settings import FlyConfig
from rvhmpc.bridge.supervisor import AbortReason, Supervisor, Verdict, Violation, check_setpoint
from rvhmpc.bridge.telemetry import MAV_LANDED_STATE_IN_AIR, MAV_LANDED_STATE_ON_GROUND, Telemetry
from rvhmpc.models import GRAVITY
from rvhmpc.plants.touchdown import TouchdownDetector, TouchdownReport, TouchdownTolerances
from rvhmpc.plants.vehicle import VehicleParams

__all__ = ["Bridge", "BridgeInputError", "FlyOutcome", "FlyResult", "Phase"]  # the last four from .outcome

logger = logging.getLogger(__name__)

#: Seconds after the OFFBOARD ACK within which a HEARTBEAT must show OFFBOARD.
OFFBOARD_CONFIRM_TIME = 3.0
#: Bridge HEARTBEAT period [s] (a companion computer's 1 Hz).
HEARTBEAT_PERIOD = 1.0


class Bridge:
    """Runs one flight (module docstring); :func:`rvhmpc.bridge.runner.run_fly` builds one.

    Parameters
    ----------
    fly : FlyConfig
    pilot : ControllerPilot
        Anything with ``observe``, ``engage``, ``step``, ``deck_estimate`` (the mission layer's pilot).
    link : MavlinkLink
        The vehicle link.
    telemetry : Telemetry
        Decoder of ``link`` (shares the clock's ``stamp``). Deck poses from other sources are appended
        to :attr:`pending_deck` (and their non-finite notes to :attr:`pending_notes`) by the clock's pump.
    clock : RealTimeClock or LockstepClock
    log : FlightLogWriter
    arm : bool
        Arm the vehicle if it is disarmed (``--arm``).
    """

    def __init__(
        self,
        fly: FlyConfig,
        pilot: ControllerPilot,
        link: Any,
        telemetry: Telemetry,
        clock: Any,
        log: Any,
        arm: bool,
    ) -> None:
        self.fly, self.cfg, self.bs = fly, fly.config, fly.bridge
        self.pilot, self.link, self.tel = pilot, link, telemetry
        self.pending_deck: list[Any] = []
        self.pending_notes: list[str] = []
        self.clock, self.log, self.arm = clock, log, arm
        self.supervisor = Supervisor(fly.supervisor)
        params = VehicleParams()
        self.detector = TouchdownDetector.from_params(params)
        self.rate_limits = np.asarray(self.bs.rate_limits or params.max_body_rates, float)
        v = self.cfg.vehicle
        self.hover_thrust = self.bs.hover_thrust or v.mass * GRAVITY / v.max_thrust
        td = self.cfg.touchdown
        self.tolerances = TouchdownTolerances(
            td.position, td.normal_speed, td.tangential_speed, math.radians(td.attitude_deg)
        )
        deadline = self.bs.deadline or self.cfg.mpc.dt
        self.timing = TimingStats(self.cfg.mpc.dt, deadline)
        self.phase = Phase.OBSERVE
        self.request: CommandRequest | None = None
        self.safe_mode: SafeModeRequest | None = None
        self.result: FlyResult | None = None
        self._t_phase = 0.0
        self._t_first_input: float | None = None
        self._deck_time: float | None = None
        self._hb_sent = -math.inf
        self._took_control = False
        self._offboard_seen = False
        self._in_air_seen = False
        self._last_airborne: tuple[Any, Any] | None = None
        self._touchdown: TouchdownReport | None = None
        self._abort: Violation | None = None
        self._last_mode: str | None = None
        self._disarm: CommandRequest | None = None
        self._t_land: float | None = None

    # ------------------------------------------------------------------ input
    def pump(self, timeout: float) -> None:
        """Wait up to ``timeout`` [s] for vehicle input, then consume everything that arrived."""
        if timeout > 0:
            self.link.wait(timeout)
        for msg in self.link.messages():
            self.tel.handle(msg)

    def _ingest(self) -> tuple[str, ...]:
        measurements = [*self.tel.deck, *self.pending_deck]
        notes = [*self.tel.take_non_finite(), *self.pending_notes]
        self.tel.deck.clear()
        self.pending_deck.clear()
        self.pending_notes.clear()
        for m in measurements:
            if m.finite:
                self.pilot.observe(m)
                self._deck_time = m.t if self._deck_time is None else max(self._deck_time, m.t)
        return tuple(notes)

    # ------------------------------------------------------------------ connection
    def connect(self) -> None:
        """Find the vehicle and check it can be flown (:func:`~rvhmpc.bridge.handshake.connect_vehicle`)."""
        hb = connect_vehicle(self.link, self.tel, self.pump, self.bs.heartbeat_timeout, self.arm)
        self.log.event(
            self.clock.now(),
            "vehicle",
            f"vehicle found: {hb.describe()}",
            system=hb.system,
            component=hb.component,
            autopilot=hb.autopilot,
            type=hb.vehicle_type,
            armed=hb.armed,
            mode=hb.mode_name,
        )

    # ------------------------------------------------------------------ main loop
    def run(self) -> FlyResult:
        """Fly: :meth:`connect`, then one step per clock tick until done. Returns the result."""
        self.connect()
        freeze_heap()  # no full garbage collection in flight (see freeze_heap)
        self.clock.start()
        while self.phase is not Phase.DONE:
            try:
                tick = self.clock.next_tick()
            except LinkTimeout as exc:
                self._finish_unreachable(str(exc))
                break
            self._step(tick)
            self.clock.end_step(tick)
        assert self.result is not None
        self.log.summary(
            {**self.result.as_dict(), "timing": self.timing.summary(getattr(self.clock, "skipped", 0))}
        )
        return dataclasses.replace(self.result, timing=self.timing.summary(getattr(self.clock, "skipped", 0)))

    def _step(self, tick: Tick) -> None:
        t = tick.t
        notes = self._ingest()
        if t - self._hb_sent >= HEARTBEAT_PERIOD:
            send_heartbeat(self.link)
            self._hb_sent = t
        self._watch_vehicle(t)
        phase = self.phase
        record, sp, verdict = None, None, Verdict()
        if phase in (Phase.OBSERVE, Phase.STREAM, Phase.OFFBOARD, Phase.ARM, Phase.FLY):
            record, sp, verdict = self._control_step(t, notes)
            if self.phase is Phase.TOUCHDOWN:
                sp = RateSetpoint(0.0, np.zeros(3))  # the contact step already gets zero thrust
        elif phase is Phase.TOUCHDOWN:
            sp = self._touchdown_step(t)
        elif phase is Phase.ABORT:
            self._abort_step(t)
        sent = False
        if sp is not None and self.phase in (
            Phase.STREAM,
            Phase.OFFBOARD,
            Phase.ARM,
            Phase.FLY,
            Phase.TOUCHDOWN,
        ):
            sent = self._send(t, sp)
        end = time.perf_counter()
        solve = None if record is None else record.get("solve_time")
        self.log.step(
            {
                "k": tick.k,
                "t": t,
                "phase": phase.value,
                "pilot": None if record is None else record["record"],
                "setpoint": None if sp is None else {**sp.as_dict(), "sent": sent},
                "timing": self.timing.record(tick, end, solve),
                "link": self._link_record(t),
                "supervisor": {"ok": verdict.ok, "violations": [v.as_dict() for v in verdict.violations]},
            }
        )

    def _link_record(self, t: float) -> dict[str, Any]:
        hb = self.tel.heartbeat

        def age(x: float | None) -> float | None:
            return None if x is None else t - x

        return {
            "state_age": age(self.tel.state_time),
            "deck_age": age(self._deck_time),
            "heartbeat_age": age(self.tel.heartbeat_time),
            "mode": None if hb is None else hb.mode_name,
            "armed": None if hb is None else hb.armed,
            "landed_state": self.tel.landed_state,
        }

    def _watch_vehicle(self, t: float) -> None:
        hb = self.tel.heartbeat
        if hb is not None and hb.mode_name != self._last_mode:
            self.log.event(
                t,
                "mode",
                f"vehicle mode {hb.mode_name}, {'armed' if hb.armed else 'disarmed'}",
                mode=hb.mode_name,
                armed=hb.armed,
            )
            self._last_mode = hb.mode_name
        while self.tel.texts:
            self.log.event(t, "statustext", self.tel.texts.popleft())
        if self.tel.landed_state == MAV_LANDED_STATE_IN_AIR and self._took_control:
            self._in_air_seen = True

    # ------------------------------------------------------------------ phases
    def _control_step(
        self, t: float, notes: tuple[str, ...]
    ) -> tuple[dict | None, RateSetpoint | None, Verdict]:
        st = self.tel.state
        if st is None or self._deck_time is None:
            if t - self._t_phase > self.bs.heartbeat_timeout:
                what = "vehicle state (ODOMETRY)" if st is None else "deck pose"
                self._abort_now(
                    t,
                    Violation(
                        AbortReason.STATE_STALE if st is None else AbortReason.DECK_STALE,
                        f"no {what} within {self.bs.heartbeat_timeout:.0f} s of connecting",
                    ),
                )
            return None, None, Verdict()
        if self._t_first_input is None:
            self._t_first_input = t
            self.log.event(t, "inputs", "vehicle state and deck pose received; observing the deck")
        step = None
        if self.phase is not Phase.OBSERVE:
            step = self.pilot.step(t, st)
            if step.phase is PilotPhase.LAND:
                self.supervisor.record_step(step.feasible)
        verdict = self.supervisor.check(
            t, st, self.tel.state_time, self._deck_time, self.tel.heartbeat_time, notes
        )
        if not verdict.ok:
            self._abort_now(t, verdict.primary)
            return (
                (None if step is None else {"record": step.record, "solve_time": step.solve_time}),
                None,
                verdict,
            )
        sp = (
            None
            if step is None
            else rate_setpoint(
                step.command, self.cfg.vehicle.mass, self.hover_thrust, self.rate_limits, GRAVITY
            )
        )
        self._advance_phase(t, step)
        rec = None if step is None else {"record": step.record, "solve_time": step.solve_time}
        return rec, sp, verdict

    def _advance_phase(self, t: float, step: Any) -> None:
        ph, dt_phase = self.phase, t - self._t_phase
        if ph is Phase.OBSERVE and t - self._t_first_input >= self.bs.observe_time:
            self._enter(t, Phase.STREAM)
        elif ph is Phase.STREAM and dt_phase >= self.bs.stream_lead_time:
            self._took_control = True
            self.request = mode_request(self.link, self.tel, Px4Mode.OFFBOARD, t, self.bs)
            self._enter(t, Phase.OFFBOARD)
        elif ph is Phase.OFFBOARD:
            self._poll_offboard(t)
        elif ph is Phase.ARM:
            status = self.request.poll(t)
            if status is RequestStatus.ACCEPTED:
                self._engage(t)
            elif status is RequestStatus.FAILED:
                self._abort_now(
                    t, Violation(AbortReason.REFUSED, "arming refused: " + self.request.describe())
                )
        elif ph is Phase.FLY:
            self._fly_checks(t, step)

    def _poll_offboard(self, t: float) -> None:
        status = self.request.poll(t)
        if status is RequestStatus.FAILED:
            self._abort_now(t, Violation(AbortReason.REFUSED, "OFFBOARD refused: " + self.request.describe()))
        elif status is RequestStatus.ACCEPTED:
            if self.tel.heartbeat is not None and self.tel.heartbeat.armed:
                self._engage(t)
            else:
                self.request = CommandRequest(
                    self.link,
                    self.tel.acks,
                    self.tel.target,
                    MAV_CMD_COMPONENT_ARM_DISARM,
                    (1.0,),
                    t,
                    self.bs.command_timeout,
                    self.bs.command_retries,
                    "arm",
                )
                self._enter(t, Phase.ARM)

    def _engage(self, t: float) -> None:
        self.pilot.engage(t, self.tel.state)
        self._enter(t, Phase.FLY)

    def _fly_checks(self, t: float, step: Any) -> None:
        hb = self.tel.heartbeat
        # PX4 sends HEARTBEAT at 1 Hz: the first ones after the ACKs may predate the switch, so a mode or
        # arming state counts as lost only once it was seen, or OFFBOARD_CONFIRM_TIME after engaging.
        confirmed = self.tel.heartbeat_time > self._t_phase
        if hb.mode is Px4Mode.OFFBOARD and hb.armed and confirmed:
            self._offboard_seen = True
        elif (self._offboard_seen and confirmed) or t - self._t_phase > OFFBOARD_CONFIRM_TIME:
            what = f"left OFFBOARD (now {hb.mode_name})" if hb.mode is not Px4Mode.OFFBOARD else "disarmed"
            self._stop(
                t,
                Violation(
                    AbortReason.MODE_CHANGED,
                    f"the vehicle {what}: the operator or a PX4 failsafe has it; streaming stopped",
                ),
            )
            return
        if step.phase is not PilotPhase.LAND:
            return
        if self._t_land is None:
            self._t_land = t
            self.log.event(t, "land", "landing enabled: robust VH-MPC steps from now on")
        deck = self.pilot.deck_estimate(t)
        st = self.tel.state
        landed = self.tel.landed_state == MAV_LANDED_STATE_ON_GROUND and self._in_air_seen
        contact = float(np.min(self.detector.clearances(st, deck))) <= 0.0
        if (landed or contact) and self._last_airborne is not None:
            self._on_touchdown(
                t, "vehicle reports ON_GROUND" if landed else "a foot reached the deck estimate"
            )
        elif t - self._t_land > self.cfg.scenario.t_max:
            self._abort_now(
                t,
                Violation(
                    AbortReason.LANDING_TIMEOUT,
                    f"no touchdown within scenario.t_max = {self.cfg.scenario.t_max} s",
                ),
            )
        else:
            self._last_airborne = (st, deck)

    def _on_touchdown(self, t: float, how: str) -> None:
        st, deck = self._last_airborne
        td = self.detector.report(st, deck)
        self._touchdown = td
        failed = tuple(c.value for c in td.reasons(self.tolerances))
        self.log.event(
            t,
            "touchdown",
            f"touchdown ({how}): position error {td.position_error:.3f} m, normal speed "
            f"{td.normal_speed:.2f} m/s, attitude error {math.degrees(td.attitude_error):.1f} deg",
            position_error=td.position_error,
            normal_speed=td.normal_speed,
            tangential_speed=td.tangential_speed,
            attitude_error_deg=math.degrees(td.attitude_error),
            failed=list(failed),
        )
        self._enter(t, Phase.TOUCHDOWN)

    def _touchdown_step(self, t: float) -> RateSetpoint | None:
        idle = RateSetpoint(0.0, np.zeros(3))
        if t - self._t_phase < self.bs.touchdown_idle_time:
            return idle
        if not self.bs.disarm_after_touchdown:
            self._finish_landed(t)
            return None
        if self._disarm is None:
            self._disarm = CommandRequest(
                self.link,
                self.tel.acks,
                self.tel.target,
                MAV_CMD_COMPONENT_ARM_DISARM,
                (0.0,),
                t,
                self.bs.command_timeout,
                self.bs.command_retries,
                "disarm",
            )
            return idle
        status = self._disarm.poll(t)
        hb = self.tel.heartbeat
        disarmed = hb is not None and not hb.armed
        if status is not RequestStatus.PENDING or disarmed:
            self.log.event(t, "disarm", self._disarm.describe(), disarmed=disarmed)
            self._finish_landed(t)
            return None
        return idle

    def _finish_landed(self, t: float) -> None:
        td = self._touchdown
        failed = tuple(c.value for c in td.reasons(self.tolerances))
        outcome = FlyOutcome.LANDED if not failed else FlyOutcome.TOUCHDOWN_OUT_OF_TOLERANCE
        msg = f"touchdown: position error {td.position_error:.3f} m, normal speed {td.normal_speed:.2f} m/s"
        if failed:
            msg += f"; out of tolerance: {', '.join(failed)}"
        self.result = FlyResult(outcome, msg, touchdown=td, failed_criteria=failed)
        self._enter(t, Phase.DONE)

    # ------------------------------------------------------------------ abort
    def _abort_now(self, t: float, why: Violation) -> None:
        """Stop streaming now; command the abort mode if the bridge ever asked for control."""
        self._abort = why
        mode = Px4Mode.HOLD if self.fly.supervisor.abort_mode == "hold" else Px4Mode.LAND
        commanding = mode.name if self._took_control else None
        self.log.event(
            t, "abort", f"{why.reason.value}: {why.message}", reason=why.reason.value, commanding=commanding
        )
        if not self._took_control:
            self.result = FlyResult(
                FlyOutcome.ABORTED, f"aborted before taking control: {why.message}", abort=why
            )
            self._enter(t, Phase.DONE)
            return
        self.safe_mode = SafeModeRequest(self.link, self.tel, mode, t, self.bs)
        self._enter(t, Phase.ABORT)

    def _abort_step(self, t: float) -> None:
        if not self.safe_mode.step(t):
            return
        sm = self.safe_mode
        self.log.event(t, "safe-mode", sm.message, confirmed=sm.confirmed)
        self.result = FlyResult(
            FlyOutcome.ABORTED,
            f"aborted ({self._abort.reason.value}): {self._abort.message}; {sm.message}",
            abort=self._abort,
            safe_mode_confirmed=sm.confirmed,
        )
        self._enter(t, Phase.DONE)

    def _stop(self, t: float, why: Violation) -> None:
        self.log.event(t, "stop", why.message, reason=why.reason.value)
        self.result = FlyResult(FlyOutcome.ABORTED, why.message, abort=why)
        self._enter(t, Phase.DONE)

    def _finish_unreachable(self, message: str) -> None:
        t = self.clock.now()
        why = Violation(AbortReason.LINK_LOST, message)
        self.log.event(t, "abort", f"link-lost: {message}", reason=why.reason.value)
        self.result = FlyResult(
            FlyOutcome.ABORTED,
            f"aborted (link-lost): {message}",
            abort=why,
            safe_mode_confirmed=False if self._took_control else None,
        )
        self.phase = Phase.DONE

    # ------------------------------------------------------------------ output
    def _enter(self, t: float, phase: Phase) -> None:
        if phase is not self.phase:
            self.log.event(t, "phase", f"{self.phase.value} -> {phase.value}", phase=phase.value)
        self.phase, self._t_phase = phase, t

    def _send(self, t: float, sp: RateSetpoint) -> bool:
        """Send ``sp`` if it passes the pre-send check; otherwise abort (it is never sent)."""
        bad = check_setpoint(sp, self.rate_limits)
        if bad is not None:
            self._abort_now(t, bad)
            return False
        tgt = self.tel.target
        self.link.mav.set_attitude_target_send(
            round(t * 1000) & 0xFFFFFFFF,
            tgt[0],
            tgt[1],
            128,
            [1.0, 0.0, 0.0, 0.0],
            *(float(r) for r in sp.rates_frd),
            float(sp.thrust),
        )
        return True
