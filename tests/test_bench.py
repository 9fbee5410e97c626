"""The benchmark produces the documented rows and verdicts; the fast and reference paths fly the same landing;
the DAQP-loop peer computes the same step as the controller."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rvhmpc.experiments.bench import BenchSettings, CvxpySolver, check_output_path, format_bench, run_bench
from rvhmpc.experiments.bench_peers import DaqpLoop
from rvhmpc.experiments.landing import run_landing
from rvhmpc.mpc.reference import ReferenceSolver
from rvhmpc.mpc.vhmpc import RobustVHMPC


@pytest.fixture(scope="module")
def linear_cfg(cfg):
    return dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, plant="linear"))


@pytest.fixture(scope="module")
def replay(linear_cfg, tubes):
    res = run_landing(linear_cfg, tubes)
    return [(s.x, s.ref) for s in res.steps]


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


def test_daqp_loop_peer_computes_the_controllers_step(axis_qps, tubes, replay):
    """The peer is a real controller step: same N and u as RobustVHMPC on the same evaluated horizons."""
    u_max = {a: t.u_max for a, t in tubes.items()}
    ctl = RobustVHMPC(axis_qps, dN=1, u_max=u_max)
    loop = DaqpLoop(axis_qps, 0.5, u_max)
    for x, r in replay[::4]:
        res = ctl.step(x, r)
        N, u = loop.step(x, r, res.evaluated)
        assert N == res.N
        for a in u:
            np.testing.assert_allclose(u[a], res.u[a], atol=1e-6)


def test_bench_rows_and_verdicts(linear_cfg, tubes, replay):
    settings = BenchSettings(dN_values=(1, "all"), repeats=2, max_slow_steps=3, first_step=False)
    res = run_bench(linear_cfg, tubes, replay[:25], settings)
    assert {(r.solver, r.dN) for r in res.rows} == {
        (s, d) for s in ("fast", "fast-step", "daqp-loop", "reference", "cvxpy") for d in (1, "all")
    }
    for r in res.rows:
        assert r.median_ms > 0 and r.p99_ms >= r.median_ms and r.max_ms >= r.p99_ms
        assert r.ratio_lo <= r.ratio <= r.ratio_hi
    assert next(r for r in res.rows if r.solver == "fast" and r.dN == "all").horizons == 30
    assert 0 < res.fast_offline_bytes < 10e6  # issue target: offline data under 10 MB
    assert {p.dN for p in res.profiles} == {1, "all"}
    assert all(p.compiled_ms > 0 and p.settled for p in res.profiles)
    text = format_bench(res)
    assert "daqp-loop" in text and "acados" in text and "target: dN=1" in text and "target: dN=all" in text


def test_bench_output_path_is_checked_before_any_work(tmp_path):
    with pytest.raises(ValueError, match="--json: .* is a directory"):
        check_output_path(str(tmp_path))
    with pytest.raises(ValueError, match="--json: the directory"):
        check_output_path(str(tmp_path / "missing" / "out.json"))
    check_output_path(str(tmp_path / "out.json"))


def test_bench_settings_are_validated():
    with pytest.raises(ValueError, match="repeats"):
        BenchSettings(repeats=0)
    with pytest.raises(ValueError, match="dN_values"):
        BenchSettings(dN_values=(-1,))
