"""Offline tube design of Sec. IV-B, per axis of the decoupled UAV model.

The algorithm, for one axis with discrete model (A, B) and box disturbance bound:

1. K = discrete LQR gain with (Q_i, R_i) (Sec. V) with ``tube.gain = "lqr"``, or with
   ``tube.gain = "min-tube"`` the gain of the LMI of :mod:`rvhmpc.tube.gain` that minimises the tube's
   position extent with K E inside ``tube.input_share`` of U; A_cl = A + B K (Schur).
2. W_d = G Box(w_max) with G from the configured disturbance model (:mod:`rvhmpc.tube.disturbance`) and
   w_max from ``axes.<axis>.w_max`` x ``tube.disturbance_scale``, or given (a W from data,
   :mod:`rvhmpc.experiments.wdata`; the tube file then carries it). Steps 1-2 are :func:`axis_problem`
   (and :func:`tube_gain` for the min-tube gain), which the tube-file loader uses too.
3. Invariant ellipsoid S(P) of e+ = A_cl e + w from an LMI (:mod:`rvhmpc.tube.ellipsoid`).
4. Facet normals H of supporting hyperplanes of S(P), sampled by rotations in each coordinate plane
   (:mod:`rvhmpc.tube.normals`).
5. Offsets h from Trodden's one-step LP (:mod:`rvhmpc.tube.rpi`) for the disturbance support grown by a
   design margin mu = ``CERTIFICATE_MARGIN_TOLS`` x ``tube.certificate_tol`` on every unit normal,
   h_W(H_i) + mu ||H_i||, then scaled by (1 + rpi_inflation). At the LP's fixed point every facet then
   has the certificate margin (1 + rpi_inflation) mu + rpi_inflation h_W(H_i) >= mu: E is RPI for
   W_d plus a ball of radius mu, so the certificate below holds with room, not at rounding level.
6. Certificate: A_cl E + W_d subset of E facet by facet (:mod:`rvhmpc.tube.certificate`); a tube
   that fails is never returned, and a measured margin below mu / 2 is logged as a warning.
7. Tightened sets X - E and U - K E (eq. 7d-e) from the box bounds; empty sets raise
   :class:`InfeasibleSetError` naming the axis and the bound.
8. For comparison, the Rakovic et al. (2005) outer approximation of the minimal RPI set in the same
   directions H, and the size of E relative to it.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import AxisConfig, Config, MPCConfig, TubeConfig
from rvhmpc.errors import ConfigError, InfeasibleSetError, TubeCertificateError
from rvhmpc.models import STATE_NAMES, axis_model, disturbance_map, dlqr
from rvhmpc.sets import Polytope
from rvhmpc.tube.certificate import RPICertificate, certify_rpi
from rvhmpc.tube.disturbance import BoxImage
from rvhmpc.tube.ellipsoid import invariant_ellipsoid
from rvhmpc.tube.gain import SHARE_ITERATIONS, min_tube_gain
from rvhmpc.tube.mrpi import MRPIOuter, mrpi_outer
from rvhmpc.tube.normals import ellipsoid_normals
from rvhmpc.tube.rpi import one_step_rpi

__all__ = [
    "CERTIFICATE_MARGIN_TOLS",
    "AxisProblem",
    "AxisTube",
    "RPISet",
    "axis_problem",
    "design_axis_tube",
    "design_rpi_set",
    "design_tubes",
    "tighten",
    "tube_gain",
]

log = logging.getLogger(__name__)

#: Design margin of the RPI certificate, in units of ``tube.certificate_tol`` (step 5 of the module
#: docstring): 100 x 1e-8 = 1e-6 on unit normals with the default config, which grows E by ~2e-5 m.
CERTIFICATE_MARGIN_TOLS = 100.0


@dataclass(frozen=True)
class AxisTube:
    """A certified tube for one axis, with everything the online problem needs.

    Attributes
    ----------
    axis : str
    A, B : (n, n), (n, m) ndarray
        Discrete model (ZOH at ``dt``).
    K : (m, n) ndarray
        Tube feedback, u = v + K (x - z) (``gain``).
    Q, R : (n, n), (m, m) ndarray
    W : BoxImage
        Discrete disturbance set W_d.
    E : Polytope
        Tube cross-section {e : H e <= h}.
    x_max, u_max : (n,), (m,) ndarray
        Original symmetric box bounds X, U.
    z_lo, z_hi : (n,) ndarray
        X - E.
    v_lo, v_hi : (m,) ndarray
        U - K E.
    certificate : RPICertificate
    lp_time : float  [s]
    mrpi : MRPIOuter or None
    ellipsoid_P : (n, n) ndarray or None
    dt : float  [s]
    gain : {"lqr", "min-tube"}
        How K was chosen (``tube.gain``).
    input_share : float or None
        With the min-tube gain, the share of U that K E is kept within (``tube.input_share``).
    w_source : {"config", "data"}
        Where W's w_max came from: the configuration, or residual data (carried by the tube file).
    """

    axis: str
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    K: NDArray[np.float64]
    Q: NDArray[np.float64]
    R: NDArray[np.float64]
    W: BoxImage
    E: Polytope
    x_max: NDArray[np.float64]
    u_max: NDArray[np.float64]
    z_lo: NDArray[np.float64]
    z_hi: NDArray[np.float64]
    v_lo: NDArray[np.float64]
    v_hi: NDArray[np.float64]
    certificate: RPICertificate
    lp_time: float
    mrpi: MRPIOuter | None
    ellipsoid_P: NDArray[np.float64] | None
    dt: float
    gain: str = "lqr"
    input_share: float | None = None
    w_source: str = "config"

    @property
    def A_cl(self) -> NDArray[np.float64]:
        return self.A + self.B @ self.K

    @property
    def n(self) -> int:
        return self.A.shape[0]

    def E_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Bounding box (lo, hi) of E."""
        return self.E.bounding_box()

    def KE_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Interval K E, (lo, hi) of shape (m,)."""
        hi = np.atleast_1d(self.E.support(self.K))
        lo = -np.atleast_1d(self.E.support(-self.K))
        return lo, hi

    def mrpi_ratio(self) -> float:
        """Mean over facets of h_E / h_mRPI-outer in the same directions (>= ~1; 1 = as tight)."""
        if self.mrpi is None:
            return float("nan")
        H, h = self.E.A, self.E.b
        scale = np.linalg.norm(H, axis=1)
        ratio = (h / scale) / np.maximum(self.mrpi.h, 1e-300)
        return float(np.mean(ratio))


def tighten(
    E: Polytope, K: NDArray[np.float64], x_max: NDArray[np.float64], u_max: NDArray[np.float64], axis: str
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """X - E and U - K E for symmetric boxes X = {|x| <= x_max}, U = {|u| <= u_max} (eq. 7d-e).

    Returns
    -------
    z_lo, z_hi, v_lo, v_hi : ndarray

    Raises
    ------
    InfeasibleSetError
        Naming the axis and the state or input bound that is too tight for the tube.
    """
    n = E.dim
    e_lo, e_hi = E.bounding_box()
    z_hi = x_max - e_hi
    z_lo = -x_max - e_lo
    names = STATE_NAMES.get(axis, tuple(f"x{i}" for i in range(n)))
    for i in range(n):
        if z_lo[i] > z_hi[i]:
            raise InfeasibleSetError(
                f"axes.{axis}.x_max[{i}] ({names[i]}): X - E is empty; the bound {x_max[i]:.4g} is "
                f"smaller than the tube's extent [{e_lo[i]:.4g}, {e_hi[i]:.4g}]; raise the bound or "
                f"shrink the disturbance set"
            )
    ke_hi = np.atleast_1d(E.support(K))
    ke_lo = -np.atleast_1d(E.support(-K))
    v_hi = u_max - ke_hi
    v_lo = -u_max - ke_lo
    for i in range(len(u_max)):
        if v_lo[i] > v_hi[i]:
            raise InfeasibleSetError(
                f"axes.{axis}.u_max[{i}]: U - K E is empty; the input bound {u_max[i]:.4g} is smaller "
                f"than the tube feedback's range [{ke_lo[i]:.4g}, {ke_hi[i]:.4g}]; raise the bound or "
                f"shrink the disturbance set"
            )
    return z_lo, z_hi, v_lo, v_hi


@dataclass(frozen=True)
class RPISet:
    """A certified RPI set of e+ = A_cl e + w (steps 3-6 of the module docstring).

    Attributes
    ----------
    E : Polytope
    ellipsoid_P : (n, n) ndarray or None
        None for the point tube of an undisturbed axis.
    lp_time : float  [s]
    certificate : RPICertificate
    design_margin : float
        The margin mu the offsets were designed for (0 for the point tube, which is exactly invariant).
    """

    E: Polytope
    ellipsoid_P: NDArray[np.float64] | None
    lp_time: float
    certificate: RPICertificate
    design_margin: float


def design_rpi_set(A_cl: NDArray[np.float64], W: BoxImage, tube: TubeConfig, name: str = "tube") -> RPISet:
    """Steps 3-6: invariant ellipsoid, its facet normals, Trodden's one-step LP, the certificate.

    Parameters
    ----------
    A_cl : (n, n) ndarray
        Schur-stable A + BK.
    W : BoxImage
        Discrete disturbance set.
    tube : TubeConfig
        ``n_rotations``, ``rpi_inflation`` and ``certificate_tol`` (which also sets the design margin
        mu = ``CERTIFICATE_MARGIN_TOLS`` x ``certificate_tol``).
    name : str
        Used in the error message.

    Raises
    ------
    TubeCertificateError
        When the certificate fails (the set is not returned).
    """
    n = A_cl.shape[0]
    if np.max(W.w_max) == 0.0:
        # No disturbance: the tube collapses to the origin, E = {0}, exactly invariant (margin 0).
        E = Polytope(np.vstack([np.eye(n), -np.eye(n)]), np.zeros(2 * n))
        P = None
        lp_time = 0.0
        mu = 0.0
    else:
        P = invariant_ellipsoid(A_cl, W.vertices()).P
        H = ellipsoid_normals(P, tube.n_rotations)
        mu = CERTIFICATE_MARGIN_TOLS * tube.certificate_tol
        res = one_step_rpi(A_cl, H, np.asarray(W.support(H)) + mu * np.linalg.norm(H, axis=1))
        lp_time = res.lp_time
        E = Polytope(H, (1.0 + tube.rpi_inflation) * res.h)
    cert = certify_rpi(E, A_cl, W.support, tube.certificate_tol)
    if not cert.ok:
        raise TubeCertificateError(
            f"{name}: tube failed its RPI certificate (min margin {cert.min_margin:.3e} < "
            f"-{tube.certificate_tol:.1e})"
        )
    if cert.min_margin < 0.5 * mu:
        log.warning("%s: certificate margin %.3e below the design margin %.1e", name, cert.min_margin, mu)
    return RPISet(E, P, lp_time, cert, mu)


@dataclass(frozen=True)
class AxisProblem:
    """What the configuration fixes about one axis before any tube (steps 1-2 of the module docstring).

    Attributes
    ----------
    axis : str
    A, B : (n, n), (n, m) ndarray
        Discrete model of eq. (11), ZOH at ``dt``.
    K : (m, n) ndarray
        Discrete LQR gain of (Q, R), u = K x.
    Q, R : (n, n), (m, m) ndarray
        diag(axes.<axis>.Q), diag(axes.<axis>.R).
    W : BoxImage
        Discrete disturbance set, G Box(tube.disturbance_scale * axes.<axis>.w_max).
    x_max, u_max : (n,), (m,) ndarray
        Symmetric box bounds (inf = unbounded).
    dt : float  [s]
    w_source : {"config", "data"}
        "data" when w_max was given to :func:`axis_problem` instead of read from the config.
    """

    axis: str
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    K: NDArray[np.float64]
    Q: NDArray[np.float64]
    R: NDArray[np.float64]
    W: BoxImage
    x_max: NDArray[np.float64]
    u_max: NDArray[np.float64]
    dt: float
    w_source: str = "config"

    @property
    def A_cl(self) -> NDArray[np.float64]:
        return self.A + self.B @ self.K


def axis_problem(
    axis: str, ax: AxisConfig, mpc: MPCConfig, tube: TubeConfig, w_max: NDArray[np.float64] | None = None
) -> AxisProblem:
    """Model, LQR gain, disturbance set and bounds of one axis from its config (steps 1-2).

    Parameters
    ----------
    axis : str
    ax : AxisConfig
    mpc : MPCConfig
    tube : TubeConfig
    w_max : (n,) ndarray, optional
        A disturbance bound from data (units of ``tube.disturbance_model``) replacing
        ``tube.disturbance_scale`` x ``axes.<axis>.w_max``.

    Raises
    ------
    ConfigError
        When the LQR weights ``axes.<axis>.Q`` / ``R`` do not give a stabilising gain.
    """
    model = axis_model(axis)
    d = model.discretize(mpc.dt)
    Q = np.diag(np.asarray(ax.Q, float))
    R = np.diag(np.asarray(ax.R, float))
    try:
        K, _ = dlqr(d.A, d.B, Q, R)
    except ValueError as exc:
        raise ConfigError(
            f"axes.{axis}.Q / axes.{axis}.R: no stabilising LQR gain from these weights ({exc}); "
            f"give every state of the axis a positive weight in Q"
        ) from None
    G = disturbance_map(model.A, mpc.dt, tube.disturbance_model)
    source = "config" if w_max is None else "data"
    w = tube.disturbance_scale * np.asarray(ax.w_max, float) if w_max is None else np.asarray(w_max, float)
    W = BoxImage(G, w)
    x_max = np.asarray(ax.x_max, float)
    u_max = np.asarray(ax.u_max, float)
    return AxisProblem(axis, d.A, d.B, K, Q, R, W, x_max, u_max, mpc.dt, source)


def ke_extent(E: Polytope, K: NDArray[np.float64]) -> NDArray[np.float64]:
    """max_{e in E} |K_i e| per input, shape (m,)."""
    return np.maximum(np.atleast_1d(E.support(K)), np.atleast_1d(E.support(-K)))


def tube_gain(pb: AxisProblem, tube: TubeConfig) -> tuple[NDArray[np.float64], RPISet]:
    """The tube gain of ``tube.gain`` and its certified RPI set (steps 1 and 3-6).

    "lqr": ``pb.K``. "min-tube": the LMI of :mod:`rvhmpc.tube.gain`, re-solved with a smaller input
    bound until the final E keeps max |K E| <= ``tube.input_share`` x u_max (E is the LP's polytope,
    not the LMI's ellipsoid). An undisturbed axis (W = {0}) keeps the LQR gain: its tube is a point.

    Raises
    ------
    InfeasibleSetError
        When the min-tube LMI is infeasible or the share cannot be met.
    TubeCertificateError
        When a certificate fails.
    """
    name = f"axis {pb.axis}"
    if tube.gain == "lqr" or np.max(pb.W.w_max) == 0.0:
        return pb.K, design_rpi_set(pb.A_cl, pb.W, tube, name=name)
    target = tube.input_share * pb.u_max
    c = target.copy()
    for _ in range(SHARE_ITERATIONS):
        try:
            K = min_tube_gain(pb.A, pb.B, pb.W.vertices(), c).K
        except RuntimeError as exc:
            raise InfeasibleSetError(f"tube.input_share ({name}): {exc}") from None
        rpi = design_rpi_set(pb.A + pb.B @ K, pb.W, tube, name=name)
        ke = ke_extent(rpi.E, K)
        if np.all(ke <= target):
            return K, rpi
        c = c * 0.99 * float(np.min(target / ke))
    raise InfeasibleSetError(
        f"tube.input_share ({name}): K E stays above {tube.input_share:g} of axes.{pb.axis}.u_max after "
        f"{SHARE_ITERATIONS} re-solves (last {ke.tolist()} > {target.tolist()}); raise the share"
    )


def design_axis_tube(
    axis: str, ax: AxisConfig, mpc: MPCConfig, tube: TubeConfig, w_max: NDArray[np.float64] | None = None
) -> AxisTube:
    """Design and certify the tube of one axis (steps 1-8 of the module docstring).

    ``w_max`` (optional): a disturbance bound from data replacing the config's (:func:`axis_problem`).

    Raises
    ------
    ConfigError
        When ``axes.<axis>.Q`` / ``R`` give no stabilising LQR gain.
    InfeasibleSetError
        When X - E or U - K E is empty.
    TubeCertificateError
        When the certificate fails (never expected; the tube is not returned).
    UnboundedTubeError
        When the one-step LP is unbounded for the normals.
    """
    pb = axis_problem(axis, ax, mpc, tube, w_max)
    K, rpi = tube_gain(pb, tube)
    A_cl = pb.A + pb.B @ K
    E = rpi.E
    z_lo, z_hi, v_lo, v_hi = tighten(E, K, pb.x_max, pb.u_max, axis)
    mrpi = mrpi_outer(
        A_cl, pb.W, np.asarray(E.A) / np.linalg.norm(E.A, axis=1, keepdims=True), tube.mrpi_epsilon
    )
    return AxisTube(
        axis=axis,
        A=pb.A,
        B=pb.B,
        K=K,
        Q=pb.Q,
        R=pb.R,
        W=pb.W,
        E=E,
        x_max=pb.x_max,
        u_max=pb.u_max,
        z_lo=z_lo,
        z_hi=z_hi,
        v_lo=v_lo,
        v_hi=v_hi,
        certificate=rpi.certificate,
        lp_time=rpi.lp_time,
        mrpi=mrpi,
        ellipsoid_P=rpi.ellipsoid_P,
        dt=pb.dt,
        gain=tube.gain,
        input_share=tube.input_share if tube.gain == "min-tube" else None,
        w_source=pb.w_source,
    )


def design_tubes(
    cfg: Config, w_max: Mapping[str, NDArray[np.float64]] | None = None
) -> Mapping[str, AxisTube]:
    """Tubes of the three UAV axes, in the order x, y, z (``w_max``: per axis, a W from data)."""
    out = {}
    for axis in ("x", "y", "z"):
        t0 = time.perf_counter()
        w = None if w_max is None else w_max[axis]
        out[axis] = design_axis_tube(axis, cfg.axes[axis], cfg.mpc, cfg.tube, w)
        log.info("tube %s: %d facets in %.2f s", axis, out[axis].E.n_constraints, time.perf_counter() - t0)
    return out
