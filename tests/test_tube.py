"""Tube design against certificates: RPI by LP, Monte Carlo, tightened sets, unbounded LP case, files."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from rvhmpc.config import AxisConfig
from rvhmpc.errors import InfeasibleSetError, TubeCertificateError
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
    load_tubes,
    mrpi_outer,
    one_step_rpi,
    save_tubes,
    tubes_from_dict,
    tubes_to_dict,
)


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_tube_is_certified_by_independent_lp(tubes, axis):
    t = tubes[axis]
    assert t.certificate.ok
    # Independent check: for each facet, max H_i A_cl e over E via the vertices of E, plus h_W.
    V = t.E.vertices()
    H, h = np.asarray(t.E.A), np.asarray(t.E.b)
    reach = np.max(V @ (H @ t.A_cl).T, axis=0) + np.max(t.W.vertices() @ H.T, axis=0)
    assert np.all(reach <= h + 1e-8)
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


def test_tube_file_round_trip_and_tamper_detection(tubes, cfg, tmp_path):
    path = save_tubes(tubes, cfg, tmp_path / "tube.json")
    loaded = load_tubes(path)
    for a in tubes:
        np.testing.assert_allclose(loaded[a].E.b, tubes[a].E.b)
        np.testing.assert_allclose(loaded[a].K, tubes[a].K)
        np.testing.assert_allclose(loaded[a].z_hi, tubes[a].z_hi)
    data = json.loads(path.read_text())
    assert set(data["axes"]["x"]) >= {"A", "B", "K", "W", "E", "X_minus_E", "U_minus_KE"}
    assert data["config"]["mpc"]["N_max"] == 30
    data["axes"]["z"]["E"]["h"] = [0.7 * v for v in data["axes"]["z"]["E"]["h"]]
    with pytest.raises(TubeCertificateError, match="axes.z"):
        tubes_from_dict(data)
    data = tubes_to_dict(tubes, cfg)
    data["axes"]["x"]["K"] = [[float("nan")] * 3]
    with pytest.raises(ValueError, match="axes.x.K"):
        tubes_from_dict(data)


def test_unstable_closed_loop_is_rejected():
    W = BoxImage(np.eye(2), np.array([0.1, 0.1]))
    with pytest.raises(ValueError, match="Schur"):
        invariant_ellipsoid(np.array([[1.1, 0], [0, 0.5]]), W.vertices())
