"""What a landing leaves behind: one :class:`StepRecord` per control step, and the :class:`LandingResult`.

Records are plain data (numbers, arrays, dicts), written by the pilot at every step, whether the run is a
simulation (:func:`rvhmpc.experiments.simulate`) or a flight (:mod:`rvhmpc.bridge`), and they serialise to
JSON (:meth:`StepRecord.to_dict`, :meth:`StepRecord.from_dict`) for flight logs and saved runs; the
reports (:mod:`rvhmpc.report`) draw from them.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config, config_to_dict
from rvhmpc.config.method import method_summary
from rvhmpc.mission.guarantee import Guarantee, landing_guarantee
from rvhmpc.mission.touchdown import TouchdownReport
from rvhmpc.mpc.result import StepStatus
from rvhmpc.tube.design import AxisTube

__all__ = [
    "TRAJECTORY_COLUMNS",
    "LandingOutcome",
    "LandingResult",
    "Phase",
    "PilotEvent",
    "StepRecord",
    "Track",
    "records_trajectory",
]


class Phase(str, enum.Enum):
    """What the pilot is doing (:class:`~rvhmpc.mission.LandingPilot`)."""

    HOLD = "hold"
    """Holding a position; the landing is not enabled yet (:meth:`LandingPilot.engage`)."""
    APPROACH = "approach"
    """Enabled, but no horizon is feasible yet: flying towards the deck until the landing is feasible."""
    LANDING = "landing"
    """Committed: robust VH-MPC landing on the predicted deck."""

    def __str__(self) -> str:  # the value, as a plain str would (numpy, f-strings)
        return self.value


class PilotEvent(str, enum.Enum):
    """What the pilot did instead of (or to) the controller's command at a step."""

    DROPOUT = "dropout"
    """No valid, fresh vehicle state: the previous command sent again."""
    STATE_LOST = "state-lost"
    """No valid, fresh vehicle state for longer than ``mission.max_dropout_steps``: a blind hover."""
    GUARDED = "guarded"
    """A non-finite command replaced by the blind hover."""
    DECK_LOST = "deck-lost"
    """No deck measurement for ``mission.deck_lost_time``: the pilot went around (or does not commit)."""

    def __str__(self) -> str:
        return self.value


class LandingOutcome(str, enum.Enum):
    """How a landing run ended."""

    LANDED = "landed"
    """Touchdown within every tolerance of ``[touchdown]``."""
    TOUCHDOWN_OUT_OF_TOLERANCE = "touchdown-out-of-tolerance"
    """Touched the deck, but an error exceeded its tolerance (see ``reasons``)."""
    TIMEOUT = "timeout"
    """Committed, but no touchdown within the schedule's ``t_max`` of the engage."""
    MISSED_DECK = "missed-deck"
    """A foot struck the deck outside its surface (``deck.size``): a miss."""
    NEVER_FEASIBLE = "never-feasible"
    """The approach never reached a state from which a landing was feasible within the schedule's ``t_max``
    of the engage (never committed)."""
    ABORTED = "aborted"
    """A flight stopped before a touchdown: the bridge's safety supervisor aborted it, the operator or a
    PX4 failsafe took the vehicle, or the flight log ends early (the bridge was killed)."""


def _arr(v: Any) -> NDArray[np.float64]:
    return np.asarray(v, dtype=float)


@dataclass(frozen=True, eq=False)
class StepRecord:
    """What happened at one control step (for reports, logs and replays).

    Attributes
    ----------
    t : float  [s]
    phase : Phase
        The pilot's phase (a ``str`` enum: ``phase == "landing"`` holds).
    position, velocity, euler : (3,) ndarray  [m], [m/s], [rad]
        The vehicle state the step saw.
    x : dict of str -> ndarray
        Axis states of eq. (11) used by the step.
    ref : dict of str -> (N_max+1, n_i) ndarray
        Reference r(k + j) per axis (empty when the MPC did not run).
    z : dict of str -> (N+1, n_i) ndarray or None
        Nominal plan of the chosen N per axis (None without a plan).
    u : (3,) ndarray  [rad/s, rad/s, m/s^2]
        Axis inputs (theta_dot, phi_dot, a_z).
    thrust : float  [N]
    body_rates : (3,) ndarray  [rad/s]
    N : int
        Chosen horizon (0 without a plan, or when the MPC did not run).
    solver_status : StepStatus or None
        The MPC step's status (None when the MPC did not run: a hold, a dropout).
    event : PilotEvent or None
        What the pilot did besides the controller (a dropout, a lost state, a guarded command), if anything.
    guarantee : bool
        Proposition 1 covers the step.
    candidates : tuple of int
    cost : dict of int -> float
        gamma N + sum_i J_i per evaluated N (inf when infeasible).
    solve_time : float  [s]
    deck_position, deck_euler : (3,) ndarray
        The pilot's deck estimate at t.
    d_hat : (3,) ndarray  [m/s^2]
        Disturbance estimate.
    thrust_gain : float  [-]
        Thrust-gain estimate (1 = the model; :mod:`rvhmpc.control.thrust_estimator`).
    """

    t: float
    phase: Phase
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    euler: NDArray[np.float64]
    x: dict[str, NDArray[np.float64]]
    ref: dict[str, NDArray[np.float64]]
    z: dict[str, NDArray[np.float64] | None]
    u: NDArray[np.float64]
    thrust: float
    body_rates: NDArray[np.float64]
    N: int
    solver_status: StepStatus | None
    event: PilotEvent | None
    guarantee: bool
    candidates: tuple[int, ...]
    cost: dict[int, float]
    solve_time: float
    deck_position: NDArray[np.float64]
    deck_euler: NDArray[np.float64]
    d_hat: NDArray[np.float64]
    thrust_gain: float = 1.0

    @property
    def status(self) -> str:
        """One word for the step (the flight log's and the reports' ``status``): the pilot's event if any,
        else the MPC step's status, else the phase ("hold")."""
        if self.event is not None:
            return self.event.value
        if self.solver_status is not None:
            return self.solver_status.value
        return self.phase.value

    @property
    def J(self) -> float:
        """gamma N* + sum_i J_i at the chosen horizon (inf without a plan)."""
        return self.cost.get(self.N, math.inf)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (arrays as lists, inf as the string "inf", dict keys as strings)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = v.value if isinstance(v, enum.Enum) else _plain(v)
        out["status"] = self.status  # the one word, for readers of flight logs
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> StepRecord:
        """Inverse of :meth:`to_dict`."""
        return cls(
            t=float(d["t"]),
            phase=Phase(d["phase"]),
            position=_arr(d["position"]),
            velocity=_arr(d["velocity"]),
            euler=_arr(d["euler"]),
            x={k: _arr(v) for k, v in d["x"].items()},
            ref={k: _arr(v) for k, v in d["ref"].items()},
            z={k: None if v is None else _arr(v) for k, v in d["z"].items()},
            u=_arr(d["u"]),
            thrust=float(d["thrust"]),
            body_rates=_arr(d["body_rates"]),
            N=int(d["N"]),
            **_statuses(d),
            guarantee=bool(d["guarantee"]),
            candidates=tuple(int(c) for c in d["candidates"]),
            cost={int(k): _num(v) for k, v in d["cost"].items()},
            solve_time=float(d["solve_time"]),
            deck_position=_arr(d["deck_position"]),
            deck_euler=_arr(d["deck_euler"]),
            d_hat=_arr(d["d_hat"]),
            thrust_gain=float(d.get("thrust_gain", 1.0)),
        )


def _statuses(d: Mapping[str, Any]) -> dict[str, Any]:
    """``solver_status`` and ``event`` of a record's dict (a log written before them: from ``status``)."""
    if "solver_status" in d:
        s, e = d["solver_status"], d.get("event")
        return {
            "solver_status": None if s is None else StepStatus(s),
            "event": None if e is None else PilotEvent(e),
        }
    status = str(d["status"])
    events = {e.value for e in PilotEvent}
    solver = {s.value for s in StepStatus}
    return {
        "solver_status": StepStatus(status) if status in solver else None,
        "event": PilotEvent(status) if status in events else None,
    }


def _num(v: Any) -> float:
    if v == "inf":
        return math.inf
    if v == "-inf":
        return -math.inf
    return float(v)


def _plain(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        return _plain(v.item())
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if isinstance(v, float) and math.isnan(v):
        return None
    return v


#: The columns of :attr:`LandingResult.trajectory`, in order: time [s], vehicle position [m], deck-centre
#: position [m], deck Euler angles (roll, pitch, yaw) [rad]. Read them by name through :class:`Track`.
TRAJECTORY_COLUMNS = (
    "t",
    "x",
    "y",
    "z",
    "deck_x",
    "deck_y",
    "deck_z",
    "deck_roll",
    "deck_pitch",
    "deck_yaw",
)


@dataclass(frozen=True, eq=False)
class Track:
    """A trajectory's columns by name (:data:`TRAJECTORY_COLUMNS`; views of the (k, 10) array, no copies).

    Attributes
    ----------
    t : (k,) ndarray  [s]
    position : (k, 3) ndarray  [m]
        The vehicle's position.
    deck_position : (k, 3) ndarray  [m]
        The deck centre (true in a simulation, the estimate in a flight).
    deck_euler : (k, 3) ndarray  [rad]
    """

    t: NDArray[np.float64]
    position: NDArray[np.float64]
    deck_position: NDArray[np.float64]
    deck_euler: NDArray[np.float64]

    @classmethod
    def of(cls, trajectory: NDArray[np.float64] | None) -> Track:
        """The named columns of a (k, 10) trajectory (None or empty: k = 0)."""
        a = np.zeros((0, 10)) if trajectory is None else np.asarray(trajectory, dtype=float)
        a = a.reshape(-1, len(TRAJECTORY_COLUMNS))
        return cls(a[:, 0], a[:, 1:4], a[:, 4:7], a[:, 7:10])

    def __len__(self) -> int:
        return len(self.t)

    def after(self, t0: float) -> Track:
        """The samples from ``t0`` [s] on (the same instant within 1e-9 s included)."""
        keep = self.t > t0 - 1e-9
        return Track(self.t[keep], self.position[keep], self.deck_position[keep], self.deck_euler[keep])


def records_trajectory(records: tuple[StepRecord, ...] | list[StepRecord]) -> NDArray[np.float64]:
    """(k, 10) trajectory of :attr:`LandingResult.trajectory` from the control steps alone (a flight: the
    vehicle positions the steps saw against the pilot's deck estimate; steps without a state left out)."""
    return np.array(
        [
            [r.t, *r.position, *r.deck_position, *r.deck_euler]
            for r in records
            if np.all(np.isfinite(r.position))
        ]
    ).reshape(-1, 10)


@dataclass(frozen=True, eq=False)
class LandingResult:
    """One landing run (simulated or flown).

    Attributes
    ----------
    outcome : LandingOutcome
    success : bool
    touchdown : TouchdownReport or None
    reasons : tuple of str
        Failed tolerance criteria, or why the run could not start.
    records : tuple of StepRecord
        Every control step the pilot made (the hold before the landing included).
    message : str
    config : Config
    tubes : mapping of str -> AxisTube
    trajectory : (k, 10) ndarray
        Fine-grained samples, columns :data:`TRAJECTORY_COLUMNS` [t, vehicle position (3), deck position
        (3), deck Euler angles (3)], by name in :attr:`track`; in a simulation the deck is the true one, in
        a flight the estimate.
    time_to_commit : float or None  [s]
        From enabling the landing to committing to it (None: never committed).
    go_arounds : int
        Times the pilot went back to the approach after committing.
    deck_samples : tuple
        Per-frame records of a camera deck sensor
        (:class:`~rvhmpc.platform.camera.CameraSample`: pose error, height, markers); empty otherwise.
    t_engaged : float or None  [s]
        When the landing was engaged, on the run's clock (0 in a simulation; the bridge's clock in a
        flight).
    abort : object or None
        A flight's abort reason (:class:`rvhmpc.bridge.supervisor.Violation`: ``reason``, ``message``,
        ``as_dict()``); None in a simulation.
    safe_mode_confirmed : bool or None
        After a flight's abort that commanded a mode: whether the vehicle's HEARTBEAT showed it.
    timing : dict
        A flight's loop timing (:meth:`rvhmpc.bridge.clock.TimingStats.summary`); empty in a simulation.
    """

    outcome: LandingOutcome
    success: bool
    touchdown: TouchdownReport | None
    reasons: tuple[str, ...]
    records: tuple[StepRecord, ...]
    message: str
    config: Config
    tubes: Mapping[str, AxisTube]
    trajectory: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 10)))
    time_to_commit: float | None = None
    go_arounds: int = 0
    deck_samples: tuple[Any, ...] = ()
    t_engaged: float | None = None
    abort: Any = None
    safe_mode_confirmed: bool | None = None
    timing: Mapping[str, Any] = field(default_factory=dict)

    @property
    def exit_code(self) -> int:
        """The command line's exit code: 0 landed, 1 anything else."""
        return 0 if self.outcome is LandingOutcome.LANDED else 1

    @property
    def track(self) -> Track:
        """:attr:`trajectory` by column name."""
        return Track.of(self.trajectory)

    @property
    def steps(self) -> tuple[StepRecord, ...]:
        """The landing's control steps (committed; the hold and the approach excluded)."""
        return tuple(r for r in self.records if r.phase == "landing")

    @property
    def cumulative_cost(self) -> float:
        """Sum over the landing's steps of gamma N* + sum_i J_i at the chosen horizon (the paper's "total
        cost"); steps without a plan add nothing."""
        return float(sum(r.J for r in self.steps if math.isfinite(r.J)))

    @property
    def solve_times(self) -> NDArray[np.float64]:
        """(k,) solve time of every landing step [s]."""
        return np.array([s.solve_time for s in self.steps])

    @property
    def horizons(self) -> NDArray[np.int64]:
        """(k,) chosen horizon of every landing step."""
        return np.array([s.N for s in self.steps], dtype=int)

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary."""
        st = self.solve_times * 1e3
        td = self.touchdown
        steps = self.steps
        return {
            "outcome": self.outcome.value,
            "success": self.success,
            "reasons": list(self.reasons),
            "message": self.message,
            "plant": self.config.scenario.plant,
            "dN": "all" if self.config.mpc.dN is None else self.config.mpc.dN,
            "solver": self.config.mpc.solver,
            "method": method_summary(self.config),
            "touchdown": None
            if td is None
            else {
                "time_s": td.time,
                "position_error_m": td.position_error,
                "normal_speed_mps": td.normal_speed,
                "tangential_speed_mps": td.tangential_speed,
                "attitude_error_deg": math.degrees(td.attitude_error),
            },
            "cumulative_cost": self.cumulative_cost,
            "time_to_commit_s": self.time_to_commit,
            "go_arounds": self.go_arounds,
            "steps": len(steps),
            "horizons": self.horizons.tolist(),
            "fallback_steps": sum(s.status != "optimal" for s in steps),
            "solve_time_ms": {
                "median": float(np.median(st)) if len(st) else None,
                "p99": float(np.percentile(st, 99)) if len(st) else None,
                "max": float(np.max(st)) if len(st) else None,
            },
            "guarantee": _plain(self.guarantee().to_dict()),
            "config": _plain(config_to_dict(self.config)),
        }

    def guarantee(self) -> Guarantee:
        """What the robustness guarantee covered in this landing (:func:`rvhmpc.mission.guarantee.
        landing_guarantee`: residuals in W, x - z_0 in E, the certified touchdown bound)."""
        return landing_guarantee(self)
