"""One landing on a moving deck: config -> tubes -> controller -> plant, with the deck EKF (Sec. IV-V).

The loop at the control rate (dt = 0.05 s):
1. the deck pose is measured (seeded Gaussian noise) and filtered by :class:`DeckEKF`, which predicts
   N_max steps ahead; ``deck.use_ekf = false`` uses the true future motion instead;
2. :func:`landing_reference` turns the prediction into r(k + j) (deck + h_gear n, deck velocity +
   v_z_land n, tilt of the deck normal);
3. :class:`UAVController` solves the axis problems and returns thrust and body rates;
4. the plant holds the command for one period. With a computation delay (``scenario.delay``: the
   measured solve time, or a fixed value, possibly longer than a period), a command computed at t_k
   takes effect at t_k + delay and the previous one stays in force until then, as on an onboard computer
   (the paper's Table IV effect, where 147 ms for all horizons meant 0 % success);
5. touchdown (a landing-gear foot on the moving deck plane) ends the run.

Before the landing starts the EKF observes the deck for ``OBSERVE_TIME`` seconds, and the vehicle
(RotorPy) holds its hover position for ``scenario.hover_time`` seconds with a PD law while the
disturbance (wind) estimate converges, as in the paper's experiments, where the vehicle is flown to a
hover above the platform and then the controller is enabled. The landing starts at t = 0.
"""

from __future__ import annotations

import argparse
import dataclasses
import enum
import logging
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config, load_config
from rvhmpc.control.architecture import UAVController
from rvhmpc.errors import ConfigError
from rvhmpc.mpc.vhmpc import StepStatus
from rvhmpc.platform import (
    DeckEKF,
    DeckMotion,
    EKFConfig,
    landing_reference,
    motion_bounds,
    sample_states,
    sea_state_deck,
    static_deck,
    stewart_pitch_deck,
    table_iii_deck,
)
from rvhmpc.plants import (
    Command,
    LinearPlant,
    TouchdownDetector,
    TouchdownReport,
    TouchdownTolerances,
    VehicleParams,
    VehicleState,
)
from rvhmpc.tube import cached_tubes
from rvhmpc.tube.design import AxisTube

__all__ = [
    "LandingOutcome",
    "LandingResult",
    "StepLog",
    "check_reachable",
    "command_segments",
    "make_deck",
    "run_landing",
    "run_landing_cli",
]

log = logging.getLogger(__name__)

#: Seconds of deck observation by the EKF before the landing starts.
OBSERVE_TIME = 20.0
#: Deck pose measurement noise (std) [m], [rad].
POSITION_NOISE, ANGLE_NOISE = 0.01, 0.01
#: Times closer than this are the same instant [s].
TIME_EPS = 1e-9
#: Plant sub-steps between touchdown checks (RotorPy) [s].
TOUCHDOWN_CHECK_DT = 0.01


class LandingOutcome(str, enum.Enum):
    """How a landing run ended."""

    LANDED = "landed"
    """Touchdown within every tolerance of ``[touchdown]``."""
    TOUCHDOWN_OUT_OF_TOLERANCE = "touchdown-out-of-tolerance"
    """Touched the deck, but an error exceeded its tolerance (see ``reasons``)."""
    TIMEOUT = "timeout"
    """No touchdown within ``scenario.t_max``."""
    INFEASIBLE_START = "infeasible-start"
    """No horizon N <= N_max was feasible from the initial state (see ``message``)."""


@dataclass(frozen=True)
class StepLog:
    """What happened at one control step (for reports and replays).

    Attributes
    ----------
    t : float  [s]
    x : dict of str -> ndarray
        Axis states (eq. 11) at t.
    ref : dict of str -> ndarray
        Reference r(k + j), j = 0..N_max, per axis.
    z : dict of str -> ndarray or None
        Nominal plan of the chosen N per axis.
    u : (3,) ndarray
        Axis inputs (theta_dot, phi_dot, a_z).
    thrust : float  [N]
    body_rates : (3,) ndarray  [rad/s]
    N : int
    status : str
    candidates : tuple of int
    cost : dict of int -> float
    solve_time : float  [s]
    position, euler : (3,) ndarray
        Vehicle position [m] and Euler angles [rad].
    deck_position, deck_euler : (3,) ndarray
        True deck pose.
    """

    t: float
    x: dict[str, NDArray[np.float64]]
    ref: dict[str, NDArray[np.float64]]
    z: dict[str, NDArray[np.float64] | None]
    u: NDArray[np.float64]
    thrust: float
    body_rates: NDArray[np.float64]
    N: int
    status: str
    candidates: tuple[int, ...]
    cost: dict[int, float]
    solve_time: float
    position: NDArray[np.float64]
    euler: NDArray[np.float64]
    deck_position: NDArray[np.float64]
    deck_euler: NDArray[np.float64]


@dataclass
class LandingResult:
    """One landing run.

    Attributes
    ----------
    outcome : LandingOutcome
    success : bool
    touchdown : TouchdownReport or None
    reasons : list of str
        Failed tolerance criteria, or why the run could not start.
    steps : list of StepLog
    cumulative_cost : float
        Sum over steps of gamma N* + sum_i J_i at the chosen horizon (the paper's "total cost").
    message : str
    tubes : mapping of str -> AxisTube
    config : Config
    trajectory : (k, 7) ndarray
        Fine-grained [t, position (3), deck position (3)] samples.
    """

    outcome: LandingOutcome
    success: bool
    touchdown: TouchdownReport | None
    reasons: list[str]
    steps: list[StepLog]
    cumulative_cost: float
    message: str
    tubes: Mapping[str, AxisTube]
    config: Config
    trajectory: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 7)))

    @property
    def solve_times(self) -> NDArray[np.float64]:
        return np.array([s.solve_time for s in self.steps])

    @property
    def horizons(self) -> NDArray[np.int64]:
        return np.array([s.N for s in self.steps], dtype=int)

    def summary(self) -> dict:
        """JSON-ready summary."""
        st = self.solve_times * 1e3
        td = self.touchdown
        return {
            "outcome": self.outcome.value,
            "success": self.success,
            "reasons": self.reasons,
            "message": self.message,
            "plant": self.config.scenario.plant,
            "dN": self.config.mpc.dN,
            "solver": self.config.mpc.solver,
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
            "steps": len(self.steps),
            "horizons": self.horizons.tolist(),
            "fallback_steps": sum(s.status != StepStatus.OPTIMAL.value for s in self.steps),
            "solve_time_ms": {
                "median": float(np.median(st)) if len(st) else None,
                "p99": float(np.percentile(st, 99)) if len(st) else None,
                "max": float(np.max(st)) if len(st) else None,
            },
        }


def make_deck(cfg: Config) -> DeckMotion:
    """The true deck motion of ``cfg.deck`` (deck centre at the origin)."""
    d = cfg.deck
    if d.kind == "table_iii":
        deck = table_iii_deck()
    elif d.kind == "stewart_pitch":
        deck = stewart_pitch_deck()
    elif d.kind == "sea_state":
        deck = sea_state_deck(d.significant_height, d.peak_period, seed=d.seed)
    else:
        deck = static_deck(np.radians([d.roll_deg, d.pitch_deg, 0.0]))
    return deck.scaled(d.amplitude_scale) if d.amplitude_scale != 1.0 else deck


def check_reachable(cfg: Config, tubes: Mapping[str, AxisTube], deck: DeckMotion) -> None:
    """Refuse a deck whose touchdown state lies outside what the tightened sets allow.

    The reference tilt equals the deck's tilt and the reference velocity is the deck velocity plus the
    landing speed; both must fit in X - E (with the tube around it) for a landing to be possible.

    Raises
    ------
    ConfigError
        Naming the deck field and the bound it violates.
    """
    mb = motion_bounds(deck, horizon=60.0, dt=0.02)
    tilt = {"x": mb.max_abs_euler[1], "y": mb.max_abs_euler[0]}
    names = {"x": "pitch", "y": "roll"}
    for a in ("x", "y"):
        lim = float(tubes[a].z_hi[2])
        if tilt[a] > lim:
            raise ConfigError(
                f"deck.amplitude_scale: the deck {names[a]} reaches {math.degrees(tilt[a]):.1f} deg, beyond the "
                f"reachable tilt {math.degrees(lim):.1f} deg (axes.{a}.x_max[2] minus the tube); the landing "
                "target is unreachable: reduce the deck amplitude or raise the tilt bound"
            )
    speed = mb.max_speed + abs(cfg.mpc.v_z_land)
    for i, a in enumerate(("x", "y", "z")):
        lim = float(tubes[a].z_hi[1])
        if speed[i] > lim:
            raise ConfigError(
                f"deck.amplitude_scale: the deck moves at up to {speed[i]:.2f} m/s along {a} (with the landing "
                f"speed), beyond the reachable {lim:.2f} m/s (axes.{a}.x_max[1] minus the tube); reduce the "
                "deck amplitude or raise the velocity bound"
            )


def _make_plant(cfg: Config, tubes: Mapping[str, AxisTube], start: VehicleState, rng: np.random.Generator):
    s = cfg.scenario
    if s.plant == "linear":
        def disturbance(_t: float) -> tuple[NDArray[np.float64], ...]:
            out = []
            for a in ("x", "y", "z"):
                W = tubes[a].W
                d = rng.uniform(-1.0, 1.0, size=W.dim) * W.w_max
                out.append(W.G @ d)
            return tuple(out)

        return LinearPlant(cfg.mpc.dt, mass=cfg.vehicle.mass, disturbance=disturbance, initial_state=start)
    from rvhmpc.plants import RotorPyPlant, make_wind

    if s.wind == "constant":
        wind = make_wind("constant", velocity=s.wind_speed)
    elif s.wind == "sinusoid":
        wind = make_wind("sinusoid", amplitudes=s.wind_speed, frequencies=(s.wind_frequency,) * 3)
    else:
        wind = None
    return RotorPyPlant(VehicleParams(), wind=wind, seed=s.seed, initial_state=start)


def _delay(cfg: Config, measured: float) -> float:
    d = cfg.scenario.delay
    if d == "none":
        return 0.0
    if d == "measured":
        return measured
    return float(d)


def command_segments(
    active: Command | None, pending: list[tuple[float, Command]], t: float, dt: float
) -> tuple[list[tuple[Command, float]], Command | None]:
    """How the period [t, t + dt] is applied with computation delays (which may exceed dt).

    ``pending`` holds (t_apply, command) in time order: each command computed at some t_k takes effect
    at t_k + delay, and stays until the next one takes effect, as on an onboard computer whose result
    reaches the autopilot when it is done (the paper's Table IV effect). The commands taking effect in
    the period are removed from ``pending``.

    Returns
    -------
    segments : list of (Command, duration [s])
    active : Command
        The command in force at the end of the period.
    """
    segments: list[tuple[Command, float]] = []
    cur, end = t, t + dt
    while pending and pending[0][0] <= end - TIME_EPS:
        t_apply, cmd = pending.pop(0)
        if active is not None and t_apply > cur + TIME_EPS:
            segments.append((active, t_apply - cur))
            cur = t_apply
        active = cmd
    if active is None:  # pragma: no cover - the first command always applies within its period
        raise RuntimeError("no command in force")
    segments.append((active, end - cur))
    return segments, active


def run_landing(
    cfg: Config,
    tubes: Mapping[str, AxisTube] | None = None,
    *,
    progress: bool = False,
    initial_offset: NDArray[np.float64] | None = None,
) -> LandingResult:
    """Simulate one landing (see the module docstring).

    Parameters
    ----------
    cfg : Config
    tubes : mapping, optional
        Pre-designed tubes; default: :func:`cached_tubes` of ``cfg``.
    progress : bool
        Write a one-line progress indicator to stderr.
    initial_offset : (3,) ndarray, optional
        Overrides ``cfg.scenario.initial_offset`` [m].
    """
    tubes = dict(tubes) if tubes is not None else cached_tubes(cfg)
    if cfg.scenario.plant == "linear" and cfg.scenario.delay != "none":
        raise ConfigError(
            "scenario.delay: computation delays are simulated on the rotorpy plant only (the linear plant "
            "steps whole periods); set scenario.plant = 'rotorpy' or delay = 'none'"
        )
    deck = make_deck(cfg)
    check_reachable(cfg, tubes, deck)
    rng = np.random.default_rng(cfg.scenario.seed)
    dt, N_max = cfg.mpc.dt, cfg.mpc.N_max
    params = VehicleParams()
    h_gear = params.gear_height

    # EKF warm-up: observe the deck before the landing starts (t < 0).
    ekf = DeckEKF(EKFConfig(dt=dt, horizon=N_max)) if cfg.deck.use_ekf else None

    def measure(t: float) -> None:
        if ekf is None:
            return
        s = deck.state(t)
        ekf.update(
            t,
            np.asarray(s.position) + rng.normal(0, POSITION_NOISE, 3),
            np.asarray(s.euler) + rng.normal(0, ANGLE_NOISE, 3),
        )

    n_obs = int(round(OBSERVE_TIME / dt))
    for i in range(-n_obs, 0):
        measure(i * dt)

    offset = np.asarray(cfg.scenario.initial_offset if initial_offset is None else initial_offset, float)
    d0 = deck.state(0.0)
    start = VehicleState.hover(np.asarray(d0.position) + offset, yaw=float(d0.euler[2]), t=0.0)
    linear = cfg.scenario.plant == "linear"
    hover_time = 0.0 if linear else cfg.scenario.hover_time
    n_hover = int(round(hover_time / dt))
    if n_hover:
        start = VehicleState.hover(start.position, yaw=float(d0.euler[2]), t=-n_hover * dt)
    plant = _make_plant(cfg, tubes, start, rng)
    # RotorPy: touchdown is a landing-gear foot on the deck plane. The linear plant is the paper's
    # analytical model (a point, no gear): its landing is the arrival of the plan (N* = 1 executed),
    # scored with the same figures at that state.
    detector = TouchdownDetector.from_params(params)
    tol = TouchdownTolerances(
        position=cfg.touchdown.position,
        normal_speed=cfg.touchdown.normal_speed,
        tangential_speed=cfg.touchdown.tangential_speed,
        attitude=math.radians(cfg.touchdown.attitude_deg),
    )
    ctl = UAVController(cfg, tubes)
    vehicle = plant.state
    hover_cmd: Command | None = None
    for _ in range(n_hover):  # position hold before the landing is enabled
        hover_cmd = ctl.hover_command(vehicle, start.position, float(d0.euler[2]))
        vehicle = plant.step(hover_cmd, dt)
    steps: list[StepLog] = []
    traj: list[list[float]] = []
    total_cost = 0.0
    active_cmd: Command | None = hover_cmd
    pending: list[tuple[float, Command]] = []
    td: TouchdownReport | None = None
    k_max = int(math.ceil(cfg.scenario.t_max / dt))
    for k in range(k_max):
        t = k * dt
        measure(t)
        predicted = ekf.predict(N_max) if ekf is not None else sample_states(deck, t, dt, N_max)
        if ekf is not None:
            # The EKF's clock is the measurement time; re-stamp to the control time (same instant).
            predicted = [dataclasses.replace(s, t=t + j * dt) for j, s in enumerate(predicted)]
        ref = landing_reference(predicted, cfg.mpc.v_z_land, h_gear)
        x_lin = dict(zip(("x", "y", "z"), plant.axis_states())) if linear else None
        out = ctl.step(vehicle, ref, predicted[0], x=x_lin)
        res = out.mpc
        if k == 0 and res.status is StepStatus.SAFE_INPUT:
            infeasible_axes = [
                a for a in ("x", "y", "z") if all(math.isinf(res.axis_cost[a][N]) for N in res.evaluated)
            ]
            msg = (
                f"initial state infeasible: no horizon N <= {N_max} ({N_max * dt:.2f} s) reaches the deck within "
                f"the tightened constraints; infeasible for every N on axes {infeasible_axes}. Start closer to "
                "the deck (paper Sec. V-B gives the feasible initial region) or raise N_max"
            )
            log.error(msg)
            return LandingResult(
                LandingOutcome.INFEASIBLE_START, False, None, [msg], steps, 0.0, msg, tubes, cfg
            )
        if math.isfinite(res.J):
            total_cost += res.J
        cmd = out.command
        true_deck = deck.state(t)
        steps.append(
            StepLog(
                t=t,
                x=out.x,
                ref=out.ref,
                z=res.z,
                u=cmd.axis_inputs,
                thrust=cmd.thrust,
                body_rates=cmd.body_rates,
                N=res.N,
                status=res.status.value,
                candidates=res.candidates,
                cost=res.cost,
                solve_time=res.solve_time,
                position=np.asarray(vehicle.position),
                euler=np.asarray(vehicle.euler),
                deck_position=np.asarray(true_deck.position),
                deck_euler=np.asarray(true_deck.euler),
            )
        )
        # Apply: with a delay the previous command is held first.
        delay = _delay(cfg, res.solve_time) if active_cmd is not None else 0.0
        pending.append((t + delay, cmd))
        segments, active_cmd = command_segments(active_cmd, pending, t, dt)
        for c, dur in segments:
            if linear:
                vehicle = plant.step(c, dt)  # the linear plant steps exactly one period
                break
            n_sub = max(1, int(round(dur / TOUCHDOWN_CHECK_DT)))
            for _ in range(n_sub):
                vehicle = plant.step(c, dur / n_sub)
                deck_now = deck.state(vehicle.t)
                traj.append([vehicle.t, *vehicle.position, *deck_now.position])
                td = detector.check(vehicle, deck_now)
                if td is not None:
                    break
            if td is not None:
                break
        if linear:
            deck_now = deck.state(vehicle.t)
            traj.append([vehicle.t, *vehicle.position, *deck_now.position])
            if res.N == 1 and res.status is StepStatus.OPTIMAL:
                td = detector.report(vehicle, deck_now)
        if progress:
            sys.stderr.write(f"\r  t = {vehicle.t:5.2f} s  N* = {res.N:2d}  height = {vehicle.position[2] - deck.state(vehicle.t).position[2]:5.2f} m ")
            sys.stderr.flush()
        if td is not None:
            break
    if progress:
        sys.stderr.write("\n")
    traj_arr = np.array(traj) if traj else np.zeros((0, 7))
    if td is None:
        msg = f"no touchdown within t_max = {cfg.scenario.t_max} s"
        return LandingResult(LandingOutcome.TIMEOUT, False, None, [msg], steps, total_cost, msg, tubes, cfg, traj_arr)
    reasons = [r.value for r in td.reasons(tol)]
    ok = not reasons
    outcome = LandingOutcome.LANDED if ok else LandingOutcome.TOUCHDOWN_OUT_OF_TOLERANCE
    msg = (
        f"touchdown at t = {td.time:.2f} s: position error {td.position_error:.3f} m, normal speed "
        f"{td.normal_speed:.2f} m/s, tangential {td.tangential_speed:.2f} m/s, attitude error "
        f"{math.degrees(td.attitude_error):.1f} deg"
    )
    return LandingResult(outcome, ok, td, reasons, steps, total_cost, msg, tubes, cfg, traj_arr)


def run_landing_cli(args: argparse.Namespace) -> int:
    """``rvhmpc land``: one landing and its report."""
    import json

    cfg = load_config(args.config)
    scen = cfg.scenario
    if args.plant:
        scen = dataclasses.replace(scen, plant=args.plant)
    if args.seed is not None:
        scen = dataclasses.replace(scen, seed=args.seed)
    mpc = cfg.mpc
    if args.dN is not None:
        mpc = dataclasses.replace(mpc, dN=None if args.dN == "all" else int(args.dN))
    cfg = dataclasses.replace(cfg, scenario=scen, mpc=mpc)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    log.info("designing (or loading cached) tubes ...")
    tubes = cached_tubes(cfg)
    log.info("landing: plant=%s deck=%s dN=%s solver=%s", scen.plant, cfg.deck.kind, mpc.dN, mpc.solver)
    result = run_landing(cfg, tubes, progress=True)
    summary = result.summary()
    summary["wall_time_s"] = time.perf_counter() - t0
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    if not args.no_figures and result.steps:
        from rvhmpc.report.landing_report import write_landing_report

        files = write_landing_report(result, out)
        log.info("figures: %s", ", ".join(str(f) for f in files))
    log.info("%s: %s", result.outcome.value, result.message)
    log.info("report written to %s (%.1f s)", out, time.perf_counter() - t0)
    return 0 if result.success else 1
