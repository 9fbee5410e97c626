"""The landing pilot: deck estimate -> landing reference -> UAV controller, with its phases and its log.

One object, built from the configuration (:meth:`LandingPilot.from_config`), serves a simulation
(:func:`rvhmpc.experiments.simulate`) and a flight (:mod:`rvhmpc.bridge`) alike:

* :meth:`LandingPilot.observe` feeds a deck measurement to the deck predictor (the EKF of ``[ekf]``, or
  the true motion when ``deck.use_ekf = false``);
* :meth:`LandingPilot.step` returns the command for the vehicle state at time t, by phase:

  - ``HOLD``: the vehicle holds a position, as in the paper's experiments, where the vehicle hovers
    above the platform before the controller is enabled; the disturbance estimate converges meanwhile;
  - after :meth:`LandingPilot.engage`, ``APPROACH``: every step predicts the deck N_max steps ahead,
    builds the reference r(k + j) (deck + h_gear n, deck velocity + v_z,land n, the deck's tilt) and asks
    the robust VH-MPC for a first step (every horizon in [1, N_max]). While no horizon is feasible the
    vehicle flies towards a point ``mission.approach_height`` above the predicted deck, moving with it,
    at most ``mission.approach_speed`` fast, which brings the state into the feasible set of Sec. V-B;
  - ``LANDING``: committed at the first feasible step (the time to commit is recorded). From here the
    horizon search of eq. (7g) runs, Proposition 1 keeping the problem feasible while the disturbance
    stays in W; after ``mission.go_around_steps`` consecutive steps with no feasible horizon at all the
    pilot goes around (back to ``APPROACH``), and so it does when no deck measurement has been fused for
    ``mission.deck_lost_time`` (a camera that lost the board; the EKF predicts through shorter gaps): it
    commits again only once a measurement is fused (event "deck-lost" on those approach steps);
* with ``control.delay_compensation`` > 0 each step plans from the state predicted at the time its
  command takes effect (:mod:`rvhmpc.mission.latency`);
* a step without a valid vehicle state (None, or one older than ``mission.max_state_age``) is a dropout:
  the previous command is sent again for up to ``mission.max_dropout_steps`` steps, then a blind hover
  (hover thrust, zero body rates) until a state arrives; the MPC restarts with a full search then
  (status "dropout" / "state-lost"). Every command leaves the pilot finite and within the vehicle's
  limits (thrust in [0, T_max], |body rate| <= the rate limits): a non-finite one is replaced by the blind
  hover and reported ("guarded");
* every step is recorded (:attr:`LandingPilot.records`), as do-mpc's ``mpc.data``.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.control import ControlOutput, UAVController
from rvhmpc.mission.latency import LatencyPredictor
from rvhmpc.mission.records import Phase, PilotEvent, StepRecord
from rvhmpc.mpc.types import AxisQP, HorizonSolver
from rvhmpc.mpc.vhmpc import StepResult, StepStatus
from rvhmpc.platform.ekf import EKFUpdate
from rvhmpc.platform.reference import descent_slope, landing_reference
from rvhmpc.platform.sensing import DeckPredictor, make_predictor
from rvhmpc.platform.state import DeckMotion
from rvhmpc.tube.design import AxisTube
from rvhmpc.types import Command, DeckMeasurement, DeckState, VehicleState

__all__ = ["LandingPilot", "Phase", "PilotStep"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PilotStep:
    """One step of the pilot.

    Attributes
    ----------
    command : Command
    phase : Phase
        The phase the command was computed in.
    record : StepRecord
    mpc : StepResult or None
        The MPC step (None in ``HOLD``).
    control : ControlOutput or None
    committed : bool
        This step committed the landing.
    """

    command: Command
    phase: Phase
    record: StepRecord
    mpc: StepResult | None = None
    control: ControlOutput | None = None
    committed: bool = False

    @property
    def status(self) -> StepStatus | None:
        """The MPC step's status (None in ``HOLD``)."""
        return None if self.mpc is None else self.mpc.status


class LandingPilot:
    """Deck predictor + landing reference + :class:`UAVController`, with its phases and a step log.

    Parameters
    ----------
    cfg : Config
    controller : UAVController
    predictor : DeckPredictor

    Attributes
    ----------
    phase : Phase
    records : list of StepRecord
    t_engaged, t_commit : float or None  [s]
        When the landing was enabled, and when it was (last) committed.
    go_arounds : int
    """

    def __init__(self, cfg: Config, controller: UAVController, predictor: DeckPredictor) -> None:
        self.cfg = cfg
        self.controller = controller
        self.predictor = predictor
        self.latency = LatencyPredictor(cfg)
        self.records: list[StepRecord] = []
        self.reset()

    @classmethod
    def from_config(
        cls, cfg: Config, tubes: Mapping[str, AxisTube] | None = None, deck: DeckMotion | None = None
    ) -> LandingPilot:
        """The pilot of ``cfg``.

        Parameters
        ----------
        cfg : Config
        tubes : mapping, optional
            Default: :func:`rvhmpc.tube.cached_tubes` of ``cfg``.
        deck : DeckMotion, optional
            The true deck motion, needed only for the ideal predictor (``deck.use_ekf = false``).
        """
        return cls(cfg, UAVController.from_config(cfg, tubes), make_predictor(cfg, deck))

    @property
    def tubes(self) -> dict[str, AxisTube]:
        return self.controller.tubes

    @property
    def time_to_commit(self) -> float | None:
        """Seconds from :meth:`engage` to the (last) commit, None before."""
        if self.t_commit is None or self.t_engaged is None:
            return None
        return self.t_commit - self.t_engaged

    def reset(self, deck: DeckMotion | None = None) -> None:
        """Back to ``HOLD`` with an empty log, a fresh controller and predictor (a reset pilot gives the same
        landing as a new one). ``deck``: the new true motion of an ideal predictor (``deck.use_ekf``
        false)."""
        self.controller.reset()
        if deck is not None and hasattr(self.predictor, "deck"):
            self.predictor.deck = deck
        self.predictor.reset()
        self.latency.reset()
        self.records.clear()
        self.phase = Phase.HOLD
        self._hold: tuple[NDArray[np.float64], float] | None = None
        self.t_engaged: float | None = None
        self.t_commit: float | None = None
        self.go_arounds = 0
        self._infeasible_run = 0
        self._dropouts = 0
        self._last_cmd: Command | None = None
        self._t_deck: float | None = None  # time of the last fused deck measurement

    def restart_control(self) -> None:
        """The controller starts afresh (disturbance estimate, plan, warm starts), the deck estimate and the
        log kept: a flight calls it when it takes the vehicle, forgetting what the controller estimated
        while its commands were not flown."""
        self.controller.reset()

    def use_solver(self, solver: str | Callable[[AxisQP], HorizonSolver]) -> None:
        """Solve the horizons' QPs with ``solver`` (:meth:`rvhmpc.control.UAVController.use_solver`: a name
        or a factory, e.g. a faulty solver of the fault table); the rest of ``[mpc]`` kept."""
        self.controller.use_solver(solver)

    def predict_deck(self, t: float, steps: int) -> list[DeckState]:
        """The deck predicted at t + j mpc.dt, j = 0..steps (``t`` [s]).

        Raises
        ------
        RuntimeError
            No deck measurement fused yet.
        """
        return self.predictor.predict(t, steps)

    def deck_estimate(self, t: float) -> DeckState | None:
        """The deck estimated at ``t`` [s]; None before the first deck measurement."""
        try:
            return self.predictor.predict(t, 0)[0]
        except RuntimeError:  # no deck measurement yet
            return None

    # ------------------------------------------------------------------ inputs
    def observe(self, meas: DeckMeasurement) -> EKFUpdate | None:
        """Fuse one deck measurement (see :class:`~rvhmpc.platform.sensing.DeckPredictor`)."""
        upd = self.predictor.observe(meas)
        if upd is not None and upd.accepted:
            self._t_deck = float(meas.t)
        return upd

    def deck_lost(self, t: float) -> bool:
        """No deck measurement fused for longer than ``mission.deck_lost_time`` at ``t`` [s] (module
        docstring; False without the EKF, or with the rule off)."""
        limit = self.cfg.mission.deck_lost_time
        if limit <= 0 or not self.cfg.deck.use_ekf:
            return False
        return self._t_deck is None or t - self._t_deck > limit

    def hold_at(self, position: NDArray[np.float64], yaw: float) -> None:
        """Set the position [m] and heading [rad] held in ``HOLD`` (default: where the first step finds the
        vehicle)."""
        self._hold = (np.asarray(position, dtype=float).copy(), float(yaw))

    def engage(self, t: float | None = None) -> None:
        """Enable the landing (at time ``t`` [s], for the time to commit): the next step asks the MPC for a
        first step over [1, N_max] and commits if it is feasible, else approaches."""
        if self.phase is Phase.HOLD:
            log.info("landing engaged")
            self.phase = Phase.APPROACH
            self.t_engaged = t
            self.controller.mpc.reset()

    # ------------------------------------------------------------------ the step
    def step(
        self,
        t: float,
        vehicle: VehicleState | None,
        axis_states: Mapping[str, NDArray[np.float64]] | None = None,
    ) -> PilotStep:
        """The command for ``vehicle`` at time ``t`` [s].

        Parameters
        ----------
        t : float  [s]
        vehicle : VehicleState or None
            The latest vehicle state; None (no valid state) or a stale one is a dropout (module docstring).
        axis_states : mapping, optional
            Exact axis states of eq. (11) (:meth:`rvhmpc.plants.Plant.exact_axis_states`), if the plant has
            them.
        """
        if vehicle is None or vehicle.t < t - self.cfg.mission.max_state_age:
            out = self._dropout_step(t, vehicle)
        else:
            self._dropouts = 0
            if self.phase is Phase.HOLD or self.cfg.control.estimate_while_landing:
                self.controller.update_estimate(vehicle)
            if self.phase is Phase.HOLD:
                out = self._hold_step(t, vehicle, axis_states)
            else:
                out = self._mpc_step(t, vehicle, axis_states)
            out = self._guarded(out)
        self.records.append(out.record)  # once, as it stands after the guard
        self._last_cmd = out.command
        self.latency.issued(t, out.command)
        return out

    def _blind_hover(self) -> Command:
        v = self.cfg.vehicle
        return Command(thrust=v.hover_thrust, body_rates=np.zeros(3), axis_inputs=np.zeros(3))

    def _dropout_step(self, t: float, vehicle: VehicleState | None) -> PilotStep:
        """No valid, fresh state: the last command a few steps, then a blind hover (module docstring)."""
        self._dropouts += 1
        self.controller.mpc.reset_plan()  # the window of eq. (7g) refers to a step that did not happen
        repeat = self._last_cmd is not None and self._dropouts <= self.cfg.mission.max_dropout_steps
        cmd = self._last_cmd if repeat else self._blind_hover()
        event = PilotEvent.DROPOUT if repeat else PilotEvent.STATE_LOST
        log.warning("t = %.2f s: no fresh vehicle state (%s)", t, event.value)
        deck = self.deck_estimate(t)
        rec = self.record(t, self.phase, vehicle, {}, {}, {}, cmd, None, deck, event=event)
        return PilotStep(cmd, self.phase, rec)

    def _guarded(self, out: PilotStep) -> PilotStep:
        """Every command finite and within the vehicle's limits (module docstring)."""
        v = self.cfg.vehicle
        cmd = out.command
        ok = (
            np.isfinite(cmd.thrust)
            and np.all(np.isfinite(cmd.body_rates))
            and np.all(np.isfinite(cmd.axis_inputs))
        )
        if not ok:
            log.error("t = %.2f s: non-finite command %s replaced by a blind hover", out.record.t, cmd)
            safe = self._blind_hover()
            rec = dataclasses.replace(
                out.record,
                thrust=safe.thrust,
                body_rates=safe.body_rates,
                u=safe.axis_inputs,
                event=PilotEvent.GUARDED,
            )
            return dataclasses.replace(out, command=safe, record=rec)
        rates = np.clip(cmd.body_rates, -v.max_body_rates, v.max_body_rates)
        thrust = float(np.clip(cmd.thrust, 0.0, v.max_thrust))
        if thrust != cmd.thrust or np.any(rates != cmd.body_rates):
            cmd = Command(thrust=thrust, body_rates=rates, axis_inputs=cmd.axis_inputs)
            rec = dataclasses.replace(out.record, thrust=thrust, body_rates=rates)
            return dataclasses.replace(out, command=cmd, record=rec)
        return out

    def _hold_step(self, t, vehicle, axis_states) -> PilotStep:
        if self._hold is None:
            self.hold_at(vehicle.position, float(vehicle.euler[2]))
        p_hold, yaw = self._hold
        ctl = self.controller
        cmd = ctl.hold_command(vehicle, p_hold, yaw, axis_states)
        deck = self.deck_estimate(t)
        rec = self.record(t, Phase.HOLD, vehicle, ctl.last_axis_states, {}, {}, cmd, None, deck)
        return PilotStep(cmd, Phase.HOLD, rec)

    def _mpc_step(self, t, vehicle, axis_states) -> PilotStep:
        cfg, ctl = self.cfg, self.controller
        x = ctl.axis_states(vehicle) if axis_states is None else dict(axis_states)
        t_plan, v_plan, x_plan = self.latency.predict(t, vehicle, x, ctl.d_hat, exact=axis_states is not None)
        predicted = self.predictor.predict(t_plan, cfg.mpc.N_max)
        ref = landing_reference(predicted, cfg.mpc.v_z_land, cfg.vehicle.gear_height)
        slope = descent_slope(ref, cfg.mpc.dt) if cfg.mission.descent == "normal" else None
        out = ctl.step(v_plan, ref, x_plan, slope, exact=axis_states is not None)
        res = out.mpc
        infeasible = res.N == 0  # no plan: nothing feasible, invalid input or a solver error
        committed, lost = False, self.deck_lost(t)
        if self.phase is Phase.APPROACH and not infeasible and not lost:
            self.phase, committed, self.t_commit = Phase.LANDING, True, t
            log.info("landing committed at t = %.2f s (N* = %d)", t, res.N)
        elif self.phase is Phase.LANDING and lost:
            log.warning(
                "t = %.2f s: no deck measurement for %.2f s: going around", t, t - (self._t_deck or t)
            )
            self.phase, self._infeasible_run = Phase.APPROACH, 0
            self.go_arounds += 1
        elif self.phase is Phase.LANDING:
            self._infeasible_run = self._infeasible_run + 1 if infeasible else 0
            go = cfg.mission.go_around_steps
            if go and self._infeasible_run >= go:
                log.warning("no feasible horizon for %d steps: going around", self._infeasible_run)
                self.phase, self._infeasible_run = Phase.APPROACH, 0
                self.go_arounds += 1
        if self.phase is Phase.APPROACH:  # not (or no longer) committed: fly the approach instead
            ctl.mpc.reset_plan()  # the next step is a first step again; warm starts kept
            deck = predicted[0]
            target = np.asarray(deck.position) + np.array([0.0, 0.0, cfg.mission.approach_height])
            cmd = ctl.hold_command(
                vehicle,
                target,
                float(ref.yaw[0]),
                axis_states,
                np.asarray(deck.velocity),
                cfg.mission.approach_speed,
            )
            event = PilotEvent.DECK_LOST if lost else None
            rec = self.record(t, Phase.APPROACH, vehicle, out.x, out.ref, res.z, cmd, res, deck, event=event)
            return PilotStep(cmd, Phase.APPROACH, rec, res, out)
        rec = self.record(t, Phase.LANDING, vehicle, out.x, out.ref, res.z, out.command, res, predicted[0])
        return PilotStep(out.command, Phase.LANDING, rec, res, out, committed)

    def record(
        self,
        t,
        phase,
        vehicle,
        x,
        ref,
        z,
        cmd: Command,
        res: StepResult | None,
        deck: DeckState | None,
        event: PilotEvent | None = None,
    ) -> StepRecord:
        """The step's record (appended to the log by :meth:`step`, after the guard; a lighter pilot built
        on this one, the paper's controller-only runs, records its steps with it too)."""
        nan3 = np.full(3, math.nan)
        return StepRecord(
            t=float(t),
            phase=phase,
            position=nan3 if vehicle is None else np.asarray(vehicle.position),
            velocity=nan3 if vehicle is None else np.asarray(vehicle.velocity),
            euler=nan3 if vehicle is None else np.asarray(vehicle.euler),
            x={k: np.asarray(v) for k, v in x.items()},
            ref=dict(ref),
            z=dict(z),
            u=cmd.axis_inputs,
            thrust=cmd.thrust,
            body_rates=cmd.body_rates,
            N=0 if res is None else res.N,
            solver_status=None if res is None else res.status,
            event=event,
            guarantee=False if res is None else bool(res.guarantee),
            candidates=() if res is None else tuple(res.candidates),
            cost={} if res is None else dict(res.cost),
            solve_time=0.0 if res is None else res.solve_time,
            deck_position=nan3 if deck is None else np.asarray(deck.position),
            deck_euler=nan3 if deck is None else np.asarray(deck.euler),
            d_hat=self.controller.d_hat.copy(),
            thrust_gain=self.controller.thrust_gain,
        )
