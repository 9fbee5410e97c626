"""Horizon search of eq. (7g), Proposition 1 (recursive feasibility) under sampled disturbances, fallback."""

from __future__ import annotations

import os

import numpy as np
import pytest

from rvhmpc.mpc.vhmpc import RobustVHMPC, StepStatus, candidate_horizons

SOLVER = os.environ.get("RVHMPC_TEST_SOLVER", "fast")
N_STEPS = int(os.environ.get("RVHMPC_TEST_STEPS", "10000"))


def test_candidate_window_rules():
    assert candidate_horizons(None, 1, 30) == tuple(range(1, 31))  # first step: full range
    assert candidate_horizons(10, 1, 30) == (8, 9, 10)
    assert candidate_horizons(10, 0, 30) == (9,)  # shrinking horizon
    assert candidate_horizons(30, 2, 30) == (27, 28, 29, 30)
    assert candidate_horizons(2, 2, 30) == (1, 2, 3)
    assert candidate_horizons(1, 0, 30) == (1,)  # target reached: the search still returns N = 1
    assert candidate_horizons(10, None, 30) == tuple(range(1, 31))  # all horizons


def _episode_starts(rng, n):
    return [
        np.array([rng.uniform(-1.5, 1.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.1, 0.1)]) for _ in range(n)
    ]


def _draw_w(t, rng, scale=1.0):
    """A disturbance in scale * W: a vertex half of the time, else a uniform interior point."""
    d = rng.uniform(-1, 1, size=t.W.dim)
    if rng.random() < 0.5:
        d = np.sign(d)
    return t.W.G @ (scale * d * t.W.w_max)


def _run_closed_loop(tube, ctl, rng, n_steps, scale=1.0, ref_speed=0.2):
    """Episodes from random feasible starts to a moving, tilted target; returns per-step records."""
    qp = ctl.qps[tube.axis]
    records = []
    while len(records) < n_steps:
        ctl.reset()
        x = _episode_starts(rng, 1)[0][: qp.n]
        t0 = len(records)
        for k in range(80):
            j = np.arange(qp.N_max + 1) + k
            r = np.zeros((qp.N_max + 1, qp.n))
            r[:, 0] = ref_speed * 0.05 * j
            r[:, 1] = ref_speed
            if qp.n == 3:
                r[:, 2] = 0.25
            N_prev = ctl.N_prev
            res = ctl.step(x, r)
            records.append((N_prev, res, x.copy()))
            if res.target_reached or len(records) >= n_steps:
                break
            w = _draw_w(tube, rng, scale)
            x_next = tube.A @ x + tube.B @ res.u[tube.axis] + w
            if res.z[tube.axis] is not None and scale <= 1.0:
                # RPI: the true state stays in z_k(1) + E.
                e = x_next - res.z[tube.axis][1]
                assert np.all(tube.E.A @ e <= tube.E.b + 1e-7)
            x = x_next
        assert len(records) > t0
    return records


@pytest.mark.parametrize("axis", ["x", "z"])
def test_recursive_feasibility_10000_steps(tubes, axis_qps, axis):
    """Proposition 1: with w in W, N*_{k-1} - 1 is always feasible; no fallback ever needed."""
    tube = tubes[axis]
    ctl = RobustVHMPC(axis_qps[axis], gamma=0.5, dN=1, solver=SOLVER, u_max={axis: tube.u_max})
    rng = np.random.default_rng(11)
    records = _run_closed_loop(tube, ctl, rng, N_STEPS if axis == "x" else N_STEPS // 2)
    n_checked = 0
    for N_prev, res, _ in records:
        if res.target_reached:  # N*_{k-1} = 1: the target was reached, Proposition 1 ends here
            continue
        assert res.status is StepStatus.OPTIMAL, (N_prev, res.feasible)
        assert not res.fallback_used and not res.deadline_hit
        # Proposition 1 covers exactly the steps after a plan with N* >= 2 (not the first step)
        assert res.guarantee == (N_prev is not None and N_prev >= 2)
        if N_prev is not None and N_prev >= 2:
            assert res.feasible[N_prev - 1]
            n_checked += 1
        u = res.u[axis]
        assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= tube.u_max + 1e-9)
    assert n_checked > 0.8 * len(records)


def test_recursive_feasibility_with_reference_solver(tubes, axis_qps):
    tube = tubes["x"]
    ctl = RobustVHMPC(axis_qps["x"], gamma=0.5, dN=0, solver="reference", u_max={"x": tube.u_max})
    rng = np.random.default_rng(12)
    records = _run_closed_loop(tube, ctl, rng, 150)
    for N_prev, res, _ in records:
        if res.target_reached:
            continue
        assert res.status is StepStatus.OPTIMAL
        if N_prev is not None and N_prev >= 2:
            assert res.candidates == (N_prev - 1,) and res.N == N_prev - 1  # shrinking horizon


def test_disturbances_outside_W_use_the_fallback_and_never_nan(tubes, axis_qps):
    tube = tubes["x"]
    ctl = RobustVHMPC(axis_qps["x"], gamma=0.5, dN=1, solver="fast", u_max={"x": tube.u_max})
    rng = np.random.default_rng(13)
    records = _run_closed_loop(tube, ctl, rng, 3000, scale=3.0)
    statuses = {res.status for _, res, _ in records}
    assert StepStatus.FALLBACK_WIDENED in statuses or StepStatus.SAFE_INPUT in statuses
    for _, res, _ in records:
        u = res.u["x"]
        assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= tube.u_max + 1e-9)
        if res.status is not StepStatus.OPTIMAL:
            assert not res.guarantee and res.fallback_used


def test_safe_input_when_nothing_is_feasible(tubes, axis_qps):
    tube = tubes["x"]
    ctl = RobustVHMPC(axis_qps["x"], gamma=0.5, dN=1, solver="reference", u_max={"x": tube.u_max})
    r = np.zeros((31, 3))
    res = ctl.step(np.array([1.0, 0.0, 0.0]), r)
    assert res.status is StepStatus.OPTIMAL
    far = np.array([40.0, 0.0, 0.0])  # unreachable in 30 steps
    res2 = ctl.step(far, r)
    assert res2.status is StepStatus.SAFE_INPUT and res2.N == 0
    assert not any(res2.feasible.values())
    assert np.all(np.isfinite(res2.u["x"])) and abs(res2.u["x"][0]) <= tube.u_max[0]
    assert res2.evaluated == tuple(range(1, 31))


def test_joint_horizon_over_axes(tubes, axis_qps):
    """Eq. (13): one N for all axes; cost = gamma N + sum_i J_i; infeasible on one axis -> N infeasible."""
    ctl = RobustVHMPC(axis_qps, gamma=0.5, dN=1, solver="reference")
    x = {"x": np.array([1.0, 0, 0]), "y": np.array([-0.5, 0, 0]), "z": np.array([1.2, 0])}
    r = {"x": np.zeros((31, 3)), "y": np.zeros((31, 3)), "z": np.tile([0, -0.35], (31, 1))}
    res = ctl.step(x, r)
    for N, J in res.cost.items():
        if res.feasible[N]:
            assert J == pytest.approx(0.5 * N + sum(res.axis_cost[a][N] for a in "xyz"))
        else:
            assert J == np.inf and any(res.axis_cost[a][N] == np.inf for a in "xyz")
    feasible = [N for N, f in res.feasible.items() if f]
    assert res.N == min(feasible, key=lambda N: res.cost[N])
    assert not res.feasible[1]  # 1.2 m in one step is impossible for z


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"gamma": -1.0}, "gamma"),
        ({"dN": -1}, "dN"),
        ({"solver": "osqp"}, "solver"),
        ({"deadline_ms": 0.0}, "deadline_ms"),
    ],
)
def test_bad_construction(axis_qps, kwargs, match):
    with pytest.raises(ValueError, match=match):
        RobustVHMPC(axis_qps["x"], **kwargs)


def test_bad_step_input(axis_qps):
    ctl = RobustVHMPC(axis_qps["x"], solver="reference")
    r = np.zeros((31, 3))
    with pytest.raises(ValueError, match="x: expected shape"):
        ctl.step(np.zeros(4), r)
    with pytest.raises(ValueError, match="r: expected a reference of shape"):
        ctl.step(np.zeros(3), np.zeros((30, 3)))
    multi = RobustVHMPC(axis_qps, solver="reference")
    with pytest.raises(ValueError, match="missing axes"):
        multi.step({"x": np.zeros(3)}, {"x": r})


def test_a_nan_plan_never_reaches_the_output(axis_qps):
    """Last line of defence: a (buggy) solver returning NaN gives a finite, bounded input."""
    from rvhmpc.mpc.types import HorizonSolution

    class NaNSolver:
        def __init__(self, qp):
            self.qp = qp

        def solve(self, x, r, horizons):
            n = self.qp.n
            return [
                HorizonSolution(N, True, 1.0, np.full((N + 1, n), np.nan), np.full((N, 1), np.nan), "optimal")
                for N in horizons
            ]

    ctl = RobustVHMPC(axis_qps["x"], solver=NaNSolver, u_max={"x": [3.8]})
    res = ctl.step(np.zeros(3), np.zeros((31, 3)))
    assert np.all(np.isfinite(res.u["x"])) and abs(res.u["x"][0]) <= 3.8
