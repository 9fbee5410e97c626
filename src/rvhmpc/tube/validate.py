"""One axis of a tube file, checked against the running configuration: nothing is taken on trust.

The file's E (the expensive part of the design: LMI, normals, one-step LP) is the only thing it
contributes. Everything else the controller uses is re-derived from the *running* configuration and the
file's copy must agree with it:

1. shapes: A (n, n), B (n, m), K (m, n), Q (n, n), R (m, m), W.G (n, n), E.H (p, n), E.h (p,), ...,
   with n and m those of the running config's axis;
2. the model: A + B K Schur; dt = mpc.dt; A, B = the ZOH model of eq. (11); Q, R = diag(axes.<a>.Q/R);
   K = their LQR gain (``gain.kind = "lqr"``) or, for ``"min-tube"``, the file's K, which must keep
   max |K E| within the file's ``gain.input_share`` of u_max (checked by LP); W's G from
   tube.disturbance_model, its w_max from tube.disturbance_scale and axes.<a>.w_max
   (``W.source = "config"``) or the file's (``"data"``: a W from data travels with its tube, so that
   ``rvhmpc land --tube FILE`` flies it with the running config); X, U from axes.<a>.x_max / u_max;
3. E: no zero row, contains the origin, bounded, and passes the RPI certificate
   max_{e in E} H_i (A + B K) e + h_W(H_i) <= h_i + tol for every facet i, with tol =
   tube.certificate_tol of the running config (the file's own ``certificate.tol`` is provenance only);
4. the file's derived copies: W's H-representation, E's bounding box, X - E and U - K E (eq. 7d-e),
   the certificate's minimum margin and the mRPI outer approximation are recomputed and compared.

Copies re-derived by LPs agree to ``tube.certificate_tol``; model data to :data:`MODEL_RTOL`.

Proposition 1 needs only a stabilising K, a W the plant's residuals respect and an E certified RPI for
(A + B K, W) with the tightened sets derived from them: a file's own K or W changes *which* guarantee
holds (the report prints both), never whether it holds.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.config.design import TUBE_GAINS
from rvhmpc.errors import InfeasibleSetError
from rvhmpc.sets import Polytope
from rvhmpc.tube.certificate import RPICertificate, certify_rpi
from rvhmpc.tube.design import AxisProblem, AxisTube, axis_problem, ke_extent, tighten
from rvhmpc.tube.fields import Where
from rvhmpc.tube.mrpi import MRPIOuter, mrpi_outer

__all__ = ["AXIS_KEYS", "MODEL_ATOL", "MODEL_RTOL", "read_axis"]

#: Relative / absolute agreement of the file's model data (A, B, K, Q, R, W, bounds) with the running
#: config's: a file written on another machine differs only by rounding (~1e-15).
MODEL_RTOL = 1e-9
MODEL_ATOL = 1e-12

#: Keys of one axis in a tube file, and of its sub-objects.
AXIS_KEYS = {
    "dt", "A", "B", "K", "Q", "R", "W", "E", "E_box", "X", "U", "X_minus_E", "U_minus_KE",
    "certificate", "lp_time_s", "ellipsoid_P", "mrpi_outer", "gain",
}  # fmt: skip
#: Values of ``W.source``.
W_SOURCES = ("config", "data")
_SUB_KEYS = {
    "W": {"G", "w_max", "H", "h", "source"},
    "gain": {"kind", "input_share"},
    "E": {"H", "h"},
    "E_box": {"lo", "hi"},
    "X": {"x_max"},
    "U": {"u_max"},
    "X_minus_E": {"lo", "hi"},
    "U_minus_KE": {"lo", "hi"},
    "certificate": {"condition", "tol", "min_margin"},
}
_MRPI_KEYS = {"D", "h", "s", "alpha"}


def _parse(d: Any, w: Where, n: int, m: int) -> dict[str, Any]:
    """Every field of one axis with its type and shape checked (step 1); sub-objects flattened."""
    top = w.table(d, None, AXIS_KEYS)
    sub = {k: w.table(top[k], k, keys) for k, keys in _SUB_KEYS.items()}
    E_H = w.array(sub["E"]["H"], "E.H", (None, n))
    p = E_H.shape[0]
    inf_ok = {"X.x_max", "U.u_max", "X_minus_E.lo", "X_minus_E.hi", "U_minus_KE.lo", "U_minus_KE.hi"}
    shapes = {
        "A": (n, n), "B": (n, m), "K": (m, n), "Q": (n, n), "R": (m, m),
        "W.G": (n, n), "W.w_max": (n,), "W.H": (2 * n, n), "W.h": (2 * n,), "E.h": (p,),
        "E_box.lo": (n,), "E_box.hi": (n,), "X.x_max": (n,), "U.u_max": (m,),
        "X_minus_E.lo": (n,), "X_minus_E.hi": (n,), "U_minus_KE.lo": (m,), "U_minus_KE.hi": (m,),
    }  # fmt: skip
    out: dict[str, Any] = {"E.H": E_H}
    for f, shape in shapes.items():
        head, _, tail = f.partition(".")
        value = sub[head][tail] if tail else top[head]
        out[f] = w.array(value, f, shape, allow_inf=f in inf_ok)
    out["dt"] = w.number(top["dt"], "dt")
    out["lp_time_s"] = w.number(top["lp_time_s"], "lp_time_s", low=0.0)
    out["certificate.min_margin"] = w.number(sub["certificate"]["min_margin"], "certificate.min_margin")
    w.number(sub["certificate"]["tol"], "certificate.tol", low=0.0)  # provenance: never used
    w.text(sub["certificate"]["condition"], "certificate.condition")
    out["ellipsoid_P"] = None if top["ellipsoid_P"] is None else _ellipsoid(top["ellipsoid_P"], w, n)
    out["mrpi_outer"] = None if top["mrpi_outer"] is None else _mrpi(top["mrpi_outer"], w, n)
    out["W.source"] = _choice(sub["W"]["source"], "W.source", W_SOURCES, w)
    out["gain.kind"] = _choice(sub["gain"]["kind"], "gain.kind", TUBE_GAINS, w)
    share = sub["gain"]["input_share"]
    if out["gain.kind"] == "lqr":
        if share is not None:
            raise w.error("gain.input_share", "must be null with the LQR gain")
        out["gain.input_share"] = None
    else:
        out["gain.input_share"] = w.number(share, "gain.input_share", low=0.0)
        if not 0.0 < out["gain.input_share"] < 1.0:
            raise w.error("gain.input_share", f"must be in (0, 1), got {out['gain.input_share']:g}")
    if out["W.source"] == "data" and np.any(out["W.w_max"] < 0):
        raise w.error("W.w_max", "a bound from data must be >= 0 in every component")
    return out


def _choice(value: Any, field: str, choices: tuple[str, ...], w: Where) -> str:
    text = w.text(value, field)
    if text not in choices:
        raise w.error(field, f"must be one of {list(choices)}, got {text!r}")
    return text


def _ellipsoid(value: Any, w: Where, n: int) -> NDArray[np.float64]:
    """The invariant ellipsoid's P (informational: it is not used online, so checked for form only)."""
    P = w.array(value, "ellipsoid_P", (n, n))
    if not np.allclose(P, P.T, rtol=1e-9, atol=0.0):
        raise w.error("ellipsoid_P", "not symmetric")
    try:
        lam = float(np.min(np.linalg.eigvalsh(0.5 * (P + P.T))))
    except np.linalg.LinAlgError:
        lam = -np.inf
    if not lam > 0:
        raise w.error("ellipsoid_P", "not positive definite")
    return P


def _mrpi(value: Any, w: Where, n: int) -> dict[str, Any]:
    t = w.table(value, "mrpi_outer", _MRPI_KEYS)
    D = w.array(t["D"], "mrpi_outer.D", (None, n))
    return {
        "D": D,
        "h": w.array(t["h"], "mrpi_outer.h", (D.shape[0],)),
        "s": w.integer(t["s"], "mrpi_outer.s"),
        "alpha": w.number(t["alpha"], "mrpi_outer.alpha", low=0.0),
    }


def _check_model(f: Mapping[str, Any], pb: AxisProblem, w: Where, cfg: Config) -> None:
    """Step 2: A + BK Schur, and the model, weights, gain, W and bounds are the running config's."""
    try:
        rho = float(np.max(np.abs(np.linalg.eigvals(f["A"] + f["B"] @ f["K"]))))
    except np.linalg.LinAlgError:
        rho = np.inf
    if not rho < 1.0:
        raise w.error("K", f"A + B K is not Schur stable (spectral radius {rho:.6g} >= 1)")
    a = pb.axis
    lqr_gain = f["gain.kind"] == "lqr"
    if not np.isclose(f["dt"], pb.dt, rtol=MODEL_RTOL, atol=0.0):
        raise w.error("dt", f"is {f['dt']:g} s in the file but the running config has mpc.dt = {pb.dt:g} s")
    model = f"the ZOH model of eq. (11) at mpc.dt = {pb.dt:g} s"
    lqr = f"the LQR gain of the running config's axes.{a}.Q and axes.{a}.R"
    wsrc = (
        f"the running config (tube.disturbance_model = {cfg.tube.disturbance_model!r}, "
        f"tube.disturbance_scale = {cfg.tube.disturbance_scale:g}, axes.{a}.w_max, mpc.dt)"
    )
    pairs = [
        ("A", pb.A, model), ("B", pb.B, model), ("Q", pb.Q, f"diag(axes.{a}.Q) of the running config"),
        ("R", pb.R, f"diag(axes.{a}.R) of the running config"), *([("K", pb.K, lqr)] if lqr_gain else []),
        ("W.G", pb.W.G, wsrc), ("W.w_max", pb.W.w_max, wsrc),
        ("X.x_max", pb.x_max, f"axes.{a}.x_max of the running config"),
        ("U.u_max", pb.u_max, f"axes.{a}.u_max of the running config"),
    ]  # fmt: skip
    for field, want, src in pairs:
        w.agree(field, f[field], want, src, MODEL_RTOL, MODEL_ATOL)


def _certify(f: Mapping[str, Any], pb: AxisProblem, w: Where, tol: float) -> tuple[Polytope, RPICertificate]:
    """Step 3: E is a bounded polytope around the origin and passes the RPI certificate with ``tol``."""
    H, h = f["E.H"], f["E.h"]
    norms = np.linalg.norm(H, axis=1)
    if np.any(norms == 0):
        raise w.error("E.H", f"row {int(np.argmin(norms))} is zero (no half-space)")
    bad = np.flatnonzero(h < -tol * norms)
    if bad.size:
        raise w.error("E.h", f"E does not contain the origin (h[{bad[0]}] = {h[bad[0]]:.6g} < 0); "
                      "an RPI set of a stable error system always does")  # fmt: skip
    E = Polytope(H, h)
    try:
        lo, hi = E.bounding_box()
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise w.error("E", "E is unbounded")
        cert = certify_rpi(E, pb.A_cl, pb.W.support, tol)
    except RuntimeError as exc:  # HiGHS gave up on the file's numbers
        raise w.error("E", f"the LPs on E failed ({exc})") from None
    if not cert.ok:
        i = int(np.argmin(cert.margins))
        raise w.error("E.h", f"E fails the RPI certificate (A + B K) E + W in E of the running config: "
                      f"facet {i} is short by {-cert.margins[i]:.3e} > "
                      f"tube.certificate_tol = {tol:.1e}")  # fmt: skip
    return E, cert


def read_axis(d: Any, axis: str, cfg: Config, w: Where) -> AxisTube:
    """Check one axis of a tube file against ``cfg`` (steps 1-4 of the module docstring).

    Parameters
    ----------
    d : object
        The parsed JSON of ``axes.<axis>``.
    axis : {"x", "y", "z"}
    cfg : Config
        The running configuration.
    w : Where
        Names the file and the axis in every error.

    Returns
    -------
    AxisTube
        The file's E with everything else from ``cfg`` (and the file's informational ``lp_time`` and
        ``ellipsoid_P``).

    Raises
    ------
    TubeFileError
        Naming the file, the axis and the field.
    """
    tol = cfg.tube.certificate_tol
    pb = axis_problem(axis, cfg.axes[axis], cfg.mpc, cfg.tube)
    f = _parse(d, w, pb.A.shape[0], pb.B.shape[1])
    if f["W.source"] == "data":
        pb = axis_problem(axis, cfg.axes[axis], cfg.mpc, cfg.tube, w_max=f["W.w_max"])
    _check_model(f, pb, w, cfg)
    if f["gain.kind"] == "min-tube":  # the file's own gain (Schur-checked above)
        pb = dataclasses.replace(pb, K=f["K"])
    E, cert = _certify(f, pb, w, tol)
    _check_share(f, pb, E, w, tol)
    try:
        z_lo, z_hi, v_lo, v_hi = tighten(E, pb.K, pb.x_max, pb.u_max, axis)
    except InfeasibleSetError as exc:
        raise w.error("E", f"the running config's bounds leave no room for this tube ({exc})") from None
    Wp = pb.W.polytope()
    lo, hi = E.bounding_box()
    lp = "the file's E (recomputed)"
    for field, want, src, atol in [
        ("W.H", Wp.A, "the running config's W", MODEL_ATOL),
        ("W.h", Wp.b, "the running config's W", MODEL_ATOL),
        ("E_box.lo", lo, lp, tol), ("E_box.hi", hi, lp, tol),
        ("X_minus_E.lo", z_lo, lp, tol), ("X_minus_E.hi", z_hi, lp, tol),
        ("U_minus_KE.lo", v_lo, lp, tol), ("U_minus_KE.hi", v_hi, lp, tol),
        ("certificate.min_margin", np.array(cert.min_margin), lp, tol),
    ]:  # fmt: skip
        w.agree(field, f[field], want, src, MODEL_RTOL, atol)
    mrpi = _check_mrpi(f, pb, E, w, cfg)
    return AxisTube(
        axis=axis, A=pb.A, B=pb.B, K=pb.K, Q=pb.Q, R=pb.R, W=pb.W, E=E, x_max=pb.x_max, u_max=pb.u_max,
        z_lo=z_lo, z_hi=z_hi, v_lo=v_lo, v_hi=v_hi, certificate=cert, lp_time=f["lp_time_s"], mrpi=mrpi,
        ellipsoid_P=f["ellipsoid_P"], dt=pb.dt, gain=f["gain.kind"], input_share=f["gain.input_share"],
        w_source=pb.w_source,
    )  # fmt: skip


def _check_share(f: Mapping[str, Any], pb: AxisProblem, E: Polytope, w: Where, tol: float) -> None:
    """A min-tube gain keeps max |K E| within its stated share of u_max (recomputed by LP)."""
    share = f["gain.input_share"]
    if share is None:
        return
    ke = ke_extent(E, pb.K)
    bound = share * pb.u_max
    if np.any(ke > bound + tol):
        i = int(np.argmax(ke - bound))
        raise w.error("gain.input_share", f"K E reaches {ke[i]:.6g} > {share:g} x u_max = {bound[i]:.6g}")


def _check_mrpi(f: Mapping[str, Any], pb: AxisProblem, E: Polytope, w: Where, cfg: Config) -> MRPIOuter:
    """Step 4 for the mRPI outer approximation: recomputed (closed form) and compared when present."""
    H = np.asarray(E.A)
    try:
        mrpi = mrpi_outer(pb.A_cl, pb.W, H / np.linalg.norm(H, axis=1, keepdims=True), cfg.tube.mrpi_epsilon)
    except RuntimeError as exc:
        raise w.error("mrpi_outer", str(exc)) from None
    got = f["mrpi_outer"]
    if got is not None:
        src = "A + B K, W and tube.mrpi_epsilon (recomputed)"
        w.agree("mrpi_outer.D", got["D"], mrpi.D, src, MODEL_RTOL, MODEL_ATOL)
        w.agree("mrpi_outer.h", got["h"], mrpi.h, src, MODEL_RTOL, MODEL_ATOL)
        w.agree("mrpi_outer.alpha", np.array(got["alpha"]), np.array(mrpi.alpha), src, MODEL_RTOL, MODEL_ATOL)
        if got["s"] != mrpi.s:
            raise w.error("mrpi_outer.s", f"is {got['s']} in the file but {mrpi.s} from {src}")
    return mrpi
