"""Configuration of the controller design: the MPC of Table I, the tube design and the axes of eq. (11)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from rvhmpc.errors import ConfigError

__all__ = ["DISTURBANCE_MODES", "MAX_N_MAX", "SOLVERS", "TUBE_GAINS", "AxisConfig", "MPCConfig", "TubeConfig"]

DISTURBANCE_MODES = ("zoh", "euler", "discrete")
TUBE_GAINS = ("lqr", "min-tube")
SOLVERS = ("fast", "reference")
#: Largest accepted ``mpc.N_max`` (see :class:`MPCConfig`).
MAX_N_MAX = 60


@dataclass(frozen=True)
class AxisConfig:
    """One decoupled axis of eq. (11): weights, box bounds and disturbance bound.

    Bounds are symmetric boxes ``|x_i| <= x_max[i]`` and ``|u| <= u_max``; ``inf`` means unbounded.
    """

    Q: tuple[float, ...]
    """Diagonal of the state weight Q_i (Table I)."""
    R: tuple[float, ...]
    """Diagonal of the input weight R_i (Table I)."""
    x_max: tuple[float, ...]
    """State bound |x_j| <= x_max[j]  [m, m/s, rad]; inf for unbounded positions."""
    u_max: tuple[float, ...]
    """Input bound |u| <= u_max  [rad/s] (tilt rates) or [m/s^2] (vertical acceleration)."""
    w_max: tuple[float, ...]
    """Disturbance bound |w_j| <= w_max[j]; see ``TubeConfig.disturbance_model`` for its units."""

    def __post_init__(self) -> None:
        for name in ("Q", "R", "x_max", "u_max", "w_max"):
            vals = getattr(self, name)
            if any(math.isnan(v) for v in vals):
                raise ConfigError(f"{name}: NaN is not allowed")
        if any(not q > 0 for q in self.Q):
            raise ConfigError(
                f"Q: every weight must be > 0, got {list(self.Q)} (Q must be positive definite: the LQR tube "
                "gain K needs every state weighted, else A + BK is not Schur stable, and the QP needs H > 0)"
            )
        if any(r <= 0 for r in self.R):
            raise ConfigError("R: weights must be > 0 (R must be positive definite)")
        if len(self.x_max) != len(self.Q) or len(self.w_max) != len(self.Q):
            raise ConfigError("x_max/w_max: need one entry per state (as many as Q)")
        if len(self.u_max) != len(self.R):
            raise ConfigError("u_max: need one entry per input (as many as R)")
        for name in ("x_max", "u_max", "w_max"):
            if any(v < 0 for v in getattr(self, name)):
                raise ConfigError(f"{name}: bounds are magnitudes and must be >= 0")


@dataclass(frozen=True)
class MPCConfig:
    """Online robust VH-MPC parameters (Table I)."""

    dt: float
    """Control period [s]."""
    N_max: int
    """Maximum horizon."""
    dN: int | None = field(metadata={"none": "all"})
    """Horizon search half-width Delta N (eq. 7g): an integer >= 0 (0 = shrinking horizon), or None
    (``"all"`` in TOML and on the command line) to search every horizon in [1, N_max] at every step."""
    gamma: float
    """Weight of the horizon length in J + gamma N."""
    v_z_land: float
    """Landing speed along the deck normal [m/s]; negative = towards the deck."""
    solver: str
    """Per-horizon QP solver: "fast" (exact condensed layer) or "reference" (Clarabel, sparse)."""
    deadline_ms: float | None = field(metadata={"none": "none"})
    """Wall-time budget of one controller step [ms]; when it is reached the best feasible horizon found
    so far is applied and the step reports it. None (``"none"`` in TOML) = no deadline (exact search)."""
    tube_offset_weight: float
    """w >= 0 of the tube-offset cost ||x(k) - z_0||^2_{Qe}, Qe = w Q_i per axis, added to eq. (6): it keeps
    the nominal start z_0 near the measured state instead of up to a tube's width ahead of it (the plan's
    lag that shows as touchdown error). Only the cost changes: the feasible sets and Proposition 1 are
    the paper's. 0 = the paper's cost (see docs/parameters.md)."""
    terminal_tilt_weight: float
    """Weight added to the tilt states of Q_1, Q_2 (theta, phi) on the last ``terminal_tilt_steps`` stages
    before the terminal one (:mod:`rvhmpc.mpc.types`, terminal-phase weight): the thrust axis meets the
    deck normal before the first foot touches, not at the plan's last step. Only the cost changes
    (Proposition 1 untouched). 0 = the paper's cost (see docs/parameters.md)."""
    terminal_tilt_steps: int
    """Stages the terminal tilt weight covers (0 = none; at most N_max)."""

    def __post_init__(self) -> None:
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ConfigError("dt: must be a positive finite number of seconds")
        if not 1 <= self.N_max <= MAX_N_MAX:
            raise ConfigError(
                f"N_max: must be in [1, {MAX_N_MAX}] (the offline data of the fast solver grows as N_max^3: "
                f"{MAX_N_MAX} steps is {MAX_N_MAX * 0.05:g} s of prediction at 20 Hz and ~65 MB), "
                f"got {self.N_max}"
            )
        if self.dN is not None and self.dN < 0:
            raise ConfigError(f"dN: must be an integer >= 0 or 'all', got {self.dN}")
        if self.dN is not None and self.dN >= self.N_max:
            raise ConfigError(
                f"dN: {self.dN} >= N_max = {self.N_max} searches every horizon; write 'all' for that, or a "
                f"smaller window"
            )
        if self.deadline_ms is not None and not (self.deadline_ms > 0 and math.isfinite(self.deadline_ms)):
            raise ConfigError(
                f"deadline_ms: must be a positive number of milliseconds or 'none', got {self.deadline_ms}"
            )
        if not (self.gamma >= 0 and math.isfinite(self.gamma)):
            raise ConfigError("gamma: must be >= 0")
        if not (self.tube_offset_weight >= 0 and math.isfinite(self.tube_offset_weight)):
            raise ConfigError(
                f"tube_offset_weight: must be a finite number >= 0 (0 = the paper's cost), got "
                f"{self.tube_offset_weight}"
            )
        if not (self.terminal_tilt_weight >= 0 and math.isfinite(self.terminal_tilt_weight)):
            raise ConfigError(
                f"terminal_tilt_weight: must be a finite number >= 0 (0 = the paper's cost), got "
                f"{self.terminal_tilt_weight}"
            )
        steps = self.terminal_tilt_steps
        if isinstance(steps, bool) or not isinstance(steps, int) or not 0 <= steps <= self.N_max:
            raise ConfigError(
                f"terminal_tilt_steps: must be an integer in [0, N_max = {self.N_max}] (0 = none), "
                f"got {steps!r}"
            )
        if not math.isfinite(self.v_z_land) or self.v_z_land > 0:
            raise ConfigError("v_z_land: must be <= 0 (a speed towards the deck)")
        if self.solver not in SOLVERS:
            raise ConfigError(f"solver: must be one of {SOLVERS}, got {self.solver!r}")


@dataclass(frozen=True)
class TubeConfig:
    """Offline tube design (Sec. IV-B)."""

    n_rotations: int
    """Facet normals sampled per coordinate plane (over a full turn)."""
    disturbance_model: str
    """How ``w_max`` enters x+ = A x + B u + w: "zoh" = continuous-time rate held over a step
    (W_d = Gamma W, Gamma = int_0^dt e^{A s} ds), "euler" = W_d = dt W, "discrete" = already per step."""
    disturbance_scale: float
    """Multiplier on every ``w_max`` (robustness studies)."""
    rpi_inflation: float
    """Relative inflation of the one-step LP offsets, giving the certificate a strict margin."""
    certificate_tol: float
    """Absolute tolerance of the RPI certificate LP, with unit-norm facet normals."""
    mrpi_epsilon: float
    """Accuracy alpha of the Rakovic et al. (2005) outer approximation of the minimal RPI set."""
    gain: str
    """Tube feedback K: "lqr" (the LQR gain of axes.*.Q / R, Sec. V) or "min-tube" (the LMI of
    :mod:`rvhmpc.tube.gain`: the smallest tube in position with K E within ``input_share`` of U)."""
    input_share: float
    """With ``gain = "min-tube"``: the share of each input bound u_max that K E may use, in (0, 1); the
    nominal plan keeps U - K E, at least (1 - share) u_max. Unused with the LQR gain."""

    def __post_init__(self) -> None:
        if self.n_rotations < 4:
            raise ConfigError("n_rotations: need at least 4 samples per coordinate plane")
        if self.disturbance_model not in DISTURBANCE_MODES:
            raise ConfigError(f"disturbance_model: must be one of {DISTURBANCE_MODES}")
        if not (self.disturbance_scale >= 0 and math.isfinite(self.disturbance_scale)):
            raise ConfigError("disturbance_scale: must be >= 0")
        if not (0 <= self.rpi_inflation < 0.1):
            raise ConfigError("rpi_inflation: must be in [0, 0.1)")
        if not (0 < self.certificate_tol < 1e-3):
            raise ConfigError("certificate_tol: must be in (0, 1e-3)")
        if not (0 < self.mrpi_epsilon < 1):
            raise ConfigError("mrpi_epsilon: must be in (0, 1)")
        if self.gain not in TUBE_GAINS:
            raise ConfigError(f"gain: must be one of {TUBE_GAINS}, got {self.gain!r}")
        share = self.input_share
        if isinstance(share, bool) or not isinstance(share, (int, float)) or not 0.0 < share < 1.0:
            raise ConfigError(
                f"input_share: must be a number in (0, 1) (the share of u_max the tube feedback may use), "
                f"got {share!r}"
            )
