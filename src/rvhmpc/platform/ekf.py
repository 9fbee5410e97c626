"""Extended Kalman Filter that estimates and predicts the deck motion (the paper's reference estimation).

The paper (Section V-C/D) predicts the platform state over the horizon with "a simple Extended Kalman
Filter" from motion-capture pose measurements; it does not give the model. This module uses, for each of
the six DOFs (x, y, z, roll, pitch, yaw) independently, a harmonic oscillator of unknown frequency
around an unknown slowly drifting mean:

.. math::
    s = [c,\\ y,\\ \\dot y,\\ \\omega]^\\top, \\qquad
    \\dot c = w_c, \\quad \\ddot y = -\\omega^2 y + w_a, \\quad \\dot \\omega = w_\\omega, \\qquad
    z = c + y + v,

with white noises w_c, w_a, w_omega and measurement noise v. The oscillator term is nonlinear in omega,
hence the EKF.

A single EKF of this model has a well-known failure: when its frequency guess is wrong, it explains the
observed curvature by a large oscillation y around a wrong mean c, and locks into omega -> 0 (seen in
about 1 of 7 random phases of the Stewart-platform motion). :class:`DeckEKF` therefore runs a small
bank of identical EKFs started at log-spaced frequencies (``EKFConfig.initial_frequencies``) and, per
DOF, reports the member with the largest exponentially forgotten innovation log-likelihood (a
multiple-model adaptive estimator with hard selection). All members share one measurement stream.

Algorithm (one call of :meth:`DeckEKF.update`)
----------------------------------------------
1. Time update over h = t - t_last with the exact rotation of the oscillator for each member's omega,
   y+ = y cos(wh) + ydot sin(wh)/w, ydot+ = -y w sin(wh) + ydot cos(wh); the Jacobian includes the
   derivatives with respect to omega. Process noise: c and omega random walks (q h), acceleration
   noise on (y, ydot) with the double-integrator covariance q [[h^3/3, h^2/2], [h^2/2, h]]
   (accurate for omega h << 1; omega h <= 0.25 at 20 Hz for omega <= 5 rad/s).
2. Non-finite measurement -> status ``nan``: only step 1 is applied (the state is never touched by NaN).
3. Innovation nu_i = z_i - (c_i + y_i), wrapped to (-pi, pi] for the angles (yaw wrap-around),
   S_i = H P_i H^T + r_i (r_i the measurement's own variance when it brings one, e.g. a camera's);
   the squared Mahalanobis distance d2 = sum_i min_m nu_im^2 / S_im over the six
   DOFs takes, per DOF, the member that finds the measurement most plausible (so a diverging selected
   member cannot gate out the data the better members need).
4. Gate: after ``gate_warmup`` accepted updates, d2 > ``gate_chi2`` -> status ``outlier`` (step 1 only).
   After ``max_consecutive_outliers`` consecutive outliers the filter re-initialises the pose at the
   measurement (keeping the frequency estimates), so that a real jump of the deck cannot lock it out.
5. Otherwise every member makes its scalar Kalman update per DOF (Joseph form); omega is clipped to
   [``min_frequency``, ``max_frequency``], the angle means are wrapped to (-pi, pi], and the member
   scores L <- exp(-h / tau) L - (nu^2 / S + log S) / 2 select the reported member per DOF.

Prediction (:meth:`DeckEKF.predict`) propagates the selected oscillators in closed form, so the j-step
prediction costs the same for every j.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rvhmpc.config import Config, EKFConfig
from rvhmpc.platform.ekf_update import EKFUpdate, UpdateStatus
from rvhmpc.types import DeckState

__all__ = ["DeckEKF", "EKFConfig", "EKFUpdate", "UpdateStatus", "wrap_angle"]

logger = logging.getLogger(__name__)

N_DOF = 6
N_STATE = 4  # [c, y, ydot, omega] per DOF
_IDX_C, _IDX_Y, _IDX_YD, _IDX_W = 0, 1, 2, 3
_POSITION = slice(0, 3)
_ANGLE = slice(3, 6)
_H = np.array([1.0, 1.0, 0.0, 0.0])
_DOF = np.arange(N_DOF)

SMALL_FREQUENCY_H = 1e-6
"""Below this value of omega * h [rad] the propagation uses the Taylor series of sin(wh)/w."""

MIN_NOISE_STD = (1e-3, 1e-3)
"""Floor of an "auto" measurement noise (position [m], angle [rad]): a noiseless simulated sensor still
leaves the filter a finite measurement variance."""

TIME_TOL = 1e-9
"""Measurements older than the filter time by more than this [s] are rejected as ``stale``."""


def wrap_angle(angle: ArrayLike) -> NDArray[np.float64]:
    """Wrap angles to (-pi, pi].

    Parameters
    ----------
    angle : array_like  [rad]

    Returns
    -------
    ndarray  [rad]
        Same shape.
    """
    a = np.asarray(angle, dtype=float)
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def _per_dof(position: float, angle: float) -> NDArray[np.float64]:
    """(6,) vector with ``position`` for x, y, z and ``angle`` for roll, pitch, yaw."""
    return np.array([position] * 3 + [angle] * 3, dtype=float)


def _variances(std: ArrayLike | None) -> NDArray[np.float64] | None:
    """(6,) measurement variances of per-measurement standard deviations (None: the configured ones)."""
    if std is None:
        return None
    r = np.asarray(std, dtype=float) ** 2
    if r.shape != (N_DOF,) or not np.all(np.isfinite(r) & (r > 0)):
        raise ValueError(f"std: expected 6 finite standard deviations > 0, got {std!r}")
    return r


def _oscillator(
    y: NDArray[np.float64], yd: NDArray[np.float64], w: NDArray[np.float64], h: float | NDArray[np.float64]
) -> tuple[NDArray[np.float64], ...]:
    """Exact oscillator propagation over ``h`` and its Jacobian entries (all arrays broadcast).

    Returns
    -------
    tuple of ndarray
        y+, ydot+, cos(wh), sin(wh)/w, -w sin(wh), d y+ / d w, d ydot+ / d w.
    """
    wh = w * h
    cwh = np.cos(wh)
    swh = np.sin(wh)
    small = np.abs(wh) < SMALL_FREQUENCY_H
    w_safe = np.where(small, 1.0, w)
    s_over_w = np.where(small, h * (1.0 - wh**2 / 6.0), swh / w_safe)
    ds_dw = np.where(small, -w * h**3 / 3.0, (h * cwh - s_over_w) / w_safe)
    y_new = y * cwh + yd * s_over_w
    yd_new = -y * w * swh + yd * cwh
    dy_dw = -y * h * swh + yd * ds_dw
    dyd_dw = -y * (swh + wh * cwh) - yd * h * swh
    return y_new, yd_new, cwh, s_over_w, -w * swh, dy_dw, dyd_dw


class DeckEKF:
    """Bank of per-DOF oscillator EKFs estimating and predicting the deck pose from pose measurements.

    Parameters
    ----------
    config : EKFConfig
        Tuning (``cfg.ekf``; the default: 1 cm / 0.01 rad measurement noise, 11 bank members
        0.1-3.2 rad/s).
    dt : float  [s]
        Prediction step (the control period ``mpc.dt``).
    horizon : int
        Default number of prediction steps (``mpc.N_max``).

    Attributes
    ----------
    config : EKFConfig
    dt : float
    horizon : int

    Examples
    --------
    >>> from rvhmpc.config import load_config
    >>> from rvhmpc.platform.deck import stewart_pitch_deck
    >>> deck, ekf = stewart_pitch_deck(15.0, 7.0), DeckEKF.from_config(load_config())
    >>> for k in range(400):
    ...     s = deck.state(0.05 * k)
    ...     _ = ekf.update(s.t, s.position, s.euler)
    >>> prediction = ekf.predict(30)   # 31 DeckStates at t, t + dt, ..., t + 30 dt
    >>> len(prediction)
    31
    """

    def __init__(self, config: EKFConfig, dt: float, horizon: int) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt: must be finite and > 0, got {dt!r}")
        if isinstance(horizon, bool) or int(horizon) != horizon or horizon < 0:
            raise ValueError(f"horizon: must be an integer >= 0, got {horizon!r}")
        if config.position_std is None or config.angle_std is None:
            raise ValueError(
                "config: position_std/angle_std are 'auto'; resolve them with DeckEKF.from_config"
            )
        self.config = config
        self.dt = float(dt)
        self.horizon = int(horizon)
        cfg = self.config
        self._r = _per_dof(cfg.position_std, cfg.angle_std) ** 2
        self._q_accel = _per_dof(cfg.position_accel_psd, cfg.angle_accel_psd)
        self._q_mean = _per_dof(cfg.position_mean_psd, cfg.angle_mean_psd)
        self._amp0 = _per_dof(cfg.initial_position_amplitude, cfg.initial_angle_amplitude)
        self._w0 = np.array(cfg.initial_frequencies, dtype=float)
        self.reset()

    @classmethod
    def from_config(cls, cfg: Config) -> DeckEKF:
        """The EKF of ``cfg.ekf``, predicting ``mpc.N_max`` steps of ``mpc.dt``; an "auto" noise level is the
        deck sensor's (``deck.noise_position`` / ``deck.noise_angle``, at least ``MIN_NOISE_STD``)."""
        e = cfg.ekf
        pos = e.position_std if e.position_std is not None else max(cfg.deck.noise_position, MIN_NOISE_STD[0])
        ang = e.angle_std if e.angle_std is not None else max(cfg.deck.noise_angle, MIN_NOISE_STD[1])
        return cls(dataclasses.replace(e, position_std=pos, angle_std=ang), cfg.mpc.dt, cfg.mpc.N_max)

    # ------------------------------------------------------------------ state access
    def reset(self) -> None:
        """Forget everything; the next finite measurement initialises the filter."""
        m = self._w0.size
        self._x = np.zeros((m, N_DOF, N_STATE))
        self._P = np.zeros((m, N_DOF, N_STATE, N_STATE))
        self._score = np.zeros((m, N_DOF))
        self._sel = np.zeros(N_DOF, dtype=int)
        self._t = math.nan
        self._initialized = False
        self._n_accepted = 0
        self._n_consecutive_outliers = 0

    @property
    def initialized(self) -> bool:
        """True once a finite measurement has initialised the filter."""
        return self._initialized

    @property
    def time(self) -> float:
        """Time [s] of the current estimate (NaN before initialisation)."""
        return self._t

    @property
    def n_models(self) -> int:
        """Number of EKFs in the bank."""
        return int(self._w0.size)

    @property
    def selected_model(self) -> NDArray[np.int_]:
        """(6,) index of the bank member reported for each DOF."""
        return self._sel.copy()

    @property
    def state_vector(self) -> NDArray[np.float64]:
        """(6, 4) selected per-DOF states [c, y, ydot, omega] [m or rad, ..., m/s or rad/s, rad/s]."""
        return self._x[self._sel, _DOF].copy()

    @property
    def covariance(self) -> NDArray[np.float64]:
        """(6, 4, 4) selected per-DOF covariances (the 24 x 24 covariance is block diagonal)."""
        return self._P[self._sel, _DOF].copy()

    @property
    def frequency(self) -> NDArray[np.float64]:
        """(6,) estimated angular frequencies omega [rad/s] (selected members)."""
        return self._x[self._sel, _DOF, _IDX_W].copy()

    @property
    def frequency_std(self) -> NDArray[np.float64]:
        """(6,) standard deviations of the frequency estimates [rad/s] (selected members)."""
        return np.sqrt(self._P[self._sel, _DOF, _IDX_W, _IDX_W])

    # ------------------------------------------------------------------ filter steps
    def _time_update(self, h: float) -> None:
        if h <= 0.0:
            return
        x = self._x
        y_new, yd_new, cwh, s_over_w, m_wswh, dy_dw, dyd_dw = _oscillator(
            x[..., _IDX_Y], x[..., _IDX_YD], x[..., _IDX_W], h
        )
        F = np.zeros(self._P.shape)
        F[..., _IDX_C, _IDX_C] = 1.0
        F[..., _IDX_Y, _IDX_Y] = cwh
        F[..., _IDX_Y, _IDX_YD] = s_over_w
        F[..., _IDX_Y, _IDX_W] = dy_dw
        F[..., _IDX_YD, _IDX_Y] = m_wswh
        F[..., _IDX_YD, _IDX_YD] = cwh
        F[..., _IDX_YD, _IDX_W] = dyd_dw
        F[..., _IDX_W, _IDX_W] = 1.0
        Q = np.zeros((N_DOF, N_STATE, N_STATE))
        Q[:, _IDX_C, _IDX_C] = self._q_mean * h
        Q[:, _IDX_Y, _IDX_Y] = self._q_accel * h**3 / 3.0
        Q[:, _IDX_Y, _IDX_YD] = self._q_accel * h**2 / 2.0
        Q[:, _IDX_YD, _IDX_Y] = self._q_accel * h**2 / 2.0
        Q[:, _IDX_YD, _IDX_YD] = self._q_accel * h
        Q[:, _IDX_W, _IDX_W] = self.config.frequency_psd * h
        x[..., _IDX_Y] = y_new
        x[..., _IDX_YD] = yd_new
        self._P = F @ self._P @ np.swapaxes(F, -1, -2) + Q
        self._score *= math.exp(-h / self.config.likelihood_time_constant)

    def _innovation(
        self, z: NDArray[np.float64], r: NDArray[np.float64] | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(M, 6) innovations (angles wrapped) and innovation variances (measurement variances ``r``,
        default the configured ones)."""
        nu = z - (self._x[..., _IDX_C] + self._x[..., _IDX_Y])
        nu[:, _ANGLE] = wrap_angle(nu[:, _ANGLE])
        S = self._P @ _H @ _H + (self._r if r is None else r)
        return nu, S

    def _measurement_update(
        self, nu: NDArray[np.float64], S: NDArray[np.float64], r: NDArray[np.float64] | None = None
    ) -> None:
        r = self._r if r is None else r
        K = (self._P @ _H) / S[..., None]  # (M, 6, 4)
        self._x += K * nu[..., None]
        IKH = np.eye(N_STATE) - K[..., :, None] * _H
        KRK = r[:, None, None] * (K[..., :, None] * K[..., None, :])
        P = IKH @ self._P @ np.swapaxes(IKH, -1, -2) + KRK
        self._P = 0.5 * (P + np.swapaxes(P, -1, -2))
        cfg = self.config
        self._x[..., _IDX_W] = np.clip(self._x[..., _IDX_W], cfg.min_frequency, cfg.max_frequency)
        self._x[:, _ANGLE, _IDX_C] = wrap_angle(self._x[:, _ANGLE, _IDX_C])

    def _initialize(
        self, z: NDArray[np.float64], keep_frequency: bool, r: NDArray[np.float64] | None = None
    ) -> None:
        m = self.n_models
        if keep_frequency:
            w = self._x[..., _IDX_W].copy()
            var_w = self._P[..., _IDX_W, _IDX_W].copy()
        else:
            w = np.repeat(self._w0[:, None], N_DOF, axis=1)
            var_w = (self.config.initial_frequency_rel_std * w) ** 2
            self._score = np.zeros((m, N_DOF))
        self._x = np.zeros((m, N_DOF, N_STATE))
        self._x[..., _IDX_C] = z
        self._x[..., _IDX_W] = w
        self._P = np.zeros((m, N_DOF, N_STATE, N_STATE))
        self._P[..., _IDX_C, _IDX_C] = self._amp0**2
        self._P[..., _IDX_Y, _IDX_Y] = self._amp0**2
        self._P[..., _IDX_YD, _IDX_YD] = (self._amp0 * w) ** 2
        self._P[..., _IDX_W, _IDX_W] = var_w
        nu, S = self._innovation(z, r)
        self._measurement_update(nu, S, r)
        self._initialized = True

    def update(
        self, t: float, position: ArrayLike, euler: ArrayLike, std: ArrayLike | None = None
    ) -> EKFUpdate:
        """Predict to time ``t`` and fuse one pose measurement.

        Parameters
        ----------
        t : float  [s]
            Measurement time (non-decreasing across calls).
        position : (3,) array_like  [m]
            Measured deck-centre position.
        euler : (3,) array_like  [rad]
            Measured (roll, pitch, yaw); any branch (innovations are wrapped).
        std : (6,) array_like  [m, m, m, rad, rad, rad], optional
            This measurement's noise (a camera's follows its detection; default the configured ones).

        Returns
        -------
        EKFUpdate
            ``status`` says whether it was fused, or why not (``"nan"``, ``"outlier"``, ``"stale"``).

        Raises
        ------
        ValueError
            Wrong shapes or non-finite ``t`` (programming errors, unlike bad measurement values).
        """
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"t: must be finite, got {t!r}")
        p = np.asarray(position, dtype=float)
        e = np.asarray(euler, dtype=float)
        if p.shape != (3,):
            raise ValueError(f"position: expected shape (3,), got {p.shape}")
        if e.shape != (3,):
            raise ValueError(f"euler: expected shape (3,), got {e.shape}")
        z = np.concatenate([p, e])
        nan6 = np.full(N_DOF, np.nan)
        r = _variances(std)

        if self._initialized and t < self._t - TIME_TOL:
            logger.debug("stale measurement at t=%.3f < filter time %.3f", t, self._t)
            return EKFUpdate(t, UpdateStatus.STALE, math.nan, nan6)
        if not np.all(np.isfinite(z)):
            if self._initialized:
                self._time_update(t - self._t)
                self._t = max(self._t, t)
            logger.debug("non-finite measurement at t=%.3f rejected", t)
            return EKFUpdate(t, UpdateStatus.NAN, math.nan, nan6)
        if not self._initialized:
            self._t = t
            self._initialize(z, keep_frequency=False, r=r)
            self._n_accepted = 1
            logger.debug("DeckEKF initialised at t=%.3f with %d models", t, self.n_models)
            return EKFUpdate(t, UpdateStatus.INITIALIZED, math.nan, nan6)

        self._time_update(t - self._t)
        self._t = max(self._t, t)
        nu, S = self._innovation(z, r)
        nu_sel = nu[self._sel, _DOF]
        d2 = float(np.sum(np.min(nu**2 / S, axis=0)))
        if self._n_accepted >= self.config.gate_warmup and d2 > self.config.gate_chi2:
            self._n_consecutive_outliers += 1
            if self._n_consecutive_outliers <= self.config.max_consecutive_outliers:
                logger.debug("outlier at t=%.3f: d2=%.3g > %.3g", t, d2, self.config.gate_chi2)
                return EKFUpdate(t, UpdateStatus.OUTLIER, d2, nu_sel)
            logger.warning(
                "DeckEKF: %d consecutive outliers, re-initialising the pose at t=%.3f",
                self._n_consecutive_outliers,
                t,
            )
            self._initialize(z, keep_frequency=True, r=r)
            self._n_consecutive_outliers = 0
            self._n_accepted = 1
            return EKFUpdate(t, UpdateStatus.REINITIALIZED, d2, nu_sel)
        self._score -= 0.5 * (nu**2 / S + np.log(S))
        self._measurement_update(nu, S, r)
        self._sel = np.argmax(self._score, axis=0)
        self._n_consecutive_outliers = 0
        self._n_accepted += 1
        return EKFUpdate(t, UpdateStatus.ACCEPTED, d2, nu_sel)

    # ------------------------------------------------------------------ outputs
    def _require_initialized(self) -> None:
        if not self._initialized:
            raise RuntimeError("DeckEKF has no estimate yet: call update() with a finite measurement first")

    def predict_at(self, offsets: NDArray[np.float64], t0: float | None = None) -> list[DeckState]:
        """Closed-form prediction at :attr:`time` + ``offsets`` [s] (any non-negative offsets).

        ``t0``: if given, the returned states are stamped ``t0 + offsets - offsets[0]`` (the caller's clock;
        e.g. the control time when the last measurement is older).
        """
        self._require_initialized()
        out = self._states_at(np.asarray(offsets, dtype=float))
        if t0 is not None:
            base = float(offsets[0])
            out = [
                DeckState(t0 + float(o) - base, s.position, s.velocity, s.euler, s.euler_rate)
                for o, s in zip(offsets, out)
            ]
        return out

    def _states_at(self, offsets: NDArray[np.float64]) -> list[DeckState]:
        x = self._x[self._sel, _DOF]  # (6, 4)
        h = offsets[None, :]  # (1, M)
        y, yd, *_ = _oscillator(x[:, _IDX_Y, None], x[:, _IDX_YD, None], x[:, _IDX_W, None], h)
        q = x[:, _IDX_C, None] + y  # (6, M)
        q[_ANGLE] = wrap_angle(q[_ANGLE])
        return [
            DeckState(
                t=self._t + float(offsets[j]),
                position=q[_POSITION, j].copy(),
                velocity=yd[_POSITION, j].copy(),
                euler=q[_ANGLE, j].copy(),
                euler_rate=yd[_ANGLE, j].copy(),
            )
            for j in range(offsets.size)
        ]

    def estimate(self) -> DeckState:
        """Current filtered deck state (at :attr:`time`).

        Returns
        -------
        DeckState
            Euler angles wrapped to (-pi, pi].

        Raises
        ------
        RuntimeError
            Before the first finite measurement.
        """
        self._require_initialized()
        return self._states_at(np.zeros(1))[0]

    def predict(self, n_steps: int | None = None) -> list[DeckState]:
        """Closed-form prediction at t, t + dt, ..., t + n_steps dt (t = :attr:`time`, dt = :attr:`dt`).

        Parameters
        ----------
        n_steps : int, optional
            Number of steps (default :attr:`horizon`, ``mpc.N_max``).

        Returns
        -------
        list of DeckState
            Length ``n_steps + 1``; element 0 equals :meth:`estimate`. Velocities and Euler rates are the
            predicted oscillator rates; Euler angles are wrapped to (-pi, pi].

        Raises
        ------
        RuntimeError
            Before the first finite measurement.
        """
        self._require_initialized()
        n = self.horizon if n_steps is None else n_steps
        if isinstance(n, bool) or int(n) != n or n < 0:
            raise ValueError(f"n_steps: must be an integer >= 0, got {n_steps!r}")
        return self._states_at(self.dt * np.arange(int(n) + 1, dtype=float))
