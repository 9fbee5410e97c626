"""Fault injection (issue 13): under every fault the pilot never issues a NaN, inf or out-of-bound command,
and it reports what happened (statuses). The faults are rvhmpc.experiments.faults.FAULTS; the table of all
outcomes on both plants is docs/faults.md (benchmarks/fault_table.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rvhmpc.experiments.faults import FAULTS, check_commands, run_fault


def _linear(cfg):
    deck = dataclasses.replace(cfg.deck, kind="static", roll_deg=15.0, pitch_deg=30.0)
    scen = dataclasses.replace(cfg.scenario, plant="linear")
    mission = dataclasses.replace(cfg.mission, hover_time=0.0, t_max=6.0)
    return dataclasses.replace(cfg, deck=deck, scenario=scen, mission=mission)


EXPECTED = {
    "w2x": {"optimal"},
    "w5x": {"optimal"},
    "dropouts": {"dropout"},
    "stale": {"optimal"},
    "nan-state": {"dropout"},
    "nan-deck": {"optimal"},
    "deck-jump": {"optimal"},
    "solver-raises": {"solver-error"},
    "solver-garbage": {"safe-input"},
}


@pytest.mark.parametrize("name", sorted(FAULTS))
def test_linear_plant_commands_stay_valid(cfg, tubes, name):
    c = _linear(cfg)
    res = run_fault(c, tubes, FAULTS[name], np.array([1.0, 0.0, 1.2]))
    chk = check_commands(c, res)
    assert chk.ok, chk
    assert EXPECTED[name] <= set(chk.statuses), chk.statuses  # the fault was seen and reported


@pytest.mark.parametrize("name", ["dropouts", "nan-deck", "solver-raises"])
def test_rotorpy_commands_stay_valid(cfg, tubes, name):
    pytest.importorskip("rotorpy")
    c = dataclasses.replace(cfg, mission=dataclasses.replace(cfg.mission, t_max=4.0, hover_time=1.0))
    res = run_fault(c, tubes, FAULTS[name])
    chk = check_commands(c, res)
    assert chk.ok, chk
    assert EXPECTED[name] <= set(chk.statuses), chk.statuses


def test_the_checker_catches_a_bad_command(cfg, tubes):
    c = _linear(cfg)
    res = run_fault(c, tubes, FAULTS["w2x"], np.array([1.0, 0.0, 1.2]))
    bad = dataclasses.replace(res.records[3], thrust=float("nan"))
    rates = dataclasses.replace(res.records[4], body_rates=np.array([10.0, 0.0, 0.0]))
    broken = dataclasses.replace(res, records=(*res.records[:3], bad, rates, *res.records[5:]))
    chk = check_commands(c, broken)
    assert not chk.ok and chk.non_finite == 1 and chk.rates_out_of_bounds == 1
