"""The experiments that compare controllers (issue 17): Table IV with both methods side by side, and the
ablation of each departure from the paper's problem.

Truths: the departure table as data (a variant's configuration has exactly the departures its name
leaves on; the paper variant none, the rvhmpc variant all); the same seeds give the same starts in every
method and variant; a Table IV run separately per method and merged equals the run of both; the reports
name the method of every row.
"""

from __future__ import annotations

import dataclasses

import pytest

from rvhmpc.config import load_config
from rvhmpc.config.method import DEPARTURES, departures, method_name
from rvhmpc.errors import ConfigError
from rvhmpc.experiments.ablation import AblationSettings, run_ablation, variant_config, variant_names
from rvhmpc.experiments.paper import ExperimentRequest
from rvhmpc.experiments.paper.common import to_jsonable, with_method
from rvhmpc.experiments.paper.table4 import Table4Settings, merge_table4, run_table4
from rvhmpc.report.experiment_report import load_experiment_result, write_experiment_report


def _strip(runs):
    """The runs without their wall-clock figures."""
    return [dataclasses.replace(r, solve_ms_median=0.0, solve_ms_max=0.0) for r in runs]


def test_with_method_sets_exactly_the_departure_fields(cfg):
    paper = with_method(cfg, "paper")
    assert departures(paper) == () and method_name(paper) == "paper"
    assert paper == load_config(method="paper")
    assert with_method(paper, "rvhmpc") == cfg  # back to the packaged default's values
    other = dataclasses.replace(cfg, mpc=dataclasses.replace(cfg.mpc, dN=4))
    assert with_method(other, "paper").mpc.dN == 4  # the rest of the configuration is kept
    with pytest.raises(ConfigError, match="method"):
        with_method(cfg, "ours")


def test_each_variant_switches_off_its_departure_alone(cfg):
    names = variant_names()
    assert names[0] == "rvhmpc" and names[-1] == "paper" and len(names) == len(DEPARTURES) + 2
    assert departures(variant_config(cfg, "rvhmpc")) == DEPARTURES
    assert departures(variant_config(cfg, "paper")) == ()
    for d in DEPARTURES:
        left = departures(variant_config(cfg, f"no {d.name}"))
        assert d not in left and len(left) == len(DEPARTURES) - 1, d.name
    with pytest.raises(ConfigError, match="variant"):
        variant_config(cfg, "no such")


def test_table4_runs_both_methods_on_the_same_starts_and_merges(cfg, tmp_path):
    s = Table4Settings(dNs=("1",), groups=("pi5",), trace_dNs=())  # fixed delays: no timing in the runs
    both = run_table4(ExperimentRequest(cfg, runs=1, seed=9, workers=1, progress=False), s)
    assert [r.method for r in both.rows] == ["paper", "rvhmpc"]
    assert set(both.method_configs) == {"paper", "rvhmpc"} and all(r.runs == 1 for r in both.rows)
    p, q = both.runs
    assert (p.method, q.method) == ("paper", "rvhmpc") and (p.start_x, p.seed) == (q.start_x, q.seed)
    alone = [
        run_table4(ExperimentRequest(cfg, runs=1, seed=9, workers=1, progress=False, method=m), s)
        for m in ("paper", "rvhmpc")
    ]
    merged = merge_table4(alone)
    assert _strip(merged.runs) == _strip(both.runs) and merged.method_configs == both.method_configs
    with pytest.raises(ValueError, match="two results"):
        merge_table4([alone[0], alone[0]])
    write_experiment_report("table4", both, tmp_path)
    md = (tmp_path / "report.md").read_text()
    assert "| paper | pi5 | 1 |" in md and "| rvhmpc | pi5 | 1 |" in md and "closest:" in md
    assert (tmp_path / "config-paper.toml").is_file() and "The cost column" in md
    name, back = load_experiment_result(tmp_path)
    assert name == "table4" and to_jsonable(back) == to_jsonable(both)


def test_ablation_pairs_runs_across_variants_and_reports_them(cfg, tmp_path):
    s = AblationSettings(runs=1, scenarios=("table3",), variants=("rvhmpc", "paper"))
    res = run_ablation(ExperimentRequest(cfg, seed=5, workers=1, progress=False), s)
    a, b = res.runs
    assert (a.variant, b.variant) == ("rvhmpc", "paper") and a.seed == b.seed
    assert all(r.outcome != "error" for r in res.runs)
    assert (
        res.rows[1].departures_off == tuple(d.name for d in DEPARTURES) and res.rows[0].departures_off == ()
    )
    write_experiment_report("ablation", res, tmp_path)
    md = (tmp_path / "report.md").read_text()
    assert "| `paper` |" in md and "no tube-offset" in md and (tmp_path / "ablation.png").is_file()
    with pytest.raises(ConfigError, match="--method"):
        run_ablation(ExperimentRequest(cfg, runs=1, progress=False, method="paper"), s)


def test_an_older_results_configuration_is_completed_with_the_defaults(cfg):
    from rvhmpc.experiments.paper.common import completed_config, config_text

    text = config_text(cfg)
    assert completed_config(text) == (cfg, ())
    lines = text.splitlines()
    tube = lines.index("[tube]")
    gain = next(i for i in range(tube, len(lines)) if lines[i].startswith("gain = "))
    older = "\n".join(lines[:gain] + lines[gain + 1 :])
    assert completed_config(older) == (cfg, ("tube.gain",))


def test_the_hardware_median_run_is_the_lower_middle_landed_run():
    from pathlib import Path

    from rvhmpc.report.hardware_report import median_run

    _, result = load_experiment_result(Path(__file__).resolve().parents[1] / "docs/results/hardware")
    errors = sorted(r.position_error for r in result.runs if r.success)
    run = median_run(result)
    assert run.success and run.position_error == errors[(len(errors) - 1) // 2]
    assert median_run(dataclasses.replace(result, runs=())) is None


def test_cli_ablation_refuses_bad_scenarios_and_a_method(capsys, tmp_path):
    from rvhmpc.cli import main

    for argv, option in (
        (["--scenarios", "typhoon"], "--scenarios"),
        (["--method", "paper", "--runs", "1", "--scenarios", "table3"], "--method"),
    ):
        assert main(["experiment", "ablation", "--out", str(tmp_path / "a"), *argv]) != 0, argv
        err = capsys.readouterr().err
        assert option in err and "Traceback" not in err, argv
