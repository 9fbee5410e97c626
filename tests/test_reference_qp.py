"""The reference per-horizon QP (Clarabel, sparse) against independent formulations.

Truths: (1) cvxpy on the same problem written as a separate model (sparse, dynamics as constraints),
(2) the closed-form KKT solution of the equality-constrained problem when no inequality is active.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from rvhmpc.mpc.reference import ReferenceSolver

TOL = 1e-6


def cvxpy_solve(qp, x, r, N):
    """An independent model of eq. (6)-(7) in cvxpy."""
    n, m = qp.n, qp.m
    z = cp.Variable((N + 1, n))
    v = cp.Variable((N, m))
    cons = [qp.E_H @ (x - z[0]) <= qp.E_h, z[N] == r[N]]
    for j in range(N):
        cons.append(z[j + 1] == qp.A @ z[j] + qp.B @ v[j])
        for i in range(n):
            if np.isfinite(qp.z_hi[i]):
                cons += [z[j, i] <= qp.z_hi[i], z[j, i] >= qp.z_lo[i]]
        cons += [v[j] <= qp.v_hi, v[j] >= qp.v_lo]
    cost = sum(cp.quad_form(z[j] - r[j], qp.Q) for j in range(N + 1)) + sum(
        cp.quad_form(v[j], qp.R) for j in range(N)
    )
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver="CLARABEL", tol_gap_abs=1e-11, tol_gap_rel=1e-11, tol_feas=1e-11)
    return prob, z, v


def random_instance(qp, rng, far: float):
    n = qp.n
    x = rng.normal(size=n) * np.r_[1.0, 0.5, 0.1][:n]
    r = np.zeros((qp.N_max + 1, n))
    r[:, 0] = rng.normal() * far
    r[:, 1] = rng.normal() * 0.3
    if n == 3:
        r[:, 2] = rng.normal() * 0.2
    return x, r


@pytest.mark.parametrize("axis", ["x", "z"])
def test_reference_matches_cvxpy(axis_qps, axis):
    qp = axis_qps[axis]
    ref = ReferenceSolver(qp)
    rng = np.random.default_rng(3)
    n_active = n_infeasible = n_feasible = 0
    for trial in range(40):
        N = int(rng.integers(1, qp.N_max + 1)) if trial % 4 == 0 else int(rng.integers(15, qp.N_max + 1))
        x, r = random_instance(qp, rng, far=[0.5, 2.0, 4.0][trial % 3])
        sol = ref.solve(x, r, [N])[0]
        prob, z, v = cvxpy_solve(qp, x, r, N)
        if prob.status == "infeasible":
            assert not sol.feasible, f"trial {trial}: reference says feasible, cvxpy infeasible"
            n_infeasible += 1
            continue
        assert prob.status == "optimal"
        assert sol.feasible, f"trial {trial}: reference says infeasible, cvxpy optimal"
        n_feasible += 1
        scale = max(1.0, abs(prob.value))
        assert abs(sol.cost - prob.value) <= TOL * scale
        np.testing.assert_allclose(sol.v[0], v.value[0], atol=TOL)
        np.testing.assert_allclose(sol.z[0], z.value[0], atol=TOL)
        active = np.sum(np.abs(sol.v) >= qp.v_hi - 1e-6) + np.sum(
            np.abs(sol.z[:-1, 1:]) >= qp.z_hi[1:] - 1e-6
        )
        n_active += int(active > 0)
    assert n_feasible >= 10 and n_infeasible >= 2 and n_active >= 3, (n_feasible, n_infeasible, n_active)


def test_reference_matches_kkt_closed_form_when_unconstrained(axis_qps):
    """z_0 = x and no inequality active: the optimum solves the KKT system of the equality-constrained QP."""
    qp = axis_qps["z"]
    N = 20
    x = np.array([0.5, 0.0])
    r = np.tile([0.0, -0.35], (qp.N_max + 1, 1))
    sol = ReferenceSolver(qp, tube=False).solve(x, r, [N])[0]
    n, m = qp.n, qp.m
    # z_j = A^j x + G_j v with G_j = [A^{j-1} B, ..., B, 0, ...].
    G = [np.zeros((n, N * m)) for _ in range(N + 1)]
    for j in range(N + 1):
        for i in range(j):
            G[j][:, i * m : (i + 1) * m] = np.linalg.matrix_power(qp.A, j - 1 - i) @ qp.B
    free = [np.linalg.matrix_power(qp.A, j) @ x for j in range(N + 1)]
    Hm = sum(Gj.T @ qp.Q @ Gj for Gj in G) + np.kron(np.eye(N), qp.R)
    f = sum(Gj.T @ qp.Q @ (free[j] - r[j]) for j, Gj in enumerate(G))
    KKT = np.block([[2 * Hm, G[N].T], [G[N], np.zeros((n, n))]])
    v = np.linalg.solve(KKT, np.r_[-2 * f, r[N] - free[N]])[: N * m]
    z = np.array([free[j] + G[j] @ v for j in range(N + 1)])
    assert np.all(np.abs(v) < qp.v_hi - 1e-3) and np.all(np.abs(z[:, 1]) < qp.z_hi[1] - 1e-3)
    np.testing.assert_allclose(sol.v.ravel(), v, atol=1e-7)
    np.testing.assert_allclose(sol.z, z, atol=1e-7)
    J = sum((z[j] - r[j]) @ qp.Q @ (z[j] - r[j]) for j in range(N + 1)) + v @ (qp.R[0, 0] * v)
    assert sol.cost == pytest.approx(J, rel=1e-8)


def test_reference_rejects_bad_input(axis_qps):
    qp = axis_qps["x"]
    ref = ReferenceSolver(qp)
    r = np.zeros((31, 3))
    with pytest.raises(ValueError, match="x: expected shape"):
        ref.solve(np.zeros(2), r, [5])
    with pytest.raises(ValueError, match="x: .*NaN"):
        ref.solve(np.array([np.nan, 0, 0]), r, [5])
    with pytest.raises(ValueError, match="r: expected a reference of shape"):
        ref.solve(np.zeros(3), np.zeros((10, 3)), [5])
    with pytest.raises(ValueError, match="horizons: 31"):
        ref.solve(np.zeros(3), r, [31])
