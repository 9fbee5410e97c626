"""Tests of touchdown detection and the touchdown metrics (rvhmpc.mission.touchdown)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rvhmpc.config import load_config
from rvhmpc.mission.touchdown import (
    TouchdownCriterion,
    TouchdownDetector,
    TouchdownReport,
    deck_angular_velocity,
)
from rvhmpc.rotations import euler_to_matrix
from rvhmpc.types import DeckState, VehicleState

EXACT = 1e-12
CFG = load_config()
TOL = CFG.touchdown  # the packaged [touchdown]
FEET = CFG.vehicle.foot_points  # (+-0.15, +-0.15, -0.20)


def _deck(
    position=(0.0, 0.0, 0.0),
    velocity=(0.0, 0.0, 0.0),
    euler=(0.0, 0.0, 0.0),
    euler_rate=(0.0, 0.0, 0.0),
    t: float = 0.0,
) -> DeckState:
    return DeckState(
        t,
        np.array(position, float),
        np.array(velocity, float),
        np.array(euler, float),
        np.array(euler_rate, float),
    )


def _vehicle(position, velocity=(0.0, 0.0, 0.0), euler=(0.0, 0.0, 0.0), t: float = 0.0) -> VehicleState:
    return VehicleState.from_euler(t, position, velocity, euler)


@pytest.fixture
def detector() -> TouchdownDetector:
    """The configured feet on an unbounded deck plane (the plane geometry; the surface is tested below)."""
    return TouchdownDetector(CFG.vehicle.foot_points)


class TestDeckSurface:
    """A contact counts on the deck surface of ``deck.size``; on its edge it is a miss; beyond, none."""

    def test_on_the_surface(self) -> None:
        det = TouchdownDetector.from_config(CFG)  # 1.0 m x 1.0 m deck
        report = det.check(_vehicle([0.2, -0.1, 0.19]), _deck())
        assert report is not None and report.on_deck
        assert TouchdownCriterion.OFF_DECK not in report.reasons(TOL)

    def test_edge_strike_is_a_miss(self) -> None:
        det = TouchdownDetector.from_config(CFG)
        # feet at x = 0.65 and 0.95, 0.10 m below the plane: the inner ones 0.15 m beyond the edge
        # (|x| <= 0.5), within the edge margin: the vehicle came down on the deck's edge
        report = det.check(_vehicle([0.80, 0.0, 0.10]), _deck())
        assert report is not None and not report.on_deck
        assert report.reasons(TOL)[0] is TouchdownCriterion.OFF_DECK

    def test_beside_the_deck_is_no_contact(self) -> None:
        det = TouchdownDetector.from_config(CFG)
        # 2 m beside a tilted deck, below the extension of its plane: no contact with the deck at all
        assert det.check(_vehicle([-2.0, 0.0, 0.10]), _deck(euler=(0.0, math.radians(12.0), 0.0))) is None
        assert (
            TouchdownDetector(CFG.vehicle.foot_points).check(
                _vehicle([-2.0, 0.0, 0.10]), _deck(euler=(0.0, math.radians(12.0), 0.0))
            )
            is not None
        )


class TestDetection:
    def test_flat_deck_above_is_none(self, detector: TouchdownDetector) -> None:
        assert detector.check(_vehicle([0.3, -0.2, 0.5]), _deck()) is None
        np.testing.assert_allclose(detector.clearances(_vehicle([0, 0, 0.5]), _deck()), 0.3, atol=EXACT)

    def test_flat_deck_on_or_below_reports(self, detector: TouchdownDetector) -> None:
        on = detector.check(_vehicle([0.0, 0.0, 0.20]), _deck())
        below = detector.check(_vehicle([0.0, 0.0, 0.15]), _deck())
        assert on is not None and on.clearance == pytest.approx(0.0, abs=EXACT)
        assert below is not None and below.clearance == pytest.approx(-0.05)
        assert detector.check(_vehicle([0.0, 0.0, 0.2001]), _deck()) is None

    def test_tilted_deck_clearances(self, detector: TouchdownDetector) -> None:
        """Deck pitched by a: n = (sin a, 0, cos a), so d_i = sin(a) x_i + cos(a) z_i for a level vehicle."""
        a = math.radians(12.0)
        vehicle = _vehicle([-1.0, 0.3, 0.40])
        feet_world = vehicle.position + FEET
        expected = math.sin(a) * feet_world[:, 0] + math.cos(a) * feet_world[:, 2]
        np.testing.assert_allclose(detector.clearances(vehicle, _deck(euler=(0, a, 0))), expected, atol=EXACT)
        # The plane rises towards -x: the rear feet (x = -1.15) touch first.
        assert detector.check(vehicle, _deck()) is None
        report = detector.check(vehicle, _deck(euler=(0, a, 0)))
        assert report is not None
        assert FEET[report.contact_foot, 0] < 0.0
        assert report.clearance == pytest.approx(expected.min())
        assert expected.max() > 0.0  # the front feet are still above the plane

    def test_tilted_vehicle_foot_touches(self, detector: TouchdownDetector) -> None:
        """A vehicle rolled by 30 deg dips its right feet (y = -0.15) below a flat deck first."""
        roll = math.radians(30.0)
        vehicle = _vehicle([0.0, 0.0, 0.2], euler=(roll, 0.0, 0.0))
        d = detector.clearances(vehicle, _deck())
        lowest = 0.2 + (euler_to_matrix([roll, 0, 0]) @ np.array([0.0, -0.15, -0.2]))[2]
        assert d.min() == pytest.approx(lowest)
        report = detector.check(vehicle, _deck())
        assert report is not None and FEET[report.contact_foot, 1] < 0.0

    def test_time_mismatch_raises(self, detector: TouchdownDetector) -> None:
        with pytest.raises(ValueError, match="deck.t"):
            detector.check(_vehicle([0, 0, 0], t=1.0), _deck(t=0.0))

    def test_bad_feet_shape(self) -> None:
        with pytest.raises(ValueError, match="shape"):
            TouchdownDetector(np.zeros((4, 2)))


class TestMetrics:
    def test_deck_angular_velocity_matches_rotation_derivative(self) -> None:
        euler, rates = np.array([0.2, -0.4, 0.9]), np.array([0.5, 1.1, -0.7])
        h = 1e-6
        rdot = (euler_to_matrix(euler + h * rates) - euler_to_matrix(euler - h * rates)) / (2 * h)
        w_hat = rdot @ euler_to_matrix(euler).T
        expected = np.array([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]])
        got = deck_angular_velocity(_deck(euler=euler, euler_rate=rates))
        np.testing.assert_allclose(got, expected, atol=1e-8)

    def test_relative_velocity_yawing_deck(self, detector: TouchdownDetector) -> None:
        """Yaw rate 1 rad/s, CoM 0.2 m off-centre along x: the deck point moves at (0, 0.2, 0) m/s."""
        deck = _deck(euler_rate=(0.0, 0.0, 1.0))
        report = detector.check(_vehicle([0.2, 0.0, 0.1], velocity=(0.0, 0.2, -0.5)), deck)
        assert report is not None
        np.testing.assert_allclose(report.relative_velocity, [0.0, 0.0, -0.5], atol=EXACT)
        assert report.normal_velocity == pytest.approx(-0.5)
        assert report.tangential_speed == pytest.approx(0.0, abs=EXACT)

    def test_relative_velocity_pitching_and_translating_deck(self, detector: TouchdownDetector) -> None:
        """theta' = 0.5 rad/s at r = (0.4, 0, 0): omega x r = (0, 0, -0.2); plus v_deck = (1, 0, 0.1)."""
        deck = _deck(velocity=(1.0, 0.0, 0.1), euler_rate=(0.0, 0.5, 0.0))
        report = detector.check(_vehicle([0.4, 0.0, 0.15], velocity=(0.1, 0.0, -0.5)), deck)
        assert report is not None
        np.testing.assert_allclose(report.relative_velocity, [-0.9, 0.0, -0.4], atol=EXACT)
        assert report.normal_velocity == pytest.approx(-0.4)
        np.testing.assert_allclose(report.tangential_velocity, [-0.9, 0.0, 0.0], atol=EXACT)
        assert report.position_error == pytest.approx(0.4)

    def test_decomposition_on_general_tilted_deck(self, detector: TouchdownDetector) -> None:
        euler, rates = np.array([0.1, -0.15, 0.7]), np.array([0.3, -0.2, 0.1])
        deck = _deck(position=(2.0, -1.0, 0.5), velocity=(0.3, 0.1, -0.2), euler=euler, euler_rate=rates)
        rot = euler_to_matrix(euler)
        n = rot[:, 2]
        in_plane = rot @ np.array([0.12, -0.07, 0.0])
        position = deck.position + in_plane + 0.05 * n
        velocity = np.array([0.4, -0.3, -0.6])
        report = detector.check(_vehicle(position, velocity), deck)
        assert report is not None
        v_point = deck.velocity + np.cross(deck_angular_velocity(deck), in_plane)
        np.testing.assert_allclose(report.relative_velocity, velocity - v_point, atol=EXACT)
        assert report.normal_velocity == pytest.approx(float(n @ (velocity - v_point)))
        assert float(report.tangential_velocity @ n) == pytest.approx(0.0, abs=EXACT)
        np.testing.assert_allclose(
            report.normal_velocity * n + report.tangential_velocity, report.relative_velocity, atol=EXACT
        )
        assert report.position_error == pytest.approx(math.hypot(0.12, 0.07))
        np.testing.assert_allclose(report.position_offset_deck, [0.12, -0.07], atol=EXACT)

    def test_attitude_error(self, detector: TouchdownDetector) -> None:
        a = math.radians(12.0)
        deck = _deck(euler=(0.0, a, 0.0))
        level = detector.check(_vehicle([0.0, 0.0, 0.0]), deck)
        aligned = detector.check(_vehicle([0.0, 0.0, 0.0], euler=(0.05, a, 0.3)), _deck(euler=(0.05, a, 0.3)))
        assert level is not None and aligned is not None
        assert level.attitude_error == pytest.approx(a)
        assert aligned.attitude_error == pytest.approx(0.0, abs=1e-9)


class TestTolerances:
    @staticmethod
    def _report(position=0.1, v_n=-0.5, v_t=(0.2, 0.0, 0.0), attitude=0.05) -> TouchdownReport:
        v_t = np.array(v_t, float)
        return TouchdownReport(
            time=1.0,
            position_error=position,
            position_offset_deck=np.array([position, 0.0]),
            relative_velocity=v_t + np.array([0.0, 0.0, v_n]),
            normal_velocity=v_n,
            tangential_velocity=v_t,
            attitude_error=attitude,
            clearance=-0.01,
            contact_foot=0,
        )

    def test_defaults(self) -> None:
        assert (TOL.position, TOL.normal_speed, TOL.tangential_speed) == (0.25, 1.0, 0.5)
        assert TOL.attitude == pytest.approx(math.radians(10.0))

    def test_pass_and_each_failure(self) -> None:
        assert self._report().evaluate(TOL)
        assert self._report().reasons(TOL) == []
        cases = {
            TouchdownCriterion.POSITION: self._report(position=0.3),
            TouchdownCriterion.NORMAL_SPEED: self._report(v_n=-1.2),
            TouchdownCriterion.TANGENTIAL_SPEED: self._report(v_t=(0.4, 0.4, 0.0)),
            TouchdownCriterion.ATTITUDE: self._report(attitude=math.radians(11.0)),
        }
        for criterion, report in cases.items():
            assert report.reasons(TOL) == [criterion]
            assert not report.evaluate(TOL)

    def test_limits_are_inclusive_and_custom(self) -> None:
        report = self._report(position=0.25, v_n=-1.0, v_t=(0.5, 0.0, 0.0), attitude=0.1)
        assert report.evaluate(dataclasses.replace(TOL, attitude_deg=math.degrees(0.1)))
        strict = dataclasses.replace(
            TOL, position=0.05, normal_speed=0.3, tangential_speed=0.1, attitude_deg=math.degrees(0.01)
        )
        assert report.reasons(strict) == [
            c for c in TouchdownCriterion if c is not TouchdownCriterion.OFF_DECK
        ]

    def test_validation(self) -> None:
        with pytest.raises(ValueError, match="normal_speed"):
            dataclasses.replace(TOL, normal_speed=-1.0)
        with pytest.raises(ValueError, match="event"):
            dataclasses.replace(TOL, event="bump")
