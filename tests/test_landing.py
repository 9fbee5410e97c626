"""UAV landing (Sec. IV-V): the grid of the paper's initial states on the linear plant, the RotorPy
default scenario, computation delay, and bad input."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from rvhmpc.errors import ConfigError
from rvhmpc.experiments.landing import run_landing
from rvhmpc.experiments.simulate import command_segments
from rvhmpc.mission import LandingOutcome
from rvhmpc.types import Command


def _static_deck_cfg(cfg):
    deck = dataclasses.replace(cfg.deck, kind="static", roll_deg=15.0, pitch_deg=30.0)
    scen = dataclasses.replace(cfg.scenario, plant="linear")
    mission = dataclasses.replace(cfg.mission, hover_time=0.0)
    return dataclasses.replace(
        cfg,
        deck=deck,
        scenario=scen,
        mission=mission,
        touchdown=dataclasses.replace(cfg.touchdown, event="arrival"),
    )


#: Deck normal of the Sec. V-A target (roll 15 deg, pitch 30 deg).
_N = np.array(
    [
        math.cos(math.radians(15)) * math.sin(math.radians(30)),
        -math.sin(math.radians(15)),
        math.cos(math.radians(15)) * math.cos(math.radians(30)),
    ]
)
#: Sec. V-A: 1.0 +- 0.5 m above the target, 1.0 +- 0.5 m horizontal offset (in 8 directions). A start
#: must be above the tilted deck's plane (a vehicle below it would be under the deck): we keep the
#: points at least 0.4 m above the plane along its normal.
GRID = [
    (r * math.cos(a), r * math.sin(a), dz)
    for dz in (0.5, 1.0, 1.5)
    for r in (0.5, 1.0, 1.5)
    for a in np.radians([0, 45, 90, 135, 180, 225, 270, 315])
    if _N @ np.array([r * math.cos(a), r * math.sin(a), dz]) >= 0.4
]


def test_grid_covers_the_paper_ranges():
    assert len(GRID) >= 40  # of 72 grid points, those above the deck plane


@pytest.mark.parametrize("offset", GRID)
def test_linear_plant_lands_from_the_paper_grid(cfg, tubes, offset):
    """Sec. V-A: 1.0 +- 0.5 m above, 1.0 +- 0.5 m horizontal, deck roll 15 deg, pitch 30 deg, w in W."""
    c = _static_deck_cfg(cfg)
    res = run_landing(c, tubes, initial_offset=np.array(offset))
    # The analytical model lands when its plan arrives (N* = 1 executed): it always does, with every
    # step feasible in the nominal window (Proposition 1) and the true state in z_k(0) + E.
    assert res.touchdown is not None, res.message
    assert res.outcome in (LandingOutcome.LANDED, LandingOutcome.TOUCHDOWN_OUT_OF_TOLERANCE)
    for s in res.steps:
        assert s.status == "optimal"
        for a, t in tubes.items():
            e = s.x[a] - s.z[a][0]
            assert np.all(t.E.A @ e <= t.E.b + 1e-7), f"t={s.t}: axis {a} left its tube"
    # At arrival x is in r + E: the position error is bounded by the tube's position extent.
    bound = np.linalg.norm(
        [tubes["x"].E_bounds()[1][0], tubes["y"].E_bounds()[1][0], tubes["z"].E_bounds()[1][0]]
    )
    td = res.touchdown
    assert td.position_error <= bound
    assert math.degrees(td.attitude_error) < 10 and abs(td.normal_velocity + 0.35) < 0.25


def test_reference_at_touchdown_is_the_deck_with_landing_velocity(cfg, tubes):
    c = _static_deck_cfg(cfg)
    c = dataclasses.replace(c, deck=dataclasses.replace(c.deck, use_ekf=False))  # the true deck, exactly
    res = run_landing(c, tubes, initial_offset=np.array([1.0, 0.0, 1.0]))
    last = res.steps[-1]
    n = np.array(
        [
            math.cos(math.radians(15)) * math.sin(math.radians(30)),
            -math.sin(math.radians(15)),
            math.cos(math.radians(15)) * math.cos(math.radians(30)),
        ]
    )
    r0 = np.array([last.ref["x"][0, 1], last.ref["y"][0, 1], last.ref["z"][0, 1]])
    np.testing.assert_allclose(r0, -0.35 * n, atol=1e-9)  # static deck: velocity = v_z_land n
    p0 = np.array([last.ref["x"][0, 0], last.ref["y"][0, 0], last.ref["z"][0, 0]])
    np.testing.assert_allclose(p0, 0.2 * n, atol=1e-9)  # deck centre + gear height along n
    # the linear plant is eq. (11) itself: its exact tilt states carry no drag or estimate, so the reference
    # keeps the deck's flat tilt whatever control.tilt_reference says
    np.testing.assert_allclose(last.ref["x"][0, 2], n[0] / n[2], atol=1e-9)
    np.testing.assert_allclose(last.ref["y"][0, 2], -n[1] / n[2], atol=1e-9)


def test_rotorpy_default_scenario_lands(cfg, tubes):
    pytest.importorskip("rotorpy")
    res = run_landing(cfg, tubes)
    assert res.success, (res.message, res.reasons)
    assert res.touchdown.position_error < cfg.touchdown.position
    assert res.touchdown.time < 5.0


def test_land_cli_writes_report(tmp_path, capsys):
    pytest.importorskip("rotorpy")
    from rvhmpc.cli import main

    rc = main(["land", "--out", str(tmp_path)])
    assert rc == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["success"] and summary["touchdown"]["position_error_m"] < 0.25
    for f in ("fig7_trajectory_3d.png", "fig8_states.png", "fig9_cost_per_horizon.png", "summary.txt"):
        assert (tmp_path / f).stat().st_size > 300


def test_command_segments_apply_the_delay():
    a = Command(20.0, np.zeros(3), np.zeros(3))
    b = Command(21.0, np.ones(3), np.ones(3))
    c = Command(22.0, np.ones(3), np.ones(3))
    # no command yet: the first applies at once
    seg, act = command_segments(None, [(0.0, b)], 0.0, 0.05)
    assert seg == [(b, 0.05)] and act is b
    # 20 ms delay: the previous command for 20 ms, then the new one
    pending = [(0.07, b)]
    seg, act = command_segments(a, pending, 0.05, 0.05)
    assert seg[0][0] is a and seg[0][1] == pytest.approx(0.02) and seg[1][0] is b and act is b and not pending
    # 120 ms delay (longer than a period): nothing new for two periods, then the command at t + 0.12
    pending = [(0.12, b), (0.17, c)]
    seg, act = command_segments(a, pending, 0.0, 0.05)
    assert seg == [(a, 0.05)] and act is a and len(pending) == 2
    seg, act = command_segments(a, pending, 0.05, 0.05)
    assert len(seg) == 1 and seg[0][0] is a and seg[0][1] == pytest.approx(0.05)
    seg, act = command_segments(a, pending, 0.10, 0.05)
    assert seg[0][0] is a and seg[0][1] == pytest.approx(0.02) and seg[1][0] is b and pending == [(0.17, c)]


def test_delay_changes_the_rotorpy_run(cfg, tubes):
    pytest.importorskip("rotorpy")
    c = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, delay="0.03"))
    res = run_landing(c, tubes)
    base = run_landing(cfg, tubes)
    assert res.touchdown is not None
    assert not np.allclose(res.trajectory[-1, 1:4], base.trajectory[-1, 1:4])


def test_unreachable_deck_amplitude_is_refused(cfg, tubes):
    c = dataclasses.replace(cfg, deck=dataclasses.replace(cfg.deck, amplitude_scale=2.0))  # 40 deg pitch
    with pytest.raises(ConfigError, match=r"deck\.amplitude_scale.*pitch"):
        run_landing(c, tubes)


def test_never_feasible_is_its_own_outcome(cfg, tubes):
    """From 8 m the approach (1.5 m/s) cannot bring the state into the feasible set before a 2 s t_max."""
    c = dataclasses.replace(
        cfg,
        scenario=dataclasses.replace(cfg.scenario, plant="linear"),
        mission=dataclasses.replace(cfg.mission, hover_time=0.0, t_max=2.0),
    )
    res = run_landing(c, tubes, initial_offset=np.array([8.0, 0.0, 2.5]))
    assert res.outcome is LandingOutcome.NEVER_FEASIBLE and not res.success and res.time_to_commit is None
    assert "never feasible" in res.message and all(r.phase == "approach" for r in res.records)


def test_approach_commits_from_far_away(cfg, tubes):
    """From 3.5 m lateral (beyond the 2.93 m of Sec. V-B) the vehicle approaches, commits, and lands."""
    c = dataclasses.replace(
        cfg,
        scenario=dataclasses.replace(cfg.scenario, plant="linear"),
        mission=dataclasses.replace(cfg.mission, hover_time=0.0),
    )
    res = run_landing(c, tubes, initial_offset=np.array([3.5, 0.0, 2.0]))
    assert res.records[0].phase == "approach" and res.time_to_commit > 0
    assert res.success, res.message


def test_unknown_plant_is_a_usage_error(tmp_path, capsys):
    from rvhmpc.cli import main

    assert main(["land", "--plant", "gazebo", "--out", str(tmp_path)]) == 2
    assert "--plant" in capsys.readouterr().err


def test_delay_on_the_linear_plant_is_simulated(cfg, tubes):
    """The linear plant integrates any duration exactly, so a computation delay applies to it too."""
    c = _static_deck_cfg(cfg)
    base = run_landing(c, tubes, initial_offset=np.array([1.0, 0.0, 1.0]))
    c = dataclasses.replace(c, scenario=dataclasses.replace(c.scenario, delay="0.03"))
    late = run_landing(c, tubes, initial_offset=np.array([1.0, 0.0, 1.0]))
    assert late.touchdown is not None and base.touchdown is not None
    assert not np.allclose(late.trajectory[-1, 1:4], base.trajectory[-1, 1:4])


def test_rotorpy_approach_commits_from_3_5_m_and_lands(cfg, tubes):
    """Beyond the feasible set of Sec. V-B (2.93 m from hover), the X500 approaches, commits and lands."""
    pytest.importorskip("rotorpy")
    res = run_landing(cfg, tubes, initial_offset=np.array([3.5, 0.0, 2.0]))
    assert res.time_to_commit is not None and res.time_to_commit > 0
    assert any(r.phase == "approach" for r in res.records)
    assert res.success, res.message
