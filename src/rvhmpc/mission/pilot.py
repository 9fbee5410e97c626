"""The landing pilot: deck estimate -> landing reference -> UAV controller, with its phases and its log.

One object, built from the configuration (:meth:`LandingPilot.from_config`), serves a simulation
(:func:`rvhmpc.experiments.simulate`) and a flight (:mod:`rvhmpc.bridge`) alike:

* :meth:`LandingPilot.observe` feeds a deck measurement to the deck predictor (the EKF of ``[ekf]``, or
  the true motion when ``deck.use_ekf = false``);
* :meth:`LandingPilot.step` returns the command for the vehicle state at time t. In the phase ``HOLD``
  the vehicle holds a position (as in the paper's experiments, where the vehicle hovers above the
  platform before the controller is enabled; the disturbance estimate converges meanwhile); after
  :meth:`LandingPilot.engage`, in ``LANDING``, every step predicts the deck N_max steps ahead, builds the
  reference r(k + j) (deck + h_gear n, deck velocity + v_z,land n, the deck's tilt) and runs the robust
  VH-MPC controller;
* every step is recorded (:attr:`LandingPilot.records`), as do-mpc's ``mpc.data``.
"""

from __future__ import annotations

import enum
import logging
import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.control import ControlOutput, UAVController
from rvhmpc.mission.records import StepRecord
from rvhmpc.mpc.vhmpc import StepResult, StepStatus
from rvhmpc.platform.ekf import EKFUpdate
from rvhmpc.platform.reference import landing_reference
from rvhmpc.platform.sensing import DeckPredictor, make_predictor
from rvhmpc.platform.state import DeckMotion
from rvhmpc.tube.design import AxisTube
from rvhmpc.types import Command, DeckMeasurement, DeckState, VehicleState

__all__ = ["LandingPilot", "Phase", "PilotStep"]

log = logging.getLogger(__name__)


class Phase(str, enum.Enum):
    """What the pilot is doing."""

    HOLD = "hold"
    """Holding a position; the landing is not enabled yet (:meth:`LandingPilot.engage`)."""
    LANDING = "landing"
    """Robust VH-MPC landing on the predicted deck."""


@dataclass(frozen=True)
class PilotStep:
    """One step of the pilot.

    Attributes
    ----------
    command : Command
    phase : Phase
    record : StepRecord
    mpc : StepResult or None
        The MPC step (None in ``HOLD``).
    control : ControlOutput or None
    """

    command: Command
    phase: Phase
    record: StepRecord
    mpc: StepResult | None = None
    control: ControlOutput | None = None

    @property
    def status(self) -> StepStatus | None:
        """The MPC step's status (None in ``HOLD``)."""
        return None if self.mpc is None else self.mpc.status


class LandingPilot:
    """Deck predictor + landing reference + :class:`UAVController`, with a hold phase and a step log.

    Parameters
    ----------
    cfg : Config
    controller : UAVController
    predictor : DeckPredictor
    """

    def __init__(self, cfg: Config, controller: UAVController, predictor: DeckPredictor) -> None:
        self.cfg = cfg
        self.controller = controller
        self.predictor = predictor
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

    def reset(self, deck: DeckMotion | None = None) -> None:
        """Back to ``HOLD`` with an empty log, a fresh controller and predictor (a reset pilot gives the same
        landing as a new one). ``deck``: the new true motion of an ideal predictor (``deck.use_ekf = false``)."""
        self.controller.reset()
        if deck is not None and hasattr(self.predictor, "deck"):
            self.predictor.deck = deck
        self.predictor.reset()
        self.records.clear()
        self.phase = Phase.HOLD
        self._hold: tuple[NDArray[np.float64], float] | None = None

    # ------------------------------------------------------------------ inputs
    def observe(self, meas: DeckMeasurement) -> EKFUpdate | None:
        """Fuse one deck measurement (see :class:`~rvhmpc.platform.sensing.DeckPredictor`)."""
        return self.predictor.observe(meas)

    def hold_at(self, position: NDArray[np.float64], yaw: float) -> None:
        """Set the position [m] and heading [rad] held in ``HOLD`` (default: where the first step finds the
        vehicle)."""
        self._hold = (np.asarray(position, dtype=float).copy(), float(yaw))

    def engage(self) -> None:
        """Enable the landing: the next step runs the robust VH-MPC (the first one searches [1, N_max])."""
        if self.phase is Phase.HOLD:
            log.info("landing engaged")
        self.phase = Phase.LANDING

    # ------------------------------------------------------------------ the step
    def step(
        self, t: float, vehicle: VehicleState, axis_states: Mapping[str, NDArray[np.float64]] | None = None
    ) -> PilotStep:
        """The command for ``vehicle`` at time ``t`` [s].

        Parameters
        ----------
        t : float  [s]
        vehicle : VehicleState
        axis_states : mapping, optional
            Exact axis states of eq. (11) (:meth:`rvhmpc.plants.Plant.exact_axis_states`), if the plant has
            them.
        """
        if self.phase is Phase.HOLD:
            return self._hold_step(t, vehicle, axis_states)
        return self._landing_step(t, vehicle, axis_states)

    def _hold_step(self, t, vehicle, axis_states) -> PilotStep:
        if self._hold is None:
            self.hold_at(vehicle.position, float(vehicle.euler[2]))
        p_hold, yaw = self._hold
        ctl = self.controller
        cmd = ctl.hold_command(vehicle, p_hold, yaw, axis_states)
        rec = self._record(t, Phase.HOLD, vehicle, ctl.last_axis_states, {}, {}, cmd, None, self._deck_now(t))
        return PilotStep(cmd, Phase.HOLD, rec)

    def _landing_step(self, t, vehicle, axis_states) -> PilotStep:
        cfg = self.cfg
        predicted = self.predictor.predict(t, cfg.mpc.N_max)
        ref = landing_reference(predicted, cfg.mpc.v_z_land, cfg.vehicle.gear_height)
        out = self.controller.step(vehicle, ref, axis_states)
        res = out.mpc
        rec = self._record(t, Phase.LANDING, vehicle, out.x, out.ref, res.z, out.command, res, predicted[0])
        return PilotStep(out.command, Phase.LANDING, rec, res, out)

    def _deck_now(self, t: float) -> DeckState | None:
        try:
            return self.predictor.predict(t, 0)[0]
        except RuntimeError:  # no deck measurement yet
            return None

    def _record(self, t, phase, vehicle, x, ref, z, cmd: Command, res: StepResult | None,
                deck: DeckState | None) -> StepRecord:
        nan3 = np.full(3, math.nan)
        rec = StepRecord(
            t=float(t),
            phase=phase.value,
            position=np.asarray(vehicle.position),
            velocity=np.asarray(vehicle.velocity),
            euler=np.asarray(vehicle.euler),
            x={k: np.asarray(v) for k, v in x.items()},
            ref=dict(ref),
            z=dict(z),
            u=cmd.axis_inputs,
            thrust=cmd.thrust,
            body_rates=cmd.body_rates,
            N=0 if res is None else res.N,
            status=phase.value if res is None else res.status.value,
            guarantee=False if res is None else bool(res.guarantee),
            candidates=() if res is None else tuple(res.candidates),
            cost={} if res is None else dict(res.cost),
            solve_time=0.0 if res is None else res.solve_time,
            deck_position=nan3 if deck is None else np.asarray(deck.position),
            deck_euler=nan3 if deck is None else np.asarray(deck.euler),
            d_hat=self.controller.d_hat.copy(),
        )
        self.records.append(rec)
        return rec
