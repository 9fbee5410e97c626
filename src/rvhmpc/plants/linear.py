"""The decoupled, hover-linearised multirotor model of eq. (11), discretised exactly, as a plant.

Continuous dynamics (eq. (11) of the paper), each axis with its own input:

* x-axis, ``x1 = (p_x, v_x, theta)``, input ``u1 = theta_dot``:
  ``p_x' = v_x, v_x' = g theta, theta' = u1``;
* y-axis, ``x2 = (p_y, v_y, phi)``, input ``u2 = phi_dot``:
  ``p_y' = v_y, v_y' = -g phi, phi' = u2``;
* z-axis, ``x3 = (p_z, v_z)``, input ``u3 = a_z = T / m - g``: ``p_z' = v_z, v_z' = u3``.

With the input held over a step of length ``dt`` (zero-order hold) the exact discrete model is
``x+ = Ad x + Bd u + w`` with ``[[Ad, Bd], [0, I]] = expm([[A, B], [0, 0]] dt)``. Because every A is
nilpotent the closed forms are (x-axis; the y-axis has -g in place of g)::

    Ad = [[1, dt, g dt^2 / 2],      Bd = [g dt^3 / 6,
          [0,  1, g dt      ],            g dt^2 / 2,
          [0,  0, 1         ]]            dt        ]

and for the z-axis double integrator ``Ad = [[1, dt], [0, 1]]``, ``Bd = [dt^2 / 2, dt]``.

The continuous models and their ZOH discretisation come from :mod:`rvhmpc.models` (``axis_model``,
``zoh``), so the plant and the controller share one definition of eq. (11). The additive disturbances
``w = (w1, w2, w3)`` are the discrete-time ones of the tube MPC, eq. (1), drawn once per step from a
:data:`DisturbanceFn`, e.g. :class:`UniformBoxDisturbance`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rvhmpc.models import AXES, DiscreteLTI, axis_model
from rvhmpc.plants.base import Command, VehicleState
from rvhmpc.plants.vehicle import GRAVITY, VehicleParams

__all__ = [
    "AXIS_DIMENSIONS",
    "DisturbanceFn",
    "LinearPlant",
    "UniformBoxDisturbance",
    "flat_tilt_attitude",
]

logger = logging.getLogger(__name__)

AXIS_DIMENSIONS: tuple[int, int, int] = (3, 3, 2)
"""State dimensions of the x, y and z subsystems of eq. (11)."""

DURATION_TOL = 1e-9
"""Allowed |duration - dt| [s] in :meth:`LinearPlant.step`."""

DisturbanceFn = Callable[[float], Sequence[ArrayLike]]
"""``w(t) -> (w1 (3,), w2 (3,), w3 (2,))``: additive disturbance of the step starting at ``t`` [s]."""


class UniformBoxDisturbance:
    """Seeded sampler of ``w_i`` uniform in the boxes ``|w_i| <= bound_i`` (the paper's W, Sec. V-D).

    Parameters
    ----------
    bounds : sequence of three array_like, shapes (3,), (3,), (2,)
        Half-widths of the boxes for the x, y and z axes, in the units of the axis states
        ([m, m/s, rad] and [m, m/s]). Default: the bounds of the hardware experiment,
        ``|w1| <= (0, 0, 0.10)``, ``|w2| <= (0, 0, 0.10)``, ``|w3| <= (0, 0, 0.15)``.
    seed : int or numpy.random.SeedSequence or numpy.random.Generator, optional
        Seed of the generator; the same seed reproduces the same sequence.
    """

    def __init__(
        self,
        bounds: Sequence[ArrayLike] = ((0.0, 0.0, 0.10), (0.0, 0.0, 0.10), (0.0, 0.15)),
        seed: int | np.random.SeedSequence | np.random.Generator | None = None,
    ) -> None:
        if len(bounds) != 3:
            raise ValueError(f"UniformBoxDisturbance.bounds needs one box per axis (3), got {len(bounds)}")
        self.bounds: tuple[NDArray[np.float64], ...] = tuple(
            _axis_vector(f"bounds[{i}]", b, n) for i, (b, n) in enumerate(zip(bounds, AXIS_DIMENSIONS))
        )
        for i, b in enumerate(self.bounds):
            if np.any(b < 0.0):
                raise ValueError(f"UniformBoxDisturbance.bounds[{i}] must be non-negative, got {b}")
        self._rng = np.random.default_rng(seed)

    def __call__(self, t: float) -> tuple[NDArray[np.float64], ...]:
        """Draw ``(w1, w2, w3)`` for the step starting at ``t`` [s] (``t`` is not used)."""
        return tuple(self._rng.uniform(-b, b) for b in self.bounds)


def flat_tilt_attitude(theta: float, phi: float, psi: float) -> tuple[float, float, float]:
    """Euler angles (roll, pitch, yaw) of the attitude the model's tilt states stand for.

    Eq. (11) says v_x_dot = g theta, v_y_dot = -g phi: the tilt states are horizontal accelerations over
    g (the flat sense of :mod:`rvhmpc.control.architecture`). At zero vertical acceleration the thrust
    axis is then b3 = [theta, -phi, 1] / |.| in the world frame; with heading psi the Euler angles are the
    tilt of Rz(-psi) b3. For small angles this is (phi, theta, psi).
    """
    b3 = np.array([theta, -phi, 1.0])
    b3 /= np.linalg.norm(b3)
    c, s_ = math.cos(psi), math.sin(psi)
    bx, by = c * b3[0] + s_ * b3[1], -s_ * b3[0] + c * b3[1]  # Rz(-psi) b3
    pitch = math.atan2(bx, b3[2])
    roll = math.asin(float(np.clip(-by, -1.0, 1.0)))
    return roll, pitch, psi


def _axis_vector(name: str, value: ArrayLike, size: int) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {np.shape(value)}")
    return arr


class LinearPlant:
    """Plant that propagates the exact discretisation of eq. (11) with additive disturbances.

    Each :meth:`step` applies ``x_i+ = Ad_i x_i + Bd_i u_i + w_i`` per axis with
    ``u = cmd.axis_inputs = (theta_dot, phi_dot, a_z)``; the yaw integrates the commanded body rate
    ``r = cmd.body_rates[2]`` (``psi+ = psi + r dt``), which is exact for the hover model where
    ``psi_dot = r``.

    Parameters
    ----------
    dt : float  [s]
        Discretisation step; every ``step`` must last exactly ``dt``.
    mass : float  [kg], optional
        Reported by :attr:`mass` (the model itself is mass-normalised). Default: the X500 mass of
        :class:`~rvhmpc.plants.vehicle.VehicleParams`.
    gravity : float  [m/s^2]
    disturbance : DisturbanceFn, optional
        Called once per step with the step's start time; returns ``(w1 (3,), w2 (3,), w3 (2,))``.
        ``None`` means no disturbance.
    initial_state : VehicleState, optional
        Default: hover at the origin at t = 0.
    """

    def __init__(
        self,
        dt: float = 0.05,
        *,
        mass: float | None = None,
        gravity: float = GRAVITY,
        disturbance: DisturbanceFn | None = None,
        initial_state: VehicleState | None = None,
    ) -> None:
        if mass is None:
            mass = VehicleParams().mass
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"LinearPlant.dt must be finite and > 0, got {dt!r}")
        if not (math.isfinite(mass) and mass > 0.0):
            raise ValueError(f"LinearPlant.mass must be finite and > 0, got {mass!r}")
        self._dt = float(dt)
        self._mass = float(mass)
        self._gravity = float(gravity)
        self._disturbance = disturbance
        self._models = tuple(axis_model(axis, self._gravity).discretize(self._dt) for axis in AXES)
        self._last_w: tuple[NDArray[np.float64], ...] = tuple(np.zeros(n) for n in AXIS_DIMENSIONS)
        self.reset(initial_state if initial_state is not None else VehicleState.hover(np.zeros(3)))

    # ------------------------------------------------------------------ properties
    @property
    def dt(self) -> float:
        """Step length [s]."""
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
    def models(self) -> tuple[DiscreteLTI, DiscreteLTI, DiscreteLTI]:
        """Discrete models (``A``, ``B``, ``dt``) of the x, y and z axes, in that order."""
        return self._models  # type: ignore[return-value]

    @property
    def last_disturbance(self) -> tuple[NDArray[np.float64], ...]:
        """``(w1, w2, w3)`` added in the most recent step (zeros before the first step)."""
        return tuple(w.copy() for w in self._last_w)

    @property
    def state(self) -> VehicleState:
        """Current state; body rates are the last applied ``(phi_dot, theta_dot, r)``."""
        return self._state

    def axis_states(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Copies of ``x1 = (p_x, v_x, theta)``, ``x2 = (p_y, v_y, phi)``, ``x3 = (p_z, v_z)``."""
        return self._x[0].copy(), self._x[1].copy(), self._x[2].copy()

    # ------------------------------------------------------------------ Plant protocol
    def reset(self, state: VehicleState) -> None:
        """Set the axis states from ``state``; the tilt states are its thrust axis in the flat sense,
        theta = b3_x / b3_z and phi = -b3_y / b3_z (see :func:`flat_tilt_attitude`)."""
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
        self._state = state

    def step(self, cmd: Command, duration: float) -> VehicleState:
        """Advance one step of length ``dt`` holding ``cmd.axis_inputs``.

        Parameters
        ----------
        cmd : Command
        duration : float  [s]
            Must equal :attr:`dt` (to :data:`DURATION_TOL`).

        Returns
        -------
        VehicleState

        Raises
        ------
        ValueError
            If ``duration != dt``, the inputs are not finite or the disturbance has a wrong shape.
        """
        if not abs(duration - self._dt) <= DURATION_TOL:
            raise ValueError(f"LinearPlant.step: duration {duration!r} s must equal dt = {self._dt} s")
        u = cmd.axis_inputs
        if not np.all(np.isfinite(u)):
            raise ValueError(f"LinearPlant.step: Command.axis_inputs must be finite, got {u}")
        r = float(cmd.body_rates[2])
        if not math.isfinite(r):
            raise ValueError(f"LinearPlant.step: Command.body_rates[2] (yaw rate) must be finite, got {r}")
        w = self._draw_disturbance()
        for i, model in enumerate(self._models):
            self._x[i] = model.A @ self._x[i] + model.B[:, 0] * u[i] + w[i]
        self._last_w = w
        self._psi += r * self._dt
        self._t += self._dt
        x1, x2, x3 = self._x
        self._state = VehicleState.from_euler(
            self._t,
            (x1[0], x2[0], x3[0]),
            (x1[1], x2[1], x3[1]),
            flat_tilt_attitude(x1[2], x2[2], self._psi),
            (u[1], u[0], r),
        )
        return self._state

    def _draw_disturbance(self) -> tuple[NDArray[np.float64], ...]:
        if self._disturbance is None:
            return tuple(np.zeros(n) for n in AXIS_DIMENSIONS)
        w = self._disturbance(self._t)
        if len(w) != 3:
            raise ValueError(f"LinearPlant: the disturbance must return (w1, w2, w3), got {len(w)} items")
        out = tuple(
            _axis_vector(f"disturbance w{i + 1}", wi, n) for i, (wi, n) in enumerate(zip(w, AXIS_DIMENSIONS))
        )
        for i, wi in enumerate(out):
            if not np.all(np.isfinite(wi)):
                raise ValueError(f"LinearPlant: disturbance w{i + 1} must be finite, got {wi}")
        return out
