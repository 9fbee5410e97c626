"""Nonlinear multirotor plant on RotorPy (rigid body, rotor/motor dynamics, aerodynamics, wind).

The plant wraps ``rotorpy.vehicles.multirotor.Multirotor`` with the ``cmd_ctbr`` control abstraction
(collective thrust + body rates). RotorPy's ``cmd_ctbr`` inner loop is a body-rate P controller,
``wdot_cmd = -k_w (w - cmd_w)``, mapped through the mixer to rotor-speed commands, which the first-order
motors (time constant ``tau_m``) follow. RotorPy evaluates that inner loop once per call, at the state at
the start of the call, so the inner loop here runs at the physics rate ``1 / physics_dt`` while the
20 Hz command of :meth:`RotorPyPlant.step` is held.

Conversions between RotorPy and this package (see :mod:`rvhmpc.plants.base`):

* RotorPy's state dict has ``'x'`` (world position [m]), ``'v'`` (world velocity [m/s]), ``'q'``
  (body-to-world attitude, scalar-last quaternion ``[x, y, z, w]``), ``'w'`` (body-frame angular
  velocity [rad/s]), ``'wind'`` (world wind velocity [m/s]) and ``'rotor_speeds'`` [rad/s]. RotorPy's
  frames are ours (world z up, body FLU), so ``x, v, w`` are copied unchanged.
* ``'q'`` is in scipy's order, so the Euler angles are ``Rotation.from_quat(q).as_euler("xyz")``
  = (phi, theta, psi) with R = Rz(psi) Ry(theta) Rx(phi), the convention of
  :mod:`rvhmpc.platform.state`; the reverse is ``Rotation.from_euler("xyz", euler).as_quat()``.
* The command dict RotorPy's ``cmd_ctbr`` reads is ``{'cmd_thrust': T [N], 'cmd_w': (3,) [rad/s]}``.

Integration
-----------
RotorPy's ``Multirotor.step`` calls ``scipy.integrate.solve_ivp`` (adaptive RK45) once per physics step,
which costs ~2 ms per step. The default :attr:`Integrator.RK4` integrates the same RotorPy state
derivative (``Multirotor._s_dot_fn``, followed by RotorPy's rotor-speed clipping and quaternion
renormalisation) with one classical Runge-Kutta step per physics step: 10 s simulated take ~1 s wall
instead of ~6 s (4 ms physics step, X500 defaults), and the two agree to a few micrometres over 2 s of
manoeuvring (the fastest mode, the 12.5 ms motor lag, is resolved with h / tau_m ~ 0.3).
:attr:`Integrator.SOLVE_IVP` uses ``Multirotor.step`` unchanged. ``_s_dot_fn`` is RotorPy-private; if a
RotorPy version lacks it the plant falls back to ``SOLVE_IVP`` with a warning.

RotorPy is an optional dependency, imported only when a plant or a wind model is built.
"""

from __future__ import annotations

import enum
import logging
import math
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rvhmpc.config import Config, VehicleConfig
from rvhmpc.plants.vehicle import plant_vehicle, rotorpy_params
from rvhmpc.types import Command, VehicleState

__all__ = ["Integrator", "RotorPyPlant", "WindKind", "WindProfile", "make_wind"]

logger = logging.getLogger(__name__)

_INSTALL_HINT = 'RotorPy is required for the nonlinear simulation plant: pip install "rvhmpc[sim]"'

SUBSTEP_ROUNDING_TOL = 1e-9
"""Relative slack when dividing a control period into physics steps (0.05 / 0.005 -> exactly 10)."""


def _import_rotorpy() -> tuple[Any, Any]:
    """Import RotorPy lazily; return ``(Multirotor class, rotorpy.wind.default_winds module)``."""
    try:
        from rotorpy.vehicles.multirotor import Multirotor
        from rotorpy.wind import default_winds
    except ImportError as exc:
        raise ImportError(_INSTALL_HINT) from exc
    return Multirotor, default_winds


class WindProfile(Protocol):
    """RotorPy's wind interface: world-frame wind velocity [m/s] at time ``t`` [s] and ``position`` [m]."""

    def update(self, t: float, position: NDArray[np.float64]) -> NDArray[np.float64]:
        """(3,) wind velocity in the world frame [m/s]."""
        ...


class WindKind(str, enum.Enum):
    """Wind models offered by :func:`make_wind` (all from ``rotorpy.wind.default_winds``)."""

    NONE = "none"
    """``NoWind``: zero wind."""
    CONSTANT = "constant"
    """``ConstantWind``: parameter ``velocity`` (3,) [m/s], world frame."""
    SINUSOID = "sinusoid"
    """``SinusoidWind``: ``amplitudes`` (3,) [m/s], ``frequencies`` (3,) [Hz], ``phase`` (3,) [s];
    wind_i(t) = A_i sin(2 pi f_i (t + phase_i))."""


_WIND_PARAMETERS: dict[WindKind, tuple[str, ...]] = {
    WindKind.NONE: (),
    WindKind.CONSTANT: ("velocity",),
    WindKind.SINUSOID: ("amplitudes", "frequencies", "phase"),
}


def _vec3(name: str, value: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"make_wind: {name} must be a finite 3-vector, got {value!r}")
    return arr


def make_wind(kind: WindKind | str = WindKind.NONE, **params: Any) -> WindProfile:
    """Build one of RotorPy's wind models.

    Parameters
    ----------
    kind : WindKind or {"none", "constant", "sinusoid"}
    **params
        ``"constant"``: ``velocity`` (3,) [m/s] (default zeros).
        ``"sinusoid"``: ``amplitudes`` (3,) [m/s] (default ones), ``frequencies`` (3,) [Hz]
        (default ones), ``phase`` (3,) [s] (default zeros).

    Returns
    -------
    WindProfile
        A RotorPy wind object with ``update(t, position) -> (3,)``.

    Raises
    ------
    ValueError
        Unknown kind, unknown parameter or a parameter that is not a finite 3-vector.
    ImportError
        If RotorPy is not installed.
    """
    try:
        wind_kind = WindKind(kind)
    except ValueError:
        options = ", ".join(repr(k.value) for k in WindKind)
        raise ValueError(f"make_wind: unknown kind {kind!r}; expected one of {options}") from None
    unknown = sorted(set(params) - set(_WIND_PARAMETERS[wind_kind]))
    if unknown:
        raise ValueError(
            f"make_wind: unknown parameter(s) {unknown} for kind {wind_kind.value!r}; "
            f"accepted: {list(_WIND_PARAMETERS[wind_kind])}"
        )
    _, winds = _import_rotorpy()
    if wind_kind is WindKind.NONE:
        return winds.NoWind()
    if wind_kind is WindKind.CONSTANT:
        wx, wy, wz = _vec3("velocity", params.get("velocity", (0.0, 0.0, 0.0)))
        return winds.ConstantWind(wx, wy, wz)
    return winds.SinusoidWind(
        amplitudes=_vec3("amplitudes", params.get("amplitudes", (1.0, 1.0, 1.0))),
        frequencies=_vec3("frequencies", params.get("frequencies", (1.0, 1.0, 1.0))),
        phase=_vec3("phase", params.get("phase", (0.0, 0.0, 0.0))),
    )


class Integrator(str, enum.Enum):
    """How :class:`RotorPyPlant` integrates one physics step."""

    RK4 = "rk4"
    """One classical RK4 step on RotorPy's state derivative (default, fast)."""
    SOLVE_IVP = "solve_ivp"
    """RotorPy's own ``Multirotor.step`` (adaptive RK45 through ``scipy.integrate.solve_ivp``)."""


class RotorPyPlant:
    """RotorPy multirotor driven by collective-thrust + body-rate commands held for a control period.

    Parameters
    ----------
    vehicle : VehicleConfig
        The vehicle (``cfg.vehicle``; see :meth:`from_config`).
    physics_dt : float  [s]
        Largest physics (and inner-loop) step. A control period of length ``d`` is split into
        ``ceil(d / physics_dt)`` equal steps, e.g. 13 steps of 3.85 ms for d = 0.05 s and the default.
    wind : WindProfile, optional
        Any RotorPy wind object (see :func:`make_wind`), sampled at the start of every physics step at
        the vehicle position; ``None`` means no wind.
    seed : int or numpy.random.SeedSequence, optional
        Seed of the generator for the rotor-speed noise (``vehicle.motor_noise_std``); RotorPy's own noise
        (drawn from the global ``numpy.random`` state) is disabled, so results do not depend on it.
    initial_state : VehicleState, optional
        Default: hover at the origin at t = 0.
    integrator : Integrator or str
        See :class:`Integrator`.
    thrust_scale : float
        Thrust of the simulated rotors at the same command over the one ``vehicle`` predicts [-]: the
        mixer computes the rotor-speed commands with ``vehicle.k_eta / thrust_scale`` (the model's
        coefficient when ``vehicle`` is :func:`~rvhmpc.plants.vehicle.plant_vehicle` of ``[plant]``), so
        the collective thrust and the body moments come out ``thrust_scale`` times the commanded ones.

    Notes
    -----
    Thrust commands are clipped to ``[0, vehicle.max_thrust / thrust_scale]`` and body-rate commands to
    ``+-vehicle.max_body_rates`` before they reach RotorPy (logged at DEBUG level); RotorPy then clips
    the rotor-speed commands of its mixer to ``[rotor_speed_min, rotor_speed_max]``, so near full
    thrust the rate authority shrinks. Ground contact is disabled in RotorPy: touchdown is detected by
    :class:`~rvhmpc.mission.touchdown.TouchdownDetector` against the moving deck.
    """

    def __init__(
        self,
        vehicle: VehicleConfig,
        physics_dt: float = 0.004,
        wind: WindProfile | None = None,
        seed: int | np.random.SeedSequence | None = None,
        *,
        initial_state: VehicleState | None = None,
        integrator: Integrator | str = Integrator.RK4,
        thrust_scale: float = 1.0,
    ) -> None:
        multirotor_cls, winds = _import_rotorpy()
        if not (math.isfinite(physics_dt) and physics_dt > 0.0):
            raise ValueError(f"RotorPyPlant.physics_dt must be finite and > 0, got {physics_dt!r}")
        if not (math.isfinite(thrust_scale) and thrust_scale > 0.0):
            raise ValueError(f"RotorPyPlant.thrust_scale must be finite and > 0, got {thrust_scale!r}")
        self._params = vehicle
        self._physics_dt = float(physics_dt)
        self._wind: WindProfile = wind if wind is not None else winds.NoWind()
        self._rng = np.random.default_rng(seed)
        self._integrator = Integrator(integrator)
        self._vehicle = multirotor_cls(
            rotorpy_params(self._params),
            initial_state=self._rotorpy_dict(VehicleState.hover(np.zeros(3)), None),
            control_abstraction="cmd_ctbr",
            aero=self._params.aero,
            enable_ground=False,
        )
        if thrust_scale != 1.0:
            self._scale_mixer(math.sqrt(thrust_scale))
        self._pack = multirotor_cls._pack_state
        self._unpack = multirotor_cls._unpack_state
        if self._integrator is Integrator.RK4 and not hasattr(self._vehicle, "_s_dot_fn"):
            logger.warning("this RotorPy version has no Multirotor._s_dot_fn; falling back to solve_ivp")
            self._integrator = Integrator.SOLVE_IVP
        self._max_rates = np.asarray(self._params.max_body_rates, dtype=float)
        self._max_thrust_cmd = self._params.max_thrust / thrust_scale
        self._last_applied: tuple[float, NDArray[np.float64]] = (
            self._params.hover_thrust / thrust_scale,
            np.zeros(3),
        )
        self.reset(initial_state if initial_state is not None else VehicleState.hover(np.zeros(3)))

    @classmethod
    def from_config(
        cls,
        cfg: Config,
        *,
        initial_state: VehicleState | None = None,
        wind: WindProfile | None = None,
        seed: int | np.random.SeedSequence | None = None,
    ) -> RotorPyPlant:
        """The plant of ``cfg.vehicle`` (mass, inertia, rotors, drag, rate loop, feet all from the config)
        with the departures of ``cfg.plant`` (:func:`~rvhmpc.plants.vehicle.plant_vehicle`)."""
        return cls(
            plant_vehicle(cfg.vehicle, cfg.plant),
            wind=wind,
            seed=seed,
            initial_state=initial_state,
            thrust_scale=cfg.plant.thrust_scale,
        )

    # ------------------------------------------------------------------ properties
    @property
    def vehicle(self) -> VehicleConfig:
        """The simulated vehicle."""
        return self._params

    @property
    def mass(self) -> float:
        """Vehicle mass [kg]."""
        return self._params.mass

    @property
    def physics_dt(self) -> float:
        """Largest physics step [s]."""
        return self._physics_dt

    @property
    def integrator(self) -> Integrator:
        """Integrator in use."""
        return self._integrator

    @property
    def state(self) -> VehicleState:
        """Current state."""
        return self._state

    @property
    def rotor_speeds(self) -> NDArray[np.float64]:
        """(4,) ndarray  [rad/s] -- current rotor speeds r1..r4."""
        return self._s[16:20].copy()

    @property
    def wind_velocity(self) -> NDArray[np.float64]:
        """(3,) ndarray  [m/s] -- world wind velocity at the last physics step."""
        return self._s[13:16].copy()

    @property
    def last_applied(self) -> tuple[float, NDArray[np.float64]]:
        """``(thrust [N], body_rates (3,) [rad/s])`` of the last step, after clipping."""
        return self._last_applied[0], self._last_applied[1].copy()

    def rotorpy_state(self) -> dict[str, NDArray[np.float64]]:
        """Copy of the current state in RotorPy's dict format (keys x, v, q, w, wind, rotor_speeds)."""
        return {k: np.array(v, dtype=float) for k, v in self._unpack(self._s).items()}

    # ------------------------------------------------------------------ Plant protocol
    def reset(self, state: VehicleState, rotor_speeds: ArrayLike | None = None) -> None:
        """Set the vehicle state.

        Parameters
        ----------
        state : VehicleState
        rotor_speeds : (4,) array_like  [rad/s], optional
            Default: all rotors at :attr:`VehicleConfig.hover_rotor_speed`, so a level vehicle commanded
            ``thrust = m g`` starts in equilibrium.
        """
        self._s = np.asarray(self._pack(self._rotorpy_dict(state, rotor_speeds)), dtype=float)
        self._s[13:16] = self._sample_wind(state.t, self._s[0:3])
        self._t = state.t
        self._state = state

    def step(self, cmd: Command, duration: float) -> VehicleState:
        """Hold ``cmd.thrust`` and ``cmd.body_rates`` for ``duration`` seconds.

        Parameters
        ----------
        cmd : Command
            Only ``thrust`` [N] and ``body_rates`` (3,) [rad/s] are used.
        duration : float  [s]
            Typically the control period, 0.05 s.

        Returns
        -------
        VehicleState
            State at ``t + duration``.

        Raises
        ------
        ValueError
            If ``cmd.thrust``, ``cmd.body_rates`` or ``duration`` is not finite (nothing is passed to
            RotorPy then), or ``duration <= 0``.
        """
        if not (math.isfinite(duration) and duration > 0.0):
            raise ValueError(f"RotorPyPlant.step: duration must be finite and > 0, got {duration!r}")
        if not math.isfinite(cmd.thrust):
            raise ValueError(f"RotorPyPlant.step: Command.thrust must be finite, got {cmd.thrust!r}")
        if not np.all(np.isfinite(cmd.body_rates)):
            raise ValueError(f"RotorPyPlant.step: Command.body_rates must be finite, got {cmd.body_rates}")
        thrust = min(max(cmd.thrust, 0.0), self._max_thrust_cmd)
        rates = np.clip(cmd.body_rates, -self._max_rates, self._max_rates)
        if thrust != cmd.thrust or np.any(rates != cmd.body_rates):
            logger.debug(
                "t=%.3f s: command clipped (thrust %.3f -> %.3f N, rates %s -> %s rad/s)",
                self._t,
                cmd.thrust,
                thrust,
                cmd.body_rates,
                rates,
            )
        control = {"cmd_thrust": thrust, "cmd_w": rates}
        self._last_applied = (thrust, rates)

        n_sub = max(1, math.ceil(duration / self._physics_dt * (1.0 - SUBSTEP_ROUNDING_TOL)))
        h = duration / n_sub
        for k in range(n_sub):
            t_k = self._t + k * h
            self._s[13:16] = self._sample_wind(t_k, self._s[0:3])
            if self._integrator is Integrator.RK4:
                self._rk4_step(control, h)
            else:
                new = self._vehicle.step(self._unpack(self._s.copy()), control, h)
                self._s = np.asarray(self._pack(new), dtype=float)
            self._add_motor_noise(h)
        self._t += duration
        self._state = self._to_vehicle_state()
        return self._state

    def exact_axis_states(self) -> None:
        """A physical plant has no exact axis states of eq. (11): the controller derives them (None)."""
        return None

    # ------------------------------------------------------------------ internals
    def _scale_mixer(self, factor: float) -> None:
        """Multiply the mixer's rotor-speed commands by ``factor`` (RotorPy's own step and RK4 alike)."""
        mixer = self._vehicle.get_cmd_motor_speeds

        def scaled(state: dict[str, Any], control: dict[str, Any]) -> NDArray[np.float64]:
            return factor * np.asarray(mixer(state, control), dtype=float)

        self._vehicle.get_cmd_motor_speeds = scaled

    def _rk4_step(self, control: dict[str, Any], h: float) -> None:
        """One RK4 step of RotorPy's dynamics with the inner loop evaluated at the step start."""
        vehicle = self._vehicle
        s = self._s
        p = self._params
        cmd_speeds = np.clip(
            vehicle.get_cmd_motor_speeds(self._unpack(s), control), p.rotor_speed_min, p.rotor_speed_max
        )
        f = vehicle._s_dot_fn
        k1 = f(0.0, s, cmd_speeds)
        k2 = f(0.0, s + 0.5 * h * k1, cmd_speeds)
        k3 = f(0.0, s + 0.5 * h * k2, cmd_speeds)
        k4 = f(0.0, s + h * k3, cmd_speeds)
        s_new = s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        s_new[6:10] /= np.linalg.norm(s_new[6:10])
        s_new[16:20] = np.clip(s_new[16:20], p.rotor_speed_min, p.rotor_speed_max)
        self._s = s_new

    def _add_motor_noise(self, h: float) -> None:
        std = self._params.motor_noise_std
        if std > 0.0:
            p = self._params
            noisy = self._s[16:20] + self._rng.normal(scale=std, size=4)
            self._s[16:20] = np.clip(noisy, p.rotor_speed_min, p.rotor_speed_max)

    def _sample_wind(self, t: float, position: NDArray[np.float64]) -> NDArray[np.float64]:
        wind = np.asarray(self._wind.update(t, position.copy()), dtype=float).reshape(-1)
        if wind.shape != (3,) or not np.all(np.isfinite(wind)):
            raise ValueError(f"RotorPyPlant: the wind model returned {wind!r}; expected a finite 3-vector")
        return wind

    def _rotorpy_dict(
        self, state: VehicleState, rotor_speeds: ArrayLike | None
    ) -> dict[str, NDArray[np.float64]]:
        """VehicleState -> RotorPy state dict (quaternion order is the same, scalar-last)."""
        if rotor_speeds is None:
            speeds = np.full(4, self._params.hover_rotor_speed)
        else:
            speeds = np.asarray(rotor_speeds, dtype=float).reshape(-1)
            if speeds.shape != (4,) or not np.all(np.isfinite(speeds)):
                raise ValueError(
                    f"RotorPyPlant.reset: rotor_speeds must be a finite (4,) vector, got {rotor_speeds!r}"
                )
        return {
            "x": np.array(state.position, dtype=float),
            "v": np.array(state.velocity, dtype=float),
            "q": np.array(state.quaternion, dtype=float),
            "w": np.array(state.body_rates, dtype=float),
            "wind": np.zeros(3),
            "rotor_speeds": speeds,
        }

    def _to_vehicle_state(self) -> VehicleState:
        """RotorPy state vector -> VehicleState (Euler angles from the scalar-last quaternion)."""
        s = self._s
        if not np.all(np.isfinite(s)):
            raise FloatingPointError(f"RotorPyPlant: the simulation diverged at t = {self._t:.3f} s")
        return VehicleState.from_quaternion(self._t, s[0:3], s[3:6], s[6:10], s[10:13])
