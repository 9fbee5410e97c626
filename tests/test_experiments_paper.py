"""The paper experiments on a handful of runs: schedulers agree, trends hold, reports carry the paper."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rvhmpc.experiments.paper import ExperimentRequest
from rvhmpc.experiments.paper.common import config_from_text, to_jsonable
from rvhmpc.experiments.paper.table2 import Table2Settings, run_table2, table2_config

TIMING = ("solve_ms_mean", "solve_ms_std", "solve_ms_max", "solve_ms_median")


def _strip(rows):
    """Rows as plain data without wall-clock fields."""
    return [{k: v for k, v in to_jsonable(r).items() if k not in TIMING} for r in rows]


@pytest.fixture(scope="module")
def dask_address():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    )
    yield cluster.scheduler_address
    cluster.close()


@pytest.fixture(scope="module")
def table2_small(cfg):
    s = Table2Settings(dNs=("0", "1", "all"))
    return run_table2(ExperimentRequest(cfg, runs=4, seed=5, workers=2, progress=False), s)


def test_table2_identical_on_dask(cfg, table2_small, dask_address):
    s = Table2Settings(dNs=("0", "1", "all"))
    on_dask = run_table2(ExperimentRequest(cfg, runs=4, seed=5, scheduler=dask_address, progress=False), s)
    assert _strip(on_dask.runs) == _strip(table2_small.runs)


def test_table2_trends(table2_small, cfg):
    runs = table2_small.runs
    assert all(r.outcome != "error" for r in runs)
    for r in runs:
        if r.dN == "0" and math.isfinite(r.landing_time):  # shrinking horizon: arrival after N0 steps
            assert r.landing_time == pytest.approx(r.first_horizon * cfg.mpc.dt)
            assert r.steps == r.first_horizon
    rows = {r.dN: r for r in table2_small.rows}
    assert rows["all"].total_cost_k.mean <= rows["1"].total_cost_k.mean * (1 + 1e-9)
    solved = {d: np.mean([r.mean_horizons_solved for r in runs if r.dN == d]) for d in rows}
    assert solved["0"] < solved["1"] < solved["all"]
    # ~30 horizons a step against ~2; medians, so a stalled worker on a shared machine cannot flip it
    assert rows["all"].solve_ms_median > 1.5 * rows["0"].solve_ms_median


def test_table2_config_is_the_paper_scenario_and_is_stored(cfg, table2_small):
    c = config_from_text(table2_small.config)
    assert c == dataclasses.replace(table2_config(cfg), mpc=c.mpc)  # the stored config is the runs' one
    assert (c.scenario.plant, c.deck.kind, c.deck.roll_deg, c.deck.pitch_deg) == (
        "linear",
        "static",
        15.0,
        30.0,
    )
    assert (c.touchdown.event, c.mission.descent, c.mission.hover_time) == ("arrival", "none", 0.0)
    # the controller is the base configuration's, solving the paper's problem (no tube-offset weight, no
    # terminal tilt weight)
    assert c.mpc == dataclasses.replace(cfg.mpc, tube_offset_weight=0.0, terminal_tilt_weight=0.0)


@pytest.fixture(scope="module")
def linear(cfg, tubes):
    from rvhmpc.experiments.paper.linear_landing import LinearLanding

    return LinearLanding(table2_config(cfg), tubes)


@pytest.mark.parametrize("dN", [0, 1, None])
def test_linear_landing_is_run_landing_and_its_fast_path_the_same_landing(linear, tubes, dN):
    from rvhmpc.experiments.landing import run_landing
    from rvhmpc.experiments.paper.linear_landing import ArrivalRun

    off = np.array([0.8, -0.4, 1.1])
    linear.run(7, np.array([0.6, 0.7, 1.2]), 1)  # another landing first: the pilot and the plant are reused
    reused = linear.run(42, off, dN)
    ref = run_landing(linear.config(42, dN), tubes, initial_offset=off)
    assert reused.config == ref.config
    assert [r.N for r in reused.records] == [r.N for r in ref.records] and len(reused.steps) > 20
    for a, b in zip(reused.records, ref.records):  # bit for bit: the reuse is exact
        assert all(np.array_equal(a.x[k], b.x[k]) for k in "xyz") and a.cost == b.cost
    assert reused.touchdown.position_error == ref.touchdown.position_error
    fast = linear.run_fast(42, off, dN)
    exact = ArrivalRun.from_result(reused)
    assert not fast.simulated and exact.simulated
    assert (
        fast.horizons == exact.horizons
        and fast.evaluated == exact.evaluated
        and fast.statuses == exact.statuses
    )
    assert fast.outcome is exact.outcome is ref.outcome
    assert fast.touchdown.time == pytest.approx(exact.touchdown.time, abs=1e-12)
    assert fast.touchdown.position_error == pytest.approx(exact.touchdown.position_error, abs=1e-12)
    assert fast.total_cost == pytest.approx(exact.total_cost, rel=1e-12)


def test_both_paths_of_a_linear_landing_run_the_one_session(linear, monkeypatch):
    """run and run_fast are compositions of LandingSession (issue 16: the loop written once)."""
    from rvhmpc.mission import session

    calls = []
    orig = session.LandingSession.run

    def spy(self):
        calls.append(type(self.pilot).__name__)
        return orig(self)

    monkeypatch.setattr(session.LandingSession, "run", spy)
    off = np.array([0.8, -0.4, 1.1])
    fast = linear.run_fast(42, off, 1)
    assert calls == ["ControllerPilot"] and not fast.simulated
    linear.run(42, off, 1)
    assert calls == ["ControllerPilot", "LandingPilot"]


def test_a_landing_that_raises_is_a_failed_row(cfg, monkeypatch):
    from rvhmpc.experiments.paper import linear_landing

    orig = linear_landing.LinearLanding.run_fast

    def flaky(self, seed, offset, dN):
        if offset[0] > 0:
            raise FloatingPointError("synthetic failure")
        return orig(self, seed, offset, dN)

    monkeypatch.setattr(linear_landing.LinearLanding, "run_fast", flaky)
    res = run_table2(
        ExperimentRequest(cfg, runs=6, seed=2, workers=2, progress=False), Table2Settings(dNs=("1",))
    )
    bad = [r for r in res.runs if r.start_x > 0]
    assert bad and all(r.outcome == "error" and "synthetic failure" in r.error for r in bad)
    assert all(r.outcome != "error" for r in res.runs if r.start_x <= 0)
    assert res.rows[0].errors == len(bad)


def test_fig3_identical_on_dask_and_gamma_shortens_the_landing(cfg, dask_address):
    from rvhmpc.experiments.paper.fig3 import Fig3Settings, run_fig3

    s = Fig3Settings(gammas=(0.05, 50.0))
    a = run_fig3(ExperimentRequest(cfg, seed=3, workers=2, progress=False), s)
    b = run_fig3(ExperimentRequest(cfg, seed=3, scheduler=dask_address, progress=False), s)
    assert to_jsonable(a.runs) == to_jsonable(b.runs) and to_jsonable(a.costs) == to_jsonable(b.costs)
    low, high = a.runs
    assert low.outcome == high.outcome == "arrived"
    assert high.arrival_time < low.arrival_time
    chosen = [c for c in a.costs if c.chosen]
    assert all(math.isfinite(c.cost) for c in chosen)
    assert config_from_text(a.config).mpc.dN == 2


def test_feasibility_reproduces_the_horizontal_range_and_brackets_its_boundaries(cfg, tubes):
    from rvhmpc.experiments.paper import feasibility as F

    res = F.run_feasibility(ExperimentRequest(cfg), cases=F.CASES[:1], variants=("ours", "thrust input"))
    rows = {(r.case, r.variant, r.axis): r for r in res.rows}
    flat = rows[("hover, flat deck", "ours", "x")]
    assert flat.lo == pytest.approx(-2.93, abs=0.01) and flat.hi == pytest.approx(2.93, abs=0.01)
    assert rows[("hover, flat deck", "thrust input", "z")].hi == pytest.approx(3.47, abs=0.02)
    prob = F._Problem(cfg, tubes, F.CASES[0], cfg.vehicle.gear_height)
    z = rows[("hover, flat deck", "ours", "z")]
    assert prob.first_horizon(np.array([0.0, 0.0, z.hi - 1e-3])) > 0
    assert prob.first_horizon(np.array([0.0, 0.0, z.hi + 1e-3])) == 0
    moving = F._Problem(cfg, tubes, F.CASES[1], cfg.vehicle.gear_height)
    assert moving.infeasible_axes(np.zeros(3)) == "y"  # -1 m/s against the deck's +2 m/s
    assert moving.first_horizon(np.array([0.0, 1.75, 0.0])) > 0  # starting ahead of the deck in y


def test_table4_and_hardware_identical_on_dask(cfg, dask_address, tmp_path):
    from rvhmpc.experiments.paper.hardware import hardware_config, run_hardware
    from rvhmpc.experiments.paper.table4 import Table4Settings, run_table4
    from rvhmpc.report.experiment_report import write_experiment_report

    s = Table4Settings(
        dNs=("1",), groups=("pi5",), trace_dNs=("0",), methods=("rvhmpc",)
    )  # fixed delays: runs do not depend on timing
    a = run_table4(ExperimentRequest(cfg, runs=2, seed=9, workers=2, progress=False), s)
    b = run_table4(
        ExperimentRequest(cfg, runs=2, seed=9, scheduler=dask_address, progress=False),
        dataclasses.replace(s, trace_dNs=()),
    )
    assert _strip(a.runs) == _strip(b.runs)
    assert all(r.outcome != "error" for r in a.runs)
    (tr,) = a.traces
    offsets = np.abs(np.array([tr.offset_x, tr.offset_y], float))
    assert len(tr.t) == len(tr.N) == offsets.shape[1]
    # eq. (7b): x(k) in z_k(0) + E, so the offset never exceeds E's half-width (the box of E bounds it)
    assert (
        np.nanmax(offsets[0]) <= tr.tube_halfwidth_x + 1e-6
        and np.nanmax(offsets[1]) <= tr.tube_halfwidth_y + 1e-6
    )
    assert a.rows[0].paper_success_rate == pytest.approx(0.708)
    fixed = hardware_config(cfg)
    fixed = dataclasses.replace(fixed, scenario=dataclasses.replace(fixed.scenario, delay="0.0151"))
    h1 = run_hardware(ExperimentRequest(cfg, runs=1, seed=4, workers=1, progress=False), config=fixed)
    h2 = run_hardware(
        ExperimentRequest(cfg, runs=1, seed=4, scheduler=dask_address, progress=False), config=fixed
    )
    assert _strip(h1.runs) == _strip(h2.runs)
    assert all(r.outcome != "error" and r.delay == "0.0151" for r in h1.runs)
    assert config_from_text(h1.config).deck.kind == "stewart_pitch"
    write_experiment_report("table4", a, tmp_path / "t4")
    md = (tmp_path / "t4" / "report.md").read_text()
    assert "70.8 %" in md and "2.20 ± 1.24" in md and "Where the errors come from" in md
    assert "Traced landings" in md and (tmp_path / "t4" / "table4_traces.png").is_file()
    write_experiment_report("hardware", h1, tmp_path / "hw")
    assert (tmp_path / "hw" / "hardware.png").is_file()
    assert "delay `0.0151`" in (tmp_path / "hw" / "report.md").read_text()


def test_report_files_carry_the_paper_and_rerender(table2_small, tmp_path):
    from rvhmpc.report.experiment_report import load_experiment_result, write_experiment_report

    files = write_experiment_report("table2", table2_small, tmp_path)
    assert {f.name for f in files} == {"results.json", "runs.csv", "config.toml", "report.md", "table2.png"}
    md = (tmp_path / "report.md").read_text()
    for paper in ("5.03 ± 0.10", "146.90 ± 2.40", "14.97 ± 9.90", "1.50 ± 0.00"):
        assert paper in md
    assert "Seed: `5`" in md and "numpy" in md and "config.toml" in md
    assert len((tmp_path / "runs.csv").read_text().splitlines()) == 1 + len(table2_small.runs)
    assert config_from_text((tmp_path / "config.toml").read_text()) == config_from_text(table2_small.config)
    name, back = load_experiment_result(tmp_path)
    assert name == "table2" and to_jsonable(back) == to_jsonable(table2_small)


def test_cli_experiment_runs_and_rejects_bad_input(tmp_path, capsys):
    from rvhmpc.cli import main

    out = tmp_path / "fig3"
    assert (
        main(["experiment", "fig3", "--workers", "1", "--out", str(out), "--json", str(tmp_path / "r.json")])
        == 0
    )
    assert (
        (out / "report.md").is_file() and (tmp_path / "r.json").is_file() and (out / "config.toml").is_file()
    )
    assert main(["experiment", "fig3", "--report-only", str(out)]) == 0
    capsys.readouterr()
    for argv, option in (
        (["table2", "--scheduler", "threads"], "--scheduler"),
        (["table2", "--report-only", str(tmp_path / "nothing")], "--report-only"),
        (["table2", "--report-only", str(out)], "--report-only"),  # holds fig3
        (["table2", "--scenarios", "wind"], "--scenarios"),
        (["table4", "--steps", str(tmp_path / "s.json")], "--steps"),
        (["envelope", "--scenarios", "wind,typhoon"], "--scenarios"),
        (["envelope", "--steps", str(tmp_path)], "--steps"),
        (["table2", "--runs", "0"], "--runs"),
        (["table2", "--seed", "-1"], "--seed"),
    ):
        assert main(["experiment", *argv]) == 2, argv
        err = capsys.readouterr().err
        assert option in err and "Traceback" not in err, argv


def test_disturbance_scale_limit_is_where_the_deck_tilt_leaves_x_minus_e(cfg, tubes):
    from rvhmpc.experiments.paper.table2 import disturbance_scale_limit
    from rvhmpc.tube.design import design_axis_tube

    tilt = (math.tan(math.radians(30.0)), math.tan(math.radians(15.0)) / math.cos(math.radians(30.0)))
    s = disturbance_scale_limit(tubes, tilt)
    assert 1.0 < s < 1.2  # the packaged W fits, a 1.0 rad/s tilt-rate bound (10x) cannot
    for factor, sign in ((0.999, 1.0), (1.001, -1.0)):
        tc = dataclasses.replace(cfg.tube, disturbance_scale=s * factor)
        x = design_axis_tube("x", cfg.axes["x"], cfg.mpc, tc)  # designed from scratch at that scale
        assert sign * (x.z_hi[2] - tilt[0]) > 0


def test_table2_starts_clear_the_deck_plane(cfg):
    from rvhmpc.experiments.landing import START_CLEARANCE, start_state
    from rvhmpc.experiments.paper.table2 import deck_normal, start_offset
    from rvhmpc.platform import make_deck

    c = table2_config(cfg)
    n, s = deck_normal(c), Table2Settings()
    deck = make_deck(c)
    for seed in range(300):
        off = np.array(start_offset(np.random.default_rng(seed), s, n, c.vehicle.foot_points))
        assert n @ off >= s.min_clearance and np.min((off + c.vehicle.foot_points) @ n) >= START_CLEARANCE
        start_state(c, deck, off)  # accepted by the landing (a start inside the deck raises)
