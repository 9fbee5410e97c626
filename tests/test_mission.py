"""The landing pilot's phases (hold, approach, commit, go-around) and its latency compensation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rvhmpc.mission import LandingPilot, Phase, PilotEvent
from rvhmpc.mission.latency import LatencyPredictor
from rvhmpc.plants import LinearPlant
from rvhmpc.platform import make_deck
from rvhmpc.types import Command, DeckMeasurement, VehicleState


def _pilot(cfg, tubes, **mission):
    cfg = dataclasses.replace(
        cfg,
        deck=dataclasses.replace(cfg.deck, kind="static", use_ekf=False),
        mission=dataclasses.replace(cfg.mission, **mission),
    )
    return LandingPilot.from_config(cfg, tubes, make_deck(cfg))


def test_hold_then_commit_when_feasible(cfg, tubes):
    pilot = _pilot(cfg, tubes)
    v = VehicleState.hover([1.0, 0.5, 1.5])
    step = pilot.step(-0.05, v)
    assert step.phase is Phase.HOLD and step.mpc is None and pilot.phase is Phase.HOLD
    pilot.engage(0.0)
    step = pilot.step(0.0, v)
    assert (
        step.committed
        and step.phase is Phase.LANDING
        and pilot.t_commit == 0.0
        and pilot.time_to_commit == 0.0
    )
    assert [r.phase for r in pilot.records] == ["hold", "landing"]


def test_approach_flies_towards_the_deck_until_feasible(cfg, tubes):
    pilot = _pilot(cfg, tubes)
    pilot.engage(0.0)
    far = VehicleState.hover([5.0, 0.0, 2.0])
    step = pilot.step(0.0, far)
    assert step.phase is Phase.APPROACH and not step.committed and step.mpc.status.value == "safe-input"
    # the approach command pitches towards the deck (the thrust axis tilts to -x: a negative pitch rate)
    assert step.command.axis_inputs[0] < 0
    near = VehicleState.hover([1.0, 0.0, 1.2], t=0.05)
    step = pilot.step(0.05, near)
    assert step.committed and pilot.time_to_commit == pytest.approx(0.05)


def test_go_around_after_infeasible_steps(cfg, tubes):
    """After mission.go_around_steps landing steps with no feasible horizon, the pilot goes around."""
    pilot = _pilot(cfg, tubes, go_around_steps=3)
    pilot.engage(0.0)
    assert pilot.step(0.0, VehicleState.hover([1.0, 0.0, 1.2])).committed

    def far(k):
        return VehicleState.hover([6.0, 0.0, 3.0], t=0.05 * k)

    phases = [pilot.step(0.05 * k, far(k)).phase for k in range(1, 5)]
    assert phases[:2] == [Phase.LANDING, Phase.LANDING] and phases[2:] == [Phase.APPROACH, Phase.APPROACH]
    assert pilot.go_arounds == 1 and pilot.phase is Phase.APPROACH
    assert pilot.step(0.25, VehicleState.hover([1.0, 0.0, 1.2], t=0.25)).committed  # and commits again
    never = _pilot(cfg, tubes, go_around_steps=0)
    never.engage(0.0)
    never.step(0.0, VehicleState.hover([1.0, 0.0, 1.2]))
    assert (
        all(never.step(0.05 * k, far(k)).phase is Phase.LANDING for k in range(1, 6))
        and never.go_arounds == 0
    )


def test_a_lost_deck_is_a_go_around_until_measured_again(cfg, tubes):
    """No deck measurement fused for mission.deck_lost_time while landing: the pilot goes around (event
    deck-lost), does not commit while the deck stays lost, and commits again once it is measured."""
    deck = make_deck(dataclasses.replace(cfg, deck=dataclasses.replace(cfg.deck, kind="static")))

    def pilot_after_observing(deck_lost_time):
        c = dataclasses.replace(
            cfg,
            deck=dataclasses.replace(cfg.deck, kind="static", use_ekf=True),
            mission=dataclasses.replace(cfg.mission, deck_lost_time=deck_lost_time),
        )
        p = LandingPilot.from_config(c, tubes, deck)
        for k in range(40):  # 2 s of motion capture, up to t = 0
            s = deck.state(0.05 * (k - 39))
            p.observe(DeckMeasurement(0.05 * (k - 39), s.position, s.euler))
        p.engage(0.0)
        return p

    def near(t):
        return VehicleState.hover([1.0, 0.0, 1.2], t=t)

    pilot = pilot_after_observing(0.5)
    assert pilot.step(0.0, near(0.0)).committed and not pilot.deck_lost(0.5)
    steps = [pilot.step(0.05 * k, near(0.05 * k)) for k in range(1, 14)]  # no measurement since t = 0
    lost = [s for s in steps if s.record.event is PilotEvent.DECK_LOST]
    assert pilot.go_arounds == 1 and lost and all(s.phase is Phase.APPROACH for s in lost)
    assert lost[0].record.t == pytest.approx(0.55) and not any(s.committed for s in steps)
    s = deck.state(0.7)
    pilot.observe(DeckMeasurement(0.7, s.position, s.euler))
    assert pilot.step(0.7, near(0.7)).committed  # measured again: commits
    off = pilot_after_observing(0.0)  # the rule off: the same steps never report a lost deck
    off.step(0.0, near(0.0))
    assert not any(off.step(0.05 * k, near(0.05 * k)).record.event for k in range(1, 14))


def test_observe_feeds_the_ekf(cfg, tubes):
    pilot = LandingPilot.from_config(cfg, tubes)
    deck = make_deck(cfg)
    for k in range(40):
        s = deck.state(0.05 * k)
        pilot.observe(DeckMeasurement(0.05 * k, s.position, s.euler))
    est = pilot.predictor.predict(40 * 0.05, 0)[0]
    np.testing.assert_allclose(est.position, deck.state(2.0).position, atol=0.05)


def test_latency_prediction_matches_the_exact_model(cfg):
    """With d = 0.12 s (2.4 periods) the predicted axis states equal the linear plant stepped through the
    commands already issued, each taking effect d after it was computed."""
    d = 0.12
    cfg = dataclasses.replace(
        cfg, control=dataclasses.replace(cfg.control, delay_compensation=d, drag_rate=0.0)
    )
    pred = LatencyPredictor(cfg)
    start = VehicleState.from_euler(0.0, [1.0, -0.5, 2.0], [0.3, -0.2, -0.4], [0.05, -0.08, 0.1])
    plant = LinearPlant.from_config(cfg, initial_state=start)
    rng = np.random.default_rng(1)
    cmds = [Command(20.0, rng.normal(size=3) * 0.3, rng.normal(size=3) * 0.5) for _ in range(8)]
    t_now = 5 * 0.05
    for i in range(6):  # issued at 0, 0.05, ..., 0.25 (the last one now)
        pred.issued(0.05 * i, cmds[i])
    # The truth: from t_now the commands in force are those issued at t_i with t_i + d <= s.
    x0 = plant.exact_axis_states()
    # the plant state at t_now is `start` (we start the plant there); integrate [t_now, t_now + d]
    segments = pred._segments(t_now)
    assert pytest.approx(sum(h for _, h in segments)) == d
    for cmd, h in segments:
        plant.step(cmd, h)
    t_p, v_p, x_p = pred.predict(t_now, start, x0, np.zeros(3), exact=True)
    assert t_p == pytest.approx(t_now + d)
    for a in "xyz":
        np.testing.assert_allclose(x_p[a], plant.exact_axis_states()[a], atol=1e-12)
    # the predicted vehicle state carries the predicted tilt (thrust axis) and position
    b3 = v_p.rotation[:, 2]
    assert b3[0] / b3[2] == pytest.approx(x_p["x"][2], abs=1e-9)
    np.testing.assert_allclose(v_p.position, [x_p["x"][0], x_p["y"][0], x_p["z"][0]])
    # inactive: the input state comes back unchanged
    off = LatencyPredictor(
        dataclasses.replace(cfg, control=dataclasses.replace(cfg.control, delay_compensation=0.0))
    )
    assert off.predict(t_now, start, x0, np.zeros(3))[0] == t_now


def test_dropouts_and_stale_states(cfg, tubes):
    """No state (None) or a stale one: the last command max_dropout_steps times, then a blind hover; the
    next fresh state restarts the MPC with a full search."""
    pilot = _pilot(cfg, tubes, max_dropout_steps=2, max_state_age=0.12)
    pilot.engage(0.0)
    v = VehicleState.hover([1.0, 0.0, 1.2])
    first = pilot.step(0.0, v)
    assert first.committed
    s1 = pilot.step(0.05, None)
    s2 = pilot.step(0.10, v)  # stamped t = 0: 0.10 s old, still fresh (age limit 0.12 s)
    assert s1.record.status == "dropout" and s1.command is first.command
    assert s2.record.status == "optimal"
    s3 = pilot.step(0.20, v)  # 0.20 s old: stale
    s4 = pilot.step(0.25, None)
    s5 = pilot.step(0.30, None)
    assert [s.record.status for s in (s3, s4, s5)] == ["dropout", "dropout", "state-lost"]
    assert s5.command.thrust == pytest.approx(cfg.vehicle.hover_thrust) and not s5.command.body_rates.any()
    fresh = VehicleState.hover([1.0, 0.0, 1.1], t=0.35)
    s6 = pilot.step(0.35, fresh)
    assert s6.mpc is not None and s6.mpc.evaluated == tuple(
        range(1, cfg.mpc.N_max + 1)
    )  # a full search again
    for s in (s1, s3, s4, s5):
        assert np.all(np.isnan(s.record.position)) or s.record.status == "dropout"


def test_commands_stay_within_the_vehicle_limits(cfg, tubes):
    """The guard clips body rates to the vehicle's limits and replaces a non-finite command."""
    pilot = _pilot(cfg, tubes)
    pilot.engage(0.0)
    # a fast-rotating vehicle whose rate lead asks for more than the rate limit
    v = VehicleState.from_euler(0.0, [1.0, 0.0, 1.2], [0, 0, 0], [0.6, -0.5, 0.0], [6.0, -6.0, 3.0])
    step = pilot.step(0.0, v)
    lim = cfg.vehicle.max_body_rates
    assert (
        np.all(np.abs(step.command.body_rates) <= lim + 1e-12)
        and 0 <= step.command.thrust <= cfg.vehicle.max_thrust
    )
    assert np.all(np.abs(step.record.body_rates) <= lim + 1e-12)


def test_physical_latency_prediction_tracks_the_rotorpy_vehicle(cfg):
    """The prediction of a physical vehicle (the commanded rates through the rate loop, the thrust along
    the predicted axis) matches the RotorPy X500 flown through the same commands over a 0.12 s latency.
    The axis inputs the commands were planned with are larger than what their (clipped) rates realise,
    as when the rate limit bites: a prediction from the planned inputs is then far off."""
    pytest.importorskip("rotorpy")
    from rvhmpc.control import axis_states
    from rvhmpc.plants import RotorPyPlant

    d = 0.12
    cfg = dataclasses.replace(cfg, control=dataclasses.replace(cfg.control, delay_compensation=d))
    pred = LatencyPredictor(cfg)
    v = cfg.vehicle
    start = VehicleState.from_euler(
        0.0, [1.0, -0.5, 2.0], [0.8, -0.3, -0.6], [0.1, -0.15, 0.3], [0.4, -0.6, 0.1]
    )
    plant = RotorPyPlant.from_config(cfg, initial_state=start)
    cmds = [
        Command(v.hover_thrust * 1.2, [0.5, -1.0, 0.2], [-3.0, 1.5, 2.0]),
        Command(v.hover_thrust * 0.9, [-1.0, 1.5, 0.0], [3.0, -2.5, -1.5]),
        Command(v.hover_thrust * 1.05, [0.3, 0.4, -0.2], [0.8, 0.6, 0.5]),
    ]
    for i, c in enumerate(cmds):
        pred.issued(-0.05 * (len(cmds) - 1 - i), c)  # issued at -0.10, -0.05, 0.0
    x0 = axis_states(start, 0.0, cfg.control.drag_rate, np.zeros(3), False)
    for cmd, h in pred._segments(0.0):
        plant.step(cmd, h)
    truth = plant.state

    def tilt_error(state):
        return np.degrees(np.arccos(np.clip(state.rotation[:, 2] @ truth.rotation[:, 2], -1, 1)))

    _, v_p, _ = pred.predict(0.0, start, x0, np.zeros(3))
    np.testing.assert_allclose(v_p.position, truth.position, atol=0.01)
    np.testing.assert_allclose(v_p.velocity, truth.velocity, atol=0.03)
    np.testing.assert_allclose(v_p.body_rates, truth.body_rates, atol=0.3)
    assert tilt_error(v_p) < 1.0  # the rate loop is second order (motor lag): 0.7 deg measured
    naive = pred._predict_exact(
        0.0, start, {a: np.array(s) for a, s in x0.items()}, pred._segments(0.0), np.zeros(3)
    )[1]
    assert tilt_error(naive) > 5 * tilt_error(v_p)
