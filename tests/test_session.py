"""The landing session (rvhmpc.mission.session) on fake ports, and the judge (rvhmpc.mission.judge).

A scripted vehicle (it hovers where it is and reports a touchdown when told, or raises LandingAborted) and a
recording deck source drive the real pilot through every outcome of the one session of simulation and
flight: landed, out of tolerance, missed deck, never feasible, timeout, aborted.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rvhmpc.mission import LandingOutcome, LandingPilot
from rvhmpc.mission.judge import flight_log_outcome, judge_no_touchdown, judge_touchdown
from rvhmpc.mission.schedule import Schedule
from rvhmpc.mission.session import LandingAborted, LandingSession, SteppedClock
from rvhmpc.mission.touchdown import TouchdownReport
from rvhmpc.platform import make_deck
from rvhmpc.platform.sensing import DeckSensor
from rvhmpc.types import VehicleState

#: 0.1 s of observation, 0.1 s of hold, 0.5 s of landing at most (mpc.dt = 0.05 s).
SCHEDULE = Schedule(observe=0.2, hold=0.1, t_max=0.5)
#: Inside the feasible region of Sec. V-B: the pilot commits at the engage.
NEAR = (1.0, -0.5, 1.2)
#: Beyond what the approach can bring into the feasible region within t_max.
FAR = (8.0, 0.0, 2.5)


def _report(position_error=0.05, on_deck=True, t=0.2) -> TouchdownReport:
    return TouchdownReport(
        time=t,
        position_error=position_error,
        position_offset_deck=np.array([position_error, 0.0]),
        relative_velocity=np.array([0.0, 0.0, -0.4]),
        normal_velocity=-0.4,
        tangential_velocity=np.zeros(3),
        attitude_error=0.01,
        clearance=-0.001,
        contact_foot=0,
        on_deck=on_deck,
    )


class ScriptedVehicle:
    """Hovers where it starts; at the ``touch_at``-th landing step reports ``report`` (or raises
    ``abort_at``)."""

    def __init__(self, position, touch_at=None, report=None, abort_at=None) -> None:
        self.state = VehicleState.hover(np.asarray(position, float), t=-SCHEDULE.hold)
        self.touch_at, self.report, self.abort_at = touch_at, report, abort_at
        self.landing_steps, self.holds = 0, 0

    def sense(self, t):
        self.state = dataclasses.replace(self.state, t=t)
        return self.state, None

    def hold(self, command, dt):
        self.holds += 1

    def land(self, t, step, dt):
        self.landing_steps += 1
        if self.landing_steps == self.abort_at:
            raise LandingAborted("the operator took the vehicle")
        return self.report if self.landing_steps == self.touch_at else None

    def arrival(self):  # pragma: no cover - touchdown.event = "contact" here
        raise AssertionError("no arrival scoring with contact touchdowns")

    def trajectory(self):
        return np.zeros((self.landing_steps, 10))


class RecordingDeck:
    """A deck sensor that records the vehicle states it was given (a camera needs them)."""

    def __init__(self, sensor: DeckSensor) -> None:
        self.sensor, self.seen = sensor, []

    def measure(self, t, vehicle=None):
        self.seen.append((t, vehicle))
        return self.sensor.measure(t, vehicle)


@pytest.fixture(scope="module")
def world(cfg, tubes):
    c = dataclasses.replace(
        cfg,
        deck=dataclasses.replace(cfg.deck, kind="static", use_ekf=False),
        scenario=dataclasses.replace(cfg.scenario, plant="linear"),
    )
    deck = make_deck(c)
    return c, tubes, deck


def _fly(world, vehicle, clock=None):
    c, tubes, deck = world
    pilot = LandingPilot.from_config(c, tubes, deck)
    source = RecordingDeck(DeckSensor.from_config(c, deck, np.random.default_rng(0)))
    res = LandingSession(pilot, vehicle, source, clock=clock, schedule=SCHEDULE).run()
    return res, source


def test_a_touchdown_within_tolerance_lands(world):
    vehicle = ScriptedVehicle(NEAR, touch_at=3, report=_report())
    res, source = _fly(world, vehicle)
    assert res.outcome is LandingOutcome.LANDED and res.success and res.reasons == ()
    assert res.message.startswith("touchdown on the deck at t = 0.20 s: position error 0.050 m")
    assert vehicle.holds == 2 and vehicle.landing_steps == 3  # hold from -0.1 s, engage at 0
    assert [r.phase for r in res.records] == ["hold", "hold", "landing", "landing", "landing"]
    assert res.time_to_commit == 0.0 and res.t_engaged == 0.0 and res.exit_code == 0
    # the deck was observed from -0.2 s on, each time with the vehicle's state
    assert [round(t, 9) for t, _ in source.seen] == [-0.2, -0.15, -0.1, -0.05, 0.0, 0.05, 0.1]
    assert all(v is not None for _, v in source.seen)


def test_a_touchdown_beyond_a_tolerance_is_out_of_tolerance(world):
    res, _ = _fly(world, ScriptedVehicle(NEAR, touch_at=2, report=_report(position_error=0.5)))
    assert res.outcome is LandingOutcome.TOUCHDOWN_OUT_OF_TOLERANCE and not res.success
    assert res.reasons == ("position",) and res.exit_code == 1


def test_a_foot_on_the_deck_edge_is_a_miss(world):
    res, _ = _fly(world, ScriptedVehicle(NEAR, touch_at=2, report=_report(on_deck=False)))
    assert res.outcome is LandingOutcome.MISSED_DECK and res.reasons == ("off_deck",)
    assert "ON THE DECK'S EDGE (a miss)" in res.message


def test_never_committing_within_t_max_is_never_feasible(world):
    vehicle = ScriptedVehicle(FAR)
    res, _ = _fly(world, vehicle)
    assert res.outcome is LandingOutcome.NEVER_FEASIBLE and res.time_to_commit is None
    assert "never feasible" in res.message and "t_max = 0.5 s" in res.message
    assert vehicle.landing_steps == 10  # every step of [0, t_max)
    assert {r.phase for r in res.records if r.t >= 0} == {"approach"}


def test_no_touchdown_after_committing_is_a_timeout(world):
    vehicle = ScriptedVehicle(NEAR)
    res, _ = _fly(world, vehicle)
    assert res.outcome is LandingOutcome.TIMEOUT and res.time_to_commit == 0.0
    assert res.message == "no touchdown within t_max = 0.5 s" and res.reasons == (res.message,)
    assert vehicle.landing_steps == 10


def test_a_port_that_aborts_ends_the_session_aborted(world):
    vehicle = ScriptedVehicle(NEAR, touch_at=5, report=_report(), abort_at=2)
    res, _ = _fly(world, vehicle)
    assert res.outcome is LandingOutcome.ABORTED and res.message == "the operator took the vehicle"
    assert vehicle.landing_steps == 2 and res.touchdown is None and res.exit_code == 1


def test_the_session_steps_on_its_clock(world):
    """A clock with only part of the schedule: the session steps exactly its ticks."""

    class ShortClock(SteppedClock):
        def ticks(self, schedule):
            return ((k, t) for k, t in super().ticks(schedule) if k <= 1)

    c = world[0]
    vehicle = ScriptedVehicle(NEAR)
    res, source = _fly(world, vehicle, clock=ShortClock(c.mpc.dt))
    assert vehicle.landing_steps == 2 and len(res.records) == 4 and len(source.seen) == 6
    assert res.outcome is LandingOutcome.TIMEOUT


def test_the_schedule_from_mission(cfg):
    s = Schedule.from_config(cfg.mission)
    assert (s.observe, s.hold, s.t_max, s.engage) == (
        cfg.mission.observe_time,
        cfg.mission.hover_time,
        cfg.mission.t_max,
        0.0,
    )
    dt = 0.05
    steps = s.steps(dt)
    assert steps[0] == -round(max(s.observe, s.hold) / dt) and steps[-1] == round(s.t_max / dt) - 1
    assert s.start_time(dt) == -s.hold_steps(dt) * dt
    assert s.engage_due(s.hold - 1e-12) and not s.engage_due(s.hold - 1e-3)
    assert s.expired(s.t_max + 1e-6) and not s.expired(s.t_max)


def test_the_judge_classifies_and_words_every_ending(cfg):
    tol = cfg.touchdown
    assert judge_touchdown(_report(), tol).outcome is LandingOutcome.LANDED
    miss = judge_touchdown(_report(position_error=0.5, on_deck=False), tol)
    assert miss.outcome is LandingOutcome.MISSED_DECK and miss.reasons == ("off_deck", "position")
    flown = judge_touchdown(_report(), tol, how="vehicle reports ON_GROUND")
    assert flown.message.startswith("touchdown on the deck (vehicle reports ON_GROUND) at t = 0.20 s")
    never = judge_no_touchdown(False, 3.0, cfg.mpc)
    assert never.outcome is LandingOutcome.NEVER_FEASIBLE and f"N <= {cfg.mpc.N_max}" in never.message
    assert judge_no_touchdown(True, 3.0, cfg.mpc).outcome is LandingOutcome.TIMEOUT
    # flight logs: the outcome as written, and the older logs' aborts by their reason
    assert flight_log_outcome("never-feasible") is LandingOutcome.NEVER_FEASIBLE
    assert flight_log_outcome("aborted", "landing-timeout") is LandingOutcome.TIMEOUT
    assert flight_log_outcome("aborted", "geofence") is LandingOutcome.ABORTED


def test_the_pilot_swaps_its_solver_keeping_the_rest_of_mpc(world):
    """The fault table's faulty solver goes in through the pilot, and [mpc]'s deadline stays (it was
    dropped when the fault table rebuilt the controller itself)."""
    c, tubes, deck = world
    c = dataclasses.replace(c, mpc=dataclasses.replace(c.mpc, deadline_ms=7.5))
    pilot = LandingPilot.from_config(c, tubes, deck)
    before = pilot.controller.mpc
    pilot.use_solver("reference")
    after = pilot.controller.mpc
    assert after is not before and after.engine is None and set(after.solvers) == {"x", "y", "z"}
    assert (after.deadline_ms, after.gamma, after.dN, after.qps) == (7.5, before.gamma, before.dN, before.qps)
    # deck.use_ekf = false here: the ideal predictor's estimate is the true deck
    np.testing.assert_array_equal(pilot.deck_estimate(0.3).position, deck.state(0.3).position)
    assert len(pilot.predict_deck(0.3, 4)) == 5


def test_a_trajectory_reads_by_column_name():
    from rvhmpc.mission.records import TRAJECTORY_COLUMNS, Track

    rows = np.arange(30.0).reshape(3, 10)
    track = Track.of(rows)
    assert len(TRAJECTORY_COLUMNS) == 10 and len(track) == 3
    np.testing.assert_array_equal(track.t, rows[:, TRAJECTORY_COLUMNS.index("t")])
    np.testing.assert_array_equal(track.position[:, 2], rows[:, TRAJECTORY_COLUMNS.index("z")])
    np.testing.assert_array_equal(track.deck_position[:, 0], rows[:, TRAJECTORY_COLUMNS.index("deck_x")])
    np.testing.assert_array_equal(track.deck_euler[:, 2], rows[:, TRAJECTORY_COLUMNS.index("deck_yaw")])
    later = track.after(rows[1, 0])
    assert len(later) == 2 and later.t[0] == rows[1, 0]
    assert len(Track.of(None)) == 0
