"""Tests of the landing reference against the deck geometry it is built from."""

from __future__ import annotations

import numpy as np
import pytest

from rvhmpc.config import load_config
from rvhmpc.platform.deck import PeriodicDeck, sample_states, table_iii_deck
from rvhmpc.platform.ekf import DeckEKF
from rvhmpc.platform.reference import (
    axis_from_tilt,
    landing_reference,
    normal_rate,
    reference_from_deck,
    tilt_from_axis,
)
from rvhmpc.platform.state import DeckState, euler_to_matrix

V_Z_LAND = load_config().mpc.v_z_land  # Table I: -0.35 m/s

TOL = 1e-12
FD_STEP = 1e-6
FD_TOL = 1e-7
H_GEAR = 0.12  # [m]


def _deck_state(t=0.0, position=(0, 0, 0), velocity=(0, 0, 0), euler=(0, 0, 0), rate=(0, 0, 0)):
    return DeckState(
        t=t,
        position=np.array(position, dtype=float),
        velocity=np.array(velocity, dtype=float),
        euler=np.array(euler, dtype=float),
        euler_rate=np.array(rate, dtype=float),
    )


def _random_states(rng, n):
    return [
        _deck_state(
            t=0.05 * j,
            position=rng.normal(size=3),
            velocity=rng.normal(size=3),
            euler=rng.uniform(-0.6, 0.6, 3) * [1, 1, 5],
            rate=rng.normal(size=3),
        )
        for j in range(n)
    ]


def test_position_velocity_from_normal():
    rng = np.random.default_rng(0)
    states = _random_states(rng, 31)
    ref = landing_reference(states, v_z_land=-0.35, h_gear=H_GEAR)
    assert ref.x.shape == (31, 3) and ref.y.shape == (31, 3) and ref.z.shape == (31, 2)
    assert ref.yaw.shape == (31,) and ref.t.shape == (31,) and ref.n_max == 30
    for j, s in enumerate(states):
        n = euler_to_matrix(s.euler)[:, 2]
        np.testing.assert_allclose(np.linalg.norm(ref.normal[j]), 1.0, atol=TOL)
        np.testing.assert_allclose(ref.position[j] - s.position, H_GEAR * n, atol=TOL)
        np.testing.assert_allclose(ref.velocity[j], s.velocity - 0.35 * n, atol=TOL)
        # The tilt reference's thrust axis is the deck normal.
        np.testing.assert_allclose(axis_from_tilt(ref.x[j, 2], ref.y[j, 2]), n, atol=TOL)
    np.testing.assert_allclose(ref.t, 0.05 * np.arange(31))


def test_flat_deck():
    s = _deck_state(position=(1.0, 2.0, 0.4), velocity=(0.1, -0.2, 0.3))
    ref = landing_reference([s, _deck_state(t=0.05, position=(1.0, 2.0, 0.4))], V_Z_LAND, H_GEAR)
    np.testing.assert_allclose(ref.x[0], [1.0, 0.1, 0.0], atol=TOL)
    np.testing.assert_allclose(ref.y[0], [2.0, -0.2, 0.0], atol=TOL)
    np.testing.assert_allclose(ref.z[0], [0.4 + H_GEAR, 0.3 + V_Z_LAND], atol=TOL)
    assert V_Z_LAND == -0.35  # the packaged default is Table I
    assert ref.v_z_land == -0.35 and ref.h_gear == H_GEAR


def test_pitched_and_rolled_decks():
    pitched = landing_reference([_deck_state(euler=(0.0, np.deg2rad(20.0), 0.0))], V_Z_LAND, 0.0)
    assert np.rad2deg(pitched.x[0, 2]) == pytest.approx(20.0, abs=1e-10)
    assert pitched.y[0, 2] == pytest.approx(0.0, abs=1e-12)
    rolled = landing_reference([_deck_state(euler=(np.deg2rad(15.0), 0.0, 0.0))], V_Z_LAND, 0.0)
    assert np.rad2deg(rolled.y[0, 2]) == pytest.approx(15.0, abs=1e-10)
    assert rolled.x[0, 2] == pytest.approx(0.0, abs=1e-12)
    # Pitched by 20 deg and yawed by 90 deg: the normal tilts towards +y, i.e. a roll of -20 deg.
    yawed = landing_reference([_deck_state(euler=(0.0, np.deg2rad(20.0), np.pi / 2))], V_Z_LAND, 0.0)
    assert np.rad2deg(yawed.y[0, 2]) == pytest.approx(-20.0, abs=1e-10)
    assert yawed.x[0, 2] == pytest.approx(0.0, abs=1e-10)
    assert yawed.yaw[0] == pytest.approx(np.pi / 2)
    # Roll and pitch together at zero yaw: the tilt is the deck's own (theta, phi).
    both = landing_reference([_deck_state(euler=(0.3, -0.4, 0.0))], V_Z_LAND, 0.0)
    np.testing.assert_allclose([both.x[0, 2], both.y[0, 2]], [-0.4, 0.3], atol=TOL)


def test_tilt_round_trip():
    rng = np.random.default_rng(1)
    for theta, phi in zip(rng.uniform(-3.0, 3.0, 200), rng.uniform(-1.5, 1.5, 200)):
        b3 = axis_from_tilt(theta, phi)
        np.testing.assert_allclose(b3, euler_to_matrix(np.array([phi, theta, 0.0]))[:, 2], atol=TOL)
        np.testing.assert_allclose(tilt_from_axis(b3), (theta, phi), atol=1e-10)
    for v in rng.normal(size=(200, 3)):
        np.testing.assert_allclose(axis_from_tilt(*tilt_from_axis(v)), v / np.linalg.norm(v), atol=TOL)
    with pytest.raises(ValueError, match="b3"):
        tilt_from_axis([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="b3"):
        tilt_from_axis([0.0, 1.0])


def test_normal_rate_is_derivative_of_normal():
    base = table_iii_deck()
    deck = PeriodicDeck(
        amplitude=base.amplitude,
        frequency=base.frequency,
        phase=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
        attitude_offset=[0.2, -0.1, 1.0],
    )
    for t in (0.0, 2.0, 7.5):
        fd = (deck.state(t + FD_STEP).normal - deck.state(t - FD_STEP).normal) / (2 * FD_STEP)
        s = deck.state(t)
        np.testing.assert_allclose(normal_rate(s.euler, s.euler_rate), fd, atol=FD_TOL)


def test_include_rotation_velocity_is_position_derivative():
    deck = PeriodicDeck(
        amplitude=[0.2, 0.3, 0.3, 0.3, 0.4, 0.2],
        frequency=[0.3, 0.5, 0.8, 1.4, 1.2, 1.1],
        attitude_offset=[0, 0, 0.5],
    )
    h = 0.5
    for t in (0.3, 4.0):
        ref = reference_from_deck(deck, t, 0.05, 2, V_Z_LAND, h, include_rotation=True)
        plus = reference_from_deck(deck, t + FD_STEP, 0.05, 0, V_Z_LAND, h)
        minus = reference_from_deck(deck, t - FD_STEP, 0.05, 0, V_Z_LAND, h)
        fd = (plus.position[0] - minus.position[0]) / (2 * FD_STEP)
        np.testing.assert_allclose(ref.velocity[0] - V_Z_LAND * ref.normal[0], fd, atol=FD_TOL)
        plain = reference_from_deck(deck, t, 0.05, 2, V_Z_LAND, h)
        assert np.max(np.abs(plain.velocity[0] - ref.velocity[0])) > 1e-3


def test_reference_from_deck_matches_sampled_states():
    deck = table_iii_deck()
    ref = reference_from_deck(deck, 3.0, 0.05, 30, -0.2, H_GEAR)
    same = landing_reference(sample_states(deck, 3.0, 0.05, 30), v_z_land=-0.2, h_gear=H_GEAR)
    for name in ("t", "x", "y", "z", "yaw", "normal"):
        np.testing.assert_array_equal(getattr(ref, name), getattr(same, name))
    np.testing.assert_allclose(ref.t, 3.0 + 0.05 * np.arange(31))


def test_yaw_unwrapped_along_horizon():
    yaws = np.pi - 0.1 + 0.05 * np.arange(5)
    wrapped = (yaws + np.pi) % (2 * np.pi) - np.pi
    states = [_deck_state(t=0.05 * j, euler=(0.0, 0.0, y)) for j, y in enumerate(wrapped)]
    ref = landing_reference(states, V_Z_LAND, 0.0)
    np.testing.assert_allclose(ref.yaw, yaws, atol=TOL)


def test_from_ekf_prediction():
    deck = table_iii_deck()
    ekf = DeckEKF.from_config(load_config())
    for k in range(200):
        s = deck.state(0.05 * k)
        ekf.update(s.t, s.position, s.euler)
    ref = landing_reference(ekf.predict(30), V_Z_LAND, H_GEAR)
    ideal = reference_from_deck(deck, ekf.time, 0.05, 30, V_Z_LAND, H_GEAR)
    assert ref.n_max == 30
    np.testing.assert_allclose(ref.t, ideal.t, atol=1e-9)
    assert np.max(np.abs(ref.position - ideal.position)) < 0.05


def test_validation_names_field():
    s = [_deck_state()]
    with pytest.raises(ValueError, match="v_z_land"):
        landing_reference(s, 0.1, 0.0)
    with pytest.raises(ValueError, match="h_gear"):
        landing_reference(s, V_Z_LAND, -0.1)
    with pytest.raises(ValueError, match="predicted"):
        landing_reference([], V_Z_LAND, 0.0)
    with pytest.raises(ValueError, match="increasing"):
        landing_reference([_deck_state(t=1.0), _deck_state(t=1.0)], V_Z_LAND, 0.0)
    with pytest.raises(ValueError, match="position"):
        landing_reference([_deck_state(position=(np.nan, 0.0, 0.0))], V_Z_LAND, 0.0)
