"""The compiled controller step (rvhmpc.mpc.engine) against the Python horizon search over the same exact
per-horizon solver, the approach slope and the tube-offset term against cvxpy, the deadline, degraded
inputs, the guarantee flag, and reset / reset_plan.

Closed loops run the three real axes (tubes of the default config) on their linear models, with
disturbances drawn in W (and at 8 W, to exercise the fallback widening and the safe input).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from mpc_truth import SparseClarabel

from rvhmpc.mpc.fast import FastSolver
from rvhmpc.mpc.result import StepStatus
from rvhmpc.mpc.types import HorizonSolution
from rvhmpc.mpc.vhmpc import RobustVHMPC

DT = 0.05


def _u_max(tubes):
    return {a: t.u_max for a, t in tubes.items()}


def _with_offset(axis_qps, w: float):
    """The axes with the tube-offset weight Qe = w Q."""
    return {a: dataclasses.replace(qp, Qe=w * qp.Q) for a, qp in axis_qps.items()}


def _reference(k: int, N_max: int, slope: bool):
    """Deck drifting at 0.3 m/s with a heave oscillation; the landing reference of the control layer."""
    t = DT * (k + np.arange(N_max + 1))
    r = {
        "x": np.c_[0.3 * t, np.full_like(t, 0.3), np.full_like(t, 0.05)],
        "y": np.c_[-0.1 * t, np.full_like(t, -0.1), np.zeros_like(t)],
        "z": np.c_[0.1 * np.sin(t), 0.1 * np.cos(t) - 0.35],
    }
    s = None
    if slope:
        s = {a: np.zeros_like(v) for a, v in r.items()}
        s["z"][:, 0] = 0.35 * DT
    return r, s


def _closed_loop(tubes, controllers, steps, rng, scale=1.0, slope=False, x0=None):
    """Drive the first controller's inputs on the linear axes; every controller steps on the same (x, r)."""
    x = x0 or {"x": np.array([-1.2, 0.0, 0.0]), "y": np.array([0.6, 0.0, 0.0]), "z": np.array([1.4, 0.0])}
    out = []
    for k in range(steps):
        r, s = _reference(k, 30, slope)
        res = [c.step(x, r, slope=s) for c in controllers]
        out.append((x, r, s, res))
        if res[0].target_reached:
            break
        x = {}
        for a, t in tubes.items():
            d = rng.uniform(-1, 1, size=t.W.dim)
            d = np.where(rng.random(d.size) < 0.5, np.sign(d), d)
            x[a] = t.A @ out[-1][0][a] + t.B @ res[0].u[a] + t.W.G @ (scale * d * t.W.w_max)
    return out


def _assert_same_step(a, b, tol=1e-9):
    assert (a.N, a.status, a.candidates, a.evaluated) == (b.N, b.status, b.candidates, b.evaluated)
    assert (a.fallback_used, a.guarantee, a.target_reached) == (
        b.fallback_used,
        b.guarantee,
        b.target_reached,
    )
    for ax in a.u:
        np.testing.assert_allclose(a.u[ax], b.u[ax], atol=tol, rtol=0)
    assert dict(a.feasible) == dict(b.feasible)
    for N in a.evaluated:
        assert a.cost[N] == pytest.approx(b.cost[N], rel=tol, abs=tol) or a.cost[N] == b.cost[N] == math.inf
        for ax in a.u:
            ca, cb = a.axis_cost[ax][N], b.axis_cost[ax][N]
            assert (math.isinf(ca) and math.isinf(cb)) or abs(ca - cb) <= tol * max(1.0, abs(cb))


@pytest.mark.parametrize(
    "dN, slope, scale, w",
    [
        (1, False, 1.0, 0.0),
        (None, False, 1.0, 0.0),
        (2, True, 1.0, 0.0),
        (1, False, 8.0, 0.0),
        (1, True, 1.0, 1000.0),
        (None, True, 1.0, 1.0),
        (2, False, 1.0, 1000.0),
        (1, False, 50.0, 1000.0),
    ],
)
def test_compiled_step_equals_the_python_search(tubes, axis_qps, dN, slope, scale, w):
    """Same horizons, statuses, inputs (1e-9) and tables as RobustVHMPC over FastSolver per horizon,
    including the entries the compiled step skipped (solved on request); w: the tube-offset weight."""
    um = _u_max(tubes)
    qps = _with_offset(axis_qps, w)
    fast = RobustVHMPC(qps, dN=dN, solver="fast", u_max=um)
    ref = RobustVHMPC(qps, dN=dN, solver=lambda qp: FastSolver(qp), u_max=um)
    rng = np.random.default_rng(3)
    run = _closed_loop(tubes, [fast, ref], 60, rng, scale=scale, slope=slope)
    assert len(run) >= 20
    statuses = set()
    for _, _, _, (a, b) in run:
        _assert_same_step(a, b)
        statuses.add(a.status)
    if scale > 1.0:
        assert statuses & {StepStatus.FALLBACK_WIDENED, StepStatus.SAFE_INPUT}, statuses
    counts = fast.engine.counts()
    assert sum(c["reach-bound"] for a, c in counts.items() if a != "daqp") > 0


def test_lazy_solutions_equal_the_per_horizon_solver(tubes, axis_qps):
    ctl = RobustVHMPC(axis_qps, dN=None, u_max=_u_max(tubes))
    x = {"x": np.array([-1.5, 0.4, 0.1]), "y": np.array([0.3, 0.0, 0.0]), "z": np.array([1.6, -0.2])}
    r, _ = _reference(0, 30, False)
    res = ctl.step(x, r)
    skipped = sum(s == "skipped" for a in res.solver_status for s in res.solver_status[a].values())
    assert skipped == 0  # the table solved them on request
    for a, qp in axis_qps.items():
        mine = res.solutions(a)
        other = FastSolver(qp).solve(x[a], r[a], res.evaluated)
        for p, q in zip(mine, other):
            assert (p.N, p.feasible) == (q.N, q.feasible)
            if p.feasible:
                assert p.cost == pytest.approx(q.cost, rel=1e-9)
                np.testing.assert_allclose(p.z, q.z, atol=1e-9)
                np.testing.assert_allclose(p.v, q.v, atol=1e-9)
    np.testing.assert_allclose(res.z["x"], res.solution("x", res.N).z, atol=1e-12)
    with pytest.raises(ValueError, match="N: horizon"):
        res.solution("x", 99)


def test_zero_slope_is_the_paper_problem_bit_for_bit(tubes, axis_qps):
    um = _u_max(tubes)
    a, b = RobustVHMPC(axis_qps, dN=1, u_max=um), RobustVHMPC(axis_qps, dN=1, u_max=um)
    x = {"x": np.array([-1.2, 0.0, 0.0]), "y": np.array([0.6, 0.0, 0.0]), "z": np.array([1.4, 0.0])}
    for k in range(25):
        r, _ = _reference(k, 30, False)
        zero = {ax: np.zeros_like(v) for ax, v in r.items()}
        ra, rb = a.step(x, r), b.step(x, r, slope=zero)
        assert ra.N == rb.N
        for ax in x:
            np.testing.assert_array_equal(ra.u[ax], rb.u[ax])
        x = {ax: tubes[ax].A @ x[ax] + tubes[ax].B @ ra.u[ax] for ax in x}


@pytest.mark.parametrize("w", [0.0, 1000.0])
@pytest.mark.parametrize("solver", ["fast", "reference"])
def test_slope_matches_cvxpy(tubes, axis_qps, solver, w):
    """With a non-zero slope (and the tube-offset weight w), the controller's joint costs (eq. 13 against
    r^N, with the offset term) and its pick agree with the independent sparse model solved for every
    evaluated horizon."""
    qps = _with_offset(axis_qps, w)
    ctl = RobustVHMPC(qps, dN=None, solver=solver, u_max=_u_max(tubes))
    truth = {a: SparseClarabel(qp) for a, qp in qps.items()}
    rng = np.random.default_rng(8)
    compared = 0
    for trial in range(4):
        x = {
            "x": np.array([rng.uniform(-1.5, 1.5), rng.uniform(-0.5, 0.5), 0.0]),
            "y": np.array([rng.uniform(-1.0, 1.0), 0.0, 0.0]),
            "z": np.array([rng.uniform(0.6, 1.8), 0.0]),
        }
        r, s = _reference(trial, 30, True)
        s["x"][:, 0] = 0.02  # a slope on a 42-facet axis too
        ctl.reset()
        res = ctl.step(x, r, slope=s)
        assert res.status is StepStatus.OPTIMAL
        J = {}
        for N in res.evaluated[::3] + (res.N,):
            tr = {a: truth[a].solve(x[a], r[a], N, slope=s[a]) for a in axis_qps}
            if all(t.status == "optimal" for t in tr.values()):
                J[N] = 0.5 * N + sum(t.cost for t in tr.values())
                assert res.cost[N] == pytest.approx(J[N], rel=1e-6, abs=1e-6)
                compared += 1
            elif all(t.status in ("optimal", "infeasible") for t in tr.values()):
                assert not res.feasible[N]
        assert res.cost[res.N] <= min(J.values()) + 1e-6
        np.testing.assert_allclose(res.z["z"][res.N], r["z"][res.N], atol=1e-8)  # r^N_N = r_N
    assert compared >= 12


def test_deadline_none_and_generous_deadline_are_identical(tubes, axis_qps):
    um = _u_max(tubes)
    a = RobustVHMPC(axis_qps, dN=2, u_max=um)
    b = RobustVHMPC(axis_qps, dN=2, u_max=um, deadline_ms=1e6)
    for _, _, _, (ra, rb) in _closed_loop(tubes, [a, b], 40, np.random.default_rng(5)):
        _assert_same_step(ra, rb, tol=0.0)
        assert not ra.deadline_hit and not rb.deadline_hit


@pytest.mark.parametrize("solver", ["fast", "reference"])
def test_a_passed_deadline_applies_the_best_found_so_far(tubes, axis_qps, solver):
    """With a deadline shorter than one horizon solve, each step evaluates one horizon: N*_{k-1} - 1 first,
    which Proposition 1 makes feasible (w in W) -- it is applied, with deadline_hit and no guarantee."""
    steps = 30 if solver == "fast" else 8
    ctl = RobustVHMPC(axis_qps, dN=1, solver=solver, u_max=_u_max(tubes), deadline_ms=1e-6)
    run = _closed_loop(tubes, [ctl], steps, np.random.default_rng(6))
    prev = None
    for _, _, _, (res,) in run:
        assert len(res.order) == 1 and res.deadline_hit and not res.guarantee
        if prev is not None and prev.N >= 2:
            assert res.order[0] == prev.N - 1 and res.N == prev.N - 1 and res.status is StepStatus.OPTIMAL
        assert all(
            np.isfinite(u).all() and np.all(np.abs(u) <= tubes[a].u_max + 1e-12) for a, u in res.u.items()
        )
        prev = res if res.N else None


@pytest.mark.parametrize("solver", ["fast", "reference"])
@pytest.mark.parametrize("where", ["x", "r", "slope"])
def test_non_finite_input_gives_the_safe_input(tubes, axis_qps, solver, where):
    ctl = RobustVHMPC(axis_qps, dN=1, solver=solver, u_max=_u_max(tubes))
    x = {"x": np.array([-1.0, 0.0, 0.0]), "y": np.array([0.5, 0.0, 0.0]), "z": np.array([1.2, 0.0])}
    r, s = _reference(0, 30, True)
    first = ctl.step(x, r, slope=s)
    assert first.status is StepStatus.OPTIMAL
    bad_x, bad_r, bad_s = dict(x), dict(r), dict(s)
    if where == "x":
        bad_x["y"] = np.array([np.nan, 0.0, 0.0])
    elif where == "r":
        bad_r["z"] = r["z"].copy()
        bad_r["z"][7, 1] = np.inf
    else:
        bad_s["x"] = s["x"].copy()
        bad_s["x"][3, 0] = np.nan
    res = ctl.step(bad_x, bad_r, slope=bad_s)
    assert res.status is StepStatus.INVALID_INPUT and res.N == 0 and not res.guarantee and res.fallback_used
    for a, qp in axis_qps.items():
        u = res.u[a]
        assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= tubes[a].u_max)
        z, v = first.z[a], first.v[a]
        expect = v[1] if a == "y" and where == "x" else v[1] + qp.K @ (bad_x[a] - z[1])
        np.testing.assert_allclose(u, np.clip(expect, -tubes[a].u_max, tubes[a].u_max), atol=1e-12)
    again = ctl.step(x, r, slope=s)
    assert again.candidates == tuple(range(1, 31)) and not again.guarantee  # a first step again


class _Raising:
    def __init__(self, qp):
        self.qp = qp

    def solve(self, x, r, horizons):
        raise RuntimeError("solver crashed")


class _Garbage:
    def __init__(self, qp):
        self.qp = qp

    def solve(self, x, r, horizons):
        n = self.qp.n
        out = []
        for N in horizons:
            if N % 3 == 0:
                out.append(
                    HorizonSolution(N + 1, True, 1.0, np.zeros((N + 2, n)), np.zeros((N + 1, 1)), "optimal")
                )
            elif N % 3 == 1:
                out.append(HorizonSolution(N, True, 1.0, np.zeros((N, n)), np.zeros((N, 1)), "optimal"))
            else:
                out.append(
                    HorizonSolution(N, True, np.nan, np.zeros((N + 1, n)), np.zeros((N, 1)), "optimal")
                )
        return out


def test_a_raising_or_garbage_solver_degrades_to_the_safe_input(tubes, axis_qps):
    x = {"x": np.array([-1.0, 0.0, 0.0]), "y": np.array([0.5, 0.0, 0.0]), "z": np.array([1.2, 0.0])}
    r, _ = _reference(0, 30, False)
    for factory, status in ((_Raising, StepStatus.SOLVER_ERROR), (_Garbage, StepStatus.SAFE_INPUT)):
        ctl = RobustVHMPC(axis_qps, dN=1, solver=factory, u_max=_u_max(tubes))
        res = ctl.step(x, r)
        assert res.status is status and not res.guarantee and res.N == 0
        assert all(np.isfinite(u).all() for u in res.u.values())
        if factory is _Garbage:
            assert set(res.solver_status["x"].values()) == {"solver-error"}


def test_compiled_layer_failure_degrades_to_the_safe_input(tubes, axis_qps, monkeypatch):
    ctl = RobustVHMPC(axis_qps, dN=1, u_max=_u_max(tubes))

    def broken(*args, **kw):
        raise FloatingPointError("injected")

    monkeypatch.setattr(ctl.engine, "run", broken)
    x = {"x": np.array([-1.0, 0.0, 0.0]), "y": np.array([0.5, 0.0, 0.0]), "z": np.array([1.2, 0.0])}
    res = ctl.step(x, _reference(0, 30, False)[0])
    assert res.status is StepStatus.SOLVER_ERROR and all(np.all(u == 0.0) for u in res.u.values())


def test_guarantee_is_false_once_the_target_is_reached(tubes, axis_qps):
    """N*_{k-1} = 1: the next step searches [1, max(1, dN)] but Proposition 1 says nothing there."""
    qp = axis_qps["z"]
    ctl = RobustVHMPC(qp, dN=1, u_max={"z": tubes["z"].u_max})
    x = np.array([0.3, 0.0])
    r = np.tile([0.0, -0.35], (31, 1))
    seen = False
    for _ in range(40):
        n_prev = ctl.N_prev
        res = ctl.step(x, r)
        if n_prev == 1:
            assert res.target_reached and not res.guarantee and res.candidates == (1,)
            seen = True
            break
        assert res.guarantee == (n_prev is not None and n_prev >= 2)
        x = qp.A @ x + qp.B @ res.u["z"]
    assert seen


def test_no_compilation_inside_the_control_loop(tubes, axis_qps):
    """Every kernel the step uses is loaded at construction: stepping (with and without a slope, reading
    every table and plan) adds no compiled signature."""
    from rvhmpc.mpc import step_kernel as sk

    ctl = RobustVHMPC(axis_qps, dN=None, u_max=_u_max(tubes))
    dispatchers = (sk.control_step, sk.solve_axis_packed, sk.axis_plan)
    before = [len(d.signatures) for d in dispatchers]
    for _, _, _, (res,) in _closed_loop(tubes, [ctl], 5, np.random.default_rng(1), slope=True):
        dict(res.axis_cost["x"]), [res.solutions(a) for a in res.u]
    for _, _, _, (res,) in _closed_loop(tubes, [ctl], 3, np.random.default_rng(2)):
        dict(res.solver_status["z"])
    x = {"x": np.array([-1.0, 0.0, 0.0]), "y": np.array([0.5, 0.0, 0.0]), "z": np.array([1.2, 0.0])}
    r, s = _reference(3, 30, True)
    for arr in (*x.values(), *r.values(), *s.values()):
        arr.setflags(write=False)  # read-only inputs (e.g. from a message buffer)
    odd = {a: np.asfortranarray(v) for a, v in r.items()}  # and other memory layouts
    assert ctl.step(x, r, slope=s).status is StepStatus.OPTIMAL
    assert ctl.step(x, odd).status is StepStatus.OPTIMAL
    assert [len(d.signatures) for d in dispatchers] == before


def test_single_axis_controller_with_arrays(tubes, axis_qps):
    ctl = RobustVHMPC(axis_qps["z"], dN=0, u_max={"z": tubes["z"].u_max})
    res = ctl.step(np.array([1.0, 0.0]), np.tile([0.0, -0.35], (31, 1)))
    assert res.status is StepStatus.OPTIMAL and res.z["z"].shape == (res.N + 1, 2)


def _trace(run):
    """Every number a step reports (horizon, inputs, joint and per-axis costs of the evaluated horizons)."""
    out = []
    for _, _, _, (res,) in run:
        out.append(
            (
                res.N,
                res.evaluated,
                res.status,
                [u.tolist() for u in res.u.values()],
                [res.cost[N] for N in res.evaluated],
                [[res.axis_cost[a][N] for N in res.evaluated] for a in res.u],
            )
        )
    return out


@pytest.mark.parametrize("solver", ["fast", "fast-per-horizon", "daqp-per-horizon"])
def test_reset_gives_a_fresh_controller_bit_for_bit(tubes, axis_qps, solver):
    """After reset() a used controller repeats a fresh one exactly (no warm start survives); the same
    controller after reset_plan() only keeps its warm starts and agrees to rounding."""
    from rvhmpc.mpc.fast import FastSolverSettings

    make = {
        "fast": "fast",
        "fast-per-horizon": lambda qp: FastSolver(qp),
        "daqp-per-horizon": lambda qp: FastSolver(qp, FastSolverSettings(backend="daqp")),
    }[solver]
    um = _u_max(tubes)
    qps = _with_offset(axis_qps, 1000.0)
    used = RobustVHMPC(qps, dN=1, solver=make, u_max=um)
    _closed_loop(tubes, [used], 25, np.random.default_rng(11), slope=True, scale=4.0)  # warm it up
    used.reset()
    fresh = RobustVHMPC(qps, dN=1, solver=make, u_max=um)
    steps = 20 if solver == "fast" else 8
    a = _trace(_closed_loop(tubes, [used], steps, np.random.default_rng(12), slope=True))
    b = _trace(_closed_loop(tubes, [fresh], steps, np.random.default_rng(12), slope=True))
    assert a == b  # exact equality of every float
    if solver == "fast":
        fresh_buffers = RobustVHMPC(qps, dN=1, solver=make, u_max=um).engine.packed
        used.reset()
        mask = used.engine._count_mask()
        np.testing.assert_array_equal(used.engine.packed.SF, fresh_buffers.SF)
        np.testing.assert_array_equal(used.engine.packed.SI[~mask], fresh_buffers.SI[~mask])


def test_reset_plan_keeps_warm_starts_and_restarts_the_search(tubes, axis_qps):
    um = _u_max(tubes)
    ctl = RobustVHMPC(axis_qps, dN=1, u_max=um)
    run = _closed_loop(tubes, [ctl], 12, np.random.default_rng(13))
    assert ctl.N_prev is not None
    pk = ctl.engine.packed
    SF, SI = pk.SF.copy(), pk.SI.copy()
    ctl.reset_plan()
    assert ctl.N_prev is None
    np.testing.assert_array_equal(pk.SF, SF)  # warm starts untouched
    np.testing.assert_array_equal(pk.SI, SI)
    x, r, _, _ = run[-1]
    res = ctl.step(x, r)
    assert res.candidates == tuple(range(1, 31)) and not res.guarantee  # a first step
    fresh = RobustVHMPC(axis_qps, dN=1, u_max=um).step(x, r)
    assert res.N == fresh.N and res.evaluated == fresh.evaluated
    for a in res.u:
        np.testing.assert_allclose(res.u[a], fresh.u[a], atol=1e-9, rtol=0)
    assert ctl.engine.counts()["x"]["seeded"] + ctl.engine.counts()["x"]["verified"] > 0
