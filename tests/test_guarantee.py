"""The guarantee reported per landing (issue 22): residuals in W, x - z_0 in E, the touchdown bound.

Truths: the linear plant of eq. (11) driven by rates drawn from the flown tube's W has every residual in
W (the residual is G d exactly) and x - z_0 in E at every step; a RotorPy landing does not (its residuals
have velocity components, the paper's W none); the touchdown bound equals E's bounding box computed by
an independent LP (scipy's HiGHS on E's H-representation) combined as documented, plus the prediction
bound's largest entry.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scipy.optimize import linprog
from wdata_synthetic import synthetic_log

from rvhmpc.experiments.landing import run_landing
from rvhmpc.experiments.scenario import Scenario, seen_through
from rvhmpc.experiments.wdata import design_from_data, load_step_log, log_rates, propose_w, step_log
from rvhmpc.mission.guarantee import (
    Guarantee,
    PredictionBound,
    guarantee_failures,
    load_prediction_bound,
    touchdown_bound,
)
from rvhmpc.report.landing_report import format_landing_summary

AXES = ("x", "y", "z")


def _lp_box(E) -> tuple[np.ndarray, np.ndarray]:
    """E's bounding box by LP (HiGHS), independent of Polytope.bounding_box."""
    n = E.A.shape[1]
    lo, hi = np.zeros(n), np.zeros(n)
    for i in range(n):
        c = np.zeros(n)
        c[i] = 1.0
        kw = dict(A_ub=np.asarray(E.A), b_ub=np.asarray(E.b), bounds=[(None, None)] * n, method="highs")
        lo[i] = linprog(c, **kw).fun
        hi[i] = -linprog(-c, **kw).fun
    return lo, hi


def test_touchdown_bound_is_e_box_by_lp_plus_prediction(tubes):
    half = {a: np.maximum(*np.abs(_lp_box(tubes[a].E))) for a in AXES}
    want = {
        "position": np.hypot(half["x"][0], half["y"][0]),
        "tangential_speed": np.hypot(half["x"][1], half["y"][1]),
        "normal_speed": half["z"][1],
        "attitude_deg": np.degrees(max(half["x"][2], half["y"][2])),
    }
    got = touchdown_bound(tubes)
    for k, v in want.items():
        assert got[k] == pytest.approx(v, rel=1e-6, abs=1e-9), k
    err = {a: np.outer(np.arange(1, 31), 1e-3 * np.arange(1, tubes[a].n + 1)) for a in AXES}
    pred = PredictionBound("table_iii", 0.99, err)
    with_pred = touchdown_bound(tubes, pred)
    px, py = half["x"] + err["x"][-1], half["y"] + err["y"][-1]  # the largest j is the last row here
    assert with_pred["position"] == pytest.approx(np.hypot(px[0], py[0]), rel=1e-6)
    assert with_pred["normal_speed"] == pytest.approx(half["z"][1] + err["z"][-1][1], rel=1e-6)
    assert with_pred["attitude_deg"] == pytest.approx(np.degrees(max(px[2], py[2])), rel=1e-6)


def test_verdict_names_what_fails():
    tol = {"position": 0.25, "tangential_speed": 0.5, "normal_speed": 1.0, "attitude_deg": 10.0}
    inside = {"position": 0.1, "tangential_speed": 0.1, "normal_speed": 0.1, "attitude_deg": 1.0}
    assert guarantee_failures(1.0, 1.0, True, inside, tol) == []
    why = guarantee_failures(0.0, 1.0, True, inside, tol)
    assert why == ["W covers 0.0 % of residual vectors"]
    out = dict(inside, position=0.4)
    why = guarantee_failures(1.0, 1.0, True, out, tol)
    assert "the touchdown bound exceeds the tolerance on position" in why
    assert any("not measured" in w for w in guarantee_failures(1.0, 1.0, False, inside, tol))
    g = Guarantee(10, {a: 10 for a in AXES}, 10, 11, 11, inside, inside, tol, "file, 99 %")
    assert g.holds and g.verdict == "guarantee holds"
    g = dataclasses.replace(g, in_w_all=0)
    assert g.verdict == "does not hold: W covers 0.0 % of residual vectors"


def test_packaged_prediction_bound_matches_the_default_setup(cfg):
    pred = load_prediction_bound(cfg)
    assert pred is not None and pred.coverage == pytest.approx(0.99)
    assert pred.error["x"].shape == (cfg.mpc.N_max, 3) and np.all(pred.error["z"] > 0)
    noisy = dataclasses.replace(cfg, deck=dataclasses.replace(cfg.deck, noise_position=0.2))
    assert load_prediction_bound(noisy) is None  # a set-up not measured: no bound, not a wrong one
    exact = dataclasses.replace(cfg, deck=dataclasses.replace(cfg.deck, use_ekf=False))
    assert np.all(load_prediction_bound(exact).worst("x") == 0)


def _data_tubes(cfg, tmp_path):
    log, _ = synthetic_log(runs=2, steps=400, seed=11)
    path = tmp_path / "steps.json"
    path.write_text(json.dumps(log))
    proposals, _, _ = propose_w(cfg, load_step_log(path), 0.99)
    return design_from_data(cfg, proposals)


def test_linear_landing_with_the_tube_files_w_is_inside_w_and_e(cfg, tmp_path):
    """The linear plant draws from the flown tubes' W (a W from data, not the config's): 100 % / 100 %."""
    lin = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, plant="linear"))
    tubes = _data_tubes(lin, tmp_path)
    run = Scenario.compose(lin, tubes)
    for i, a in enumerate(AXES):
        assert np.array_equal(run.plant._disturbance.bounds[i], tubes[a].W.w_max)
    res = run.fly(run.pilot(tubes))
    g = res.guarantee()
    assert g.steps > 10 and g.plan_steps > 10
    assert g.share_w() == 1.0 and all(g.share_w(a) == 1.0 for a in AXES)
    assert g.share_e == 1.0
    # the data tube's W has every component nonzero: the config's W (zero velocity components) would hold
    # none of these residuals, so the check is not vacuous
    paper = {a: np.asarray(lin.axes[a].w_max, float) for a in AXES}
    rates = log_rates(lin, step_log([("lin", 0, res)]))[0]
    assert all(np.mean(np.all(np.abs(rates[a]) <= paper[a] + 1e-12, axis=1)) < 0.5 for a in AXES)
    summary = res.summary()["guarantee"]
    assert summary["in_W"]["all"] == 1.0 and summary["x_minus_z0_in_E"] == 1.0
    assert "residual in W      : 100.0 %" in format_landing_summary(res)


def test_guarantee_residuals_are_wdatas(cfg, tubes):
    """The guarantee's residual rates are those of ``rvhmpc tube --w-from`` (the same step selection)."""
    lin = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, plant="linear"))
    res = run_landing(lin, tubes)
    g = res.guarantee()
    rates = log_rates(lin, step_log([("lin", 0, res)]))[0]
    assert len(rates["x"]) == g.steps > 10
    assert g.share_w() == 1.0 and g.share_e == 1.0


def test_rotorpy_landing_is_not_inside_the_papers_w(cfg, tubes):
    res = run_landing(cfg, tubes)
    g = res.guarantee()
    assert g.steps > 10
    assert g.share_w() < 1.0
    assert not g.holds and "W covers" in g.verdict
    assert "guarantee    : does not hold" in format_landing_summary(res)


def test_state_fault_composes_with_the_state_estimate():
    seen = []

    def estimate(t, s):
        return s + 1.0

    def fault(t, s):
        seen.append(s)
        return None if t == 2.0 else s

    sense = seen_through(estimate, fault)
    assert sense(1.0, 1.0) == 2.0 and sense(2.0, 5.0) is None and seen == [2.0, 6.0]
    assert seen_through(None, fault) is fault and seen_through(estimate, None) is estimate


def test_prediction_bound_covers_held_out_seeds(cfg):
    """The j-step bound fitted on 4 seeds holds >= 99 % - 3 % (the sampling slack: 4 x 80 correlated
    steps per entry) of 3 other seeds' predictions, pooled over j and components, on the default deck."""
    from rvhmpc.experiments.prediction import bound_of, held_out_coverage, prediction_errors

    fit = prediction_errors(cfg, [101, 102, 103, 104], window=4.0)
    assert fit["x"].shape == (4, 80, cfg.mpc.N_max, 3)
    bound = bound_of(fit, 0.99)
    assert all(np.all(bound[a] > 0) for a in AXES)
    held = held_out_coverage(bound, prediction_errors(cfg, [201, 202, 203], window=4.0))
    pooled = np.mean(np.concatenate([held[a].ravel() for a in AXES]))
    assert pooled >= 0.99 - 0.03
    # the fitted bound holds its own samples at the stated share
    own = held_out_coverage(bound, fit)
    assert min(float(own[a].min()) for a in AXES) >= 0.99
