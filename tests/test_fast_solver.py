"""Tests of the fast exact per-horizon solver (rvhmpc.mpc.fast) and its offline data (rvhmpc.mpc.condensed).

The truth is an independent formulation (tests/mpc_truth.py): the SPARSE problem of eq. (6)-(7) (z and v both
variables, dynamics as equality rows) written in cvxpy and solved by Clarabel with tight tolerances. Instances
here are the paper's
UAV axes (Table I weights, dt = 0.05 s, N_max = 30) with a box tube and tightened bounds.

Solution comparison: when v_0, z_0 or the cost differ by more than TOL_AGREE, the truth is recomputed with
Clarabel tolerances of 1e-13 (ill-conditioned instances with multipliers ~1e4, where a 1e-12 violation
by the interior-point solution moves v_0 by ~1e-6) and the comparison is repeated; such cases are counted.

Both backends of the fast layer are tested: "numba" (the compiled Goldfarb-Idnani kernel of
rvhmpc.mpc.qp_kernel) and "daqp" (numpy verification + DAQP); they are also compared with each other.

Verdict comparison: an instance counts as near-degenerate -- and is left out of the feasibility-verdict
comparison only -- when Clarabel's status is inaccurate, or when the two verdicts differ and Clarabel's own
verdict flips after moving every inequality bound by DEGENERATE_SHIFT (i.e. the instance is within that
distance of the feasibility boundary). Every near-degenerate case is counted and reported.
"""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sla
from mpc_truth import TOL_AGREE, SparseClarabel, Tally, compare

from rvhmpc.mpc.condensed import condense
from rvhmpc.mpc.fast import FastSolver, FastSolverSettings
from rvhmpc.mpc.types import AxisQP

logger = logging.getLogger(__name__)

DT = 0.05
N_MAX = 30
G0 = 9.81
BACKENDS = ("numba", "daqp")


def solver(qp: AxisQP, backend: str, **kw) -> FastSolver:
    fast = FastSolver(qp, FastSolverSettings(backend=backend, **kw))
    assert fast.backend == backend
    return fast


# ---------------------------------------------------------------------------------------------- instances
def zoh(Ac: np.ndarray, Bc: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation via the matrix exponential of [[Ac, Bc], [0, 0]]."""
    n, m = Bc.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = Ac, Bc
    E = sla.expm(M * dt)
    return E[:n, :n], E[:n, n:]


def make_axis(name: str, N_max: int = N_MAX) -> AxisQP:
    """UAV axis of eq. (11) (x: pitch, y: roll, z: vertical), LQR tube gain, box tube, tightened bounds."""
    if name == "z":
        Ac, Bc = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]])
        Q, R = np.diag([30.0, 10.0]), np.array([[2.0]])
        eh = np.array([0.1, 0.05])
        z_max, u_max = np.array([np.inf, 1.5]), np.array([4.0])
    else:
        g = G0 if name == "x" else -G0
        Ac = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, g], [0.0, 0.0, 0.0]])
        Bc = np.array([[0.0], [0.0], [1.0]])
        Q, R = np.diag([2.0, 2.0, 0.8]), np.array([[6.0]])
        eh = np.array([0.1, 0.05, 0.03])
        z_max, u_max = np.array([np.inf, 2.0, 0.6]), np.array([2.0])
    A, B = zoh(Ac, Bc, DT)
    P = sla.solve_discrete_are(A, B, Q, R)
    K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    n = A.shape[0]
    E_H, E_h = np.vstack([np.eye(n), -np.eye(n)]), np.r_[eh, eh]
    zt = z_max - eh  # X - E for a box E
    ut = u_max - np.abs(K) @ eh  # U - K E
    return AxisQP(name, A, B, K, E_H, E_h, -zt, zt, -ut, ut, Q, R, N_max)


def random_instance(
    qp: AxisQP, rng: np.random.Generator, length: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(x, r) of a landing-like situation (a deck moving at constant speed, a fixed attitude target);
    distances are spread so that short horizons are often infeasible. ``r`` has ``length`` rows
    (default N_max + 1): row j is the target at time j dt."""
    t = DT * np.arange(length or qp.N_max + 1)
    scale = rng.choice([0.1, 0.4, 1.0, 2.5])
    if qp.n == 3:
        speed = rng.uniform(-1.5, 1.5) * min(1.0, 1.5 * scale)
        x = np.array([rng.uniform(-1, 1) * scale, speed, rng.uniform(-0.6, 0.6)])
        v_t, ang = rng.uniform(-1.0, 1.0), rng.uniform(-0.5, 0.5)
        r = np.c_[rng.uniform(-0.3, 0.3) + v_t * t, np.full_like(t, v_t), np.full_like(t, ang)]
    else:
        x = np.array([rng.uniform(-0.5, 1.0) * scale, rng.uniform(-1.6, 1.6)])
        v_t = rng.uniform(-0.8, 0.8)
        r = np.c_[rng.uniform(-0.2, 0.2) + v_t * t, np.full_like(t, v_t - 0.35)]
    return x, r


def run_random(axis: str, n_instances: int, per_instance: int, seed: int, backend: str = "numba") -> Tally:
    """Random (x, r): fast solves all 30 horizons (warm starts carried across instances), a random subset
    of ``per_instance`` horizons is compared with the truth."""
    qp = make_axis(axis)
    fast, truth = solver(qp, backend), SparseClarabel(qp)
    rng = np.random.default_rng(seed)
    tally = Tally()
    all_h = list(range(1, N_MAX + 1))
    for _ in range(n_instances):
        x, r = random_instance(qp, rng)
        sols = fast.solve(x, r, all_h)
        for N in rng.choice(all_h, size=per_instance, replace=False):
            compare(qp, sols[N - 1], truth, x, r, tally)
    logger.info("axis %s: %s; fast paths %s", axis, tally.summary(), dict(fast.counts))
    return tally


# ---------------------------------------------------------------------------------------------- tests
@pytest.fixture(scope="module")
def qp_x() -> AxisQP:
    return make_axis("x")


@pytest.fixture(scope="module")
def qp_z() -> AxisQP:
    return make_axis("z")


def test_condensed_matches_simulation_and_cost(qp_x):
    """Phi_j reproduces the dynamics; 1/2 y'H_N y + f_N'y + c_N equals the sparse cost."""
    c = condense(qp_x)
    rng = np.random.default_rng(0)
    N = 17
    d = c.d(N)
    y = rng.normal(size=d)
    z = [y[: qp_x.n]]
    for i in range(N):
        z.append(qp_x.A @ z[-1] + qp_x.B @ y[qp_x.n + i : qp_x.n + i + 1])
    z = np.array(z)
    for j in range(N + 1):
        np.testing.assert_allclose(c.Phi[j][:, :d] @ y, z[j], atol=1e-12)
    r = rng.normal(size=(N_MAX + 1, qp_x.n))
    J = sum((z[j] - r[j]) @ qp_x.Q @ (z[j] - r[j]) for j in range(N + 1)) + sum(
        y[qp_x.n + i] ** 2 * qp_x.R[0, 0] for i in range(N)
    )
    f = -2.0 * c.PhiQ[:d, : (N + 1) * qp_x.n] @ r[: N + 1].ravel()
    const = sum(r[j] @ qp_x.Q @ r[j] for j in range(N + 1))
    assert abs(0.5 * y @ c.H[N - 1, :d, :d] @ y + f @ y + const - J) <= 1e-9 * max(1.0, J)


def test_condensed_equality_optimum_satisfies_kkt(qp_z):
    """G_N r is the minimiser of the cost subject to z_N = r_N only (KKT via the null space of C_N)."""
    c = condense(qp_z)
    rng = np.random.default_rng(1)
    r = rng.normal(size=(N_MAX + 1, qp_z.n))
    for N in (1, 2, 7, 30):
        d = c.d(N)
        y0 = (c.G[N - 1] @ r.ravel())[:d]
        assert np.all(c.G[N - 1][d:] == 0.0)
        C = c.Phi[N][:, :d]
        np.testing.assert_allclose(C @ y0, r[N], atol=1e-10)
        grad = c.H[N - 1, :d, :d] @ y0 - 2.0 * c.PhiQ[:d, : (N + 1) * qp_z.n] @ r[: N + 1].ravel()
        Zn = sla.null_space(C)
        assert np.max(np.abs(Zn.T @ grad)) <= 1e-8 * max(1.0, np.max(np.abs(grad)))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_random_instances_agree_with_sparse_clarabel(axis, backend):
    """Default-size random comparison (feasible, infeasible, active start/middle/terminal constraints)."""
    if backend == "daqp" and axis == "y":
        pytest.skip("the y axis mirrors x; covered for the default backend")
    tally = run_random(
        axis, n_instances=35, per_instance=4, seed={"x": 11, "y": 13, "z": 12}[axis], backend=backend
    )
    assert tally.mismatches == 0
    assert tally.feasible >= 20 and tally.infeasible >= 10, tally.summary()
    assert tally.active_start and tally.active_middle, tally.summary()
    assert tally.active_terminal and tally.active_tube, tally.summary()
    assert tally.degenerate <= 0.05 * tally.compared, tally.summary()


@pytest.mark.slow
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_random_instances_agree_with_sparse_clarabel_thousands(axis, backend):
    """Thousands of (x, r, N) per axis over all N in 1..30."""
    tally = run_random(
        axis, n_instances=500, per_instance=5, seed={"x": 21, "y": 22, "z": 23}[axis], backend=backend
    )
    print(f"[axis {axis}, {backend}] {tally.summary()}")  # pytest -s report of the statistics
    assert tally.compared == 2500 and tally.mismatches == 0
    assert tally.degenerate <= 0.02 * tally.compared, tally.summary()
    assert tally.active_start and tally.active_middle and tally.active_terminal and tally.active_tube


def _closed_loop_sequence(qp: AxisQP, steps: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(x, r) along a closed loop on this axis driven by the fast solver over all horizons."""
    fast = FastSolver(qp)
    rng = np.random.default_rng(seed)
    t = DT * np.arange(qp.N_max + 1 + steps)
    if qp.n == 3:  # 1.2 m behind a deck moving at 0.4 m/s, pitch target 0.1 rad
        x, r_long = np.array([-1.2, 0.0, 0.0]), np.c_[0.4 * t, np.full_like(t, 0.4), np.full_like(t, 0.1)]
    else:  # 1.3 m above a deck rising at 0.1 m/s, touchdown at -0.35 m/s relative
        x, r_long = np.array([1.3, 0.0]), np.c_[0.1 * t, np.full_like(t, 0.1 - 0.35)]
    out = []
    for k in range(steps):
        r = r_long[k : k + qp.N_max + 1]
        out.append((x.copy(), r.copy()))
        feas = [s for s in fast.solve(x, r, range(1, qp.N_max + 1)) if s.feasible]
        if not feas:
            break
        best = min(feas, key=lambda s: s.cost + 0.5 * s.N)
        if best.N <= 1:
            break
        u = best.v[0] + qp.K @ (x - best.z[0])
        x = qp.A @ x + qp.B @ u + rng.uniform(-1, 1, size=qp.n) * 1e-3
    return out


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("axis", ["x", "z"])
def test_warm_started_sequence_equals_cold_and_truth(axis, backend):
    """Along a closed loop the warm-started solver (verified active sets, certificates, DAQP / dual active-set
    warm starts) returns what a cold solver returns, and agrees with the truth."""
    qp = make_axis(axis)
    seq = _closed_loop_sequence(qp, 30, seed=5)
    assert len(seq) >= 10
    truth = SparseClarabel(qp)
    tally = Tally()
    replay = solver(qp, backend, reach_bound=False)  # so that stored certificates are exercised
    for k, (x, r) in enumerate(seq):
        hs = list(range(1, N_MAX + 1))
        a = replay.solve(x, r, hs)
        cold = solver(qp, backend, certificates=False)
        b = cold.solve(x, r, hs)
        for sa, sb in zip(a, b):
            assert sa.feasible == sb.feasible and sa.N == sb.N
            if sa.feasible:
                assert abs(sa.cost - sb.cost) <= 1e-8 * max(1.0, sb.cost)
                np.testing.assert_allclose(sa.v, sb.v, atol=1e-7)
        if k % 6 == 0:
            for N in (1, 5, 12, 20, 30):
                compare(qp, a[N - 1], truth, x, r, tally)
    # the warm paths were exercised
    assert replay.counts["verified"] > 0 and replay.counts["certificate"] > 0, dict(replay.counts)
    assert tally.mismatches == 0


@pytest.mark.parametrize("backend", BACKENDS)
def test_unconstrained_optimal_status(qp_z, backend):
    """If x is the equality-constrained optimum's z_0 and no bound binds, the plan is returned as
    'unconstrained-optimal' and equals the truth."""
    inf2 = np.full(2, np.inf)
    qp = replace(qp_z, z_lo=-inf2, z_hi=inf2, v_lo=np.array([-1e3]), v_hi=np.array([1e3]))
    fast, truth = solver(qp, backend), SparseClarabel(qp)
    t = DT * np.arange(N_MAX + 1)
    r = np.c_[0.3 + 0.2 * t, np.full_like(t, 0.2)]
    c = fast.cond
    x = (c.G[7] @ r.ravel())[:2]  # z_0 of the N = 8 optimum
    tally = Tally()
    for hs in ([3, 8, 15, 30], [2, 3, 8, 15, 22, 30]):  # direct DAQP path, batched path
        for _ in range(2):
            sols = fast.solve(x, r, hs)
            assert sols[hs.index(8)].status == "unconstrained-optimal"
        for s in sols:
            compare(qp, s, truth, x, r, tally)
    assert fast.counts["verified"] > 0


def test_certificate_proves_infeasibility_again(qp_x):
    """An infeasible horizon gets a Farkas certificate after two DAQP verdicts; later calls are settled by it;
    the certificate satisfies lambda >= 0 and lambda' G + nu' C = rho with tiny rho."""
    fast = solver(qp_x, "daqp")
    t = DT * np.arange(N_MAX + 1)
    x = np.array([2.5, 0.0, 0.0])
    r = np.c_[np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)]
    for _ in range(4):
        sols = fast.solve(x, r, [2, 3])
        assert [s.status for s in sols] == ["infeasible", "infeasible"]
    assert fast.counts["daqp-infeasible"] == 4 and fast.counts["certificate"] == 4
    certs = fast.backend_impl.certs
    Gt = certs._model(2).Gt
    w = certs.weights[2]
    p = qp_x.E_H.shape[0]
    assert np.all(w[1 : 1 + p] <= 0.0)  # -lambda on the tube rows
    assert np.all(w[1 + p + qp_x.n :] <= 1e-9)  # |rho| on z_0: the Farkas identity holds to rounding
    assert Gt.shape[0] == qp_x.n + 3
    # a state for which horizon 3 is feasible is not declared infeasible by the stale certificate
    sols = fast.solve(np.array([0.02, 0.0, 0.0]), r, [3])
    assert sols[0].feasible


def test_daqp_failure_falls_back_cold_then_reports_solver_error(qp_z, monkeypatch):
    """A non-standard DAQP exit flag triggers a cold retry; a second failure gives 'solver-error'."""
    fast = solver(qp_z, "daqp", certificates=False)
    x, r = np.array([0.6, 0.0]), np.c_[np.zeros(N_MAX + 1), np.full(N_MAX + 1, -0.35)]
    good = fast.solve(x, r, [20])[0]
    assert good.feasible

    class Failing:
        def __init__(self, inner, fails):
            self.inner, self.fails = inner, fails

        def update(self, **kw):
            return self.inner.update(**kw)

        def solve(self):
            y, fval, flag, info = self.inner.solve()
            if self.fails > 0:
                self.fails -= 1
                return y * np.nan, fval, -2, info  # cycling
            return y, fval, flag, info

    fast.reset_warm_start()  # (rebuilds the DAQP workspaces: patch the new one)
    dq = fast.backend_impl.daqp[19]
    monkeypatch.setattr(dq, "model", Failing(dq.model, 1))
    sol = fast.solve(x, r, [20])[0]
    assert sol.feasible and abs(sol.cost - good.cost) <= 1e-9 * good.cost
    assert fast.counts["daqp-cold"] == 1
    fast.reset_warm_start()
    dq = fast.backend_impl.daqp[19]
    monkeypatch.setattr(dq, "model", Failing(dq.model, 2))
    sol = fast.solve(x, r, [20])[0]
    assert (sol.feasible, sol.status, sol.cost, sol.z, sol.v) == (False, "solver-error", np.inf, None, None)


@pytest.mark.parametrize("backend", BACKENDS)
def test_order_duplicates_and_validation(qp_z, backend):
    fast = solver(qp_z, backend)
    x, r = np.array([0.4, -0.2]), np.c_[np.zeros(N_MAX + 1), np.full(N_MAX + 1, -0.35)]
    sols = fast.solve(x, r, [12, 3, 12, 30])
    assert [s.N for s in sols] == [12, 3, 12, 30]
    assert sols[0].cost == sols[2].cost
    ref = solver(qp_z, backend).solve(x, r, [3])[0]
    assert sols[1].feasible == ref.feasible and (not ref.feasible or abs(sols[1].cost - ref.cost) < 1e-9)
    assert fast.solve(x, r, []) == []
    with pytest.raises(ValueError, match="horizons"):
        fast.solve(x, r, [0])
    with pytest.raises(ValueError, match="horizons"):
        fast.solve(x, r, [N_MAX + 1])
    with pytest.raises(ValueError, match="x"):
        fast.solve(np.array([np.nan, 0.0]), r, [3])
    with pytest.raises(ValueError, match="r"):
        fast.solve(x, r[:5], [3])
    with pytest.raises(ValueError):
        fast.solve(x, np.where(np.arange(N_MAX + 1)[:, None] == 4, np.inf, r), [3])


@pytest.mark.parametrize("backend", BACKENDS)
def test_results_are_independent_of_later_calls(qp_z, backend):
    """Returned arrays are not overwritten by the next call (no aliasing of internal buffers)."""
    fast = solver(qp_z, backend)
    r = np.c_[np.zeros(N_MAX + 1), np.full(N_MAX + 1, -0.35)]
    a = fast.solve(np.array([0.5, 0.0]), r, range(10, 30))
    z_copy = [s.z.copy() for s in a if s.feasible]
    fast.solve(np.array([1.0, 0.3]), r, range(10, 30))
    for s, zc in zip([s for s in a if s.feasible], z_copy):
        np.testing.assert_array_equal(s.z, zc)


@pytest.mark.parametrize("backend", BACKENDS)
def test_agrees_with_reference_solver(qp_x, backend):
    """Cross-check against the project's ReferenceSolver (Clarabel on the sparse problem)."""
    from rvhmpc.mpc.reference import ReferenceSolver

    ref = ReferenceSolver(qp_x)
    fast = solver(qp_x, backend)
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(10):
        x, r = random_instance(qp_x, rng)
        hs = sorted(rng.choice(np.arange(1, N_MAX + 1), size=4, replace=False).tolist())
        for sa, sb in zip(fast.solve(x, r, hs), ref.solve(x, r, hs)):
            if sb.status not in ("optimal", "infeasible"):
                continue
            assert sa.feasible == sb.feasible, (sa.N, sa.status, sb.status)
            if sa.feasible:
                checked += 1
                assert abs(sa.cost - sb.cost) <= TOL_AGREE * max(1.0, abs(sb.cost))
                np.testing.assert_allclose(sa.v[0], sb.v[0], atol=TOL_AGREE)
                np.testing.assert_allclose(sa.z[0], sb.z[0], atol=TOL_AGREE)
    assert checked > 0


@pytest.mark.parametrize("backend", BACKENDS)
def test_offline_memory_is_reported(qp_x, backend):
    fast = solver(qp_x, backend)
    assert 1e5 < fast.nbytes() < 2e7


# ---------------------------------------------------------------------------------------------- numba backend
@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_numba_backend_equals_daqp_backend(axis):
    """Many random instances, all 30 horizons, warm starts carried across instances (so the kernel's warm
    active sets, dual iterations, new and stored certificates are all exercised): identical verdicts and
    plans/costs within 1e-8."""
    qp = make_axis(axis)
    # the reachability bound off, so that the kernel's own infeasibility proofs are exercised; a third
    # solver with the bound on must give the same verdicts
    a, b, c3 = solver(qp, "numba", reach_bound=False), solver(qp, "daqp"), solver(qp, "numba")
    rng = np.random.default_rng({"x": 31, "y": 32, "z": 33}[axis])
    hs = list(range(1, N_MAX + 1))
    n_feas = n_inf = 0
    max_dv = max_dJ = 0.0
    for k in range(80):
        x, r = random_instance(qp, rng)
        if k % 2:  # a nearby second instance: the warm-start paths (verified / stored certificate)
            x = x + rng.normal(size=qp.n) * 1e-3
        for sa, sb, sc in zip(a.solve(x, r, hs), b.solve(x, r, hs), c3.solve(x, r, hs)):
            assert sa.feasible == sb.feasible == sc.feasible, (axis, sa.N, sa.status, sb.status, x.tolist())
            if sa.feasible:
                n_feas += 1
                max_dv = max(max_dv, float(np.max(np.abs(sa.v - sb.v))))
                max_dJ = max(max_dJ, abs(sa.cost - sb.cost) / max(1.0, abs(sb.cost)))
                assert sa.status == sb.status or {sa.status, sb.status} <= {
                    "optimal",
                    "unconstrained-optimal",
                }
            else:
                n_inf += 1
                assert sa.status == "infeasible" and sa.cost == np.inf and sa.z is None
    logger.info(
        "axis %s: numba vs daqp feasible=%d infeasible=%d max|dv|=%.1e max dJ=%.1e; paths %s",
        axis,
        n_feas,
        n_inf,
        max_dv,
        max_dJ,
        dict(a.counts),
    )
    assert max_dv <= 1e-8 and max_dJ <= 1e-8
    assert n_feas >= 300 and n_inf >= 300
    c = a.counts
    assert c["verified"] and c["dual-active-set"] and c["dual-infeasible"] and c["certificate"], dict(c)
    assert c["daqp"] == 0 and c["solver-error"] == 0, dict(c)
    assert c3.counts["reach-bound"] > 0


def test_numba_kernel_failure_falls_back_to_daqp(qp_x):
    """A horizon the kernel hands back (status PENDING: iteration limit, failed verification, inconclusive
    certificate) is solved by DAQP; the results equal those of the DAQP backend."""
    import types

    from rvhmpc.mpc import step_kernel

    fast, ref = solver(qp_x, "numba"), solver(qp_x, "daqp")

    def failing(*args):
        step_kernel.solve_axis_packed(*args)
        status, cost, Y = args[13], args[14], args[15]
        status[::2] = 0  # pretend every other horizon failed
        cost[::2] = np.inf
        Y[::2] = 0.0

    fast.backend_impl._sk = types.SimpleNamespace(solve_axis_packed=failing, axis_plan=step_kernel.axis_plan)
    rng = np.random.default_rng(7)
    hs = list(range(1, N_MAX + 1))
    for _ in range(5):
        x, r = random_instance(qp_x, rng)
        for sa, sb in zip(fast.solve(x, r, hs), ref.solve(x, r, hs)):
            assert sa.feasible == sb.feasible
            if sa.feasible:
                assert abs(sa.cost - sb.cost) <= 1e-8 * max(1.0, sb.cost)
                np.testing.assert_allclose(sa.z, sb.z, atol=1e-8)
                np.testing.assert_allclose(sa.v, sb.v, atol=1e-8)
    assert fast.counts["daqp"] + fast.counts["daqp-infeasible"] == 5 * 15


def test_numba_unavailable_falls_back_to_daqp_backend(qp_z, monkeypatch, caplog):
    import sys

    monkeypatch.setitem(sys.modules, "rvhmpc.mpc.step_kernel", None)  # import raises ImportError
    with caplog.at_level(logging.WARNING):
        fast = FastSolver(qp_z, FastSolverSettings(backend="numba"))
    assert fast.backend == "daqp" and "numba backend unavailable" in caplog.text
    x, r = np.array([0.6, 0.0]), np.c_[np.zeros(N_MAX + 1), np.full(N_MAX + 1, -0.35)]
    assert fast.solve(x, r, [20])[0].feasible


def test_numba_refactorisation_and_reset_keep_results(qp_x, monkeypatch):
    """Forcing a fresh factorisation of every warm active set, or a full warm-start reset, does not change
    the results."""
    from rvhmpc.mpc.kernel_data import O_NUPD

    fast, ref = solver(qp_x, "numba"), solver(qp_x, "daqp")
    pk = fast.backend_impl.packed
    nupd = pk.SI[pk.hdr[0, O_NUPD] : pk.hdr[0, O_NUPD] + N_MAX]
    rng = np.random.default_rng(9)
    hs = list(range(1, N_MAX + 1))
    for k in range(12):
        x, r = random_instance(qp_x, rng)
        if k % 3 == 1:
            nupd[:] = 10**6  # next call refactorises J, R from scratch
        elif k % 3 == 2:
            fast.reset_warm_start()
        for sa, sb in zip(fast.solve(x, r, hs), ref.solve(x, r, hs)):
            assert sa.feasible == sb.feasible
            if sa.feasible:
                assert abs(sa.cost - sb.cost) <= 1e-8 * max(1.0, sb.cost)
    assert nupd.max() < 10**6
