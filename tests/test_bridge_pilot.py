"""The bridge's pilot adapter: flies like ``rvhmpc land`` (same horizons and touchdown), records its steps."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rvhmpc.bridge.pilot import ControllerPilot, DeckMeasurement, PilotPhase
from rvhmpc.errors import ConfigError
from rvhmpc.plants.base import VehicleState


def test_deck_measurement_shapes_and_finiteness():
    m = DeckMeasurement.from_quaternion(1.0, [0, 0, 0], [0, 0, math.sin(0.1), math.cos(0.1)])
    assert m.finite
    np.testing.assert_allclose(m.euler, [0, 0, 0.2], atol=1e-12)
    bad = DeckMeasurement.from_quaternion(1.0, [0, 0, 0], [float("nan"), 0, 0, 1])
    assert not bad.finite and np.all(np.isnan(bad.euler))
    assert not DeckMeasurement(1.0, [0, float("nan"), 0], [0, 0, 0]).finite
    with pytest.raises(ValueError, match="position"):
        DeckMeasurement(0.0, [0, 0], [0, 0, 0])


def test_pilot_refuses_the_true_deck_mode(cfg, tubes):
    import dataclasses

    c = dataclasses.replace(cfg, deck=dataclasses.replace(cfg.deck, use_ekf=False))
    with pytest.raises(ConfigError, match="deck.use_ekf"):
        ControllerPilot(c, tubes)


def test_phases_follow_engage_and_hover_time(cfg, tubes):
    pilot = ControllerPilot(cfg, tubes, hover_time=0.1)
    v = VehicleState.hover([1.0, 0.0, 2.0], t=0.0)
    assert pilot.step(0.0, v).phase is PilotPhase.HOLD  # not engaged: holds
    for k in range(5):
        pilot.observe(DeckMeasurement(k * 0.05, np.zeros(3), np.zeros(3)))
    pilot.engage(0.2, v)
    assert pilot.step(0.25, v).phase is PilotPhase.HOLD
    s = pilot.step(0.3, v)
    assert s.phase is PilotPhase.LAND and s.record["mpc"]["N"] >= 1 and s.feasible
    json.dumps(s.record, allow_nan=False)  # the record is plain, strict JSON
    assert s.record["deck"]["t"] == pytest.approx(0.3)  # the estimate is brought to the control time


def test_the_pilot_lands_like_rvhmpc_land(cfg, tubes):
    """Same deck, noise draws and plant as run_landing: the same horizons and touchdown (to 1 mm)."""
    pytest.importorskip("rotorpy")
    from rvhmpc.experiments.landing import make_deck, run_landing
    from rvhmpc.plants import RotorPyPlant, TouchdownDetector, VehicleParams

    ref = run_landing(cfg, tubes)
    deck, rng, dt = make_deck(cfg), np.random.default_rng(cfg.scenario.seed), cfg.mpc.dt
    pilot = ControllerPilot(cfg, tubes)

    def measure(t):
        s = deck.state(t)
        pilot.observe(
            DeckMeasurement(t, s.position + rng.normal(0, 0.01, 3), s.euler + rng.normal(0, 0.01, 3))
        )

    for i in range(-400, 0):
        measure(i * dt)
    d0 = deck.state(0.0)
    start = VehicleState.hover(
        d0.position + np.array(cfg.scenario.initial_offset), yaw=float(d0.euler[2]), t=-5.0
    )
    plant = RotorPyPlant(VehicleParams(), seed=cfg.scenario.seed, initial_state=start)
    v = plant.state
    pilot.engage(-5.0, v)
    for _ in range(100):
        v = plant.step(pilot.step(v.t, v).command, dt)
    detector, td, horizons = TouchdownDetector.from_params(VehicleParams()), None, []
    for k in range(400):
        measure(k * dt)
        s = pilot.step(k * dt, v)
        horizons.append(s.record["mpc"]["N"])
        for _ in range(5):
            v = plant.step(s.command, dt / 5)
            td = detector.check(v, deck.state(v.t))
            if td is not None:
                break
        if td is not None:
            break
    assert td is not None
    assert horizons == ref.horizons.tolist()
    assert td.time == pytest.approx(ref.touchdown.time, abs=1e-9)
    assert td.position_error == pytest.approx(ref.touchdown.position_error, abs=1e-3)
    assert td.normal_speed == pytest.approx(ref.touchdown.normal_speed, abs=1e-3)
