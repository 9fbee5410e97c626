"""The bridge's pilot: deck EKF -> landing reference -> :class:`UAVController`, as ``rvhmpc land`` runs them.

A thin, isolated adapter until the mission layer's ``LandingPilot`` exists: it has the same interface
(``from_config(cfg)``, ``observe(DeckMeasurement)``, ``step(t, vehicle) -> PilotStep``), so the bridge
will take ``LandingPilot.from_config(cfg)`` in its place. It does what ``run_landing`` does around the
controller (experiments/landing.py):

* every deck pose is fed to :class:`DeckEKF`; each step the filter is brought to the control time and
  predicts N_max steps (the reference r(k + j), :func:`landing_reference`, with the gear height);
* before :meth:`ControllerPilot.engage` (OFFBOARD not yet confirmed) and for ``hover_time`` after it, the
  command is the controller's position hold (:meth:`UAVController.hover_command`) at the point where it
  began, heading to the deck's yaw, while the disturbance estimate converges (phase ``hold``);
* then every step is one robust VH-MPC step (phase ``land``).
"""

from __future__ import annotations

import enum
import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from rvhmpc.config import Config
from rvhmpc.control.architecture import ControlOutput, UAVController
from rvhmpc.errors import ConfigError
from rvhmpc.mpc.vhmpc import StepStatus
from rvhmpc.plants.base import Command, VehicleState
from rvhmpc.plants.vehicle import VehicleParams
from rvhmpc.platform.ekf import DeckEKF, EKFConfig, UpdateStatus
from rvhmpc.platform.reference import landing_reference
from rvhmpc.platform.state import DeckState
from rvhmpc.tube.design import AxisTube

__all__ = ["ControllerPilot", "DeckMeasurement", "PilotPhase", "PilotStep"]

logger = logging.getLogger(__name__)

_NAN3 = np.full(3, np.nan)


@dataclass(frozen=True, eq=False)
class DeckMeasurement:
    """One measured deck pose, in the project's frames.

    Attributes
    ----------
    t : float  [s]
        Time on the bridge's clock.
    position : (3,) ndarray  [m]
        Deck centre, world ENU.
    euler : (3,) ndarray  [rad]
        (roll, pitch, yaw), ``R = Rz Ry Rx``; may hold NaN (a broken sample, see :attr:`finite`).
    """

    t: float
    position: NDArray[np.float64]
    euler: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ("position", "euler"):
            arr = np.array(getattr(self, name), dtype=float).reshape(-1)
            if arr.shape != (3,):
                raise ValueError(f"DeckMeasurement.{name} must have shape (3,), got {arr.shape}")
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "t", float(self.t))

    @classmethod
    def from_quaternion(cls, t: float, position: ArrayLike, q_xyzw: ArrayLike) -> DeckMeasurement:
        """From a scalar-last quaternion; a non-finite or zero one gives NaN angles."""
        q = np.asarray(q_xyzw, dtype=float).reshape(4)
        if np.all(np.isfinite(q)) and np.linalg.norm(q) > 1e-9:
            euler = Rotation.from_quat(q).as_euler("xyz")
        else:
            euler = _NAN3
        return cls(t, np.asarray(position, dtype=float), euler)

    @property
    def finite(self) -> bool:
        """True when time, position and angles are all finite."""
        return bool(
            math.isfinite(self.t) and np.all(np.isfinite(self.position)) and np.all(np.isfinite(self.euler))
        )


class PilotPhase(str, enum.Enum):
    """What the pilot is doing."""

    HOLD = "hold"
    """Position hold (before and just after the bridge takes control)."""
    LAND = "land"
    """Robust VH-MPC landing steps."""


@dataclass(frozen=True, eq=False)
class PilotStep:
    """One step of the pilot.

    Attributes
    ----------
    t : float  [s]
    phase : PilotPhase
    command : Command
        Thrust [N] and FLU body rates [rad/s].
    feasible : bool
        False when no horizon was feasible (the MPC's safe input); always True while holding.
    solve_time : float  [s]
        Wall time of the controller call.
    record : dict
        JSON-ready record of the step (the ``pilot`` field of a flight-log step, docs/flight-log.md).
    """

    t: float
    phase: PilotPhase
    command: Command
    feasible: bool
    solve_time: float
    record: dict[str, Any]


def _vec(a: Any) -> list[float]:
    return [float(v) for v in np.asarray(a, dtype=float).reshape(-1)]


def _deck_dict(d: DeckState | None) -> dict | None:
    if d is None:
        return None
    return {
        "t": float(d.t),
        "position": _vec(d.position),
        "velocity": _vec(d.velocity),
        "euler": _vec(d.euler),
        "euler_rate": _vec(d.euler_rate),
    }


def _mpc_dict(out: ControlOutput) -> dict:
    res = out.mpc
    return {
        "N": int(res.N),
        "status": res.status.value,
        "candidates": [int(n) for n in res.candidates],
        "cost": {str(n): (float(c) if math.isfinite(c) else None) for n, c in res.cost.items()},
        "solve_time": float(res.solve_time),
        "x": {a: _vec(v) for a, v in out.x.items()},
        "ref": {a: np.asarray(v, float).tolist() for a, v in out.ref.items()},
        "z": {a: (None if v is None else np.asarray(v, float).tolist()) for a, v in res.z.items()},
    }


class ControllerPilot:
    """EKF + landing reference + :class:`UAVController` behind the ``LandingPilot`` interface.

    Parameters
    ----------
    cfg : Config
    tubes : mapping of str -> AxisTube
    hover_time : float, optional  [s]
        Position hold after :meth:`engage` (default ``cfg.scenario.hover_time``).
    """

    def __init__(self, cfg: Config, tubes: Mapping[str, AxisTube], hover_time: float | None = None) -> None:
        if not cfg.deck.use_ekf:
            raise ConfigError(
                "deck.use_ekf: a flight has no true deck motion to read; set deck.use_ekf = true"
            )
        self.cfg = cfg
        self.controller = UAVController(cfg, tubes)
        self.ekf = DeckEKF(EKFConfig(dt=cfg.mpc.dt, horizon=cfg.mpc.N_max))
        self.h_gear = VehicleParams().gear_height
        self.hover_time = cfg.scenario.hover_time if hover_time is None else float(hover_time)
        self._engaged_at: float | None = None
        self._phase = PilotPhase.HOLD
        self._hold: tuple[NDArray[np.float64], float] | None = None

    @classmethod
    def from_config(cls, cfg: Config, tubes: Mapping[str, AxisTube] | None = None) -> ControllerPilot:
        """Pilot of ``cfg``; tubes from the cache (:func:`rvhmpc.tube.cached_tubes`) unless given."""
        if tubes is None:
            from rvhmpc.tube import cached_tubes

            tubes = cached_tubes(cfg)
        return cls(cfg, tubes)

    # ------------------------------------------------------------------ inputs
    def observe(self, m: DeckMeasurement) -> UpdateStatus:
        """Feed one deck pose to the EKF (a non-finite one is rejected by the filter, status ``nan``)."""
        return self.ekf.update(m.t, m.position, m.euler).status

    @property
    def engaged(self) -> bool:
        """True once :meth:`engage` was called (the vehicle follows this pilot's commands)."""
        return self._engaged_at is not None

    @property
    def phase(self) -> PilotPhase:
        """Phase of the last step."""
        return self._phase

    def engage(self, t: float, vehicle: VehicleState) -> None:
        """The vehicle now follows the commands: forget the controller's past and hold here ``hover_time``."""
        self.controller.reset()
        deck = self.deck_estimate(t)
        yaw = float(deck.euler[2]) if deck is not None else vehicle.yaw
        self._hold = (np.asarray(vehicle.position, float).copy(), yaw)
        self._engaged_at = float(t)
        logger.info(
            "pilot engaged at t = %.2f s: hold at %s for %.1f s",
            t,
            np.round(self._hold[0], 2),
            self.hover_time,
        )

    def deck_estimate(self, t: float) -> DeckState | None:
        """The EKF's deck state brought to time ``t`` [s] (None before the first deck pose)."""
        if not self.ekf.initialized:
            return None
        self._advance(t)
        return self.ekf.estimate()

    def _advance(self, t: float) -> None:
        # The filter time is the latest measurement; an update with NaN runs only its time update to t
        # (DeckEKF's documented NaN path), so the prediction starts at the control time.
        if t > self.ekf.time:
            self.ekf.update(t, _NAN3, _NAN3)

    # ------------------------------------------------------------------ steps
    def step(self, t: float, vehicle: VehicleState) -> PilotStep:
        """The command for ``vehicle`` at time ``t`` [s] (see the module docstring for the phases)."""
        landing = self._engaged_at is not None and t - self._engaged_at >= self.hover_time - 1e-9
        self._phase = PilotPhase.LAND if landing else PilotPhase.HOLD
        t0 = time.perf_counter()
        if landing:
            return self._land(t, vehicle, t0)
        if self._hold is None:
            self._hold = (np.asarray(vehicle.position, float).copy(), vehicle.yaw)
        cmd = self.controller.hover_command(vehicle, self._hold[0], self._hold[1])
        solve = time.perf_counter() - t0
        rec = self._record(t, PilotPhase.HOLD, vehicle, self.deck_estimate(t), cmd, None)
        return PilotStep(t, PilotPhase.HOLD, cmd, True, solve, rec)

    def _land(self, t: float, vehicle: VehicleState, t0: float) -> PilotStep:
        if not self.ekf.initialized:
            raise RuntimeError("ControllerPilot: no deck pose observed yet; cannot land")
        self._advance(t)
        predicted = self.ekf.predict(self.cfg.mpc.N_max)
        ref = landing_reference(predicted, self.cfg.mpc.v_z_land, self.h_gear)
        out = self.controller.step(vehicle, ref, predicted[0])
        solve = time.perf_counter() - t0
        feasible = out.mpc.status is not StepStatus.SAFE_INPUT
        rec = self._record(t, PilotPhase.LAND, vehicle, predicted[0], out.command, _mpc_dict(out))
        return PilotStep(t, PilotPhase.LAND, out.command, feasible, solve, rec)

    @staticmethod
    def _record(
        t: float, phase: PilotPhase, v: VehicleState, deck: DeckState | None, cmd: Command, mpc: dict | None
    ) -> dict[str, Any]:
        return {
            "t": float(t),
            "phase": phase.value,
            "vehicle": {
                "position": _vec(v.position),
                "velocity": _vec(v.velocity),
                "euler": _vec(v.euler),
                "body_rates": _vec(v.body_rates),
            },
            "deck": _deck_dict(deck),
            "command": {
                "thrust": float(cmd.thrust),
                "body_rates": _vec(cmd.body_rates),
                "axis_inputs": _vec(cmd.axis_inputs),
            },
            "mpc": mpc,
        }

    def warm_up(self) -> float:
        """Run the controller once on a synthetic hover above a level deck (JIT compilation) and reset.

        Returns
        -------
        float  [s]
            Wall time it took (seconds of numba compilation on a cold cache, milliseconds when warm).
        """
        t0 = time.perf_counter()
        dt, n = self.cfg.mpc.dt, self.cfg.mpc.N_max
        deck = [DeckState(j * dt, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)) for j in range(n + 1)]
        ref = landing_reference(deck, self.cfg.mpc.v_z_land, self.h_gear)
        self.controller.step(VehicleState.hover([0.5, 0.0, 1.5]), ref, deck[0])
        self.controller.reset()
        return time.perf_counter() - t0
