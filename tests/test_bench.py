"""The benchmark produces the documented rows; the fast and reference paths fly the same landing."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rvhmpc.experiments.bench import CvxpySolver, run_bench
from rvhmpc.experiments.landing import run_landing
from rvhmpc.mpc.reference import ReferenceSolver


@pytest.fixture(scope="module")
def linear_cfg(cfg):
    return dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, plant="linear"))


def test_fast_and_reference_fly_the_same_landing(linear_cfg, tubes):
    runs = {}
    for solver in ("fast", "reference"):
        c = dataclasses.replace(linear_cfg, mpc=dataclasses.replace(linear_cfg.mpc, solver=solver))
        runs[solver] = run_landing(c, tubes)
    fast, ref = runs["fast"], runs["reference"]
    assert fast.success and ref.success
    np.testing.assert_array_equal(fast.horizons, ref.horizons)
    U_f = np.array([s.u for s in fast.steps])
    U_r = np.array([s.u for s in ref.steps])
    np.testing.assert_allclose(U_f, U_r, atol=1e-6)


def test_cvxpy_baseline_agrees_with_reference(axis_qps):
    qp = axis_qps["z"]
    x = np.array([1.0, 0.0])
    r = np.tile([0.0, -0.35], (31, 1))
    a = CvxpySolver(qp).solve(x, r, [25])[0]
    b = ReferenceSolver(qp).solve(x, r, [25])[0]
    assert a.feasible and b.feasible
    assert a.cost == pytest.approx(b.cost, rel=1e-3)  # OSQP's default accuracy


def test_bench_rows(linear_cfg, tubes):
    res = run_landing(linear_cfg, tubes)
    replay = [(s.x, s.ref) for s in res.steps]
    rows, extra = run_bench(linear_cfg, tubes, replay, dN_values=(1, "all"), max_slow_steps=3, repeats=1)
    assert {(r.solver, r.dN) for r in rows} == {(s, d) for s in ("fast", "reference", "cvxpy") for d in (1, "all")}
    for r in rows:
        assert r.median_ms > 0 and r.p99_ms >= r.median_ms and r.max_ms >= r.p99_ms
    assert next(r for r in rows if r.solver == "fast" and r.dN == "all").horizons == 30
    assert 0 < extra["fast_offline_bytes"] < 10e6  # issue target: offline data under 10 MB
