"""The bridge's use of the LandingPilot (warm-up) and a flight read back from its log as a LandingResult."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rvhmpc.bridge.flightlog import FlightLogWriter, read_flight_log
from rvhmpc.bridge.replay import config_from_log, landing_result_from_log
from rvhmpc.bridge.runner import warm_up
from rvhmpc.bridge.touchdown import touchdown_from_dict, touchdown_to_dict
from rvhmpc.config import config_to_dict
from rvhmpc.mission import LandingOutcome, LandingPilot
from rvhmpc.platform import make_deck
from rvhmpc.types import DeckMeasurement, VehicleState


def _fly(pilot, deck, n=12):
    """Observe, hold two steps, engage, land a few steps from a fixed state; the commands."""
    out = []
    for k in range(40):
        s = deck.state(0.05 * k)
        pilot.observe(DeckMeasurement(0.05 * k, s.position, s.euler))
    v = VehicleState.hover([1.0, -0.3, 1.2], t=2.0)
    for k in range(n):
        t = 2.0 + 0.05 * k
        if k == 2:
            pilot.engage(t)
        v = dataclasses.replace(v, t=t)
        out.append(pilot.step(t, v).command)
    return out


def test_warm_up_leaves_the_pilot_as_new(cfg, tubes):
    """warm_up runs a hold and an MPC step (compiling the kernels), then resets: the pilot then flies as a new
    one (to rounding: the solvers keep their workspaces, which moves the last bit of a few commands)."""
    deck = make_deck(cfg)
    warmed = LandingPilot.from_config(cfg, tubes)
    assert warm_up(warmed) > 0.0
    assert not warmed.records and warmed.phase.value == "hold" and warmed.t_engaged is None
    a, b = _fly(warmed, deck), _fly(LandingPilot.from_config(cfg, tubes), deck)
    for x, y in zip(a, b):
        np.testing.assert_allclose(
            [x.thrust, *x.body_rates], [y.thrust, *y.body_rates], rtol=1e-12, atol=1e-12
        )


@pytest.fixture(scope="module")
def landing(cfg, tubes):
    pytest.importorskip("rotorpy")
    from rvhmpc.experiments.landing import run_landing

    odd = dataclasses.replace(  # None-valued fields round-trip through their TOML keywords
        cfg,
        mpc=dataclasses.replace(cfg.mpc, dN=None),
        deck=dataclasses.replace(cfg.deck, phase=None),
        bridge=dataclasses.replace(cfg.bridge, deadline=None, hover_thrust=0.5),
    )
    return run_landing(odd, tubes)


def _write_log(path, res, t_engaged, summary):
    with FlightLogWriter(path, {"config": config_to_dict(res.config)}) as log:
        log.event(t_engaged, "engage", "landing engaged")
        for k, r in enumerate(res.records):
            log.step(
                {"k": k, "t": r.t + t_engaged, "pilot": dataclasses.replace(r, t=r.t + t_engaged).to_dict()}
            )
        if summary is not None:
            log.summary(summary)
    return read_flight_log(path)


def test_a_flight_log_reads_back_as_the_landing_it_recorded(landing, tubes, tmp_path):
    res, t0 = landing, 25.6
    td = dataclasses.replace(res.touchdown, time=res.touchdown.time + t0)
    summary = {
        "outcome": "landed",
        "message": res.message,
        "failed_criteria": [],
        "t_engaged": t0,
        "touchdown": touchdown_to_dict(td),
        "time_to_commit": res.time_to_commit,
        "go_arounds": 0,
    }
    log = _write_log(tmp_path / "f.jsonl", res, t0, summary)
    back = landing_result_from_log(log, tubes)
    assert config_from_log(log) == res.config and back.config == res.config
    assert (
        back.outcome is LandingOutcome.LANDED and back.success and back.time_to_commit == res.time_to_commit
    )
    assert len(back.records) == len(res.records) and len(back.steps) == len(res.steps)
    for a, b in zip(back.records, res.records):
        assert a.t == pytest.approx(b.t, abs=1e-9) and a.phase == b.phase and a.N == b.N and a.cost == b.cost
        np.testing.assert_array_equal(a.position, b.position)
        for axis in b.x:
            np.testing.assert_array_equal(a.x[axis], b.x[axis])
    assert back.touchdown.time == pytest.approx(res.touchdown.time, abs=1e-9)
    assert back.touchdown.position_error == res.touchdown.position_error and back.touchdown.on_deck
    np.testing.assert_array_equal(back.touchdown.position_offset_deck, res.touchdown.position_offset_deck)
    assert back.cumulative_cost == pytest.approx(res.cumulative_cost, rel=1e-12)
    assert back.trajectory.shape == (len(res.records), 10)
    assert back.summary()["touchdown"]["attitude_error_deg"] == pytest.approx(
        math.degrees(res.touchdown.attitude_error)
    )


@pytest.mark.parametrize(
    ("summary", "outcome"),
    [
        (None, LandingOutcome.ABORTED),
        (
            {"outcome": "aborted", "message": "m", "abort": {"reason": "never-feasible"}},
            LandingOutcome.NEVER_FEASIBLE,
        ),
        (
            {"outcome": "aborted", "message": "m", "abort": {"reason": "landing-timeout"}},
            LandingOutcome.TIMEOUT,
        ),
        ({"outcome": "aborted", "message": "m", "abort": {"reason": "geofence"}}, LandingOutcome.ABORTED),
        (
            {"outcome": "missed-deck", "message": "m", "failed_criteria": ["off_deck"]},
            LandingOutcome.MISSED_DECK,
        ),
    ],
)
def test_how_a_flight_ended_maps_to_a_landing_outcome(landing, tubes, tmp_path, summary, outcome):
    back = landing_result_from_log(_write_log(tmp_path / "f.jsonl", landing, 0.0, summary), tubes)
    assert back.outcome is outcome and not back.success and back.reasons
    assert back.touchdown is None


def test_touchdown_reports_round_trip(landing):
    td = landing.touchdown
    back = touchdown_from_dict(touchdown_to_dict(td))
    for f in dataclasses.fields(td):
        np.testing.assert_array_equal(getattr(back, f.name), getattr(td, f.name))
