"""A W from data that the tube can carry: vector coverage, a certified tube for it, the CLI's tube file.

The step log is synthetic (:mod:`wdata_synthetic`): eq. (11) driven by known Gaussian rates on every
component, so the residuals recovered from the log are those rates and coverage is checked on truth.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from wdata_synthetic import synthetic_log

from rvhmpc.config import load_config
from rvhmpc.errors import TubeFileError
from rvhmpc.experiments.wdata import design_from_data, load_step_log, log_rates, propose_w
from rvhmpc.tube import load_tubes
from rvhmpc.tube.design import CERTIFICATE_MARGIN_TOLS
from rvhmpc.tube.identify import box_coverage, propose_w_max, propose_w_vectors


@pytest.fixture(scope="module")
def synth(tmp_path_factory):
    log, rates = synthetic_log(runs=4, steps=500, seed=3)
    path = tmp_path_factory.mktemp("wdata") / "steps.json"
    path.write_text(json.dumps(log))
    return path, rates


def test_log_residuals_are_the_driving_rates(synth, cfg):
    path, rates = synth
    pooled, per_scen = log_rates(cfg, load_step_log(path))
    for a in ("x", "y", "z"):
        np.testing.assert_allclose(pooled[a], rates[a], atol=1e-9)
    assert sorted(per_scen) == ["synthetic0", "synthetic1"]


@pytest.mark.parametrize("coverage", [0.9, 0.99])
def test_w_covers_the_stated_share_of_vectors_and_of_a_held_out_half(coverage):
    rng = np.random.default_rng(0)
    rates = rng.normal(0.0, [0.01, 0.1, 0.05], size=(8000, 3)) * rng.uniform(0.5, 1.5, size=(8000, 1))
    fit, held = rates[:4000], rates[4000:]
    w = propose_w_vectors(fit, coverage)
    assert box_coverage(fit, w) >= coverage  # exact by construction (the inverted-CDF quantile)
    assert box_coverage(fit, w) < coverage + 2e-3  # and not more than needed
    # held-out: binomial sd sqrt(c (1 - c) / 4000) <= 0.005
    assert abs(box_coverage(held, w) - coverage) < 0.02
    # the per-component quantile box holds fewer vectors than the stated share (what this fixes)
    assert box_coverage(fit, propose_w_max(fit, coverage)) < coverage - 0.005


def test_vector_box_closed_forms():
    # one component only: the vector box is the component quantile
    r = np.column_stack([np.linspace(-1, 1, 201), np.zeros(201)])
    np.testing.assert_allclose(propose_w_vectors(r, 1.0), [1.0, 0.0])
    # two components that miss at different steps: each 1 of 10 is large; 80 % coverage needs both cut
    r = np.ones((10, 2))
    r[0, 0] = r[1, 1] = 5.0
    w = propose_w_vectors(r, 0.8)
    np.testing.assert_allclose(w, [1.0, 1.0])
    assert box_coverage(r, w) == pytest.approx(0.8)
    w = propose_w_vectors(r, 0.9)  # 9 of 10 vectors: one of the misses must be covered, the box grows
    assert box_coverage(r, w) >= 0.9 and np.all(w >= 5.0 - 1e-12)


def test_proposal_covers_the_log_vectors(synth, cfg):
    path, rates = synth
    proposals, _, _ = propose_w(cfg, load_step_log(path), 0.99)
    for a, p in proposals.items():
        assert np.all(p.w_max > 0)  # every component the data need, velocities included
        assert box_coverage(rates[a], p.w_max) >= 0.99 and p.inside_proposed >= 0.99
        assert p.inside_component < 0.99  # the per-component box does not hold 99 % of the vectors


@pytest.fixture(scope="module")
def data_tubes(synth, cfg):
    path, _ = synth
    proposals, _, _ = propose_w(cfg, load_step_log(path), 0.99)
    return proposals, design_from_data(cfg, proposals)


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_tube_from_data_is_certified_rpi(data_tubes, axis):
    proposals, tubes = data_tubes
    t = tubes[axis]
    assert t.w_source == "data"
    np.testing.assert_array_equal(t.W.w_max, proposals[axis].w_max)
    V, H, h = t.E.vertices(), np.asarray(t.E.A), np.asarray(t.E.b)
    reach = np.max(V @ (H @ t.A_cl).T, axis=0) + np.max(t.W.vertices() @ H.T, axis=0)
    assert np.min((h - reach) / np.linalg.norm(H, axis=1)) >= 0.999 * CERTIFICATE_MARGIN_TOLS * 1e-8
    # a larger W than the paper's (velocity components): a larger tube than the config's
    assert t.E_bounds()[1][0] > 0


def test_cli_writes_a_tube_file_load_tubes_accepts(synth, tmp_path, capsys):
    from rvhmpc.cli import main

    path, _ = synth
    out = tmp_path / "tube.json"
    args = ["tube", "--w-from", str(path), "--coverage", "0.99", "--design", "--out", str(out)]
    assert main([*args, "--no-feasibility"]) == 0
    text = capsys.readouterr().out
    assert "proposed w_max" in text and "CERTIFIED" in text and "guaranteed touchdown bound" in text
    assert "position" in text and "tolerance 0.25 m" in text
    tubes = load_tubes(out)  # the default running config: the file carries its W
    data = json.loads(out.read_text())
    for a in ("x", "y", "z"):
        assert data["axes"][a]["W"]["source"] == "data"
        np.testing.assert_array_equal(tubes[a].W.w_max, data["axes"][a]["W"]["w_max"])
        assert not np.allclose(tubes[a].W.w_max, load_config().axes[a].w_max)

    # a changed number breaks it: a larger W is not what E was certified for, a smaller E is not RPI
    def scale(d, *keys, by):
        leaf = d
        for k in keys[:-1]:
            leaf = leaf[k]
        leaf[keys[-1]] *= by

    for edit, match in [
        (lambda d: scale(d["axes"]["x"]["W"]["w_max"], 1, by=2.0), r"axes\.x\.[EW]"),
        (lambda d: scale(d["axes"]["z"]["E"]["h"], 0, by=0.9), r"axes\.z"),
        (lambda d: d["axes"]["y"]["W"].__setitem__("source", "config"), r"axes\.y\.W\.w_max"),
    ]:
        bad = json.loads(out.read_text())
        edit(bad)
        (tmp_path / "bad.json").write_text(json.dumps(bad))
        with pytest.raises(TubeFileError, match=match):
            load_tubes(tmp_path / "bad.json")


def test_cli_design_needs_w_from(capsys):
    from rvhmpc.cli import main

    assert main(["tube", "--design"]) == 2


def test_land_flies_a_tube_file_and_refuses_a_bad_one(data_tubes, cfg, tmp_path):
    from rvhmpc.cli import main
    from rvhmpc.tube import save_tubes

    _, tubes = data_tubes
    path = save_tubes(tubes, cfg, tmp_path / "tube.json")
    out = tmp_path / "land"
    code = main(["land", "--plant", "linear", "--tube", str(path), "--no-figures", "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    assert code == (0 if summary["success"] else 1) and summary["steps"] > 10
    data = json.loads(path.read_text())
    data["axes"]["x"]["E"]["h"][0] *= 0.5
    path.write_text(json.dumps(data))
    assert main(["land", "--plant", "linear", "--tube", str(path), "--no-figures", "--out", str(out)]) == 2


def test_a_data_tube_holds_the_stated_share_of_held_out_runs(synth, data_tubes, cfg, tmp_path, capsys):
    """W fitted on one log, measured on another with the same disturbances (``--w-in``): ~99 % held."""
    from rvhmpc.cli import main
    from rvhmpc.tube import save_tubes

    _, tubes = data_tubes
    tube = save_tubes(tubes, cfg, tmp_path / "tube.json")
    log, _ = synthetic_log(runs=4, steps=500, seed=4)  # held out: other seeds
    held = tmp_path / "held.json"
    held.write_text(json.dumps(log))
    w_in = {a: t.W.w_max for a, t in tubes.items()}
    proposals, _, _ = propose_w(cfg, load_step_log(held), 0.99, in_use=w_in)
    for a, p in proposals.items():
        # binomial sd of a 99 % share over 1996 vectors is 0.0022; the fit's own sampling error adds ~as much
        assert p.inside_current == pytest.approx(0.99, abs=0.012), (a, p.inside_current)
        np.testing.assert_array_equal(p.w_current, w_in[a])
    assert main(["tube", "--w-from", str(held), "--w-in", str(tube)]) == 0
    text = capsys.readouterr().out
    assert f"in use   w_max = [{', '.join(f'{x:.4g}' for x in w_in['x'])}]" in text
