"""What a landing's robustness guarantee covered (issue 22): W, E and the certified touchdown bound.

Proposition 1 (robust feasibility and x - z in E) holds while every residual of the axis model stays in
W. For one landing :func:`landing_guarantee` measures, from its step log:

* the share of landing steps whose residual vector lies in W, per axis and on all axes at once. The
  residual of consecutive steps k, k + 1 is w_k = x_{k+1} - A x_k - B u_k (the tube's discrete model,
  the states as the controller used them, the input held over the period), and w_k in W_d = G Box(w_max)
  iff |G^{-1} w_k| <= w_max (the tube's own G and w_max): :func:`step_rates`, which
  :mod:`rvhmpc.experiments.wdata` uses for its W from data too. Only committed steps ("landing") whose
  successor is one period later count, and none of a run whose commands take effect late (a computation
  delay: u_k is then not what acted over [t_k, t_k+1]);
* the share of steps with a nominal plan at which x(k) - z_k(0) lies in E on every axis;
* the certified touchdown bound (:func:`touchdown_bound`): at the plan's end z_N = r(k + N) and
  x - z_N in E, so the state's offset from the *predicted* reference is E's projection; the offset of the
  prediction from the true deck is the EKF's j-step error bound (:class:`PredictionBound`, measured by
  ``benchmarks/prediction_error.py``, packaged as ``rvhmpc/data/prediction_error.json``), taken at its
  largest over j = 1..N_max (the plan that ends at the touchdown may have any horizon). The sum is set
  beside the ``[touchdown]`` tolerances.

The verdict "guarantee holds" needs all of it: every residual in W, every x - z_0 in E, a prediction
bound measured for the run's deck set-up and the bound inside every tolerance. What it does not cover:
the prediction bound is a quantile (a stated share of the measured predictions, not all of them); the
touchdown is judged on the deck-plane frame equal to the axes' frame (a level deck); a residual outside
W voids Proposition 1 from that step on.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rvhmpc.tube.identify import axis_residuals, box_inside, residual_rates

if TYPE_CHECKING:  # pragma: no cover - typing only
    from rvhmpc.config import Config
    from rvhmpc.tube.design import AxisTube

__all__ = [
    "BOUND_KEYS",
    "guarantee_failures",
    "verdict_text",
    "PREDICTION_FORMAT",
    "PREDICTION_RESOURCE",
    "Guarantee",
    "PredictionBound",
    "landing_guarantee",
    "load_prediction_bound",
    "prediction_setup",
    "step_rates",
    "touchdown_bound",
]

AXES = ("x", "y", "z")
INPUT_INDEX = {"x": 0, "y": 1, "z": 2}
#: The touchdown quantities of the bound, as the ``[touchdown]`` fields name them, with their units.
BOUND_KEYS = (
    ("position", "m"),
    ("tangential_speed", "m/s"),
    ("normal_speed", "m/s"),
    ("attitude_deg", "deg"),
)
#: Format tag of a prediction-error file; the packaged one (``rvhmpc/data``).
PREDICTION_FORMAT = "rvhmpc-prediction-error/1"
PREDICTION_RESOURCE = "data/prediction_error.json"
#: x(k) - z_k(0) in E up to this (the controller's own tolerance on the initial constraint).
E_TOL = 1e-6


def _consecutive_landing(t: NDArray[np.float64], phase: Any, dt: float) -> NDArray[np.bool_]:
    """Mask of steps k (of K - 1) committed to the landing whose successor is one period later."""
    keep = np.isclose(np.diff(t), dt, rtol=0, atol=1e-6)
    if phase is not None:
        keep &= np.asarray([str(p) for p in phase][:-1]) == "landing"
    return keep


def step_rates(
    t: NDArray[np.float64],
    phase: Any,
    X: Mapping[str, NDArray[np.float64]],
    U: NDArray[np.float64],
    models: Mapping[str, tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]],
    dt: float,
) -> dict[str, NDArray[np.float64]]:
    """Residual disturbance rates d_k = G^{-1} (x_{k+1} - A x_k - B u_k) of a run's landing steps.

    Parameters
    ----------
    t : (K,) ndarray  [s]
        Step times.
    phase : sequence of str, length K, or None
        The pilot's phase per step (None: every step counts).
    X : dict of str -> (K, n) ndarray
        Axis states per step.
    U : (K, 3) ndarray
        Axis inputs per step.
    models : dict of str -> (A, B, G)
        Discrete model and disturbance map per axis.
    dt : float  [s]
        The control period.

    Returns
    -------
    dict of str -> (k, n) ndarray
        Per axis, the rates of the steps k committed to the landing with a successor one period later.
    """
    t = np.asarray(t, float)
    if len(t) < 2:
        return {a: np.zeros((0, np.asarray(models[a][0]).shape[0])) for a in models}
    keep = _consecutive_landing(t, phase, dt)
    U = np.asarray(U, float)
    out = {}
    for a, (A, B, G) in models.items():
        w = axis_residuals(np.asarray(X[a], float), U[:, INPUT_INDEX[a]], A, B)
        out[a] = residual_rates(w, G)[keep]
    return out


# ------------------------------------------------------------------------------------ prediction bound
@dataclass(frozen=True)
class PredictionBound:
    """The deck EKF's j-step prediction error bound in the reference the controller uses.

    Attributes
    ----------
    deck : str
        ``deck.kind`` it was measured on.
    coverage : float
        The share of the measured predictions each entry bounds (per component and j).
    error : dict of str -> (N_max, n) ndarray
        Per axis, row j - 1: the ``coverage`` quantile of |r(k + j | k) - r_true(k + j)| per component of
        the axis state (position [m], velocity [m/s], tilt [rad]; z: position, velocity).
    source : str
        Where it came from (a file, "exact": the true deck is predicted, ``deck.use_ekf = false``).
    """

    deck: str
    coverage: float
    error: Mapping[str, NDArray[np.float64]]
    source: str = ""

    def worst(self, axis: str) -> NDArray[np.float64]:
        """(n,) the largest bound over j = 1..N_max of ``axis``."""
        e = np.asarray(self.error[axis], float)
        return e.max(axis=0) if len(e) else np.zeros(e.shape[1])


def prediction_setup(cfg: Config) -> dict[str, Any]:
    """What a measured prediction bound depends on (a packaged bound applies only to a run that matches)."""
    d = cfg.deck
    return {
        "kind": d.kind,
        "dt": cfg.mpc.dt,
        "N_max": cfg.mpc.N_max,
        "sensor": d.sensor,
        "noise_position": d.noise_position,
        "noise_angle": d.noise_angle,
        "amplitude_scale": d.amplitude_scale,
    }


def load_prediction_bound(cfg: Config, path: Any = None) -> PredictionBound | None:
    """The prediction bound for ``cfg``'s deck set-up: zero for the true deck (``deck.use_ekf = false``),
    else the entry of the prediction-error file (default: the packaged one) whose set-up
    (:func:`prediction_setup`) equals the run's; None when there is none (not measured)."""
    if not cfg.deck.use_ekf:
        zero = {a: np.zeros((cfg.mpc.N_max, 2 if a == "z" else 3)) for a in AXES}
        return PredictionBound(cfg.deck.kind, 1.0, zero, "exact")
    try:
        if path is None:
            text = resources.files("rvhmpc").joinpath(PREDICTION_RESOURCE).read_text()
            path = "rvhmpc/" + PREDICTION_RESOURCE
        else:
            text = open(path, encoding="utf-8").read()
        data = json.loads(text)
    except (OSError, FileNotFoundError, json.JSONDecodeError):
        return None
    if data.get("format") != PREDICTION_FORMAT:
        return None
    want = prediction_setup(cfg)
    for entry in data.get("decks", []):
        if entry.get("setup") == want:
            err = {a: np.asarray(entry["error"][a], float) for a in AXES}
            return PredictionBound(want["kind"], float(data["coverage"]), err, str(path))
    return None


# ------------------------------------------------------------------------------------ touchdown bound
def touchdown_bound(
    tubes: Mapping[str, AxisTube], prediction: PredictionBound | None = None
) -> dict[str, float]:
    """The certified touchdown bound: E's projection plus the prediction error bound (module docstring).

    Per axis and component the offset of the state from the true deck reference is at most E's half-width
    plus the prediction bound's largest entry (0 without one); the horizontal position and the
    tangential speed combine x and y (the corner), the normal speed is z's velocity, the attitude the
    larger of the x/y tilts.

    Returns
    -------
    dict
        "position" [m], "tangential_speed" [m/s], "normal_speed" [m/s], "attitude_deg" [deg].
    """
    h = {a: np.maximum(*np.abs(tubes[a].E_bounds())) for a in AXES}
    if prediction is not None:
        h = {a: h[a] + prediction.worst(a) for a in AXES}
    hx, hy, hz = h["x"], h["y"], h["z"]
    return {
        "position": float(np.hypot(hx[0], hy[0])),
        "tangential_speed": float(np.hypot(hx[1], hy[1])),
        "normal_speed": float(hz[1]),
        "attitude_deg": float(np.degrees(max(hx[2], hy[2]))),
    }


# ------------------------------------------------------------------------------------------ guarantee
def _pct(v: float) -> str:
    return "n/a" if not math.isfinite(v) else f"{100 * v:.1f} %"


def guarantee_failures(
    share_w: float,
    share_e: float,
    measured: bool,
    bound: Mapping[str, float],
    tolerances: Mapping[str, float],
    delayed: bool = False,
) -> list[str]:
    """Why a guarantee does not hold, of one landing or a campaign's pooled steps (empty: it holds).

    Parameters
    ----------
    share_w : float
        Share of the residual vectors in W on every axis (NaN: no residual measured).
    share_e : float
        Share of the steps with x - z_0 in E (NaN: no step with a plan).
    measured : bool
        A deck prediction bound is in ``bound``.
    bound, tolerances : dict of str -> float
        The certified touchdown bound and the ``[touchdown]`` tolerances (:data:`BOUND_KEYS`).
    delayed : bool
        The commands took effect late (no residual is measured).
    """
    why = []
    if delayed:
        why.append("commands take effect late (a computation delay): the residuals are not measured")
    elif not math.isfinite(share_w):
        why.append("no landing step with a residual")
    elif share_w < 1.0:
        why.append(f"W covers {_pct(share_w)} of residual vectors")
    if math.isfinite(share_e) and share_e < 1.0:
        why.append(f"x - z_0 in E at {_pct(share_e)} of steps")
    if not measured:
        why.append("the deck prediction error is not measured for this deck set-up")
    out = [k for k, _ in BOUND_KEYS if bound[k] > tolerances[k]]
    if out:
        why.append("the touchdown bound exceeds the tolerance on " + ", ".join(out))
    return why


def verdict_text(failures: list[str]) -> str:
    """ "guarantee holds" or "does not hold: <the reasons>"."""
    return "guarantee holds" if not failures else "does not hold: " + "; ".join(failures)


@dataclass(frozen=True)
class Guarantee:
    """What one landing's guarantee covered (module docstring).

    Attributes
    ----------
    steps : int
        Landing steps with a residual (committed, a successor one period later, commands not delayed).
    in_w : dict of str -> int
        Per axis, the steps whose residual vector lies in W.
    in_w_all : int
        Steps whose residual vectors lie in W on every axis.
    plan_steps : int
        Landing steps with a nominal plan on every axis.
    in_e : int
        Of those, the steps with x(k) - z_k(0) in E on every axis.
    bound : dict of str -> float
        The certified touchdown bound (:func:`touchdown_bound` with the prediction bound, if any).
    e_bound : dict of str -> float
        E's projection alone.
    tolerances : dict of str -> float
        The ``[touchdown]`` tolerances of :data:`BOUND_KEYS`.
    prediction : str or None
        The prediction bound's source and coverage (None: not measured for the run's deck set-up).
    """

    steps: int
    in_w: Mapping[str, int]
    in_w_all: int
    plan_steps: int
    in_e: int
    bound: Mapping[str, float]
    e_bound: Mapping[str, float]
    tolerances: Mapping[str, float]
    prediction: str | None = None
    delayed: bool = field(default=False)

    def share_w(self, axis: str | None = None) -> float:
        """Share of the steps in W on ``axis`` (None: every axis at once); NaN without steps."""
        n = self.in_w_all if axis is None else self.in_w[axis]
        return n / self.steps if self.steps else math.nan

    @property
    def share_e(self) -> float:
        """Share of the steps with a plan at which x - z_0 lies in E (NaN without such steps)."""
        return self.in_e / self.plan_steps if self.plan_steps else math.nan

    def failures(self) -> list[str]:
        """Why the guarantee does not hold (empty: it holds): :func:`guarantee_failures`."""
        measured = self.prediction is not None
        return guarantee_failures(
            self.share_w(), self.share_e, measured, self.bound, self.tolerances, self.delayed
        )

    @property
    def holds(self) -> bool:
        return not self.failures()

    @property
    def verdict(self) -> str:
        """ "guarantee holds" or "does not hold: <the reasons>"."""
        return verdict_text(self.failures())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (shares as fractions, NaN as None)."""

        def num(v: float) -> float | None:
            return None if not math.isfinite(v) else float(v)

        return {
            "verdict": self.verdict,
            "holds": self.holds,
            "residual_steps": self.steps,
            "in_W": {**{a: num(self.share_w(a)) for a in AXES}, "all": num(self.share_w())},
            "plan_steps": self.plan_steps,
            "x_minus_z0_in_E": num(self.share_e),
            "touchdown_bound": dict(self.bound),
            "E_projection": dict(self.e_bound),
            "tolerances": dict(self.tolerances),
            "prediction_bound": self.prediction,
        }

    def lines(self) -> list[str]:
        """The summary's guarantee block (text)."""
        w = ", ".join(f"{a} {_pct(self.share_w(a))}" for a in AXES)
        out = [
            f"guarantee    : {self.verdict}",
            f"  residual in W      : {_pct(self.share_w())} of {self.steps} steps on all axes ({w})",
            f"  x - z_0 in E       : {_pct(self.share_e)} of {self.plan_steps} steps with a plan",
            "  touchdown bound    : E's projection + the deck prediction error "
            f"({self.prediction or 'not measured: E alone'})",
        ]
        for key, unit in BOUND_KEYS:
            b, e, tol = self.bound[key], self.e_bound[key], self.tolerances[key]
            verdict = "inside" if b <= tol else "OUTSIDE"
            out.append(f"    {key:<17}: {b:.4g} {unit} (E {e:.4g}) tolerance {tol:g} {unit}: {verdict}")
        return out


def _in_e(result: Any) -> tuple[int, int]:
    """(steps with x(k) - z_k(0) in E on every axis, landing steps with a nominal plan on every axis)."""
    inside = total = 0
    tubes = result.tubes or {}
    for s in result.steps:
        offsets = []
        for a in AXES:
            z = (s.z or {}).get(a)
            if z is None or a not in tubes or a not in s.x or len(np.atleast_2d(z)) == 0:
                break
            offsets.append((tubes[a], np.asarray(s.x[a], float) - np.atleast_2d(np.asarray(z, float))[0]))
        else:
            total += 1
            inside += all(bool(t.E.contains(e, tol=E_TOL)) for t, e in offsets)
    return inside, total


def landing_guarantee(result: Any, prediction: PredictionBound | None = None) -> Guarantee:
    """The guarantee of one landing (a :class:`~rvhmpc.mission.LandingResult`; module docstring);
    ``prediction``: default the packaged bound for the run's deck set-up (:func:`load_prediction_bound`)."""
    cfg = result.config
    tubes = result.tubes
    if prediction is None:
        prediction = load_prediction_bound(cfg)
    delayed = cfg.scenario.delay != "none" or cfg.control.delay_compensation > 0
    recs = result.records
    n_steps, in_w, in_all = 0, {a: 0 for a in AXES}, 0
    if not delayed and len(recs) > 1:
        models = {a: (tubes[a].A, tubes[a].B, tubes[a].W.G) for a in AXES}
        rates = step_rates(
            np.array([r.t for r in recs]),
            [r.phase for r in recs],
            {a: np.array([r.x[a] for r in recs]) for a in AXES},
            np.array([r.u for r in recs]),
            models,
            cfg.mpc.dt,
        )
        n_steps = len(rates["x"])
        inside = [box_inside(rates[a], tubes[a].W.w_max) for a in AXES]
        in_w = {a: int(m.sum()) for a, m in zip(AXES, inside)}
        in_all = int(np.logical_and.reduce(inside).sum()) if n_steps else 0
    in_e, plans = _in_e(result)
    tol = {k: float(getattr(cfg.touchdown, k)) for k, _ in BOUND_KEYS}
    source = None if prediction is None else f"{prediction.source}, {100 * prediction.coverage:g} %"
    return Guarantee(
        steps=n_steps,
        in_w=in_w,
        in_w_all=in_all,
        plan_steps=plans,
        in_e=in_e,
        bound=touchdown_bound(tubes, prediction),
        e_bound=touchdown_bound(tubes),
        tolerances=tol,
        prediction=source,
        delayed=delayed,
    )
