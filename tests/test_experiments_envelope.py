"""The envelope campaign (issue 9) and the reuse of one pilot per worker (issue 10's RotorPy kernels).

A handful of RotorPy landings: the campaign gives the same rows on a process pool and on a two-worker
Dask cluster, writes a step log that ``rvhmpc tube --w-from`` reads, counts failure causes, records a run
that raises; a reused pilot lands exactly as a fresh one.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rvhmpc.experiments.envelope import SCENARIOS, EnvelopeRun, scenario_config
from rvhmpc.experiments.paper import ExperimentRequest
from rvhmpc.experiments.paper.common import to_jsonable
from rvhmpc.experiments.paper.envelope import ENVELOPE_SEED, EnvelopeSettings, run_envelope, summarize

#: Campaign seeds used by the tests (of this file and test_experiments_paper); the envelope's default
#: seed is none of them, so the published table is not one the tests were tuned on.
TEST_SEEDS = (1, 2, 3, 4, 5, 6, 9)
SMALL = EnvelopeSettings(runs=2, scenarios=("table3", "delay80"))


@pytest.fixture(scope="module")
def dask_address():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    )
    yield cluster.scheduler_address
    cluster.close()


@pytest.fixture(scope="module")
def small(cfg, tmp_path_factory):
    steps = tmp_path_factory.mktemp("envelope") / "steps.json"
    req = ExperimentRequest(cfg, seed=6, workers=2, progress=False, steps_path=str(steps))
    return run_envelope(req, SMALL), steps


def test_default_seed_is_not_a_test_seed():
    assert ENVELOPE_SEED not in TEST_SEEDS and ENVELOPE_SEED != 0


def test_envelope_identical_on_dask_and_rows_match_their_scenarios(cfg, small, dask_address):
    res, _ = small
    on_dask = run_envelope(ExperimentRequest(cfg, seed=6, scheduler=dask_address, progress=False), SMALL)
    assert to_jsonable(on_dask.runs) == to_jsonable(res.runs)
    assert [r.scenario for r in res.runs] == ["table3", "table3", "delay80", "delay80"]
    assert all(r.outcome != "error" for r in res.runs)
    assert res.runs[0].seed == res.runs[2].seed != res.runs[1].seed  # run i of every scenario shares its seed
    for r in res.runs:  # the start is the scenario's, drawn from the run's seed
        _, start = scenario_config(cfg, SCENARIOS[r.scenario], r.seed)
        assert r.start == tuple(start)
        lo, hi = SCENARIOS[r.scenario].start_low, SCENARIOS[r.scenario].start_high
        assert all(a - 1e-12 <= s <= b + 1e-12 for a, s, b in zip(lo, r.start, hi))
    rows = {r.scenario: r for r in res.rows}
    assert rows["table3"].runs == 2 and rows["table3"].landed == sum(r.success for r in res.runs[:2])
    assert rows["delay80"].target == pytest.approx(39 / 40)
    landed = [r for r in res.runs if r.success]
    assert all(
        r.position_error <= cfg.touchdown.position and r.normal_speed <= cfg.touchdown.normal_speed
        for r in landed
    )


def test_step_log_is_written_and_read_by_w_from(cfg, small):
    from rvhmpc.experiments.wdata import load_step_log, propose_w

    res, steps = small
    log = load_step_log(steps)
    assert [(r["scenario"], r["seed"]) for r in log["runs"]] == [(r.scenario, r.seed) for r in res.runs]
    assert [r["delayed"] for r in log["runs"]] == [False, False, True, True]  # delay80 is left out of W
    proposals, inside, _ = propose_w(cfg, log, coverage=1.0)
    # the landing steps of the two table3 runs (~2.5 s each), not their hover
    assert set(inside) == {"table3"} and all(60 < p.samples < 150 for p in proposals.values())
    assert all(p.inside_proposed == 1.0 for p in proposals.values())


def test_report_has_the_table_the_causes_and_a_figure_per_scenario(small, tmp_path):
    from rvhmpc.report.experiment_report import load_experiment_result, write_experiment_report

    res, _ = small
    files = {f.name for f in write_experiment_report("envelope", res, tmp_path)}
    assert {"envelope_table3.png", "envelope_delay80.png", "report.md", "config.toml"} <= files
    md = (tmp_path / "report.md").read_text()
    for text in (
        "| table3 |",
        "| delay80 |",
        "target (issue 9)",
        "time to commit",
        "Failure causes",
        "2/2: ",
    ):
        assert text in md
    name, back = load_experiment_result(tmp_path)
    assert name == "envelope" and to_jsonable(back) == to_jsonable(res)
    assert "## Guarantee" in md and "Not measured" not in md  # these runs recorded the guarantee
    older = dataclasses.replace(
        res, rows=summarize(tuple(_run("table3", i, "landed") for i in range(3)), ("table3",))
    )
    from rvhmpc.report.envelope_report import guarantee_section

    assert "Not measured" in guarantee_section(
        older
    )  # runs without the figures: said, not a table of "no runs"


def _run(scenario, i, outcome, reasons=(), pos=0.1):
    ok = outcome == "landed"
    nan = math.nan
    return EnvelopeRun(
        scenario,
        i,
        (0.0, 0.0, 1.0),
        outcome,
        ok,
        tuple(reasons),
        pos if outcome != "timeout" else nan,
        0.4,
        0.1,
        2.0,
        1.5,
        0.2,
        0,
        0,
        "",
    )


def test_summary_counts_causes_and_targets():
    runs = [_run("gust", i, "landed") for i in range(35)] + [
        _run("gust", 35, "touchdown-out-of-tolerance", ("position",), 0.3),
        _run("gust", 36, "touchdown-out-of-tolerance", ("position",), 0.4),
        _run("gust", 37, "touchdown-out-of-tolerance", ("attitude", "position"), 0.5),
        _run("gust", 38, "timeout"),
        EnvelopeRun.failed("gust", 39, np.zeros(3), "RuntimeError: boom"),
    ]
    (row,) = summarize(tuple(runs), ("gust",))
    assert (row.runs, row.landed, row.errors) == (40, 35, 1)
    assert [(c.cause, c.count) for c in row.causes] == [
        ("touchdown-out-of-tolerance: position", 2),
        ("error", 1),
        ("timeout", 1),
        ("touchdown-out-of-tolerance: attitude + position", 1),
    ]
    assert row.position_error.max == 0.5 and row.position_error.n == 38  # no touchdown: not counted
    assert row.target == pytest.approx(36 / 40) and row.meets_target is False  # 35 < 36
    (row,) = summarize(tuple(runs[:35]) + tuple(_run("gust", 35 + i, "landed") for i in range(5)), ("gust",))
    assert row.meets_target is True and row.causes == ()


def test_a_run_that_raises_is_recorded(cfg, monkeypatch):
    from rvhmpc.experiments.paper import pilots

    def boom(self, cfg, initial_offset=None):
        raise FloatingPointError("synthetic failure")

    monkeypatch.setattr(pilots.PilotPool, "land", boom)
    res = run_envelope(
        ExperimentRequest(cfg, seed=3, workers=1, progress=False),
        EnvelopeSettings(runs=2, scenarios=("wind",)),
    )
    assert [r.outcome for r in res.runs] == ["error", "error"]
    assert all("synthetic failure" in r.error for r in res.runs) and res.rows[0].errors == 2
    assert res.rows[0].causes[0].cause == "error" and res.rows[0].causes[0].count == 2


def test_unknown_scenario_names_the_option(cfg):
    from rvhmpc.errors import ConfigError

    with pytest.raises(ConfigError, match="--scenarios"):
        run_envelope(ExperimentRequest(cfg, scenarios=("typhoon",), progress=False))


def test_a_reused_pilot_lands_as_a_fresh_one(cfg, tubes):
    from rvhmpc.experiments.landing import run_landing
    from rvhmpc.experiments.paper.pilots import PilotPool

    pool = PilotPool(tubes)
    first, _ = scenario_config(cfg, SCENARIOS["stewart"], 4)
    run, start = scenario_config(cfg, SCENARIOS["table3"], 5)
    pool.land(first, np.array([0.5, -0.5, 1.0]))  # a different landing (deck, phase, start) first
    reused = pool.land(run, start)
    assert pool.built == 1  # the scenarios differ only in what the plant side reads
    fresh = run_landing(run, tubes, initial_offset=start)
    assert reused.config == fresh.config == run
    assert reused.outcome is fresh.outcome and len(reused.records) == len(fresh.records) > 100
    assert [r.N for r in reused.records] == [r.N for r in fresh.records]
    np.testing.assert_array_equal(reused.trajectory, fresh.trajectory)  # bit for bit
    assert reused.touchdown.position_error == fresh.touchdown.position_error


def test_pilots_are_shared_only_between_equal_controller_settings(cfg, tubes):
    from rvhmpc.experiments.paper.pilots import PilotPool, pilot_key

    seed_only = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, seed=7, delay="0.05"))
    windy = dataclasses.replace(cfg, wind=dataclasses.replace(cfg.wind, mean=(3.0, 0.0, 0.0)))
    assert pilot_key(seed_only) == pilot_key(windy) == pilot_key(cfg)
    for changed in (
        dataclasses.replace(cfg, mpc=dataclasses.replace(cfg.mpc, dN=2)),
        dataclasses.replace(cfg, control=dataclasses.replace(cfg.control, delay_compensation=0.08)),
        dataclasses.replace(cfg, deck=dataclasses.replace(cfg.deck, noise_position=0.05)),
        dataclasses.replace(cfg, mission=dataclasses.replace(cfg.mission, hover_time=1.0)),
    ):
        assert pilot_key(changed) != pilot_key(cfg)
    pool = PilotPool(tubes)
    assert pool.get(cfg) is pool.get(seed_only) is pool.get(windy) and pool.built == 1
    assert pool.get(dataclasses.replace(cfg, mpc=dataclasses.replace(cfg.mpc, dN=0))) is not pool.get(cfg)
    assert pool.built == 2 and len(pool) == 2
