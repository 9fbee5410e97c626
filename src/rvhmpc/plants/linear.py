"""The decoupled, hover-linearised multirotor model of eq. (11), discretised exactly, as a plant.

Continuous dynamics (eq. (11) of the paper), each axis with its own input:

* x-axis, ``x1 = (p_x, v_x, theta)``, input ``u1 = theta_dot``:
  ``p_x' = v_x, v_x' = g theta, theta' = u1``;
* y-axis, ``x2 = (p_y, v_y, phi)``, input ``u2 = phi_dot``:
  ``p_y' = v_y, v_y' = -g phi, phi' = u2``;
* z-axis, ``x3 = (p_z, v_z)``, input ``u3 = a_z = T / m - g``: ``p_z' = v_z, v_z' = u3``.

With the input and a disturbance rate d held over a step of length ``h`` (zero-order hold) the exact
discrete model is ``x+ = Ad x + Gd (B u + d)`` with ``Ad = e^{A h}`` and ``Gd = int_0^h e^{A s} ds``, so
``Bd = Gd B``. Because every A is nilpotent the closed forms are, for h = dt (x-axis; the y-axis has -g in
place of g)::

    Ad = [[1, dt, g dt^2 / 2],      Bd = [g dt^3 / 6,
          [0,  1, g dt      ],            g dt^2 / 2,
          [0,  0, 1         ]]            dt        ]

and for the z-axis double integrator ``Ad = [[1, dt], [0, 1]]``, ``Bd = [dt^2 / 2, dt]``.

The continuous models and their ZOH discretisation come from :mod:`rvhmpc.models` (``axis_model``,
``zoh``), so the plant and the controller share one definition of eq. (11). The disturbances
``d = (d1, d2, d3)`` are continuous-time rates added to x_dot (the paper's w_i of eq. 11), drawn at the
start of every period of length ``dt`` from a :data:`DisturbanceFn` (e.g. :class:`UniformBoxDisturbance`)
and held over it; over a whole period they enter the discrete model as ``w = Gd d``, which is exactly the
tube's W_d = Gd Box(w_max) of ``tube.disturbance_model = "zoh"``. A step may last any duration (a
computation delay splits a period in two): the integration stays exact.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rvhmpc.config import AXIS_DIMENSIONS, Config
from rvhmpc.constants import GRAVITY
from rvhmpc.models import AXES, ContinuousLTI, axis_model, zoh
from rvhmpc.rotations import euler_from_thrust_axis
from rvhmpc.types import Command, VehicleState

__all__ = [
    "STATE_DIMENSIONS",
    "DisturbanceFn",
    "LinearPlant",
    "UniformBoxDisturbance",
    "flat_tilt_attitude",
]

logger = logging.getLogger(__name__)

STATE_DIMENSIONS: tuple[int, ...] = tuple(AXIS_DIMENSIONS[a][0] for a in AXES)
"""State dimensions of the x, y and z subsystems of eq. (11) (:data:`rvhmpc.config.AXIS_DIMENSIONS`)."""

TIME_EPS = 1e-9
"""Times closer than this are the same instant [s] (period boundaries of the disturbance)."""

DisturbanceFn = Callable[[float], Sequence[ArrayLike]]
"""``d(t) -> (d1 (3,), d2 (3,), d3 (2,))``: disturbance rates of the period starting at ``t`` [s]."""


class UniformBoxDisturbance:
    """Seeded sampler of disturbance rates ``d_i`` uniform in the boxes ``|d_i| <= bound_i`` (the paper's
    W, Sec. V-D).

    Parameters
    ----------
    bounds : sequence of three array_like, shapes (3,), (3,), (2,)
        Half-widths of the boxes for the x, y and z axes, in the units of the axis state rates
        ([m/s, m/s^2, rad/s] and [m/s, m/s^2]), e.g. ``axes.*.w_max`` of the config.
    seed : int or numpy.random.SeedSequence or numpy.random.Generator, optional
        Seed of the generator; the same seed reproduces the same sequence.
    """

    def __init__(
        self,
        bounds: Sequence[ArrayLike],
        seed: int | np.random.SeedSequence | np.random.Generator | None = None,
    ) -> None:
        if len(bounds) != 3:
            raise ValueError(f"UniformBoxDisturbance.bounds needs one box per axis (3), got {len(bounds)}")
        self.bounds: tuple[NDArray[np.float64], ...] = tuple(
            _axis_vector(f"bounds[{i}]", b, n) for i, (b, n) in enumerate(zip(bounds, STATE_DIMENSIONS))
        )
        for i, b in enumerate(self.bounds):
            if np.any(b < 0.0):
                raise ValueError(f"UniformBoxDisturbance.bounds[{i}] must be non-negative, got {b}")
        self._rng = np.random.default_rng(seed)

    def __call__(self, t: float) -> tuple[NDArray[np.float64], ...]:
        """Draw ``(d1, d2, d3)`` for the period starting at ``t`` [s] (``t`` is not used)."""
        return tuple(self._rng.uniform(-b, b) for b in self.bounds)


def flat_tilt_attitude(theta: float, phi: float, psi: float) -> tuple[float, float, float]:
    """Euler angles (roll, pitch, yaw) of the attitude the model's tilt states stand for.

    Eq. (11) says v_x_dot = g theta, v_y_dot = -g phi: the tilt states are horizontal accelerations over
    g (the flat sense of :mod:`rvhmpc.control`). At zero vertical acceleration the thrust axis is then
    b3 = [theta, -phi, 1] / |.| in the world frame (:func:`rvhmpc.rotations.euler_from_thrust_axis`).
    For small angles this is (phi, theta, psi).
    """
    return euler_from_thrust_axis(np.array([theta, -phi, 1.0]), psi)


def _axis_vector(name: str, value: ArrayLike, size: int) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {np.shape(value)}")
    return arr


class LinearPlant:
    """Plant that integrates eq. (11) exactly, with disturbance rates held over each period.

    Each :meth:`step` holds ``u = cmd.axis_inputs = (theta_dot, phi_dot, a_z)`` and integrates
    ``x_i_dot = A_i x_i + B_i u_i + d_i`` exactly (module docstring); the yaw integrates the commanded body
    rate ``r = cmd.body_rates[2]`` (``psi_dot = r``, exact for the hover model).

    Parameters
    ----------
    dt : float  [s]
        Period of the disturbance (the control period): a new ``d`` is drawn at every multiple of ``dt``
        after the reset time.
    mass : float  [kg]
        Reported by :attr:`mass` (the model itself is mass-normalised).
    gravity : float  [m/s^2]
    disturbance : DisturbanceFn, optional
        Called at the start of every period with its start time; returns ``(d1 (3,), d2 (3,), d3 (2,))``.
        ``None`` means no disturbance.
    initial_state : VehicleState, optional
        Default: hover at the origin at t = 0.
    """

    def __init__(
        self,
        dt: float,
        *,
        mass: float,
        gravity: float = GRAVITY,
        disturbance: DisturbanceFn | None = None,
        initial_state: VehicleState | None = None,
    ) -> None:
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"LinearPlant.dt must be finite and > 0, got {dt!r}")
        if not (math.isfinite(mass) and mass > 0.0):
            raise ValueError(f"LinearPlant.mass must be finite and > 0, got {mass!r}")
        self._dt = float(dt)
        self._mass = float(mass)
        self._gravity = float(gravity)
        self._disturbance = disturbance
        self._models = tuple(axis_model(axis, self._gravity) for axis in AXES)
        self._maps: dict[float, tuple[tuple[NDArray[np.float64], NDArray[np.float64]], ...]] = {}
        self._d: tuple[NDArray[np.float64], ...] = tuple(np.zeros(n) for n in STATE_DIMENSIONS)
        self.reset(initial_state if initial_state is not None else VehicleState.hover(np.zeros(3)))

    @classmethod
    def from_config(
        cls,
        cfg: Config,
        *,
        disturbance: DisturbanceFn | None = None,
        initial_state: VehicleState | None = None,
    ) -> LinearPlant:
        """The plant of ``cfg`` (period ``mpc.dt``, mass ``vehicle.mass``)."""
        return cls(cfg.mpc.dt, mass=cfg.vehicle.mass, disturbance=disturbance, initial_state=initial_state)

    # ------------------------------------------------------------------ properties
    @property
    def dt(self) -> float:
        """Disturbance period [s]."""
        return self._dt

    @property
    def mass(self) -> float:
        """Vehicle mass [kg]."""
        return self._mass

    @property
    def gravity(self) -> float:
        """Gravitational acceleration [m/s^2]."""
        return self._gravity

    @property
    def models(self) -> tuple[ContinuousLTI, ContinuousLTI, ContinuousLTI]:
        """Continuous models of the x, y and z axes (eq. 11), in that order."""
        return self._models  # type: ignore[return-value]

    @property
    def disturbance_rates(self) -> tuple[NDArray[np.float64], ...]:
        """``(d1, d2, d3)`` held in the current period (zeros before the first step)."""
        return tuple(d.copy() for d in self._d)

    @property
    def state(self) -> VehicleState:
        """Current state; body rates are the last applied ``(phi_dot, theta_dot, r)``."""
        return self._state

    def exact_axis_states(self) -> dict[str, NDArray[np.float64]]:
        """Copies of ``x1 = (p_x, v_x, theta)``, ``x2 = (p_y, v_y, phi)``, ``x3 = (p_z, v_z)`` (eq. 11)."""
        return {a: x.copy() for a, x in zip(AXES, self._x)}

    # ------------------------------------------------------------------ Plant protocol
    def reset(self, state: VehicleState) -> None:
        """Set the axis states from ``state``; the tilt states are its thrust axis in the flat sense,
        theta = b3_x / b3_z and phi = -b3_y / b3_z (see :func:`flat_tilt_attitude`). The next step
        starts a disturbance period."""
        p, v, psi = state.position, state.velocity, float(state.euler[2])
        b3 = state.rotation[:, 2]
        theta, phi = float(b3[0] / b3[2]), float(-b3[1] / b3[2])
        self._x = [
            np.array([p[0], v[0], theta]),
            np.array([p[1], v[1], phi]),
            np.array([p[2], v[2]]),
        ]
        self._psi = float(psi)
        self._t = state.t
        self._next_draw = state.t
        self._state = state

    def step(self, cmd: Command, duration: float) -> VehicleState:
        """Hold ``cmd.axis_inputs`` for ``duration`` seconds (exact integration).

        Parameters
        ----------
        cmd : Command
        duration : float  [s]
            Any positive duration; the disturbance is redrawn at every period boundary crossed.

        Returns
        -------
        VehicleState

        Raises
        ------
        ValueError
            If ``duration <= 0``, the inputs are not finite or the disturbance has a wrong shape.
        """
        if not (math.isfinite(duration) and duration > 0.0):
            raise ValueError(f"LinearPlant.step: duration must be finite and > 0, got {duration!r}")
        u = cmd.axis_inputs
        if not np.all(np.isfinite(u)):
            raise ValueError(f"LinearPlant.step: Command.axis_inputs must be finite, got {u}")
        r = float(cmd.body_rates[2])
        if not math.isfinite(r):
            raise ValueError(f"LinearPlant.step: Command.body_rates[2] (yaw rate) must be finite, got {r}")
        end = self._t + duration
        while self._t < end - TIME_EPS:
            if self._t >= self._next_draw - TIME_EPS:
                self._d = self._draw_disturbance()
                self._next_draw += self._dt
            h = min(end, self._next_draw) - self._t
            for i, (Ad, Gd) in enumerate(self._map(h)):
                self._x[i] = Ad @ self._x[i] + Gd @ (self._models[i].B[:, 0] * u[i] + self._d[i])
            self._t += h
        self._t = end
        self._psi += r * duration
        x1, x2, x3 = self._x
        self._state = VehicleState.from_euler(
            self._t,
            (x1[0], x2[0], x3[0]),
            (x1[1], x2[1], x3[1]),
            flat_tilt_attitude(x1[2], x2[2], self._psi),
            (u[1], u[0], r),
        )
        return self._state

    def _map(self, h: float) -> tuple[tuple[NDArray[np.float64], NDArray[np.float64]], ...]:
        """(e^{A h}, int_0^h e^{A s} ds) per axis, cached by duration."""
        key = round(h, 12)
        got = self._maps.get(key)
        if got is None:
            got = tuple(zoh(m.A, np.eye(m.n), h) for m in self._models)
            if len(self._maps) > 64:
                self._maps.clear()
            self._maps[key] = got
        return got

    def _draw_disturbance(self) -> tuple[NDArray[np.float64], ...]:
        if self._disturbance is None:
            return tuple(np.zeros(n) for n in STATE_DIMENSIONS)
        w = self._disturbance(self._t)
        if len(w) != 3:
            raise ValueError(f"LinearPlant: the disturbance must return (d1, d2, d3), got {len(w)} items")
        out = tuple(
            _axis_vector(f"disturbance d{i + 1}", wi, n) for i, (wi, n) in enumerate(zip(w, STATE_DIMENSIONS))
        )
        for i, wi in enumerate(out):
            if not np.all(np.isfinite(wi)):
                raise ValueError(f"LinearPlant: disturbance d{i + 1} must be finite, got {wi}")
        return out
