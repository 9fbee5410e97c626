"""Tube design against certificates: RPI by LP, Monte Carlo, tightened sets, unbounded LP case, files."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rvhmpc.config import AxisConfig
from rvhmpc.errors import ConfigError, InfeasibleSetError
from rvhmpc.models import axis_model, disturbance_map, dlqr
from rvhmpc.sets import Polytope
from rvhmpc.tube import (
    BoxImage,
    UnboundedTubeError,
    certify_rpi,
    coordinate_plane_directions,
    design_axis_tube,
    ellipsoid_normals,
    invariant_ellipsoid,
    mrpi_outer,
    one_step_rpi,
)
from rvhmpc.tube.design import CERTIFICATE_MARGIN_TOLS, design_rpi_set


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_tube_is_certified_by_independent_lp(tubes, axis):
    t = tubes[axis]
    assert t.certificate.ok
    # Independent check: for each facet, max H_i A_cl e over E via the vertices of E, plus h_W.
    V = t.E.vertices()
    H, h = np.asarray(t.E.A), np.asarray(t.E.b)
    reach = np.max(V @ (H @ t.A_cl).T, axis=0) + np.max(t.W.vertices() @ H.T, axis=0)
    # Every facet has the design margin (docs of tube.design, step 5), far above certificate_tol = 1e-8.
    margin = (h - reach) / np.linalg.norm(H, axis=1)
    assert np.min(margin) >= 0.999 * CERTIFICATE_MARGIN_TOLS * 1e-8
    # The set A_cl E + W (Minkowski sum built from vertices) is inside E (containment by LP).
    assert t.E.contains((t.A_cl @ t.E) + t.W.polytope(), tol=1e-8)


@pytest.mark.parametrize("axis", ["x", "z"])
def test_monte_carlo_error_stays_in_tube(tubes, axis):
    """e+ = A_cl e + w stays in E for thousands of random e in E and w at the vertices of W."""
    t = tubes[axis]
    rng = np.random.default_rng(1)
    V = t.E.vertices()
    Wv = t.W.vertices()
    n_samples = 4000
    lam = rng.dirichlet(np.ones(len(V)) * 0.3, size=n_samples)
    e = lam @ V
    w = Wv[rng.integers(len(Wv), size=n_samples)]
    e_next = e @ t.A_cl.T + w
    slack = t.E.b[None, :] - e_next @ np.asarray(t.E.A).T
    assert np.min(slack) >= -1e-9
    # And along closed-loop trajectories from the vertices of E.
    x = V.copy()
    for _ in range(200):
        x = x @ t.A_cl.T + Wv[rng.integers(len(Wv), size=len(x))]
        assert np.min(t.E.b[None, :] - x @ np.asarray(t.E.A).T) >= -1e-9


def test_tightened_sets_are_the_pontryagin_differences(tubes):
    for t in tubes.values():
        X = Polytope.box(-t.x_max, t.x_max)
        XmE = X - t.E
        lo, hi = XmE.bounding_box()
        np.testing.assert_allclose(lo, t.z_lo, atol=1e-9)
        np.testing.assert_allclose(hi, t.z_hi, atol=1e-9)
        KE = t.K @ t.E
        klo, khi = KE.bounding_box()
        np.testing.assert_allclose(t.v_hi, t.u_max - khi, atol=1e-9)
        np.testing.assert_allclose(t.v_lo, -t.u_max - klo, atol=1e-9)
        # z in X - E and e in E keep x = z + e in X (positions clipped to a finite range).
        Z = Polytope.box(np.maximum(t.z_lo, -50.0), np.minimum(t.z_hi, 50.0))
        assert X.contains(Z + t.E, tol=1e-8)


def test_rpi_certificate_detects_a_non_invariant_set(tubes):
    t = tubes["z"]
    shrunk = Polytope(t.E.A, 0.8 * np.asarray(t.E.b))
    cert = certify_rpi(shrunk, t.A_cl, t.W.support, 1e-8)
    assert not cert.ok and cert.min_margin < 0


def test_plain_coordinate_directions_make_the_lp_unbounded(cfg):
    """The x axis couples (p, v, theta) strongly: coordinate-plane normals admit no RPI polytope."""
    ax = cfg.axes["x"]
    m = axis_model("x")
    d = m.discretize(cfg.mpc.dt)
    K, _ = dlqr(d.A, d.B, np.diag(ax.Q), np.diag(ax.R))
    A_cl = d.A + d.B @ K
    W = BoxImage(disturbance_map(m.A, cfg.mpc.dt, "zoh"), np.array(ax.w_max))
    H = coordinate_plane_directions(3, 16)
    with pytest.raises(UnboundedTubeError, match="unbounded"):
        one_step_rpi(A_cl, H, W.support(H))
    # The ellipsoid-shaped normals of the same count give a bounded, certified tube.
    P = invariant_ellipsoid(A_cl, W.vertices()).P
    H2 = ellipsoid_normals(P, 16)
    res = one_step_rpi(A_cl, H2, W.support(H2))
    assert certify_rpi(Polytope(H2, res.h * (1 + 1e-6)), A_cl, W.support, 1e-8).ok


def test_invariant_ellipsoid_is_invariant(tubes):
    t = tubes["x"]
    P = t.ellipsoid_P
    rng = np.random.default_rng(2)
    L = np.linalg.cholesky(np.linalg.inv(P))
    u = rng.normal(size=(2000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    e = u @ L.T  # boundary of S(P)
    for w in t.W.vertices():
        en = e @ t.A_cl.T + w
        assert np.max(np.einsum("ij,jk,ik->i", en, P, en)) <= 1 + 1e-4


def test_mrpi_outer_approximation_is_inside_tube_and_exact_for_scalar():
    # Scalar x+ = a x + w, |w| <= 1: F_inf = [-1/(1-a), 1/(1-a)].
    W = BoxImage(np.eye(1), np.array([1.0]))
    out = mrpi_outer(np.array([[0.5]]), W, np.array([[1.0], [-1.0]]), 1e-6)
    np.testing.assert_allclose(out.h, [2.0, 2.0], rtol=1e-5)
    assert np.all(out.h >= 2.0 - 1e-12)  # an outer approximation


def test_mrpi_ratio_reported(tubes):
    for t in tubes.values():
        assert t.mrpi is not None
        assert 0.999 <= t.mrpi_ratio() < 10  # E is RPI, so it contains the mRPI set


def test_empty_tightened_set_names_axis_and_bound(cfg):
    ax = dataclasses.replace(cfg.axes["x"], x_max=(np.inf, 0.1, 0.6))
    with pytest.raises(InfeasibleSetError, match=r"axes\.x\.x_max\[1\] \(v_x\)"):
        design_axis_tube("x", ax, cfg.mpc, cfg.tube)
    ax = dataclasses.replace(cfg.axes["z"], u_max=(0.05,))
    with pytest.raises(InfeasibleSetError, match=r"axes\.z\.u_max\[0\]"):
        design_axis_tube("z", ax, cfg.mpc, cfg.tube)


def test_zero_disturbance_gives_point_tube(cfg):
    ax = AxisConfig(Q=(30.0, 10.0), R=(2.0,), x_max=(np.inf, 2.5), u_max=(3.5,), w_max=(0.0, 0.0))
    t = design_axis_tube("z", ax, cfg.mpc, cfg.tube)
    np.testing.assert_allclose(t.E.bounding_box()[1], 0.0, atol=1e-12)
    np.testing.assert_allclose(t.z_hi, [np.inf, 2.5])


def test_unstable_closed_loop_is_rejected():
    W = BoxImage(np.eye(2), np.array([0.1, 0.1]))
    with pytest.raises(ValueError, match="Schur"):
        invariant_ellipsoid(np.array([[1.1, 0], [0, 0.5]]), W.vertices())


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_certificate_margin_is_the_designed_one(tubes, cfg, axis):
    """At the one-step LP's fixed point, facet i's margin is (1 + eps) mu + eps h_W(H_i) (unit H_i).

    With the old relative inflation alone (mu = 0) this was eps h_W(H_i) ~ 2e-11, below the 1e-8
    tolerance; now it is mu = 100 tol = 1e-6 on every facet, and the tube grows by < 0.1 %.
    """
    t = tubes[axis]
    eps, mu = cfg.tube.rpi_inflation, CERTIFICATE_MARGIN_TOLS * cfg.tube.certificate_tol
    H = np.asarray(t.E.A)
    Hn = H / np.linalg.norm(H, axis=1, keepdims=True)
    predicted = (1 + eps) * mu + eps * t.W.support(Hn)
    np.testing.assert_allclose(t.certificate.margins, predicted, rtol=0, atol=1e-12)
    assert t.certificate.min_margin >= 50 * cfg.tube.certificate_tol
    # The same normals without the design margin: the tube it replaces.
    res = one_step_rpi(t.A_cl, H, t.W.support(H))
    old = Polytope(H, (1 + eps) * res.h)
    assert certify_rpi(old, t.A_cl, t.W.support, 1e-8).min_margin < cfg.tube.certificate_tol
    lo, hi = old.bounding_box()
    new_lo, new_hi = t.E_bounds()
    assert np.all(new_hi >= hi) and np.all(new_lo <= lo)
    np.testing.assert_allclose(new_hi, hi, rtol=1e-3)


def test_point_tube_is_exactly_invariant(cfg):
    W = BoxImage(np.eye(2), np.zeros(2))
    rpi = design_rpi_set(np.array([[0.5, 0.1], [0.0, 0.4]]), W, cfg.tube)
    assert rpi.design_margin == 0.0 and rpi.certificate.min_margin == 0.0


def test_lqr_weights_that_do_not_stabilise_name_the_field(cfg):
    # the config refuses them at load time, naming the field and why ...
    with pytest.raises(ConfigError, match=r"Q: every weight must be > 0"):
        dataclasses.replace(cfg.axes["x"], Q=(0.0, 0.0, 0.0))
    # ... and the design refuses weights that slip past it (an AxisConfig built around the validation)
    ax = dataclasses.replace(cfg.axes["x"])
    object.__setattr__(ax, "Q", (0.0, 0.0, 0.0))
    with pytest.raises(ConfigError, match=r"axes\.x\.Q"):
        design_axis_tube("x", ax, cfg.mpc, cfg.tube)
