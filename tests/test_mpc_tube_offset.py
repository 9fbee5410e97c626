"""The tube-offset term ||x - z_0||^2_{Qe}, Qe = w Q (``mpc.tube_offset_weight``), in every solver path.

Truths: the sparse cvxpy model of tests/mpc_truth.py (eq. 6-7 written from the paper plus the term), the
closed-form KKT solution when no inequality is active, the penalty argument (the offset cannot grow with
w), the feasible set (independent of w: every verdict equal to the w = 0 verdict) and, for w = 0, the
results of the code before the term existed (tests/data/tube_offset_w0.json, bit for bit).
"""

from __future__ import annotations

import dataclasses
import math
from importlib import resources

import numpy as np
import pytest
import tomllib
from mpc_truth import SparseClarabel, Tally, compare
from test_fast_solver import make_axis, random_instance
from test_mpc_real_tubes import landing_instance

from rvhmpc.config import parse_config
from rvhmpc.errors import ConfigError
from rvhmpc.mpc.condensed import MAX_REDUCED_HESSIAN_COND, condense
from rvhmpc.mpc.fast import FastSolver, FastSolverSettings
from rvhmpc.mpc.reference import ReferenceSolver
from rvhmpc.mpc.types import AxisQP
from rvhmpc.mpc.vhmpc import RobustVHMPC

WEIGHTS = (1.0, 1000.0)


def _qp(tube_or_qp, w: float, N_max: int = 30) -> AxisQP:
    if isinstance(tube_or_qp, AxisQP):
        return dataclasses.replace(tube_or_qp, Qe=w * tube_or_qp.Q)
    return AxisQP.from_tube(tube_or_qp, N_max, w)


# ------------------------------------------------------------------------------------------- validation
def test_the_config_field_is_validated_and_wired(cfg, tubes):
    data = tomllib.loads(resources.files("rvhmpc").joinpath("data/default.toml").read_text())
    assert cfg.mpc.tube_offset_weight == data["mpc"]["tube_offset_weight"] == 1000.0
    for bad in (-1.0, math.inf, math.nan):
        data["mpc"]["tube_offset_weight"] = bad
        with pytest.raises(ConfigError, match=r"mpc\.tube_offset_weight: must be a finite number >= 0"):
            parse_config(data)
    data["mpc"]["tube_offset_weight"] = 0.0
    assert parse_config(data).mpc.tube_offset_weight == 0.0
    ctl = RobustVHMPC.from_tubes(tubes, dataclasses.replace(cfg.mpc, tube_offset_weight=7.0))
    for a, qp in ctl.qps.items():
        np.testing.assert_array_equal(qp.Qe, 7.0 * tubes[a].Q)


def test_bad_weights_are_named(tubes):
    t = tubes["z"]
    for bad in (-0.5, math.nan, math.inf):
        with pytest.raises(ValueError, match="tube_offset_weight: must be a finite number >= 0"):
            AxisQP.from_tube(t, 30, bad)
    qp = AxisQP.from_tube(t, 30)
    assert not qp.has_tube_offset and np.all(qp.Qe == 0.0)
    for Qe, match in (
        (np.eye(3), r"Qe: expected shape \(2, 2\)"),
        (np.array([[1.0, 1.0], [0.0, 1.0]]), "symmetric"),
        (np.diag([1.0, -1.0]), "semi-definite"),
        (np.diag([1.0, np.nan]), "NaN"),
    ):
        with pytest.raises(ValueError, match=match):
            dataclasses.replace(qp, Qe=Qe)
    # a weight so large that the offline maps lose their digits is refused, naming the option to lower
    with pytest.raises(ValueError, match="reduced Hessian condition number .* mpc.tube_offset_weight"):
        condense(AxisQP.from_tube(t, 30, 1e15))


# ------------------------------------------------------------------------------------- closed forms
@pytest.mark.parametrize("backend", ["numba", "daqp"])
def test_unconstrained_optimum_is_the_closed_form(backend):
    """No inequality active: the plan solves the KKT system of min J + ||x - z_0||_Qe^2 s.t. z_N = r_N
    (z_0 and v free), assembled here densely from the dynamics."""
    base = make_axis("z")
    inf2 = np.full(2, np.inf)
    qp = dataclasses.replace(
        base,
        z_lo=-inf2,
        z_hi=inf2,
        v_lo=np.array([-1e3]),
        v_hi=np.array([1e3]),
        E_h=10.0 * base.E_h,
        Qe=40.0 * base.Q,
    )
    N, n, m = 12, 2, 1
    x = np.array([0.9, -0.4])
    t = 0.05 * np.arange(31)
    r = np.c_[0.3 + 0.2 * t, np.full_like(t, 0.2)]
    # z_j = A^j z_0 + sum_i A^{j-1-i} B v_i  =  M_j @ [z_0; v]
    M = []
    for j in range(N + 1):
        Mj = np.zeros((n, n + N * m))
        Mj[:, :n] = np.linalg.matrix_power(qp.A, j)
        for i in range(j):
            Mj[:, n + i] = (np.linalg.matrix_power(qp.A, j - 1 - i) @ qp.B)[:, 0]
        M.append(Mj)
    S = np.zeros((n, n + N * m))
    S[:, :n] = np.eye(n)
    H = sum(Mj.T @ qp.Q @ Mj for Mj in M) + S.T @ qp.Qe @ S
    H[n:, n:] += qp.R[0, 0] * np.eye(N)
    f = -sum(Mj.T @ qp.Q @ r[j] for j, Mj in enumerate(M)) - S.T @ qp.Qe @ x
    K = np.block([[H, M[N].T], [M[N], np.zeros((n, n))]])
    y = np.linalg.solve(K, np.r_[-f, r[N]])[: n + N * m]
    z = np.array([Mj @ y for Mj in M])
    J = (
        sum((z[j] - r[j]) @ qp.Q @ (z[j] - r[j]) for j in range(N + 1))
        + qp.R[0, 0] * y[n:] @ y[n:]
        + ((x - z[0]) @ qp.Qe @ (x - z[0]))
    )
    sol = FastSolver(qp, FastSolverSettings(backend=backend)).solve(x, r, [N])[0]
    assert sol.status == "unconstrained-optimal"
    np.testing.assert_allclose(sol.z, z, atol=1e-9)
    np.testing.assert_allclose(sol.v.ravel(), y[n:], atol=1e-9)
    assert sol.cost == pytest.approx(J, rel=1e-10)
    ref = ReferenceSolver(qp).solve(x, r, [N])[0]
    np.testing.assert_allclose(ref.z, z, atol=1e-7)
    assert ref.cost == pytest.approx(J, rel=1e-7)


@pytest.mark.parametrize("axis", ["x", "z"])
def test_offset_shrinks_with_the_weight_and_verdicts_do_not_change(tubes, axis):
    """Penalty argument: for w1 < w2 the optima satisfy (w2 - w1)(p(y2) - p(y1)) <= 0, p = ||x - z_0||_Q^2,
    so the offset never grows with w; the feasible set does not depend on w, so neither do verdicts."""
    ws = (0.0, 1.0, 30.0, 1000.0)
    solvers = [FastSolver(_qp(tubes[axis], w)) for w in ws]
    Q = solvers[0].qp.Q
    rng = np.random.default_rng(17)
    hs = list(range(1, 31))
    ratios = []
    for _ in range(25):
        x, r, s = landing_instance(solvers[0].qp, rng)
        runs = [f.solve(x, r, hs, slope=s) for f in solvers]
        for N in hs:
            sols = [run[N - 1] for run in runs]
            assert len({q.feasible for q in sols}) == 1, f"N={N}: verdict depends on w"
            if not sols[0].feasible:
                continue
            p = [float((x - q.z[0]) @ Q @ (x - q.z[0])) for q in sols]
            assert all(b <= a + 1e-9 for a, b in zip(p, p[1:])), p
            ratios.append(p[-1] / max(p[0], 1e-12))
    # measured medians of p(w = 1000) / p(0): 0.10 (x), 0.14 (z); where x lies outside X - E (fast or far
    # states) the constraints keep z_0 away from x whatever w
    assert len(ratios) >= 150 and np.median(ratios) < 0.25


# ---------------------------------------------------------------------------------- against cvxpy
def _run_real(qp, n_instances: int, per_instance: int, seed: int, backend: str = "numba") -> Tally:
    fast, truth = FastSolver(qp, FastSolverSettings(backend=backend)), SparseClarabel(qp)
    rng = np.random.default_rng(seed)
    tally = Tally()
    hs = list(range(1, qp.N_max + 1))
    for _ in range(n_instances):
        x, r, s = landing_instance(qp, rng)
        sols = fast.solve(x, r, hs, slope=s)
        for N in rng.choice(hs, size=per_instance, replace=False):
            compare(qp, sols[N - 1], truth, x, r, tally, slope=s)
    counts = fast.counts
    assert counts["solver-error"] == 0 and counts["kernel-verify-failed"] == 0, dict(counts)
    return tally


@pytest.mark.parametrize("w", WEIGHTS)
@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_fast_layer_with_offset_agrees_with_cvxpy_on_real_tubes(tubes, axis, w):
    """The compiled kernel on the 42/16-facet tubes, half of the instances with an approach slope:
    identical verdicts, v_0, z_0 and cost (with the offset term) within 1e-6."""
    seed = {"x": 71, "y": 72, "z": 73}[axis] + int(w)
    tally = _run_real(_qp(tubes[axis], w), n_instances=20, per_instance=4, seed=seed)
    assert tally.mismatches == 0 and tally.degenerate <= 0.05 * tally.compared, tally.summary()
    assert tally.feasible >= 20 and tally.infeasible >= 8, tally.summary()


@pytest.mark.parametrize("w", WEIGHTS)
def test_daqp_backend_with_offset_agrees_with_cvxpy_on_real_tubes(tubes, w):
    tally = _run_real(_qp(tubes["x"], w), n_instances=12, per_instance=4, seed=81 + int(w), backend="daqp")
    assert tally.mismatches == 0 and tally.feasible >= 15 and tally.infeasible >= 5, tally.summary()


@pytest.mark.parametrize("backend", ["numba", "daqp"])
@pytest.mark.parametrize("w", (0.0,) + WEIGHTS)
@pytest.mark.parametrize("axis", ["x", "z"])
def test_box_tubes_with_offset_agree_with_cvxpy(axis, w, backend):
    qp = _qp(make_axis(axis), w)
    fast, truth = FastSolver(qp, FastSolverSettings(backend=backend)), SparseClarabel(qp)
    rng = np.random.default_rng({"x": 91, "z": 92}[axis])
    tally = Tally()
    for _ in range(12):
        x, r = random_instance(qp, rng)
        sols = fast.solve(x, r, list(range(1, 31)))
        for N in rng.choice(30, size=4, replace=False) + 1:
            compare(qp, sols[N - 1], truth, x, r, tally)
    assert tally.mismatches == 0 and tally.feasible >= 10 and tally.infeasible >= 5, tally.summary()


@pytest.mark.slow
@pytest.mark.parametrize("w", (0.0, 1.0, 30.0, 1000.0))
@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_fast_layer_with_offset_agrees_with_cvxpy_thousands(tubes, axis, w):
    qp = _qp(tubes[axis], w)
    tally = _run_real(qp, n_instances=300, per_instance=5, seed={"x": 101, "y": 102, "z": 103}[axis] + int(w))
    box = _run_real(_qp(make_axis(axis), w), n_instances=100, per_instance=5, seed=7 + int(w), backend="daqp")
    print(f"[tube offset w={w:g}, axis {axis}] real: {tally.summary()}; box/daqp: {box.summary()}")
    assert tally.compared == 1500 and tally.mismatches == 0 and box.mismatches == 0
    assert tally.degenerate <= 0.02 * tally.compared, tally.summary()


def _run_reference(qp, seed: int, horizons: list[int], n_instances: int = 8) -> Tally:
    """The reference (Clarabel) solver against the cvxpy model on landing instances with a slope."""
    ref, truth = ReferenceSolver(qp), SparseClarabel(qp)
    rng = np.random.default_rng(seed)
    tally = Tally()
    for _ in range(n_instances):
        x, r, s = landing_instance(qp, rng)
        for sol in ref.solve(x, r, horizons, slope=s):
            compare(qp, sol, truth, x, r, tally, slope=s)
    return tally


@pytest.mark.parametrize("axis", ["x", "z"])
def test_reference_solver_with_offset_agrees_with_cvxpy(tubes, axis):
    tally = _run_reference(_qp(tubes[axis], 1000.0), seed=5, horizons=[6, 20, 30])
    assert tally.mismatches == 0 and tally.feasible >= 6, tally.summary()


def test_kernel_fallback_to_daqp_with_offset(tubes):
    """Horizons the compiled kernel hands back are solved by DAQP with the offset's linear term: the
    results equal those of the DAQP backend."""
    import types

    from rvhmpc.mpc import step_kernel

    qp = _qp(tubes["x"], 1000.0)
    fast, other = FastSolver(qp), FastSolver(qp, FastSolverSettings(backend="daqp"))

    def failing(*args):
        step_kernel.solve_axis_packed(*args)
        status, cost = args[13], args[14]
        status[::2] = 0  # every other horizon "pending"
        cost[::2] = np.inf

    fast.backend_impl._sk = types.SimpleNamespace(solve_axis_packed=failing, axis_plan=step_kernel.axis_plan)
    rng = np.random.default_rng(4)
    hs = list(range(1, 31))
    feasible = 0
    for _ in range(5):
        x, r, s = landing_instance(qp, rng)
        for sa, sb in zip(fast.solve(x, r, hs, slope=s), other.solve(x, r, hs, slope=s)):
            assert sa.feasible == sb.feasible
            if sa.feasible:
                feasible += 1
                assert abs(sa.cost - sb.cost) <= 1e-8 * max(1.0, sb.cost)
                np.testing.assert_allclose(sa.z, sb.z, atol=1e-8)
    assert feasible >= 20 and fast.counts["daqp"] > 0


@pytest.mark.parametrize("axis", ["x", "z"])
def test_reduced_hessian_stays_well_conditioned_at_the_default_weight(tubes, axis):
    """Measured: cond(Z'H_N Z) grows linearly with w (x: 2.8 at w = 0, 294 at 1000; z: 10.9, 1030);
    the offline maps need <= MAX_REDUCED_HESSIAN_COND (1e12)."""
    c = condense(_qp(tubes[axis], 1000.0))
    worst = 0.0
    for N in range(1, 31):
        d = c.d(N)
        Z = np.linalg.svd(c.Phi[N][:, :d])[2][c.n :].T
        worst = max(worst, np.linalg.cond(Z.T @ c.H[N - 1, :d, :d] @ Z))
    assert worst < 1e4 < MAX_REDUCED_HESSIAN_COND


# ------------------------------------------------------------------- w = 0: the paper's problem
def _paper_cfg_qps(cfg, tubes):
    """The QPs of the controller built through the config with both cost additions off."""
    mpc = dataclasses.replace(
        cfg.mpc, tube_offset_weight=0.0, terminal_tilt_weight=0.0, terminal_tilt_steps=0
    )
    return RobustVHMPC.from_tubes(tubes, mpc).qps


def test_zero_weight_through_the_config_builds_the_papers_problem(cfg, tubes):
    """w = 0 through the config (RobustVHMPC.from_tubes) gives exactly the QP data of eq. (7) that
    AxisQP.from_tube builds without the term: Qe = 0, no terminal phase, every array equal."""
    qps = _paper_cfg_qps(cfg, tubes)
    for a, t in tubes.items():
        ref = AxisQP.from_tube(t, cfg.mpc.N_max)
        qp = qps[a]
        assert not qp.has_tube_offset and not qp.has_terminal_phase and np.all(qp.Qe == 0.0)
        for f in dataclasses.fields(AxisQP):
            va, vb = getattr(qp, f.name), getattr(ref, f.name)
            if isinstance(va, np.ndarray):
                np.testing.assert_array_equal(va, vb, err_msg=f"{a}.{f.name}")
            else:
                assert va == vb, f"{a}.{f.name}"


@pytest.mark.parametrize("case", ["compiled-d1-slope", "compiled-all", "daqp-d1"])
def test_zero_weight_solves_the_papers_problem_in_closed_loop(cfg, tubes, case):
    """w = 0: every solver path solves the paper's problem of eq. (6)-(7), checked in the same run on the
    same tubes against two independent computations (no numbers recorded on another machine: the tubes
    themselves differ between machines, see below).

    Closed loops of the linear axes under disturbances from W (the compiled step at dN = 1 with an approach
    slope, the compiled step over every horizon, the Python search over the DAQP backend at dN = 1). At every
    step, (a) the compiled step and the Python horizon search over FastSolver with the DAQP backend give the
    same horizon, statuses, inputs and cost tables (1e-9: both verify the KKT conditions at 1e-9); (b) on a
    sample of horizons per axis, the plan and cost equal the sparse cvxpy model of the paper's problem without
    the term (tests/mpc_truth.py, Clarabel at 1e-10; TOL_AGREE = 1e-6, the comparison's own tolerance).

    Why no recording: the tube's facet normals come from the Kothare LMI, solved by Clarabel to its tolerance
    with OpenBLAS linear algebra whose kernels are chosen per CPU (Haswell, SkylakeX, ...); across kernels the
    normals differ by ~1.5e-7 and the offsets h by ~5e-7 (relative), so a recording of costs depends on the
    machine that designed the tube at ~1e-6, far above rounding (issue 21)."""
    from test_mpc_engine import _assert_same_step, _closed_loop

    qps = _paper_cfg_qps(cfg, tubes)
    um = {a: t.u_max for a, t in tubes.items()}
    daqp = lambda qp: FastSolver(qp, FastSolverSettings(backend="daqp"))  # noqa: E731
    dN, slope, steps = {
        "compiled-d1-slope": (1, True, 30),
        "compiled-all": (None, False, 8),
        "daqp-d1": (1, False, 10),
    }[case]
    first = RobustVHMPC(qps, dN=dN, solver=daqp if case == "daqp-d1" else "fast", u_max=um)
    other = RobustVHMPC(qps, dN=dN, solver="fast" if case == "daqp-d1" else daqp, u_max=um)
    truths = {a: SparseClarabel(qp) for a, qp in qps.items()}
    kernels = {a: FastSolver(qp) for a, qp in qps.items()}  # the compiled kernel, one horizon at a time
    rng = np.random.default_rng(3)
    pick = np.random.default_rng(11)
    tally = Tally()
    loop = _closed_loop(tubes, [first, other], steps, rng, slope=slope)
    assert len(loop) >= min(steps, 8)
    for x, r, s, (a_res, b_res) in loop:
        _assert_same_step(a_res, b_res, tol=1e-9)
        for a, qp in qps.items():
            sa = s[a] if s is not None else None
            for N in pick.choice(a_res.evaluated, size=min(3, len(a_res.evaluated)), replace=False):
                sol = kernels[a].solve(x[a], r[a], [int(N)], slope=sa)[0]
                compare(qp, sol, truths[a], x[a], r[a], tally, slope=sa)
                if sol.feasible:
                    assert a_res.axis_cost[a][int(N)] == pytest.approx(sol.cost, rel=1e-9, abs=1e-9)
    assert tally.mismatches == 0 and tally.feasible >= 10, tally.summary()


def test_zero_weight_reference_solver_is_the_papers_problem(cfg, tubes):
    """The reference (Clarabel on the sparse QP) path at w = 0 against the independent cvxpy model."""
    qps = _paper_cfg_qps(cfg, tubes)
    rng = np.random.default_rng(12)
    for a, qp in qps.items():
        ref, truth = ReferenceSolver(qp), SparseClarabel(qp)
        tally = Tally()
        x, r, s = landing_instance(qp, rng)
        for sol in ref.solve(x, r, [10, 25], slope=s):
            compare(qp, sol, truth, x, r, tally, slope=s)
        assert tally.mismatches == 0, tally.summary()
