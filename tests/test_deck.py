"""Tests of the true deck motion models against closed forms and the paper's numbers."""

from __future__ import annotations

import numpy as np
import pytest

from rvhmpc.platform.deck import (
    DOF_NAMES,
    MultiSineDeck,
    PeriodicDeck,
    bretschneider_spectrum,
    motion_bounds,
    sample_states,
    sea_state_deck,
    static_deck,
    stewart_pitch_deck,
    table_iii_deck,
)

FD_STEP = 1e-5  # [s] central-difference step
FD_TOL = 1e-7  # central differences are O(h^2 a w^3) accurate; 1e-7 leaves room for round-off
EXACT_TOL = 1e-12


def _pose(deck, t: float) -> np.ndarray:
    s = deck.state(t)
    return np.concatenate([s.position, s.euler])


def _rates(deck, t: float) -> np.ndarray:
    s = deck.state(t)
    return np.concatenate([s.velocity, s.euler_rate])


def _decks():
    rng = np.random.default_rng(7)
    yield table_iii_deck(phase=rng.uniform(0, 2 * np.pi, 6), offset=[1.0, -2.0, 0.5])
    yield stewart_pitch_deck(15.0, 7.0, phase=0.4)
    yield PeriodicDeck(
        amplitude=rng.uniform(0, 0.5, 6),
        frequency=rng.uniform(0, 2, 6),
        phase=rng.uniform(0, 6, 6),
        attitude_offset=[0.1, -0.2, 3.0],
    )
    yield sea_state_deck(1.5, 7.0, n_components=8, seed=3)


@pytest.mark.parametrize("deck", list(_decks()))
@pytest.mark.parametrize("t", [0.0, 1.3, 17.9, 123.4])
def test_rates_are_derivatives_of_pose(deck, t):
    fd = (_pose(deck, t + FD_STEP) - _pose(deck, t - FD_STEP)) / (2 * FD_STEP)
    np.testing.assert_allclose(_rates(deck, t), fd, atol=FD_TOL)


def test_state_fields_and_time():
    s = table_iii_deck().state(2.5)
    assert s.t == 2.5
    for arr in (s.position, s.velocity, s.euler, s.euler_rate):
        assert arr.shape == (3,)


def test_periodic_closed_form():
    deck = PeriodicDeck(
        amplitude=[0.1, 0.2, 0.3, 0.01, 0.02, 0.03],
        frequency=[1.0, 2.0, 3.0, 0.5, 0.25, 0.125],
        phase=[0.0, 0.5, 1.0, 1.5, 2.0, 2.5],
        offset=[5.0, 6.0, 7.0],
        attitude_offset=[0.0, 0.1, -3.0],
    )
    t = 0.7
    expected = deck.nominal + deck.amplitude * np.sin(deck.frequency * t + deck.phase)
    np.testing.assert_allclose(_pose(deck, t), expected, atol=EXACT_TOL)
    expected_rate = deck.amplitude * deck.frequency * np.cos(deck.frequency * t + deck.phase)
    np.testing.assert_allclose(_rates(deck, t), expected_rate, atol=EXACT_TOL)
    # A one-component MultiSineDeck is the same motion.
    np.testing.assert_allclose(_pose(deck.as_multisine(), t), expected, atol=EXACT_TOL)


def test_table_iii_values():
    deck = table_iii_deck()
    np.testing.assert_allclose(deck.amplitude[:3], [0.2, 0.3, 0.3])
    np.testing.assert_allclose(np.rad2deg(deck.amplitude[3:]), [10.0, 20.0, 5.0])
    np.testing.assert_allclose(deck.frequency, [0.3, 0.5, 0.8, 0.4, 0.2, 0.1])
    np.testing.assert_allclose(deck.offset, np.zeros(3))
    # Sampled extremes over the slowest period reach the amplitudes.
    b = motion_bounds(deck, horizon=2 * np.pi / 0.1, dt=0.01)
    np.testing.assert_allclose(b.max_excursion, [0.2, 0.3, 0.3], rtol=1e-3)
    np.testing.assert_allclose(np.rad2deg(b.max_abs_euler), [10.0, 20.0, 5.0], rtol=1e-3)


def test_stewart_pitch_period_and_amplitude():
    deck = stewart_pitch_deck(15.0, 7.0)
    assert deck.period[4] == pytest.approx(7.0)
    for t in (0.0, 1.1, 3.3, 5.2):
        np.testing.assert_allclose(_pose(deck, t + 7.0), _pose(deck, t), atol=1e-12)
        np.testing.assert_allclose(_rates(deck, t + 7.0), _rates(deck, t), atol=1e-12)
    pitch = np.array([deck.state(t).euler[1] for t in np.arange(0.0, 7.0, 0.001)])
    assert np.rad2deg(pitch.max()) == pytest.approx(15.0, rel=1e-5)
    assert np.rad2deg(pitch.min()) == pytest.approx(-15.0, rel=1e-5)
    # Half a period later the pitch is reversed; all other DOFs stay at rest.
    np.testing.assert_allclose(deck.state(3.5 + 0.8).euler[1], -deck.state(0.8).euler[1], atol=1e-12)
    s = deck.state(2.0)
    np.testing.assert_allclose(np.r_[s.position, s.euler[[0, 2]], s.velocity], 0.0)


def test_bounds_analytic_vs_sampled():
    deck = table_iii_deck(phase=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    exact = deck.bounds()
    np.testing.assert_allclose(exact.max_speed, [0.06, 0.15, 0.24])
    sampled = motion_bounds(deck, horizon=2 * np.pi / 0.1, dt=0.01)
    for field in ("max_excursion", "max_speed", "max_abs_euler", "max_abs_euler_rate"):
        np.testing.assert_allclose(getattr(sampled, field), getattr(exact, field), rtol=1e-3)
    sea = sea_state_deck(1.0, 6.0, seed=1)
    upper = sea.bounds()
    sampled = motion_bounds(sea, horizon=120.0, dt=0.02)
    assert np.all(sampled.max_speed <= upper.max_speed + 1e-12)
    assert np.all(sampled.max_abs_euler <= upper.max_abs_euler + 1e-12)


def test_sample_states_grid():
    states = sample_states(table_iii_deck(), t0=2.0, dt=0.05, n_steps=30)
    assert len(states) == 31
    np.testing.assert_allclose([s.t for s in states], 2.0 + 0.05 * np.arange(31))
    with pytest.raises(ValueError, match="dt"):
        sample_states(table_iii_deck(), 0.0, 0.0, 3)
    with pytest.raises(ValueError, match="n_steps"):
        sample_states(table_iii_deck(), 0.0, 0.05, -1)


def test_bretschneider_zeroth_moment():
    hs, tp = 2.0, 8.0
    w = np.linspace(0.05, 20.0, 400_000)
    m0 = np.trapezoid(bretschneider_spectrum(w, hs, tp), w)
    assert m0 == pytest.approx(hs**2 / 16.0, rel=1e-4)
    # The peak is at w_p = 2 pi / T_p.
    assert w[np.argmax(bretschneider_spectrum(w, hs, tp))] == pytest.approx(2 * np.pi / tp, rel=1e-3)


def test_sea_state_reproducible_and_seed_dependent():
    a = sea_state_deck(1.0, 6.0, n_components=10, seed=42)
    b = sea_state_deck(1.0, 6.0, n_components=10, seed=42)
    c = sea_state_deck(1.0, 6.0, n_components=10, seed=43)
    assert isinstance(a, MultiSineDeck)
    assert a.amplitude.shape == (6, 10)
    for t in (0.0, 3.7, 50.0):
        np.testing.assert_array_equal(_pose(a, t), _pose(b, t))
    assert np.max(np.abs(_pose(a, 3.7) - _pose(c, 3.7))) > 1e-3


def test_sea_state_significant_height_and_band():
    hs, tp = 1.2, 7.0
    deck = sea_state_deck(hs, tp, n_components=16, seed=5)
    heave_var = np.sum(deck.amplitude[2] ** 2) / 2.0
    assert 4.0 * np.sqrt(heave_var) == pytest.approx(hs, rel=1e-12)
    wp = 2 * np.pi / tp
    assert np.all(deck.frequency >= 0.6 * wp) and np.all(deck.frequency <= 2.5 * wp)
    # Long time average of the heave variance matches the spectrum's Hs^2 / 16.
    t = np.arange(0.0, 4000.0, 0.25)
    z = np.array([deck.state(ti).position[2] for ti in t[::4]])
    assert np.var(z) == pytest.approx(hs**2 / 16.0, rel=0.1)


def test_sea_state_heading_and_wave_following_slope():
    # Head seas (heading 0): no roll, no sway; the pitch amplitude of each component is the wave slope k a.
    deck = sea_state_deck(1.0, 6.0, n_components=6, seed=2, heading=0.0, slope_gain=1.0)
    np.testing.assert_allclose(deck.amplitude[3], 0.0, atol=1e-15)
    np.testing.assert_allclose(deck.amplitude[1], 0.0, atol=1e-15)
    k = deck.frequency[2] ** 2 / 9.81
    np.testing.assert_allclose(deck.amplitude[4], k * deck.amplitude[2], rtol=1e-12)
    # Wave-following: the deck normal tilts down-slope, theta = -d eta/dx; check with the heave field
    # eta(x, t) = sum a cos(w t - k x + eps) differentiated numerically in x at x = 0.
    a, w, ph = deck.amplitude[2], deck.frequency[2], deck.phase[2] - np.pi / 2  # eps
    dx = 1e-4
    for t in (0.0, 2.3, 9.1):
        eta = lambda x: np.sum(a * np.cos(w * t - k * x + ph))  # noqa: E731
        slope = (eta(dx) - eta(-dx)) / (2 * dx)
        assert deck.state(t).euler[1] == pytest.approx(-slope, abs=1e-8)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"amplitude": [-0.1, 0, 0, 0, 0, 0], "frequency": np.zeros(6)}, "amplitude"),
        ({"amplitude": np.zeros(6), "frequency": [0, 0, -1.0, 0, 0, 0]}, "frequency"),
        ({"amplitude": np.zeros(6), "frequency": np.zeros(6), "phase": [np.nan, 0, 0, 0, 0, 0]}, "phase"),
        ({"amplitude": np.zeros(6), "frequency": np.zeros(6), "offset": [0.0, 1.0]}, "offset"),
        (
            {"amplitude": np.zeros(6), "frequency": np.zeros(6), "attitude_offset": [np.inf, 0, 0]},
            "attitude_offset",
        ),
        ({"amplitude": np.zeros(5), "frequency": np.zeros(6)}, "amplitude"),
    ],
)
def test_periodic_validation_names_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        PeriodicDeck(**kwargs)


def test_multisine_validation_names_field():
    ok = np.zeros((6, 3))
    with pytest.raises(ValueError, match="frequency"):
        MultiSineDeck(amplitude=ok, frequency=np.zeros((6, 2)), phase=ok)
    with pytest.raises(ValueError, match="amplitude"):
        MultiSineDeck(amplitude=-np.ones((6, 3)), frequency=ok, phase=ok)
    with pytest.raises(ValueError, match="significant_height"):
        sea_state_deck(-1.0, 6.0)
    with pytest.raises(ValueError, match="peak_period"):
        sea_state_deck(1.0, 0.0)
    with pytest.raises(ValueError, match="n_components"):
        sea_state_deck(1.0, 6.0, n_components=0)
    with pytest.raises(ValueError, match="surge_gain"):
        sea_state_deck(1.0, 6.0, surge_gain=-1.0)


def test_decks_are_immutable():
    deck = table_iii_deck()
    with pytest.raises(ValueError):
        deck.amplitude[0] = 1.0
    with pytest.raises(AttributeError):
        deck.offset = np.ones(3)  # type: ignore[misc]
    assert DOF_NAMES == ("x", "y", "z", "roll", "pitch", "yaw")


def test_scaled_and_static_decks():
    deck = table_iii_deck(phase=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6], offset=[1.0, 0.0, 0.2])
    half = deck.scaled(0.5)
    t = 3.1
    expected = 0.5 * (_pose(deck, t) - deck.nominal)
    np.testing.assert_allclose(_pose(half, t) - half.nominal, expected, atol=EXACT_TOL)
    np.testing.assert_allclose(_rates(half, t), 0.5 * _rates(deck, t), atol=EXACT_TOL)
    sea = sea_state_deck(1.0, 6.0, seed=1)
    np.testing.assert_allclose(_pose(sea.scaled(0.0), t), sea.nominal, atol=EXACT_TOL)
    with pytest.raises(ValueError, match="factor"):
        deck.scaled(-1.0)
    tilted = static_deck(euler=np.deg2rad([15.0, 30.0, 0.0]), offset=[0.0, 0.0, 1.0])
    for t in (0.0, 5.0):
        np.testing.assert_allclose(_pose(tilted, t), np.r_[0.0, 0.0, 1.0, np.deg2rad([15.0, 30.0, 0.0])])
        np.testing.assert_allclose(_rates(tilted, t), 0.0)
