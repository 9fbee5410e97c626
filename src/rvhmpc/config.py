"""Frozen configuration of rvhmpc, loaded from TOML and validated field by field.

Every parameter of the paper's Table I has a field here, plus the bounds the paper leaves open. The
default file ``rvhmpc/data/default.toml`` ships inside the package and explains each chosen bound.
Change a loaded config with :func:`dataclasses.replace`; every error names the dotted field
(``axes.x.u_max``) and what would fix it.

Examples
--------
>>> from rvhmpc.config import load_config
>>> cfg = load_config()                    # the packaged default
>>> cfg.mpc.N_max, cfg.mpc.gamma
(30, 0.5)
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any, Mapping, get_args, get_origin, get_type_hints

from rvhmpc.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "AxisConfig",
    "Config",
    "DeckConfig",
    "MPCConfig",
    "ScenarioConfig",
    "TouchdownConfig",
    "TubeConfig",
    "VehicleConfig",
    "config_to_dict",
    "load_config",
    "parse_config",
]

DISTURBANCE_MODES = ("zoh", "euler", "discrete")
SOLVERS = ("fast", "reference")
DECK_KINDS = ("table_iii", "stewart_pitch", "sea_state", "static")
PLANTS = ("rotorpy", "linear")
WIND_KINDS = ("none", "constant", "sinusoid")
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
        if any(q < 0 for q in self.Q):
            raise ConfigError("Q: weights must be >= 0")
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

    dt: float = 0.05
    """Control period [s]."""
    N_max: int = 30
    """Maximum horizon."""
    dN: int | None = field(default=1, metadata={"none": "all"})
    """Horizon search half-width Delta N (eq. 7g): an integer >= 0 (0 = shrinking horizon), or None
    (``"all"`` in TOML and on the command line) to search every horizon in [1, N_max] at every step."""
    gamma: float = 0.5
    """Weight of the horizon length in J + gamma N."""
    v_z_land: float = -0.35
    """Landing speed along the deck normal [m/s]; negative = towards the deck."""
    solver: str = "fast"
    """Per-horizon QP solver: "fast" (exact condensed layer) or "reference" (Clarabel, sparse)."""
    deadline_ms: float | None = field(default=None, metadata={"none": "none"})
    """Wall-time budget of one controller step [ms]; when it is reached the best feasible horizon found
    so far is applied and the step reports it. None (``"none"`` in TOML) = no deadline (exact search)."""

    def __post_init__(self) -> None:
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ConfigError("dt: must be a positive finite number of seconds")
        if not 1 <= self.N_max <= MAX_N_MAX:
            raise ConfigError(
                f"N_max: must be in [1, {MAX_N_MAX}] (the offline data of the fast solver grows as N_max^3: "
                f"{MAX_N_MAX} steps is {MAX_N_MAX * 0.05:g} s of prediction at 20 Hz and ~65 MB), got {self.N_max}"
            )
        if self.dN is not None and self.dN < 0:
            raise ConfigError(f"dN: must be an integer >= 0 or 'all', got {self.dN}")
        if self.deadline_ms is not None and not (self.deadline_ms > 0 and math.isfinite(self.deadline_ms)):
            raise ConfigError(f"deadline_ms: must be a positive number of milliseconds or 'none', got {self.deadline_ms}")
        if not (self.gamma >= 0 and math.isfinite(self.gamma)):
            raise ConfigError("gamma: must be >= 0")
        if not math.isfinite(self.v_z_land) or self.v_z_land > 0:
            raise ConfigError("v_z_land: must be <= 0 (a speed towards the deck)")
        if self.solver not in SOLVERS:
            raise ConfigError(f"solver: must be one of {SOLVERS}, got {self.solver!r}")


@dataclass(frozen=True)
class TubeConfig:
    """Offline tube design (Sec. IV-B)."""

    n_rotations: int = 16
    """Facet normals sampled per coordinate plane (over a full turn)."""
    disturbance_model: str = "zoh"
    """How ``w_max`` enters x+ = A x + B u + w: "zoh" = continuous-time rate held over a step
    (W_d = Gamma W, Gamma = int_0^dt e^{A s} ds), "euler" = W_d = dt W, "discrete" = already per step."""
    disturbance_scale: float = 1.0
    """Multiplier on every ``w_max`` (robustness studies)."""
    rpi_inflation: float = 1e-6
    """Relative inflation of the one-step LP offsets, giving the certificate a strict margin."""
    certificate_tol: float = 1e-8
    """Absolute tolerance of the RPI certificate LP, with unit-norm facet normals."""
    mrpi_epsilon: float = 1e-3
    """Accuracy alpha of the Rakovic et al. (2005) outer approximation of the minimal RPI set."""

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


@dataclass(frozen=True)
class VehicleConfig:
    """The simulated vehicle (a Holybro X500-like quadrotor, PX4's public model)."""

    mass: float = 2.064
    """[kg]"""
    gear_height: float = 0.20
    """Distance from the centre of mass to the plane of the landing-gear feet [m]."""
    yaw_kp: float = 2.0
    """Yaw PD proportional gain [1/s]."""
    yaw_kd: float = 0.2
    """Yaw PD derivative gain [-] on the yaw-rate error."""
    max_yaw_rate: float = 1.5
    """Bound on the commanded yaw rate [rad/s]."""
    max_thrust: float = 34.19
    """Collective thrust limit [N] (4 k_eta w_max^2 of the X500 model)."""
    rate_time_constant: float = 0.03
    """Time constant of the vehicle's body-rate loop [s], for the lead in the rate command (0 = none)."""
    drag_rate: float = 0.3
    """Known linear horizontal drag rate c [1/s] (a_drag = -c v), compensated by feed-forward (0 = none)."""
    drag_rate_z: float = 0.3
    """Known linear vertical drag rate [1/s], compensated by feed-forward (0 = none)."""
    tilt_model: str = "hover"
    """Sense of the tilt states of eq. (11): "flat" (horizontal acceleration over g with the held
    vertical acceleration, exact) or "hover" (the paper's: b3_x / b3_z, the a_z tan(tilt) term left to W)."""
    disturbance_observer_tau: float = 1.5
    """Time constant of the unknown-acceleration (wind) estimator [s]; 0 turns it off."""

    def __post_init__(self) -> None:
        for name in ("mass", "max_thrust", "max_yaw_rate"):
            v = getattr(self, name)
            if not (v > 0 and math.isfinite(v)):
                raise ConfigError(f"{name}: must be a positive finite number")
        if self.tilt_model not in ("flat", "hover"):
            raise ConfigError(f"tilt_model: must be 'flat' or 'hover', got {self.tilt_model!r}")
        if not (self.disturbance_observer_tau == 0 or 0.05 <= self.disturbance_observer_tau <= 10):
            raise ConfigError("disturbance_observer_tau: must be 0 (off) or in [0.05, 10] s")
        if not (0 <= self.drag_rate < 5 and 0 <= self.drag_rate_z < 5):
            raise ConfigError("drag_rate/drag_rate_z: must be in [0, 5) 1/s")
        if not (0 <= self.rate_time_constant < 0.05):
            raise ConfigError("rate_time_constant: must be in [0, 0.05) s (below the control period)")
        if not (0 <= self.gear_height < 2):
            raise ConfigError("gear_height: must be in [0, 2) m")
        if self.yaw_kp < 0 or self.yaw_kd < 0:
            raise ConfigError("yaw_kp/yaw_kd: gains must be >= 0")


@dataclass(frozen=True)
class DeckConfig:
    """Deck motion (Table III default)."""

    kind: str = "table_iii"
    """"table_iii", "stewart_pitch" (hardware case), "sea_state" (multi-sine) or "static"."""
    amplitude_scale: float = 1.0
    """Multiplier on every amplitude of the chosen motion."""
    significant_height: float = 1.0
    """Sea state only: significant wave height [m]."""
    peak_period: float = 8.0
    """Sea state only: spectral peak period [s]."""
    roll_deg: float = 0.0
    """Static deck only: roll [deg]."""
    pitch_deg: float = 0.0
    """Static deck only: pitch [deg]."""
    seed: int = 0
    """Sea state only: seed of the random phases."""
    use_ekf: bool = True
    """Predict the deck with the EKF (True) or use the true future motion (False)."""

    def __post_init__(self) -> None:
        if self.kind not in DECK_KINDS:
            raise ConfigError(f"kind: must be one of {DECK_KINDS}, got {self.kind!r}")
        if not (self.amplitude_scale >= 0 and math.isfinite(self.amplitude_scale)):
            raise ConfigError("amplitude_scale: must be >= 0")
        if self.significant_height < 0 or self.peak_period <= 0:
            raise ConfigError("significant_height/peak_period: must be >= 0 / > 0")


@dataclass(frozen=True)
class ScenarioConfig:
    """A landing run: where the vehicle starts, the plant, wind, limits."""

    plant: str = "rotorpy"
    """"rotorpy" (realistic quadrotor) or "linear" (the decoupled model with disturbances from W)."""
    initial_offset: tuple[float, float, float] = (2.5, -0.5, 2.5)
    """Initial hover position relative to the deck centre [m] (Table III: x in [2.5, 3], y in [-1, 0],
    z = 2.5)."""
    t_max: float = 20.0
    """Abort the run after this much simulated time [s]."""
    wind: str = "none"
    """"none", "constant" or "sinusoid" (RotorPy wind models)."""
    wind_speed: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Mean wind velocity (world) [m/s]; for "sinusoid" the amplitude per axis."""
    wind_frequency: float = 0.5
    """Sinusoid wind frequency [Hz]."""
    hover_time: float = 5.0
    """Hover hold before the landing is enabled [s] (RotorPy only): the disturbance estimate converges."""
    delay: str = "none"
    """Computation delay: "none", "measured" (apply after the measured solve time) or a number of
    seconds as a string, e.g. "0.02"."""
    seed: int = 0
    """Seed of every random draw of the run."""

    def __post_init__(self) -> None:
        if self.plant not in PLANTS:
            raise ConfigError(f"plant: must be one of {PLANTS}, got {self.plant!r}")
        if self.wind not in WIND_KINDS:
            raise ConfigError(f"wind: must be one of {WIND_KINDS}, got {self.wind!r}")
        if not (0 <= self.hover_time <= 60):
            raise ConfigError("hover_time: must be in [0, 60] s")
        if not (self.t_max > 0 and math.isfinite(self.t_max)):
            raise ConfigError("t_max: must be > 0")
        if self.delay not in ("none", "measured"):
            try:
                d = float(self.delay)
            except ValueError:
                raise ConfigError(
                    "delay: must be 'none', 'measured' or a number of seconds such as '0.02'"
                ) from None
            if not (0 <= d < 1):
                raise ConfigError("delay: a fixed delay must be in [0, 1) s (it may exceed the period)")
        if any(not math.isfinite(v) for v in self.initial_offset):
            raise ConfigError("initial_offset: must be finite")


@dataclass(frozen=True)
class TouchdownConfig:
    """Success criteria at touchdown (our definition; the paper reports accuracies of 0.14-0.17 m)."""

    position: float = 0.25
    """Max horizontal offset of the centre of mass from the deck centre, in the deck plane [m]."""
    normal_speed: float = 1.0
    """Max speed along the deck normal, relative to the deck [m/s]."""
    tangential_speed: float = 0.5
    """Max speed along the deck plane, relative to the deck [m/s]."""
    attitude_deg: float = 10.0
    """Max angle between the vehicle's thrust axis and the deck normal [deg]."""


@dataclass(frozen=True)
class Config:
    """The whole configuration; ``axes`` maps "x", "y", "z" to the axis of eq. (11)."""

    mpc: MPCConfig = field(default_factory=MPCConfig)
    tube: TubeConfig = field(default_factory=TubeConfig)
    axes: Mapping[str, AxisConfig] = field(default_factory=dict)
    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    deck: DeckConfig = field(default_factory=DeckConfig)
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    touchdown: TouchdownConfig = field(default_factory=TouchdownConfig)

    def __post_init__(self) -> None:
        if set(self.axes) != {"x", "y", "z"}:
            raise ConfigError("axes: need exactly the tables [axes.x], [axes.y] and [axes.z]")
        dims = {"x": (3, 1), "y": (3, 1), "z": (2, 1)}
        for name, ax in self.axes.items():
            n, m = dims[name]
            if len(ax.Q) != n or len(ax.R) != m:
                raise ConfigError(f"axes.{name}: Q needs {n} entries and R {m} (eq. 11)")


def _coerce(value: Any, typ: Any, where: str, none: str | None = None) -> Any:
    origin = get_origin(typ)
    args = get_args(typ)
    if none is not None and type(None) in args:  # Optional field: TOML spells None as a keyword
        if isinstance(value, str) and value.strip().lower() == none:
            return None
        inner = next(a for a in args if a is not type(None))
        try:
            return _coerce(value, inner, where)
        except ConfigError:
            raise ConfigError(f"{where}: expected {_type_word(inner)} or {none!r}, got {value!r}") from None
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        if isinstance(value, str):
            if value.strip().lower() not in ("inf", "+inf", "-inf"):
                raise ConfigError(f"{where}: expected a number, got the string {value!r}")
        return float(value)
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if typ is str:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return str(value)
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if origin is tuple:
        args = get_args(typ)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{where}: expected {len(args)} entries, got {len(value)}")
        return tuple(_coerce(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    raise TypeError(f"unsupported config type {typ!r}")  # pragma: no cover


def _type_word(typ: Any) -> str:
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(typ, str(typ))


def _build(cls: type, table: Any, where: str) -> Any:
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where}: expected a table")
    hints = get_type_hints(cls)
    names = {f.name for f in fields(cls)}
    unknown = set(table) - names
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {sorted(unknown)}; known: {sorted(names)}")
    kwargs = {}
    for f in fields(cls):
        if f.name not in table:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(f"{where}.{f.name}: missing (required)")
            continue
        kwargs[f.name] = _coerce(table[f.name], hints[f.name], f"{where}.{f.name}", f.metadata.get("none"))
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{where}.{exc}") from None


_SECTIONS = {
    "mpc": MPCConfig,
    "tube": TubeConfig,
    "vehicle": VehicleConfig,
    "deck": DeckConfig,
    "scenario": ScenarioConfig,
    "touchdown": TouchdownConfig,
}


def parse_config(data: Mapping[str, Any]) -> Config:
    """Build a validated :class:`Config` from a parsed TOML mapping.

    Raises
    ------
    ConfigError
        Naming the dotted field that is wrong.
    """
    unknown = set(data) - set(_SECTIONS) - {"axes"}
    if unknown:
        raise ConfigError(f"unknown section(s) {sorted(unknown)}; known: {sorted([*_SECTIONS, 'axes'])}")
    kwargs: dict[str, Any] = {
        name: _build(cls, data[name], name) for name, cls in _SECTIONS.items() if name in data
    }
    axes_table = data.get("axes")
    if not isinstance(axes_table, Mapping):
        raise ConfigError("axes: missing; need the tables [axes.x], [axes.y] and [axes.z]")
    kwargs["axes"] = {k: _build(AxisConfig, v, f"axes.{k}") for k, v in axes_table.items()}
    return Config(**kwargs)


def load_config(path: str | Path | None = None) -> Config:
    """Load a TOML config; ``None`` loads the packaged default.

    A user file is read on top of nothing: it must hold every required field. Start from a copy
    of the default (``rvhmpc config --dump``) to change a few values.
    """
    if path is None:
        text = resources.files("rvhmpc").joinpath("data/default.toml").read_text()
        where = "default config"
    else:
        p = Path(path)
        if not p.is_file():
            raise ConfigError(f"config file {str(p)!r} does not exist")
        text = p.read_text()
        where = str(p)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: not valid TOML: {exc}") from None
    return parse_config(data)


def config_to_dict(cfg: Config) -> dict[str, Any]:
    """Plain-data view of a config (for JSON and report files); ``inf`` kept as float."""
    out: dict[str, Any] = {}
    for name in _SECTIONS:
        out[name] = dataclasses.asdict(getattr(cfg, name))
    out["axes"] = {k: dataclasses.asdict(v) for k, v in cfg.axes.items()}
    return out
