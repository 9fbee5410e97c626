"""The realistic envelope (issue 9): deck phase, the pitching Stewart platform, changing wind, gusts,
sensor noise and computation delay, each a scenario of seeded RotorPy landings.

Every scenario starts from the default configuration and changes only what it is about; every run draws
its own deck phase (``deck.phase = "random"``), start and wind direction from its seed
(:func:`scenario_config`), so a campaign re-runs to the same numbers and the runs are independent. A
scenario is data (:class:`Scenario`): a name, the config overrides as a TOML-like mapping, the start
region, the horizontal wind and issue 9's success target. The campaign itself (seeds from
``SeedSequence(seed)``, the shared runner, the report) is ``rvhmpc experiment envelope``
(:mod:`rvhmpc.experiments.paper.envelope`).

Scenarios (the table of the issue):

============== ===================================================================================
table3         Table III deck and starts (x in [2.5, 3], y in [-1, 0], z = 2.5 m), random phase
stewart        Stewart platform, pure pitch 15 deg, 7 s; starts +-1 m lateral, 0.75-1.4 m above
wind           3 m/s mean + 1.5 m/s sinusoid at 0.3 Hz, horizontal, random direction
sinusoid       1.5 m/s sinusoid at 0.3 Hz alone
gust           a 4 m/s 1 - cos gust of 2 s that starts 0.8 s after the commit (mid-descent)
noise5x        deck measurement noise 5x the default (5 cm, 0.05 rad), EKF on
delay80        80 ms computation delay, compensated (``control.delay_compensation``)
delay120       120 ms computation delay, compensated
camera         table3 measured by the onboard camera (``deck.sensor = "camera"``: 30 Hz, 40 ms latency,
               3 grey levels of pixel noise) instead of motion capture
camera-stewart stewart measured by the onboard camera; starts where it sees the deck (0-1 m behind,
               +-0.5 m beside, 1.0-1.4 m above: the camera looks down and 20 deg backwards)
mismatch       the simulated vehicle 15 % heavier, 10 % less thrust at the same command, drag x2
estimate       the controller sees the state with 2 cm / 5 cm/s / 1 deg noise, 30 ms late
sea            the 6-DOF sea-state deck in 3 m/s wind with a 1 m/s sinusoid at 0.3 Hz
combined       mass +10 %, thrust -5 %, drag x1.5, the noise above 20 ms late, 2 m/s wind
payload        a 25 % payload the controller is not told of
weak           20 % less thrust at the same command (weaker motors, battery sag)
============== ===================================================================================

The last six (issue 22) change the simulated vehicle (``[plant]``) or what the controller sees of it
(``[state_estimate]``); the controller's model stays ``[vehicle]``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rvhmpc.config import Config
from rvhmpc.mission import LandingResult
from rvhmpc.mission.guarantee import BOUND_KEYS

__all__ = ["SCENARIOS", "EnvelopeRun", "Scenario", "scenario_config"]


@dataclass(frozen=True)
class Scenario:
    """One scenario of the envelope.

    Attributes
    ----------
    name : str
    description : str
    overrides : mapping of section -> mapping of field -> value
        Changes to the base configuration (TOML spelling, e.g. ``{"deck": {"kind": "stewart_pitch"}}``).
    start_low, start_high : (3,) tuple of float  [m]
        The start offset from the deck centre is drawn uniformly in [low, high] per coordinate.
    wind_speed : tuple of (mean, sinusoid amplitude, gust peak) [m/s]
        Horizontal wind parts, along a direction drawn per run (uniform in [0, 2 pi)).
    target : float or None
        Issue 9's required success fraction (39/40 or 36/40); None where the issue sets none.
    """

    name: str
    description: str
    overrides: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    start_low: tuple[float, float, float] = (2.5, -1.0, 2.5)
    start_high: tuple[float, float, float] = (3.0, 0.0, 2.5)
    wind_speed: tuple[float, float, float] = (0.0, 0.0, 0.0)
    target: float | None = 39 / 40


#: Issue 9's target for the hardest scenarios (a gust mid-descent, a 120 ms delay; issue 22: combined).
TARGET_HARD = 36 / 40

#: Issue 22's state-estimate noise (position, velocity, attitude standard deviations).
_NOISY = {"position_std": 0.02, "velocity_std": 0.05, "attitude_std_deg": 1.0}


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario("table3", "Table III deck and starts, random deck phase"),
        Scenario(
            "stewart",
            "Stewart platform, pitch 15 deg / 7 s, starts +-1 m lateral, 0.75-1.4 m above",
            {"deck": {"kind": "stewart_pitch"}},
            (-1.0, -1.0, 0.75),
            (1.0, 1.0, 1.4),
        ),
        Scenario(
            "wind",
            "3 m/s mean + 1.5 m/s sinusoid at 0.3 Hz",
            {"wind": {"sinusoid_frequency": 0.3}},
            wind_speed=(3.0, 1.5, 0.0),
        ),
        Scenario(
            "sinusoid",
            "1.5 m/s sinusoid at 0.3 Hz",
            {"wind": {"sinusoid_frequency": 0.3}},
            wind_speed=(0.0, 1.5, 0.0),
            target=None,
        ),
        Scenario(
            "gust",
            "4 m/s 1 - cos gust (2 s) starting 0.8 s after the commit",
            {"wind": {"gust_start": 0.8, "gust_duration": 2.0}},
            wind_speed=(0.0, 0.0, 4.0),
            target=TARGET_HARD,
        ),
        Scenario(
            "noise5x",
            "deck measurement noise 5x (0.05 m, 0.05 rad), EKF on",
            {"deck": {"noise_position": 0.05, "noise_angle": 0.05}},
        ),
        Scenario(
            "delay80",
            "80 ms computation delay (compensated)",
            {"scenario": {"delay": "0.08"}, "control": {"delay_compensation": 0.08}},
        ),
        Scenario(
            "delay120",
            "120 ms computation delay (compensated)",
            {"scenario": {"delay": "0.12"}, "control": {"delay_compensation": 0.12}},
            target=TARGET_HARD,
        ),
        Scenario(
            "camera",
            "Table III deck and starts, the onboard camera (30 Hz, 40 ms latency, pixel noise 3)",
            {
                "deck": {"sensor": "camera"},
                "camera": {"frame_rate": 30.0, "latency": 0.04, "pixel_noise": 3.0},
            },
        ),
        Scenario(
            "camera-stewart",
            "Stewart platform, the onboard camera; starts 0-1 m behind, +-0.5 m beside, 1.0-1.4 m above",
            {
                "deck": {"kind": "stewart_pitch", "sensor": "camera"},
                "camera": {"frame_rate": 30.0, "latency": 0.04, "pixel_noise": 3.0},
            },
            (0.0, -0.5, 1.0),
            (1.0, 0.5, 1.4),
        ),
        Scenario(
            "mismatch",
            "simulated vehicle: mass +15 %, thrust -10 % at the same command, drag x2",
            {"plant": {"mass_scale": 1.15, "thrust_scale": 0.9, "drag_scale": 2.0}},
        ),
        Scenario(
            "estimate",
            "state seen with 0.02 m / 0.05 m/s / 1 deg noise, 30 ms late",
            {"state_estimate": _NOISY | {"latency": 0.03}},
        ),
        Scenario(
            "sea",
            "6-DOF sea-state deck, 3 m/s wind + 1 m/s sinusoid at 0.3 Hz",
            {"deck": {"kind": "sea_state"}, "wind": {"sinusoid_frequency": 0.3}},
            wind_speed=(3.0, 1.0, 0.0),
        ),
        Scenario(
            "combined",
            "mass +10 %, thrust -5 %, drag x1.5, the estimate's noise 20 ms late, 2 m/s wind",
            {
                "plant": {"mass_scale": 1.10, "thrust_scale": 0.95, "drag_scale": 1.5},
                "state_estimate": _NOISY | {"latency": 0.02},
            },
            wind_speed=(2.0, 0.0, 0.0),
            target=TARGET_HARD,
        ),
        Scenario("payload", "a 25 % payload the controller is not told of", {"plant": {"mass_scale": 1.25}}),
        Scenario("weak", "20 % less thrust at the same command", {"plant": {"thrust_scale": 0.8}}),
    )
}


def scenario_config(base: Config, scenario: Scenario, seed: int) -> tuple[Config, np.ndarray]:
    """The configuration and start offset [m] of run ``seed`` of ``scenario``.

    ``base`` with the scenario's overrides, ``deck.phase = "random"`` and ``scenario.seed = seed`` (the
    deck phase and every other draw of the run follow from it); the wind direction and the start are
    drawn from ``SeedSequence(seed)``.
    """
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    cfg = base
    over = {k: dict(v) for k, v in scenario.overrides.items()}
    over.setdefault("deck", {})["phase"] = None
    over.setdefault("scenario", {})["seed"] = int(seed)
    mean, amp, gust = scenario.wind_speed
    if mean or amp or gust:
        a = rng.uniform(0.0, 2.0 * math.pi)
        u = (math.cos(a), math.sin(a), 0.0)
        w = over.setdefault("wind", {})
        w["mean"] = tuple(mean * c for c in u)
        w["sinusoid_amplitude"] = tuple(amp * c for c in u)
        w["gust_amplitude"] = tuple(gust * c for c in u)
    for section, fields in over.items():
        cfg = dataclasses.replace(cfg, **{section: dataclasses.replace(getattr(cfg, section), **fields)})
    start = rng.uniform(scenario.start_low, scenario.start_high)
    return cfg, start


@dataclass(frozen=True)
class EnvelopeRun:
    """One run of a scenario: what the envelope table reports.

    Attributes
    ----------
    scenario : str
    seed : int
    start : (3,) tuple of float  [m]
        Start offset from the deck centre.
    outcome : str
        :class:`~rvhmpc.mission.LandingOutcome` value, or "error" (the run raised).
    success : bool
    reasons : tuple of str
        The failed ``[touchdown]`` criteria of a touchdown.
    position_error, normal_speed, tangential_speed : float  [m], [m/s], [m/s]
        At touchdown (nan without one).
    attitude_error_deg : float  [deg]
    landing_time : float  [s]
        From the commit to the touchdown (nan without one).
    time_to_commit : float  [s]
        From enabling the landing to committing (nan: never committed).
    fallback_steps : int
        Landing steps whose status was not "optimal".
    go_arounds : int
    message : str
    error : str
        The exception of a run that raised ("" otherwise).
    camera_heights, camera_errors : tuple of float  [m]
        ``deck.sensor = "camera"``: each frame exposed from the engage on, its camera height above the deck
        and the measured deck position's error (nan: a dropout); empty otherwise.
    camera_dropout_time : float  [s]
        Time without a deck measurement in those frames (nan without a camera).
    w_steps : int
        Landing steps with a residual (:mod:`rvhmpc.mission.guarantee`).
    w_in : (4,) tuple of int
        Of those, the steps whose residual vector lies in W on x, y, z and on all axes at once.
    e_steps, e_in : int
        Landing steps with a nominal plan; of those, the steps with x - z_0 in E.
    bound : tuple of float
        The certified touchdown bound (position [m], tangential speed [m/s], normal speed [m/s], attitude
        [deg]; E's projection plus the deck prediction error bound).
    prediction_measured : bool
        A deck prediction bound is in ``bound`` (the run's deck set-up was measured).
    delayed : bool
        The commands took effect late (the residuals are not measured).
    """

    scenario: str
    seed: int
    start: tuple[float, float, float]
    outcome: str
    success: bool
    reasons: tuple[str, ...]
    position_error: float
    normal_speed: float
    tangential_speed: float
    attitude_error_deg: float
    landing_time: float
    time_to_commit: float
    fallback_steps: int
    go_arounds: int
    message: str
    error: str = ""
    camera_heights: tuple[float, ...] = ()
    camera_errors: tuple[float, ...] = ()
    camera_dropout_time: float = math.nan
    w_steps: int = 0
    w_in: tuple[int, int, int, int] = (0, 0, 0, 0)
    e_steps: int = 0
    e_in: int = 0
    bound: tuple[float, ...] = ()
    prediction_measured: bool = False
    delayed: bool = False

    @property
    def cause(self) -> str:
        """Why the run failed: the outcome and the failed criteria ("" for a success)."""
        if self.success:
            return ""
        return f"{self.outcome}: {' + '.join(self.reasons)}" if self.reasons else self.outcome

    @classmethod
    def from_result(cls, scenario: str, seed: int, start: np.ndarray, res: LandingResult) -> EnvelopeRun:
        td = res.touchdown
        nan = math.nan
        t_commit = res.time_to_commit
        return cls(
            scenario=scenario,
            seed=seed,
            start=tuple(float(v) for v in start),
            outcome=res.outcome.value,
            success=res.success,
            reasons=tuple(res.reasons) if td is not None else (),
            position_error=td.position_error if td else nan,
            normal_speed=td.normal_speed if td else nan,
            tangential_speed=td.tangential_speed if td else nan,
            attitude_error_deg=math.degrees(td.attitude_error) if td else nan,
            landing_time=(td.time - (t_commit or 0.0)) if td else nan,
            time_to_commit=nan if t_commit is None else t_commit,
            fallback_steps=sum(s.status != "optimal" for s in res.steps),
            go_arounds=res.go_arounds,
            message=res.message,
            **_camera_fields(res),
            **_guarantee_fields(res),
        )

    @classmethod
    def failed(cls, scenario: str, seed: int, start: np.ndarray, error: str) -> EnvelopeRun:
        """The row of a run that raised ``error``."""
        nan = math.nan
        return cls(
            scenario,
            seed,
            tuple(float(v) for v in start),
            "error",
            False,
            (),
            nan,
            nan,
            nan,
            nan,
            nan,
            nan,
            0,
            0,
            error,
            error,
        )


def _camera_fields(res: LandingResult) -> dict[str, Any]:
    """The camera columns of a run (:class:`EnvelopeRun`): the frames exposed from the engage (t = 0) on."""
    frames = [f for f in res.deck_samples if f.t >= 0.0]
    if not frames:
        return {}
    errors = tuple(float(f.position_error) for f in frames)
    return {
        "camera_heights": tuple(round(float(f.height), 4) for f in frames),
        "camera_errors": errors,
        "camera_dropout_time": sum(math.isnan(e) for e in errors) / res.config.camera.frame_rate,
    }


def _guarantee_fields(res: LandingResult) -> dict[str, Any]:
    """The guarantee columns of a run (:class:`EnvelopeRun`), from its :meth:`LandingResult.guarantee`."""
    if not res.tubes:
        return {}
    g = res.guarantee()
    return {
        "w_steps": g.steps,
        "w_in": (g.in_w["x"], g.in_w["y"], g.in_w["z"], g.in_w_all),
        "e_steps": g.plan_steps,
        "e_in": g.in_e,
        "bound": tuple(float(g.bound[k]) for k, _ in BOUND_KEYS),
        "prediction_measured": g.prediction is not None,
        "delayed": g.delayed,
    }
