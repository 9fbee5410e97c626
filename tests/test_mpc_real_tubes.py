"""The fast layer on the REAL tubes of the default config (42-facet x/y tubes, 16-facet z tube) against the
independent sparse cvxpy model of tests/mpc_truth.py, and the reachability bound against exact verdicts.

Instances are drawn around landings: a deck moving with a drift and a heave/sway oscillation, the landing
reference of the control layer (deck state plus the touchdown speed on z, the deck attitude on x/y), states
near, mid-way and far from the deck and fast ones, so that short horizons are infeasible, long ones
feasible, and state, input and tube constraints are active at the start, middle and end of the plans. Half
of the instances carry a non-zero approach slope (r^N_j = r_j + (N - j) s_j).
"""

from __future__ import annotations

import logging

import numpy as np
import pytest
from mpc_truth import SparseClarabel, Tally, compare

from rvhmpc.mpc.condensed import condense
from rvhmpc.mpc.fast import FastSolver, FastSolverSettings
from rvhmpc.mpc.kernel_data import build_axis_data
from rvhmpc.mpc.reach import reach_bound

logger = logging.getLogger(__name__)

DT = 0.05
V_LAND = 0.35


def landing_instance(qp, rng) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(x, r, slope) around a landing on a moving deck (see the module docstring)."""
    t = DT * np.arange(qp.N_max + 1)
    kind = rng.choice(["near", "mid", "far", "fast"])
    dist = {"near": 0.15, "mid": 0.8, "far": 2.5, "fast": 1.2}[kind]
    amp, om, ph = rng.uniform(0.0, 0.3), rng.uniform(0.3, 1.5), rng.uniform(0, 2 * np.pi)
    drift = rng.uniform(-1.0, 1.0)
    p = drift * t + amp * np.sin(om * t + ph)
    v = drift + amp * om * np.cos(om * t + ph)
    vmax = 2.5 if kind == "fast" else 0.6
    if qp.n == 3:
        ang = rng.uniform(-0.2, 0.2)
        r = np.c_[p, v, np.full_like(t, ang)]
        x = np.array([rng.uniform(-1, 1) * dist, v[0] + rng.uniform(-vmax, vmax), rng.uniform(-0.35, 0.35)])
        normal = np.sin(ang)
    else:
        r = np.c_[p, v - V_LAND]
        x = np.array([p[0] + dist * rng.uniform(0.3, 1.2), rng.uniform(-vmax, vmax)])
        normal = 1.0
    slope = None
    if rng.random() < 0.5:  # the landing reference approaches the deck along its normal at the landing speed
        slope = np.zeros_like(r)
        slope[:, 0] = V_LAND * DT * normal
    return x, r, slope


def run_real(qp, n_instances: int, per_instance: int, seed: int) -> Tally:
    """Fast solver on all horizons (warm starts carried across instances); a random subset compared."""
    fast, truth = FastSolver(qp), SparseClarabel(qp)
    rng = np.random.default_rng(seed)
    tally = Tally()
    hs = list(range(1, qp.N_max + 1))
    for _ in range(n_instances):
        x, r, s = landing_instance(qp, rng)
        sols = fast.solve(x, r, hs, slope=s)
        for N in rng.choice(hs, size=per_instance, replace=False):
            compare(qp, sols[N - 1], truth, x, r, tally, slope=s)
    logger.info(
        "axis %s (real tube, %d facets): %s; paths %s",
        qp.name,
        qp.E_H.shape[0],
        tally.summary(),
        dict(fast.counts),
    )
    return tally


def test_real_tubes_have_the_documented_facets(axis_qps):
    assert axis_qps["x"].E_H.shape == (42, 3) and axis_qps["y"].E_H.shape == (42, 3)
    assert axis_qps["z"].E_H.shape == (16, 2)


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_fast_layer_agrees_with_cvxpy_on_real_tubes(axis_qps, axis):
    """A few hundred (x, r, slope, N) per run: identical verdicts, plans and costs within 1e-6."""
    tally = run_real(axis_qps[axis], n_instances=30, per_instance=4, seed={"x": 41, "y": 42, "z": 43}[axis])
    assert tally.mismatches == 0
    assert tally.feasible >= 25 and tally.infeasible >= 10, tally.summary()
    assert tally.active_start and tally.active_middle and tally.active_tube, tally.summary()
    assert tally.degenerate <= 0.05 * tally.compared, tally.summary()


@pytest.mark.slow
@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_fast_layer_agrees_with_cvxpy_on_real_tubes_thousands(axis_qps, axis):
    tally = run_real(axis_qps[axis], n_instances=400, per_instance=6, seed={"x": 51, "y": 52, "z": 53}[axis])
    print(f"[real tube, axis {axis}] {tally.summary()}")  # pytest -s report of the statistics
    assert tally.compared == 2400 and tally.mismatches == 0
    assert tally.degenerate <= 0.02 * tally.compared, tally.summary()
    assert tally.active_start and tally.active_middle and tally.active_terminal and tally.active_tube


def _reach_verdicts(data, x, r, backward=True) -> np.ndarray:
    Nm = r.shape[0] - 1
    ok = np.ones(Nm, dtype=np.int8)
    w = [np.empty(x.size) for _ in range(4)]
    FL, FH = np.empty((Nm, x.size)), np.empty((Nm, x.size))
    c = np.array  # the kernel's one compiled signature takes writable C-contiguous arrays
    reach_bound(
        c(x),
        np.ascontiguousarray(r).reshape(-1),
        c(data.A),
        c(data.B),
        c(data.Ai),
        c(data.AiB),
        backward and data.backward,
        c(data.z_lo),
        c(data.z_hi),
        c(data.v_lo),
        c(data.v_hi),
        c(data.ebox),
        Nm,
        ok,
        FL,
        FH,
        *w,
    )
    return ok.astype(bool)


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_reachability_bound_never_rejects_a_feasible_horizon(axis_qps, axis):
    """Against the exact verdicts of the fast layer with the bound switched off (thousands of horizons)
    and against cvxpy on every rejected horizon of the first instances; it must also reject a good part
    of the infeasible horizons (otherwise it is useless)."""
    qp = axis_qps[axis]
    data = build_axis_data(condense(qp), qp)
    assert data.reach and data.backward and np.all(np.isfinite(data.ebox))
    exact = FastSolver(qp, FastSolverSettings(reach_bound=False))
    truth = SparseClarabel(qp)
    rng = np.random.default_rng({"x": 61, "y": 62, "z": 63}[axis])
    hs = list(range(1, qp.N_max + 1))
    rejected = infeasible = checked_truth = forward_only = 0
    for k in range(150):
        x, r, s = landing_instance(qp, rng)
        ok = _reach_verdicts(data, x, r)
        fwd = _reach_verdicts(data, x, r, backward=False)
        assert np.all(ok <= fwd)  # the backward pass only adds rejections
        forward_only += int((~fwd).sum())
        sols = exact.solve(x, r, hs, slope=s)
        for sol in sols:
            infeasible += not sol.feasible
            if not ok[sol.N - 1]:
                rejected += 1
                assert not sol.feasible, f"axis {axis} N={sol.N}: the bound rejects a feasible horizon, x={x}"
                if k < 15:
                    assert truth.solve(x, r, sol.N).status == "infeasible"
                    checked_truth += 1
    logger.info(
        "axis %s: reach bound rejected %d of %d infeasible horizons (forward pass alone: %d)",
        axis,
        rejected,
        infeasible,
        forward_only,
    )
    assert infeasible > 300 and checked_truth > 20
    assert rejected >= 0.3 * infeasible


def test_reachability_bound_closed_form_double_integrator():
    """Closed form on z_{j+1} = z_j + v_j with |v| <= 1, no state bound, E = [-0.1, 0.1]: from x = 0 the
    reach set of z_N is [-(N - 1) - 1 - 0.1, ...] = +-(N + 0.1), so r_N = 5.5 is rejected exactly for
    N <= 5."""
    from rvhmpc.mpc.types import AxisQP

    one = np.ones((1, 1))
    qp = AxisQP(
        "di",
        one,
        one,
        -0.5 * one,
        np.array([[1.0], [-1.0]]),
        np.array([0.1, 0.1]),
        np.array([-np.inf]),
        np.array([np.inf]),
        -one[0],
        one[0],
        one,
        one,
        10,
    )
    data = build_axis_data(condense(qp), qp)
    r = np.full((11, 1), 5.5)
    ok = _reach_verdicts(data, np.zeros(1), r)
    np.testing.assert_array_equal(ok, [False] * 5 + [True] * 5)
    # backward: with |z_j| <= 1 for j < N, z_N = 5.5 needs z_{N-1} >= 4.5: rejected for every N
    qpb = AxisQP(
        "di",
        one,
        one,
        -0.5 * one,
        np.array([[1.0], [-1.0]]),
        np.array([0.1, 0.1]),
        np.array([-1.0]),
        np.array([1.0]),
        -one[0],
        one[0],
        one,
        one,
        10,
    )
    datab = build_axis_data(condense(qpb), qpb)
    assert not _reach_verdicts(datab, np.zeros(1), r).any()
    # r_N = 1.5: N = 1 cannot (z_1 <= 0.1 + 1), N >= 2 can (z_{N-1} = 0.5 is within the box)
    np.testing.assert_array_equal(
        _reach_verdicts(datab, np.zeros(1), np.full((11, 1), 1.5)), [False] + [True] * 9
    )
