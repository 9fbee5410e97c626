"""The realistic vehicle (issue 22): ``[plant]`` departures reach the simulated vehicle only, and
``[state_estimate]`` gives the controller the delayed, biased, noisy state it describes."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rvhmpc.config import load_config, parse_config
from rvhmpc.constants import GRAVITY
from rvhmpc.errors import ConfigError
from rvhmpc.plants.state_estimate import StateEstimate
from rvhmpc.types import Command, VehicleState

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib
from importlib import resources


def _data():
    return tomllib.loads(resources.files("rvhmpc").joinpath("data/default.toml").read_text())


FIELDS = [
    ("plant", "mass_scale", 1.25, 0.0),
    ("plant", "mass_scale", 0.9, float("nan")),
    ("plant", "thrust_scale", 0.8, -1.0),
    ("plant", "drag_scale", 2.0, 10.0),
    ("plant", "rate_gain_scale", 0.5, 0.0),
    ("plant", "motor_time_constant_scale", 2.0, 5.0),
    ("state_estimate", "position_std", 0.02, -0.01),
    ("state_estimate", "velocity_std", 0.05, float("inf")),
    ("state_estimate", "attitude_std_deg", 1.0, 20.0),
    ("state_estimate", "latency", 0.03, -0.01),
    ("state_estimate", "latency", 0.2, 0.6),
    ("state_estimate", "position_bias", [0.05, 0.0, -0.02], [2.0, 0.0, 0.0]),
    ("state_estimate", "velocity_bias", [0.0, 0.1, 0.0], [0.0, float("nan"), 0.0]),
]


@pytest.mark.parametrize(
    "section, key, valid, invalid", FIELDS, ids=[f"{s}.{k}-{v}" for s, k, v, _ in FIELDS]
)
def test_fields_load_and_refuse(section, key, valid, invalid):
    data = _data()
    data[section][key] = valid
    got = getattr(getattr(parse_config(data), section), key)
    assert got == (tuple(valid) if isinstance(valid, list) else valid)
    data = _data()
    data[section][key] = invalid
    with pytest.raises(ConfigError, match=rf"{section}\.{key}"):
        parse_config(data)


def test_a_simulated_vehicle_that_cannot_hover_is_refused_on_load():
    data = _data()
    data["plant"]["mass_scale"] = 1.5
    data["plant"]["thrust_scale"] = 0.6
    with pytest.raises(ConfigError, match=r"plant\.mass_scale: .* thrust limit"):
        parse_config(data)


def test_defaults_are_neutral_and_exact():
    cfg = load_config()
    assert cfg.plant.neutral and cfg.state_estimate.exact
    assert StateEstimate.from_config(cfg, np.random.default_rng(0)) is None


def test_plant_vehicle_applies_every_factor_and_refuses_a_vehicle_that_cannot_hover():
    from rvhmpc.plants.vehicle import plant_vehicle

    cfg = load_config()
    v = cfg.vehicle
    p = dataclasses.replace(
        cfg.plant,
        mass_scale=1.2,
        thrust_scale=0.9,
        drag_scale=2.0,
        rate_gain_scale=0.5,
        motor_time_constant_scale=3.0,
    )
    s = plant_vehicle(v, p)
    assert s.mass == pytest.approx(1.2 * v.mass) and s.k_eta == pytest.approx(0.9 * v.k_eta)
    assert s.k_m == pytest.approx(0.9 * v.k_m) and s.inertia == v.inertia
    assert s.drag_coefficients == pytest.approx(tuple(2 * c for c in v.drag_coefficients))
    assert (s.k_d, s.k_z) == pytest.approx((2 * v.k_d, 2 * v.k_z))
    assert s.rate_gains == pytest.approx(tuple(0.5 * g for g in v.rate_gains))
    assert s.tau_m == pytest.approx(3 * v.tau_m)
    assert plant_vehicle(v, cfg.plant) is v
    heavy = dataclasses.replace(cfg.plant, mass_scale=2.0, thrust_scale=0.8)
    with pytest.raises(ConfigError, match=r"plant\.mass_scale"):
        plant_vehicle(v, heavy)


@pytest.mark.parametrize("thrust_scale, mass_scale", [(1.0, 1.0), (0.8, 1.0), (1.0, 1.25), (1.15, 0.9)])
def test_thrust_scale_is_a_thrust_at_the_same_command(thrust_scale, mass_scale):
    """Commanded the model's hover thrust, the simulated vehicle (no aerodynamics) accelerates
    vertically at (thrust_scale / mass_scale - 1) g once the motors have settled."""
    pytest.importorskip("rotorpy")
    from rvhmpc.plants import RotorPyPlant

    cfg = load_config()
    cfg = dataclasses.replace(
        cfg,
        vehicle=dataclasses.replace(cfg.vehicle, aero=False),
        plant=dataclasses.replace(cfg.plant, thrust_scale=thrust_scale, mass_scale=mass_scale),
    )
    plant = RotorPyPlant.from_config(cfg)
    cmd = Command(thrust=cfg.vehicle.hover_thrust, body_rates=np.zeros(3), axis_inputs=np.zeros(3))
    for _ in range(10):
        plant.step(cmd, 0.05)
    v0 = plant.state.velocity[2]
    for _ in range(10):
        plant.step(cmd, 0.05)
    acc = (plant.state.velocity[2] - v0) / 0.5
    assert acc == pytest.approx((thrust_scale / mass_scale - 1.0) * GRAVITY, abs=1e-6)
    assert np.allclose(plant.state.velocity[:2], 0.0, atol=1e-9)


def _estimate(**kw) -> StateEstimate:
    cfg = load_config()
    return StateEstimate(dataclasses.replace(cfg.state_estimate, **kw), np.random.default_rng(1))


def _ramp(t: float) -> VehicleState:
    """A vehicle moving at 1 m/s along x, yawing at 0.5 rad/s through +-pi (linear in t)."""
    yaw = (0.5 * t + 3.1 + math.pi) % (2 * math.pi) - math.pi
    return VehicleState.from_euler(t, [t, 0.0, 1.0], [1.0, 0.0, 0.2 * t], [0.0, 0.0, yaw])


def test_latency_gives_the_true_state_that_old():
    see = _estimate(latency=0.03)
    for k in range(40):
        t = 0.05 * k
        seen = see(t, _ramp(t))
        if k >= 1:
            truth = _ramp(t - 0.03)
            assert seen.t == pytest.approx(t - 0.03)
            assert np.allclose(seen.position, truth.position, atol=1e-12)
            assert np.allclose(seen.velocity, truth.velocity, atol=1e-12)
            d = (seen.euler - truth.euler + math.pi) % (2 * math.pi) - math.pi
            assert np.allclose(d, 0.0, atol=1e-9)
    first = _estimate(latency=0.03)(0.0, _ramp(0.0))
    assert first.t == 0.0  # nothing older yet: the oldest sample


def test_noise_has_the_stated_standard_deviation_and_the_bias_is_added():
    see = _estimate(position_std=0.02, velocity_std=0.05, attitude_std_deg=1.0, position_bias=(0.1, 0.0, 0.0))
    s = VehicleState.hover(np.zeros(3), t=0.0)
    out = np.array([np.r_[o.position, o.velocity, o.euler] for o in (see(0.0, s) for _ in range(20000))])
    std = out.std(axis=0)
    expect = np.repeat([0.02, 0.05, math.radians(1.0)], 3)
    assert np.allclose(std, expect, rtol=0.03)
    assert out[:, 0].mean() == pytest.approx(0.1, abs=1e-3) and abs(out[:, 1].mean()) < 1e-3
