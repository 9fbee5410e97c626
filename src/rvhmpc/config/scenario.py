"""Configuration of a landing run: the deck and its estimator, the scenario, the success criteria."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from rvhmpc.config.camera import DECK_SENSORS
from rvhmpc.errors import ConfigError

__all__ = [
    "DECK_KINDS",
    "PLANTS",
    "TOUCHDOWN_EVENTS",
    "DeckConfig",
    "EKFConfig",
    "ScenarioConfig",
    "TouchdownConfig",
    "WindConfig",
]

DECK_KINDS = ("table_iii", "stewart_pitch", "sea_state", "static")
PLANTS = ("rotorpy", "linear")
TOUCHDOWN_EVENTS = ("contact", "arrival")


@dataclass(frozen=True)
class DeckConfig:
    """The deck: its motion, its size and how it is measured (Table III by default)."""

    kind: str
    """"table_iii" (Table III), "stewart_pitch" (the hardware case), "sea_state" (multi-sine) or "static"."""
    amplitude_scale: float
    """Multiplier on every amplitude of the chosen motion."""
    phase: float | None = field(metadata={"none": "random"})
    """Phase of the motion [rad], added to every degree of freedom's sinusoid; "random" draws each
    degree of freedom's phase uniformly in [0, 2 pi) from the run's seed (``scenario.seed``)."""
    stewart_pitch_deg: float
    """Stewart platform: amplitude of the harmonic pitch [deg] (the paper's hardware: 15)."""
    stewart_period: float
    """Stewart platform: period of the pitch [s] (the paper's hardware: 7)."""
    significant_height: float
    """Sea state only: significant wave height [m]."""
    peak_period: float
    """Sea state only: spectral peak period [s]."""
    roll_deg: float
    """Static deck only: roll [deg]."""
    pitch_deg: float
    """Static deck only: pitch [deg]."""
    seed: int
    """Sea state only: seed of the random wave components."""
    size: tuple[float, float]
    """Length and width of the deck surface [m] (deck x, y): a foot that reaches the deck plane outside
    it is a miss, not a landing."""
    use_ekf: bool
    """Predict the deck with the EKF (True) or use the true future motion (False)."""
    noise_position: float
    """Standard deviation of the deck-position measurement noise [m] (motion capture: ~1 cm)."""
    noise_angle: float
    """Standard deviation of the deck-attitude measurement noise [rad]."""
    sensor: str
    """What measures the deck pose in a simulation: "mocap" (the true pose with the noise above) or
    "camera" (the onboard camera of ``[camera]`` and the fiducial board on the deck; the ``camera``
    extra)."""

    def __post_init__(self) -> None:
        if self.sensor not in DECK_SENSORS:
            raise ConfigError(f"sensor: must be one of {DECK_SENSORS}, got {self.sensor!r}")
        if self.kind not in DECK_KINDS:
            raise ConfigError(f"kind: must be one of {DECK_KINDS}, got {self.kind!r}")
        if not (self.amplitude_scale >= 0 and math.isfinite(self.amplitude_scale)):
            raise ConfigError(f"amplitude_scale: must be >= 0, got {self.amplitude_scale}")
        if self.phase is not None and not math.isfinite(self.phase):
            raise ConfigError(f"phase: must be a finite angle in rad or 'random', got {self.phase}")
        if not (0 <= self.stewart_pitch_deg < 60):
            raise ConfigError(f"stewart_pitch_deg: must be in [0, 60) deg, got {self.stewart_pitch_deg}")
        if not (self.stewart_period > 0 and math.isfinite(self.stewart_period)):
            raise ConfigError(
                f"stewart_period: must be a positive number of seconds, got {self.stewart_period}"
            )
        if not all(math.isfinite(v) and 0.1 <= v <= 100 for v in self.size):
            raise ConfigError(f"size: length and width must be in [0.1, 100] m, got {list(self.size)}")
        for name in ("noise_position", "noise_angle"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"{name}: a standard deviation must be finite and >= 0, got {v!r}")
        if self.significant_height < 0 or self.peak_period <= 0:
            raise ConfigError("significant_height/peak_period: must be >= 0 / > 0")


@dataclass(frozen=True)
class WindConfig:
    """Wind (world frame, RotorPy plant): a mean, a sinusoid, a 1 - cos gust and Dryden-style turbulence.

    w(t) = mean + A sin(2 pi f t + phase) + G (1 - cos(2 pi (t - t_g) / T)) / 2 on [t_g, t_g + T] + u(t),
    with t_g = ``gust_start`` after the landing is committed and u a seeded first-order Gauss-Markov
    process per axis (the Dryden spectrum's low-order form) of standard deviation ``turbulence``.
    """

    mean: tuple[float, float, float]
    """Mean wind velocity [m/s]."""
    sinusoid_amplitude: tuple[float, float, float]
    """Amplitude of the sinusoidal part per axis [m/s]."""
    sinusoid_frequency: float
    """Frequency of the sinusoidal part [Hz]."""
    gust_amplitude: tuple[float, float, float]
    """Peak of the 1 - cos gust per axis [m/s] (0 = no gust)."""
    gust_start: float
    """Start of the gust, after the landing is committed [s]."""
    gust_duration: float
    """Duration of the gust [s]."""
    turbulence: float
    """Intensity (standard deviation) of the turbulence per axis [m/s]; 0 = off."""
    turbulence_length: float
    """Turbulence scale length [m]; with the mean wind speed (at least 1 m/s) it sets the correlation
    time L / V (Dryden's low-altitude model)."""

    def __post_init__(self) -> None:
        for name in ("mean", "sinusoid_amplitude", "gust_amplitude"):
            if not all(math.isfinite(v) and abs(v) <= 30 for v in getattr(self, name)):
                raise ConfigError(
                    f"{name}: three finite speeds of at most 30 m/s, got {list(getattr(self, name))}"
                )
        if not (0 <= self.sinusoid_frequency <= 20):
            raise ConfigError(f"sinusoid_frequency: must be in [0, 20] Hz, got {self.sinusoid_frequency}")
        if not (self.gust_start >= 0 and math.isfinite(self.gust_start)):
            raise ConfigError(f"gust_start: must be >= 0 s, got {self.gust_start}")
        if not (self.gust_duration > 0 and math.isfinite(self.gust_duration)):
            raise ConfigError(f"gust_duration: must be > 0 s, got {self.gust_duration}")
        if not (0 <= self.turbulence <= 10):
            raise ConfigError(f"turbulence: must be in [0, 10] m/s, got {self.turbulence}")
        if not (self.turbulence_length > 0 and math.isfinite(self.turbulence_length)):
            raise ConfigError(f"turbulence_length: must be > 0 m, got {self.turbulence_length}")


@dataclass(frozen=True)
class EKFConfig:
    """Tuning of the deck EKF (:class:`rvhmpc.platform.ekf.DeckEKF`).

    Position entries apply to x, y, z; angle entries to roll, pitch, yaw.

    Attributes
    ----------
    position_std : float or None  [m]
        Measurement noise standard deviation of each position coordinate; None ("auto" in TOML) takes
        the deck sensor's ``deck.noise_position`` (at least ``MIN_NOISE_STD``), so the gate scales with it.
    angle_std : float or None  [rad]
        Measurement noise standard deviation of each Euler angle; None ("auto") takes ``deck.noise_angle``.
    position_accel_psd : float  [m^2/s^3]
        Spectral density of the white acceleration noise on the position oscillators: the model error
        of a non-sinusoidal motion. Larger values track irregular (sea-state) motion better and
        predict pure sinusoids worse.
    angle_accel_psd : float  [rad^2/s^3]
        Same for the attitude oscillators.
    position_mean_psd : float  [m^2/s]
        Random-walk density of the position means c (drift of the vessel's mean position).
    angle_mean_psd : float  [rad^2/s]
        Random-walk density of the attitude means (heading changes).
    frequency_psd : float  [rad^2/s^3]
        Random-walk density of the oscillation frequencies omega.
    initial_frequencies : tuple of float  [rad/s]
        Prior means of omega, one per bank member (a single value gives a plain EKF).
    initial_frequency_rel_std : float  [-]
        Prior standard deviation of each member's omega, relative to its prior mean.
    initial_position_amplitude : float  [m]
        Prior standard deviation of the position mean and oscillation (splits the first measurement
        into c and y).
    initial_angle_amplitude : float  [rad]
        Same for the angles.
    min_frequency, max_frequency : float  [rad/s]
        Clip range of the omega estimates (0 < min < max; contains ``initial_frequencies``).
    likelihood_time_constant : float  [s]
        Forgetting time constant tau of the member scores.
    gate_chi2 : float  [-]
        Mahalanobis gate on the 6-DOF innovation; 38.3 is the 1 - 1e-6 quantile of chi2(6).
    gate_warmup : int
        Accepted updates before the gate is armed (the prior is crude at start-up).
    max_consecutive_outliers : int
        Consecutive outliers after which the pose is re-initialised at the measurement (>= 1).
    """

    position_std: float | None = field(metadata={"none": "auto"})
    angle_std: float | None = field(metadata={"none": "auto"})
    position_accel_psd: float
    angle_accel_psd: float
    position_mean_psd: float
    angle_mean_psd: float
    frequency_psd: float
    initial_frequencies: tuple[float, ...]
    initial_frequency_rel_std: float
    initial_position_amplitude: float
    initial_angle_amplitude: float
    min_frequency: float
    max_frequency: float
    likelihood_time_constant: float
    gate_chi2: float
    gate_warmup: int
    max_consecutive_outliers: int

    def __post_init__(self) -> None:
        for name in ("position_std", "angle_std"):
            val = getattr(self, name)
            if val is not None and not (math.isfinite(val) and val > 0.0):
                raise ConfigError(
                    f"{name}: must be finite and > 0, or 'auto' (the deck's noise), got {val!r}"
                )
        positive = (
            "initial_frequency_rel_std",
            "initial_position_amplitude",
            "initial_angle_amplitude",
            "min_frequency",
            "max_frequency",
            "likelihood_time_constant",
            "gate_chi2",
        )
        nonnegative = (
            "position_accel_psd",
            "angle_accel_psd",
            "position_mean_psd",
            "angle_mean_psd",
            "frequency_psd",
        )
        for name in positive:
            val = getattr(self, name)
            if not (math.isfinite(val) and val > 0.0):
                raise ConfigError(f"{name}: must be finite and > 0, got {val!r}")
        for name in nonnegative:
            val = getattr(self, name)
            if not (math.isfinite(val) and val >= 0.0):
                raise ConfigError(f"{name}: must be finite and >= 0, got {val!r}")
        for name, low in (("gate_warmup", 0), ("max_consecutive_outliers", 1)):
            val = getattr(self, name)
            if isinstance(val, bool) or int(val) != val or val < low:
                raise ConfigError(f"{name}: must be an integer >= {low}, got {val!r}")
        if self.min_frequency >= self.max_frequency:
            raise ConfigError(
                f"max_frequency: must exceed min_frequency ({self.min_frequency}), got {self.max_frequency}"
            )
        freqs = tuple(float(f) for f in self.initial_frequencies)
        if len(freqs) == 0:
            raise ConfigError("initial_frequencies: needs at least one frequency")
        if not all(math.isfinite(f) and self.min_frequency <= f <= self.max_frequency for f in freqs):
            raise ConfigError(
                f"initial_frequencies: each must lie in [min_frequency, max_frequency], got {freqs}"
            )
        object.__setattr__(self, "initial_frequencies", freqs)


@dataclass(frozen=True)
class ScenarioConfig:
    """The simulated world of a landing run: where the vehicle starts, the plant, the computation delay, the
    seed. (When the landing observes, holds, engages and gives up is ``[mission]``'s:
    :class:`rvhmpc.mission.schedule.Schedule`.)"""

    plant: str
    """"rotorpy" (realistic quadrotor) or "linear" (the decoupled model with disturbances from W)."""
    initial_offset: tuple[float, float, float]
    """Initial hover position relative to the deck centre [m] (Table III: x in [2.5, 3], y in [-1, 0],
    z = 2.5)."""
    delay: str
    """Computation delay: "none", "measured" (apply after the measured solve time) or a number of
    seconds as a string, e.g. "0.02"."""
    seed: int
    """Seed of every random draw of the run."""

    def __post_init__(self) -> None:
        if self.plant not in PLANTS:
            raise ConfigError(f"plant: must be one of {PLANTS}, got {self.plant!r}")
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

    position: float
    """Max horizontal offset of the centre of mass from the deck centre, in the deck plane [m]."""
    normal_speed: float
    """Max speed along the deck normal, relative to the deck [m/s]."""
    tangential_speed: float
    """Max speed along the deck plane, relative to the deck [m/s]."""
    attitude_deg: float
    """Max angle between the vehicle's thrust axis and the deck normal [deg]."""
    event: str
    """What ends a landing: "contact" (a landing-gear foot reaches the deck plane) or "arrival" (the
    plan's arrival, N* = 1 executed: the paper's analytical simulations of Sec. V-A)."""

    def __post_init__(self) -> None:
        for name in ("position", "normal_speed", "tangential_speed", "attitude_deg"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name}: a tolerance must be a positive finite number, got {v!r}")
        if self.event not in TOUCHDOWN_EVENTS:
            raise ConfigError(f"event: must be one of {TOUCHDOWN_EVENTS}, got {self.event!r}")

    @property
    def attitude(self) -> float:
        """attitude_deg in [rad]."""
        return math.radians(self.attitude_deg)
