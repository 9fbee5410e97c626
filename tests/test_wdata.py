"""W from data: the residuals of eq. (11) on logged runs, the proposal and its coverage.

On the linear plant the controller uses the exact axis states and the plant adds known disturbance
rates, so the residuals recovered from the log are exactly those rates: the proposal at coverage 1 is
their maximum, inside the bound they were drawn from, and it holds every residual it was computed from.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from rvhmpc.experiments.landing import run_landing
from rvhmpc.experiments.wdata import StepLogError, load_step_log, propose_w, step_log
from rvhmpc.tube.identify import box_coverage, component_coverage, propose_w_max


@pytest.fixture(scope="module")
def linear_log(cfg, tubes, tmp_path_factory):
    c = dataclasses.replace(
        cfg,
        scenario=dataclasses.replace(cfg.scenario, plant="linear"),
        mission=dataclasses.replace(cfg.mission, hover_time=1.0),
    )
    runs = []
    for seed in (1, 2, 3):
        c2 = dataclasses.replace(c, scenario=dataclasses.replace(c.scenario, seed=seed))
        runs.append(("linear", seed, run_landing(c2, tubes)))
    path = tmp_path_factory.mktemp("wdata") / "steps.json"
    path.write_text(json.dumps(step_log(runs)))
    return c, path


def test_residuals_are_the_plant_disturbance(linear_log):
    cfg, path = linear_log
    proposals, inside, _ = propose_w(cfg, load_step_log(path), coverage=1.0)
    for a in ("x", "y", "z"):
        p = proposals[a]
        bound = np.asarray(cfg.axes[a].w_max, float)
        assert p.samples > 100
        # every component within the bound the plant drew from, and the drawn part actually explored
        assert np.all(p.w_max <= bound + 1e-9)
        assert np.all(p.w_max[bound > 0] > 0.8 * bound[bound > 0])
        assert np.all(p.w_max[bound == 0] < 1e-9)
        assert p.inside_proposed == 1.0 and p.inside_current == 1.0  # covers the residuals it came from
    assert inside["linear"] == {"x": 1.0, "y": 1.0, "z": 1.0}


def test_only_the_landing_steps_enter(linear_log):
    cfg, path = linear_log
    log = load_step_log(path)
    landing = 0
    for run in log["runs"]:
        phase, t = np.asarray(run["phase"]), np.asarray(run["t"])
        assert "hold" in phase  # the hover before the landing is in the log ...
        consecutive = np.isclose(np.diff(t), cfg.mpc.dt, rtol=0, atol=1e-6)
        landing += int(np.sum(consecutive & (phase[:-1] == "landing")))
    proposals, _, _ = propose_w(cfg, log, coverage=1.0)
    assert all(proposals[a].samples == landing for a in ("x", "y", "z"))  # ... and not in the residuals
    for run in log["runs"]:
        del run["phase"]  # an older log without phases: every consecutive step
    older, _, _ = propose_w(cfg, log, coverage=1.0)
    assert older["x"].samples > landing


def test_a_tighter_w_in_use_is_reported(linear_log):
    cfg, path = linear_log
    half = dataclasses.replace(cfg, tube=dataclasses.replace(cfg.tube, disturbance_scale=0.5))
    _, inside, each = propose_w(half, load_step_log(path), coverage=1.0)
    assert 0.3 < inside["linear"]["x"] < 0.7  # half the box holds about half of uniform tilt-rate samples
    # per component: positions and velocities carry no disturbance (all inside), the tilt rate the same half
    np.testing.assert_array_equal(each["linear"]["x"][:2], [1.0, 1.0])
    assert each["linear"]["x"][2] == pytest.approx(inside["linear"]["x"])


def test_quantile_and_coverage_closed_forms():
    rates = np.column_stack([np.linspace(-1, 1, 101), np.zeros(101)])
    np.testing.assert_allclose(propose_w_max(rates, 1.0), [1.0, 0.0])
    np.testing.assert_allclose(propose_w_max(rates, 0.5), [0.5, 0.0], atol=0.011)
    assert box_coverage(rates, [0.5, 0.0]) == pytest.approx(51 / 101)
    np.testing.assert_allclose(component_coverage(rates, [0.5, 0.0]), [51 / 101, 1.0])
    np.testing.assert_allclose(component_coverage(rates + 1e-3, [0.5, 0.0]), [50 / 101, 0.0])


def test_bad_step_logs_are_named(tmp_path, cfg):
    with pytest.raises(StepLogError, match="--w-from"):
        load_step_log(tmp_path / "none.json")
    bad = tmp_path / "bad.json"
    bad.write_text("[1, 2")
    with pytest.raises(StepLogError, match="bad.json"):
        load_step_log(bad)
    bad.write_text(json.dumps({"format": "rvhmpc-steps/1", "dt": 0.05, "runs": [{"scenario": "a"}]}))
    with pytest.raises(StepLogError, match=r"runs\[0\]\.t"):
        load_step_log(bad)


def test_cli_prints_the_proposal(linear_log, capsys):
    from rvhmpc.cli import main

    _, path = linear_log
    assert main(["tube", "--w-from", str(path), "--coverage", "1"]) == 0
    out = capsys.readouterr().out
    assert "proposed w_max" in out and "[axes.x]" in out and "linear" in out
    assert "per component: p_x 100.0%" in out and "the same per component:" in out and "x.theta" in out
    assert main(["tube", "--w-from", str(path), "--coverage", "2"]) == 2
