"""``rvhmpc fly``: the PX4 offboard bridge.

The sequence (one phase per row; every step is checked by the supervisor before anything is sent):

=============  =================================================================================
phase          what the bridge does
=============  =================================================================================
``observe``    receive the vehicle state and the deck pose (each checked, ``deck-implausible``); feed the
               deck EKF for ``bridge.observe_time``
``stream``     stream the pilot's position hold where the vehicle is, until the setpoints sent span
               ``bridge.stream_lead_time``: PX4 refuses OFFBOARD without a setpoint stream
``offboard``   keep streaming; request OFFBOARD (MAV_CMD_DO_SET_MODE) until its COMMAND_ACK, again on
               TEMPORARILY_REJECTED for ``bridge.offboard_retry_s`` (:mod:`~rvhmpc.bridge.takeover`)
``arm``        only with ``--arm``: request arming (MAV_CMD_COMPONENT_ARM_DISARM), keep streaming
``fly``        the pilot has the vehicle: it holds where it is, facing the deck's heading, for
               ``mission.hover_time`` (the disturbance estimate converges), then the bridge engages the
               landing: the pilot approaches until a horizon is feasible, commits and lands
               (:class:`~rvhmpc.mission.LandingPilot`: go-arounds, dropouts, guarded commands)
``touchdown``  the vehicle reports it landed, or a foot reached the deck estimate
               (:mod:`~rvhmpc.bridge.touchdown`): zero thrust for ``bridge.touchdown_idle_time``, then a
               disarm request
``abort``      a supervisor rule broke: no more setpoints; command ``supervisor.abort_mode`` (Hold or
               Land) until the vehicle's HEARTBEAT shows it, for at most ``bridge.abort_timeout``
=============  =================================================================================

If the vehicle leaves OFFBOARD or disarms on its own during ``fly`` (a pilot took over, a PX4
failsafe), the bridge stops streaming and does not command anything: the operator has the vehicle (a
disarm that comes with the touchdown or after it ends the landing instead: the touchdown is judged
first). No
touchdown within ``mission.t_max`` of the engage aborts (``never-feasible`` when the pilot never
committed, ``landing-timeout`` otherwise), as ``rvhmpc land`` ends such a run.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from typing import Any

import numpy as np

from rvhmpc.bridge.abort import SafeModeRequest
from rvhmpc.bridge.clock import LinkTimeout, Tick, TimingStats, freeze_heap
from rvhmpc.bridge.commands import CommandRequest, RequestStatus
from rvhmpc.bridge.events import FlightRecorder
from rvhmpc.bridge.frames import measurement_finite
from rvhmpc.bridge.handshake import connect_vehicle, send_heartbeat
from rvhmpc.bridge.outcome import BridgeInputError, FlightPhase, flight_summary
from rvhmpc.bridge.params import vehicle_params
from rvhmpc.bridge.px4 import ATTITUDE_AND_THRUST_TYPE_MASK, RATES_AND_THRUST_TYPE_MASK, Px4Mode
from rvhmpc.bridge.setpoint import RateSetpoint, attitude_setpoint, rate_setpoint
from rvhmpc.bridge.supervisor import (
    AbortReason,
    Supervisor,
    Verdict,
    Violation,
    check_setpoint,
    deck_pose_problem,
)
from rvhmpc.bridge.takeover import Takeover, TakeoverStatus, arm_request
from rvhmpc.bridge.telemetry import MAV_LANDED_STATE_IN_AIR, MAV_LANDED_STATE_ON_GROUND, Telemetry
from rvhmpc.bridge.touchdown import TouchdownWatch, touchdown_to_dict
from rvhmpc.config import Config
from rvhmpc.constants import GRAVITY
from rvhmpc.mission import LandingPilot, LandingResult
from rvhmpc.mission import Phase as PilotPhase
from rvhmpc.mission.judge import Judgement, aborted, judge_no_touchdown, judge_touchdown, landing_result
from rvhmpc.mission.records import records_trajectory
from rvhmpc.mission.schedule import Schedule
from rvhmpc.mission.touchdown import TouchdownReport
from rvhmpc.types import Command, VehicleState

__all__ = ["Bridge", "BridgeInputError", "FlightPhase"]  # the last two from .outcome

logger = logging.getLogger(__name__)

#: Seconds after the OFFBOARD ACK within which a HEARTBEAT must show OFFBOARD.
OFFBOARD_CONFIRM_TIME = 3.0
#: Bridge HEARTBEAT period [s] (a companion computer's 1 Hz).
HEARTBEAT_PERIOD = 1.0
#: Phases in which the pilot's command goes on the wire.
_P = FlightPhase
STREAMING = (_P.STREAM, _P.OFFBOARD, _P.ARM, _P.FLY, _P.TOUCHDOWN)
#: Phases of the control loop (the pilot steps in all but ``observe``).
CONTROLLING = (_P.OBSERVE, _P.STREAM, _P.OFFBOARD, _P.ARM, _P.FLY)


class Bridge:
    """Runs one flight (module docstring); :func:`rvhmpc.bridge.runner.run_fly` builds one.

    Parameters
    ----------
    cfg : Config
        Everything: ``[bridge]``, ``[supervisor]``, the vehicle, the touchdown tolerances, the pilot's.
    pilot : LandingPilot
        Built from ``cfg``, in ``HOLD`` with no deck measurement yet.
    link : MavlinkLink
        The vehicle link.
    telemetry : Telemetry
        Decoder of ``link`` (shares the clock's ``stamp``). Deck poses from other sources are appended
        to :attr:`pending_deck` (and their non-finite notes to :attr:`pending_notes`) by the clock's pump.
    clock : RealTimeClock or LockstepClock
    log : FlightLogWriter
    arm : bool
        Arm the vehicle if it is disarmed (``--arm``).
    camera : bool
        The deck is measured by the onboard camera (the supervisor's ``camera_deck_max_age``).
    """

    def __init__(
        self,
        cfg: Config,
        pilot: LandingPilot,
        link: Any,
        telemetry: Telemetry,
        clock: Any,
        log: Any,
        arm: bool,
        camera: bool = False,
    ) -> None:
        self.cfg, self.bs = cfg, cfg.bridge
        self.pilot, self.link, self.tel = pilot, link, telemetry
        self.pending_deck: list[Any] = []
        self.pending_notes: list[str] = []
        self.clock, self.log, self.arm = clock, log, arm
        self.recorder = FlightRecorder(log)
        self.supervisor = Supervisor.from_config(cfg, camera=camera)
        self.watch = TouchdownWatch.from_config(cfg)
        self.schedule = Schedule.from_config(cfg.mission)  # its hold and t_max (the bridge observes itself)
        v = cfg.vehicle
        self.rate_limits = np.asarray(self.bs.rate_limits or v.max_body_rates, float)
        self.hover_thrust = self.bs.hover_thrust or v.hover_thrust / v.max_thrust
        self.timing = TimingStats(cfg.mpc.dt, self.bs.deadline or cfg.mpc.dt)
        self.phase = FlightPhase.OBSERVE
        self.takeover = Takeover(link, telemetry, self.bs)
        self.safe_mode: SafeModeRequest | None = None
        self.result: LandingResult | None = None
        self._t_phase = 0.0
        self._t_first_input: float | None = None
        self._deck_time: float | None = None
        self._hb_sent = -math.inf
        self._took_control = self._offboard_seen = self._in_air_seen = False
        self._judged: Judgement | None = None  # the judge's word on the touchdown
        self._expired: Judgement | None = None  # ... on no touchdown within mission.t_max
        self._abort: Violation | None = None
        self._disarm: CommandRequest | None = None
        self._implausible: str | None = None  # the first implausible deck pose (deck_pose_problem)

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
            if measurement_finite(m):
                problem = deck_pose_problem(m, self.bs.deck_max_tilt_deg, self.bs.deck_height_range)
                if problem is not None:
                    self._implausible = self._implausible or problem
                    continue
                self.pilot.observe(m)
                self._deck_time = m.t if self._deck_time is None else max(self._deck_time, m.t)
        return tuple(notes)

    def connect(self) -> None:
        """Find the vehicle and check it can be flown (:func:`~rvhmpc.bridge.handshake.connect_vehicle`),
        then read and check its parameters (:mod:`~rvhmpc.bridge.params`)."""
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
        check = vehicle_params(self.link, self.tel, self.pump, self.bs, self._connect_event)
        if self.bs.hover_thrust is None and check.hover_thrust is not None:
            self.hover_thrust = check.hover_thrust  # PX4's own, rather than the linear-curve guess

    def _connect_event(self, kind: str, message: str, **data: Any) -> None:
        self.log.event(self.clock.now(), kind, message, **data)

    # ------------------------------------------------------------------ main loop
    def run(self) -> LandingResult:
        """Fly: :meth:`connect`, then one step per clock tick until done. Returns the result."""
        self.connect()
        freeze_heap()  # no full garbage collection in flight (see freeze_heap)
        self.clock.start()
        while self.phase is not FlightPhase.DONE:
            try:
                tick = self.clock.next_tick()
            except LinkTimeout as exc:
                self._finish_unreachable(str(exc))
                break
            self._step(tick)
            self.clock.end_step(tick)
        assert self.result is not None
        timing = self.timing.summary(getattr(self.clock, "skipped", 0))
        self.result = dataclasses.replace(self.result, timing=timing)
        self.log.summary(flight_summary(self.result))
        return self.result

    def _step(self, tick: Tick) -> None:
        t = tick.t
        notes = self._ingest()
        if t - self._hb_sent >= HEARTBEAT_PERIOD:
            send_heartbeat(self.link)
            self._hb_sent = t
        self.recorder.vehicle(t, self.tel)
        if self.tel.landed_state == MAV_LANDED_STATE_IN_AIR and self._took_control:
            self._in_air_seen = True
        phase = self.phase
        step, solve, sp, verdict = None, None, None, Verdict()
        if phase in CONTROLLING and self._implausible is not None:
            self._abort_now(t, Violation(AbortReason.DECK_IMPLAUSIBLE, self._implausible))
        elif phase in CONTROLLING:
            step, solve, sp, verdict = self._control_step(t, notes)
            if self.phase is FlightPhase.TOUCHDOWN:
                sp = RateSetpoint(0.0, np.zeros(3))  # the contact step already gets zero thrust
        elif phase is FlightPhase.TOUCHDOWN:
            sp = self._touchdown_step(t)
        elif phase is FlightPhase.ABORT:
            self._abort_step(t)
        sent = self._send(t, sp) if sp is not None and self.phase in STREAMING else False
        if sent:
            self._streamed(t)
        end = time.perf_counter()
        self.log.step(
            {
                "k": tick.k,
                "t": t,
                "phase": phase.value,
                "pilot": None if step is None else step.record.to_dict(),
                "setpoint": None if sp is None else {**sp.as_dict(), "sent": sent},
                "timing": self.timing.record(tick, end, solve),
                "link": self.recorder.link(t, self.tel, self._deck_time),
                "supervisor": {"ok": verdict.ok, "violations": [v.as_dict() for v in verdict.violations]},
            }
        )

    # ------------------------------------------------------------------ control steps
    def _control_step(self, t: float, notes: tuple[str, ...]) -> tuple[Any, Any, Any, Verdict]:
        """One step of the control loop: the pilot's command, checked; returns (step, solve, sp, verdict)."""
        st = self.tel.state
        if st is None or self._deck_time is None:
            if t - self._t_phase > self.bs.heartbeat_timeout:
                what = "vehicle state (ODOMETRY)" if st is None else "deck pose"
                reason = AbortReason.STATE_STALE if st is None else AbortReason.DECK_STALE
                self._abort_now(
                    t, Violation(reason, f"no {what} within {self.bs.heartbeat_timeout:.0f} s of connecting")
                )
            return None, None, None, Verdict()
        if self._t_first_input is None:
            self._t_first_input = t
            self.log.event(t, "inputs", "vehicle state and deck pose received; observing the deck")
        if self.phase is FlightPhase.OBSERVE and t - self._t_first_input >= self.bs.observe_time:
            self._enter(t, FlightPhase.STREAM)  # this step's setpoint is the stream's first
        step, solve = None, None
        if self.phase is not FlightPhase.OBSERVE:
            if (
                self.phase is FlightPhase.FLY
                and self.pilot.phase is PilotPhase.HOLD
                and self.schedule.engage_due(t - self._t_phase)
            ):
                self.pilot.engage(t)
                self.log.event(t, "engage", "landing engaged: approach, commit and land from now on")
            t0 = time.perf_counter()
            step = self.pilot.step(t, st)
            solve = time.perf_counter() - t0
            self.recorder.pilot(t, step, self.pilot)
            self.supervisor.record_step(
                step.phase is PilotPhase.LANDING and step.mpc is not None and step.mpc.N == 0  # no plan
            )
        verdict = self.supervisor.check(
            t, st, self.tel.state_time, self._deck_time, self.tel.heartbeat_time, notes
        )
        if not verdict.ok:
            self._abort_now(t, verdict.primary)
            return step, solve, None, verdict
        sp = None if step is None else self.setpoint(step.command, st)
        self._advance_phase(t)
        return step, solve, sp, verdict

    def setpoint(self, command: Command, state: VehicleState | None = None) -> RateSetpoint:
        """The setpoint of ``command`` (``bridge.hover_thrust``, ``bridge.rate_limits``): see
        :func:`~rvhmpc.bridge.setpoint.rate_setpoint`; with ``bridge.setpoint = "attitude"`` and the
        ``state`` it was computed from, :func:`~rvhmpc.bridge.setpoint.attitude_setpoint`."""
        sp = rate_setpoint(command, self.cfg.vehicle.mass, self.hover_thrust, self.rate_limits, GRAVITY)
        if self.bs.setpoint == "attitude" and state is not None:
            sp = attitude_setpoint(sp, state, self.bs.attitude_lead)
        return sp

    def _advance_phase(self, t: float) -> None:
        ph = self.phase
        if ph in (FlightPhase.OFFBOARD, FlightPhase.ARM):
            status = self.takeover.poll(t)
            if status is TakeoverStatus.DONE:
                self._take_vehicle(t)
            elif status is TakeoverStatus.FAILED:
                self._abort_now(t, Violation(AbortReason.REFUSED, self.takeover.failure))
            elif status is TakeoverStatus.ARMING:
                self._enter(t, FlightPhase.ARM)
        elif ph is FlightPhase.FLY:
            self._fly_checks(t)

    def _streamed(self, t: float) -> None:
        """A setpoint went out at ``t``: in ``stream``, OFFBOARD is requested once the lead is met."""
        if self.phase is FlightPhase.STREAM:
            self.takeover.setpoint_sent(t)
            if self.takeover.requested:
                self._took_control = True
                self._enter(t, FlightPhase.OFFBOARD)

    def _take_vehicle(self, t: float) -> None:
        """OFFBOARD and armed: the vehicle follows the pilot now. The pilot's controller forgets the estimate
        it made while its commands were not flown, and holds here facing the deck's heading."""
        st = self.tel.state
        self.pilot.restart_control()
        deck = self._deck_estimate(t)
        self.pilot.hold_at(st.position, float(deck.euler[2]) if deck is not None else st.yaw)
        self._enter(t, FlightPhase.FLY)

    def _deck_estimate(self, t: float):
        return self.pilot.deck_estimate(t)

    def _fly_checks(self, t: float) -> None:
        hb = self.tel.heartbeat
        # PX4 sends HEARTBEAT at 1 Hz: the first ones after the ACKs may predate the switch, so a mode or
        # arming state counts as lost only once it was seen, or OFFBOARD_CONFIRM_TIME after engaging.
        confirmed = self.tel.heartbeat_time > self._t_phase
        flying = hb.mode is Px4Mode.OFFBOARD and hb.armed and confirmed
        self._offboard_seen = self._offboard_seen or flying
        late = t - self._t_phase > OFFBOARD_CONFIRM_TIME
        lost = not flying and ((self._offboard_seen and confirmed) or late)
        t_engaged = self.pilot.t_engaged
        if t_engaged is not None:
            # the touchdown first: a disarm that comes with it (PX4's auto-disarm, a kill switch at
            # touchdown) ends a landing, it does not abort one
            landed = self.tel.landed_state == MAV_LANDED_STATE_ON_GROUND and self._in_air_seen
            td = self.watch.update(self.tel.state, self._deck_estimate(t), landed)
            if td is not None:
                how = "vehicle reports ON_GROUND" if landed else "a foot reached the deck estimate"
                self._on_touchdown(t, td, how)
                return
        if lost:
            what = f"left OFFBOARD (now {hb.mode_name})" if hb.mode is not Px4Mode.OFFBOARD else "disarmed"
            self._stop(
                t,
                Violation(
                    AbortReason.MODE_CHANGED,
                    f"the vehicle {what}: the operator or a PX4 failsafe has it; streaming stopped",
                ),
            )
        elif t_engaged is not None and self.schedule.expired(t - t_engaged):
            p = self.pilot
            committed = p.t_commit is not None
            self._expired = judge_no_touchdown(committed, self.schedule.t_max, self.cfg.mpc, p.records)
            reason = AbortReason.LANDING_TIMEOUT if committed else AbortReason.NEVER_FEASIBLE
            self._abort_now(t, Violation(reason, self._expired.message))

    # ------------------------------------------------------------------ touchdown
    def _on_touchdown(self, t: float, td: TouchdownReport, how: str) -> None:
        self._judged = judge_touchdown(td, self.cfg.touchdown, how)
        self.log.event(
            t, "touchdown", self._judged.message, **touchdown_to_dict(td), failed=list(self._judged.reasons)
        )
        self._enter(t, FlightPhase.TOUCHDOWN)

    def _touchdown_step(self, t: float) -> RateSetpoint | None:
        idle = RateSetpoint(0.0, np.zeros(3))
        hb = self.tel.heartbeat
        if self._disarm is None and hb is not None and not hb.armed:
            self.log.event(t, "disarm", "the vehicle disarmed itself after the touchdown", disarmed=True)
            self._finish_landed(t)
            return None
        if t - self._t_phase < self.bs.touchdown_idle_time:
            return idle
        if not self.bs.disarm_after_touchdown:
            self._finish_landed(t)
            return None
        if self._disarm is None:
            self._disarm = arm_request(self.link, self.tel, t, self.bs, False)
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
        self._finish(t, self._judged)

    def _finish(self, t: float, judgement: Judgement, **flight: Any) -> None:
        """The flight's result: the judge's ``judgement`` with the pilot's log (``flight``: ``abort``,
        ``safe_mode_confirmed``)."""
        p = self.pilot
        self.result = landing_result(judgement, p, records_trajectory(p.records), **flight)
        self._enter(t, FlightPhase.DONE)

    # ------------------------------------------------------------------ abort
    def _abort_now(self, t: float, why: Violation) -> None:
        """Stop streaming now; command the abort mode if the bridge ever asked for control."""
        self._abort = why
        mode = Px4Mode.HOLD if self.cfg.supervisor.abort_mode == "hold" else Px4Mode.LAND
        commanding = mode.name if self._took_control else None
        self.log.event(
            t, "abort", f"{why.reason.value}: {why.message}", reason=why.reason.value, commanding=commanding
        )
        if not self._took_control:
            self._finish(t, aborted(f"aborted before taking control: {why.message}"), abort=why)
            return
        self.safe_mode = SafeModeRequest(self.link, self.tel, mode, t, self.bs)
        self._enter(t, FlightPhase.ABORT)

    def _abort_step(self, t: float) -> None:
        if not self.safe_mode.step(t):
            return
        sm = self.safe_mode
        self.log.event(t, "safe-mode", sm.message, confirmed=sm.confirmed, mode=sm.mode.name)
        msg = f"aborted ({self._abort.reason.value}): {self._abort.message}; {sm.message}"
        # a timeout or a never-feasible landing keeps the judge's outcome; any other abort is ABORTED
        judgement = aborted(msg) if self._expired is None else dataclasses.replace(self._expired, message=msg)
        self._finish(t, judgement, abort=self._abort, safe_mode_confirmed=sm.confirmed)

    def _stop(self, t: float, why: Violation) -> None:
        self.log.event(t, "stop", why.message, reason=why.reason.value)
        self._finish(t, aborted(why.message), abort=why)

    def _finish_unreachable(self, message: str) -> None:
        t = self.clock.now()
        why = Violation(AbortReason.LINK_LOST, message)
        self.log.event(t, "abort", f"link-lost: {message}", reason=why.reason.value)
        self._finish(
            t,
            aborted(f"aborted (link-lost): {message}"),
            abort=why,
            safe_mode_confirmed=False if self._took_control else None,
        )

    # ------------------------------------------------------------------ output
    def _enter(self, t: float, phase: FlightPhase) -> None:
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
        attitude = sp.q_wxyz is not None
        self.link.mav.set_attitude_target_send(
            round(t * 1000) & 0xFFFFFFFF,
            tgt[0],
            tgt[1],
            ATTITUDE_AND_THRUST_TYPE_MASK if attitude else RATES_AND_THRUST_TYPE_MASK,
            [float(v) for v in sp.q_wxyz] if attitude else [1.0, 0.0, 0.0, 0.0],
            *((0.0, 0.0, 0.0) if attitude else (float(r) for r in sp.rates_frd)),
            float(sp.thrust),
        )
        return True
