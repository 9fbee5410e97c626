"""The terminal-phase weight sum_{N-Nt<=j<N} ||z_j - r_j||^2_Qt (``mpc.terminal_tilt_weight`` over
``mpc.terminal_tilt_steps``) in every solver path.

Truths: the sparse cvxpy model of tests/mpc_truth.py (eq. 6-7 written from the paper plus the term) on the
real 42/16-facet tubes, the feasible set (independent of the weight: every verdict equal to the verdict
without it) and, without the weight, the condensed data bit for bit as before the term existed.
"""

from __future__ import annotations

import dataclasses
import math
from importlib import resources

import numpy as np
import pytest
import tomllib
from test_mpc_real_tubes import landing_instance
from test_mpc_tube_offset import _run_real, _run_reference

from rvhmpc.config import parse_config
from rvhmpc.errors import ConfigError
from rvhmpc.mpc.condensed import condense
from rvhmpc.mpc.fast import FastSolver
from rvhmpc.mpc.types import AxisQP
from rvhmpc.mpc.vhmpc import RobustVHMPC

TILT = np.diag([0.0, 0.0, 100.0])


def _qp(tube, Qt=TILT, Nt: int = 10, w: float = 0.0) -> AxisQP:
    return AxisQP.from_tube(tube, 30, w, Qt, Nt)


# ------------------------------------------------------------------------------------------- validation
def test_the_config_fields_are_validated_and_wired(cfg, tubes):
    data = tomllib.loads(resources.files("rvhmpc").joinpath("data/default.toml").read_text())
    assert (cfg.mpc.terminal_tilt_weight, cfg.mpc.terminal_tilt_steps) == (100.0, 10)
    for bad in (-1.0, math.inf, math.nan):
        d = {**data, "mpc": {**data["mpc"], "terminal_tilt_weight": bad}}
        with pytest.raises(ConfigError, match=r"mpc\.terminal_tilt_weight: must be a finite number >= 0"):
            parse_config(d)
    for bad in (-1, 31, 2.5, True):
        d = {**data, "mpc": {**data["mpc"], "terminal_tilt_steps": bad}}
        with pytest.raises(ConfigError, match=r"mpc\.terminal_tilt_steps: (must be|expected) an integer"):
            parse_config(d)
    mpc = dataclasses.replace(cfg.mpc, terminal_tilt_weight=7.0, terminal_tilt_steps=4)
    ctl = RobustVHMPC.from_tubes(tubes, mpc)
    for a in ("x", "y"):
        np.testing.assert_array_equal(ctl.qps[a].Qt, np.diag([0.0, 0.0, 7.0]))
        assert ctl.qps[a].Nt == 4 and ctl.qps[a].has_terminal_phase
    assert not ctl.qps["z"].has_terminal_phase  # no tilt state on the vertical axis
    off = RobustVHMPC.from_tubes(tubes, dataclasses.replace(cfg.mpc, terminal_tilt_weight=0.0))
    assert not any(qp.has_terminal_phase for qp in off.qps.values())


def test_bad_weights_are_named(tubes):
    t = tubes["x"]
    with pytest.raises(ValueError, match=r"Qt: expected shape \(3, 3\)"):
        _qp(t, np.eye(2))
    with pytest.raises(ValueError, match="Qt: terminal-phase weight of axis 'x' must be positive semi-def"):
        _qp(t, -TILT)
    with pytest.raises(ValueError, match="Nt: terminal-phase steps of axis 'x' must be an integer >= 0"):
        _qp(t, TILT, -1)


def test_stage_weights_cover_the_last_Nt_stages(tubes):
    qp = _qp(tubes["x"], Nt=3)
    N = 8
    heavy = [j for j in range(N + 1) if qp.stage_weight(N, j)[2, 2] > qp.Q[2, 2]]
    assert heavy == [5, 6, 7]  # the terminal stage N is fixed by the equality z_N = r_N
    assert [j for j in range(3) if qp.stage_weight(2, j)[2, 2] > qp.Q[2, 2]] == [0, 1]  # N < Nt


def test_without_the_weight_the_condensed_data_are_unchanged_bit_for_bit(tubes):
    base = condense(AxisQP.from_tube(tubes["x"], 30, 1000.0))
    for qp in (_qp(tubes["x"], TILT, 0, 1000.0), _qp(tubes["x"], np.zeros((3, 3)), 10, 1000.0)):
        c = condense(qp)
        assert not c.has_qt
        for name in ("H", "P", "T", "G", "Gx", "PhiQ"):
            np.testing.assert_array_equal(getattr(c, name), getattr(base, name), err_msg=name)


# ---------------------------------------------------------------------------------- against cvxpy
@pytest.mark.parametrize("w", (0.0, 1000.0))
@pytest.mark.parametrize("axis", ["x", "y"])
def test_fast_layer_with_terminal_weight_agrees_with_cvxpy_on_real_tubes(tubes, axis, w):
    """The compiled kernel on the 42-facet tubes, with and without the tube-offset term, half of the
    instances with an approach slope: identical verdicts, v_0, z_0 and cost within 1e-6."""
    tally = _run_real(_qp(tubes[axis], w=w), n_instances=16, per_instance=4, seed=131 + int(w))
    assert tally.mismatches == 0 and tally.degenerate <= 0.05 * tally.compared, tally.summary()
    assert tally.feasible >= 16 and tally.infeasible >= 6, tally.summary()


def test_daqp_backend_with_terminal_weight_agrees_with_cvxpy(tubes):
    tally = _run_real(_qp(tubes["x"], w=1000.0), n_instances=10, per_instance=4, seed=141, backend="daqp")
    assert tally.mismatches == 0 and tally.feasible >= 12 and tally.infeasible >= 4, tally.summary()


def test_reference_solver_with_terminal_weight_agrees_with_cvxpy(tubes):
    tally = _run_reference(_qp(tubes["x"], w=1000.0), seed=6, horizons=[4, 12, 30])
    assert tally.mismatches == 0 and tally.feasible >= 6, tally.summary()


def test_the_weight_changes_the_plan_not_the_feasible_set(tubes):
    """Verdicts equal with and without the weight; with it the tilt error of the last Nt stages cannot grow
    (the penalty argument: each plan is optimal for its own cost) and does shrink."""
    plain, heavy = FastSolver(_qp(tubes["x"], Nt=0, w=1000.0)), FastSolver(_qp(tubes["x"], w=1000.0))
    rng = np.random.default_rng(8)
    hs = list(range(1, 31))
    errs_plain, errs_heavy = [], []
    for _ in range(20):
        x, r, s = landing_instance(plain.qp, rng)
        for a, b in zip(plain.solve(x, r, hs, slope=s), heavy.solve(x, r, hs, slope=s)):
            assert a.feasible == b.feasible, f"N={a.N}: verdict depends on the terminal weight"
            if a.feasible and a.N > 10:
                j = slice(a.N - 10, a.N)
                errs_plain.append(np.sum((a.z[j, 2] - r[j, 2]) ** 2))
                errs_heavy.append(np.sum((b.z[j, 2] - r[j, 2]) ** 2))
    assert len(errs_plain) >= 50
    assert all(h <= p * (1 + 1e-7) + 1e-10 for p, h in zip(errs_plain, errs_heavy))
    # measured median ratio 0.86 on these landing instances (the tube-offset term holds z_0 at x)
    assert np.median(np.array(errs_heavy) / np.maximum(errs_plain, 1e-12)) < 0.95
