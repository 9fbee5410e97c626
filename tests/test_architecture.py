"""The UAV architecture's maps: axis states from the vehicle, axis inputs to thrust and body rates."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rvhmpc.constants import GRAVITY
from rvhmpc.control import (
    UAVController,
    attitude_tilt_reference,
    axis_inputs_to_command,
    axis_states,
    flat_tilt_reference,
)
from rvhmpc.rotations import axis_from_tilt
from rvhmpc.types import LandingReference, VehicleState

M, TMAX, DT = 2.064, 34.19, 0.05


def _rotate(vehicle: VehicleState, rates: np.ndarray, dt: float) -> VehicleState:
    """Ideal rate tracking: constant body rates for dt (exact rotation)."""
    R = Rotation.from_euler("xyz", vehicle.euler) * Rotation.from_rotvec(rates * dt)
    return VehicleState.from_euler(
        vehicle.t + dt, vehicle.position, vehicle.velocity, R.as_euler("xyz"), rates
    )


def test_hover_limit_matches_eq_11():
    """At a level hover the body rates are (phi_dot, theta_dot, psi_dot) and T = m (g + a_z)."""
    v = VehicleState.hover([0, 0, 1])
    x = axis_states(v)
    np.testing.assert_allclose(x["x"], [0, 0, 0])
    np.testing.assert_allclose(x["z"], [1, 0])
    cmd = axis_inputs_to_command(np.array([0.02, -0.01, 0.5]), x, v, 0.0, M, TMAX, DT, flat=False)
    np.testing.assert_allclose(cmd.body_rates[:2], [-0.01, 0.02], rtol=1e-3)
    assert cmd.thrust == pytest.approx(M * (GRAVITY + 0.5))


@pytest.mark.parametrize("flat", [False, True])
def test_commanded_rotation_realises_the_planned_tilt(flat):
    """With ideal rate tracking, one period of the command moves the tilt states by u dt."""
    v = VehicleState.from_euler(0.0, [0, 0, 1], [0.5, -0.2, 0.0], np.radians([8.0, -12.0, 30.0]), np.zeros(3))
    a_z = 1.0
    x = axis_states(v, a_z, 0.3, None, flat)
    u = np.array([0.6, -0.4, a_z])
    cmd = axis_inputs_to_command(u, x, v, 0.0, M, TMAX, DT, 0.0, 0.3, 0.3, None, flat)
    v2 = _rotate(v, cmd.body_rates, DT)
    x2 = axis_states(v2, a_z, 0.3, None, flat)
    assert x2["x"][2] == pytest.approx(x["x"][2] + u[0] * DT, abs=2e-4)
    assert x2["y"][2] == pytest.approx(x["y"][2] + u[1] * DT, abs=2e-4)
    # The thrust keeps the vertical acceleration at a_z (plus the drag feed-forward).
    assert cmd.thrust * v.rotation[2, 2] / M == pytest.approx(GRAVITY + a_z + 0.3 * v.velocity[2])


def test_tilt_states_are_thrust_axis_ratios():
    v = VehicleState.from_euler(0.0, [0, 0, 0], [0, 0, 0], np.radians([10.0, 20.0, 45.0]), np.zeros(3))
    b3 = v.rotation[:, 2]
    x = axis_states(v, 0.0, 0.0, None, False)
    assert x["x"][2] == pytest.approx(b3[0] / b3[2]) and x["y"][2] == pytest.approx(-b3[1] / b3[2])
    xf = axis_states(v, 2.0, 0.0, None, True)
    assert xf["x"][2] == pytest.approx((1 + 2.0 / GRAVITY) * b3[0] / b3[2])


@pytest.mark.parametrize("flat", [False, True])
def test_attitude_reference_is_the_tilt_state_of_a_thrust_axis_along_the_deck_normal(flat):
    """In wind, the reference tilt states are those :func:`axis_states` gives a vehicle whose thrust axis
    is the deck normal, moving with the reference velocity; the deck tilt alone is off by d / g."""
    theta_d, phi_d, c = 0.12, -0.07, 0.3
    d = np.array([1.1, -0.6, 0.2])
    vel = np.array([0.4, -0.3, -0.35])
    n = axis_from_tilt(theta_d, phi_d)
    one = np.ones(1)
    ref = LandingReference(
        t=np.zeros(1),
        x=np.array([[0.0, vel[0], theta_d]]),
        y=np.array([[0.0, vel[1], phi_d]]),
        z=np.array([[0.0, vel[2]]]),
        yaw=0 * one,
        yaw_rate=0 * one,
        normal=n[None, :],
        v_z_land=-0.35,
        h_gear=0.2,
    )
    rx, ry = attitude_tilt_reference(ref, c, d)
    v = VehicleState.from_euler(0.0, [0, 0, 1], vel, [phi_d, theta_d, 0.0], np.zeros(3))
    np.testing.assert_allclose(v.rotation[:, 2], n, atol=1e-12)
    x = axis_states(v, 0.0, c, d, flat)
    assert rx[0, 2] == pytest.approx(x["x"][2], abs=1e-12)
    assert ry[0, 2] == pytest.approx(x["y"][2], abs=1e-12)
    fx, fy = flat_tilt_reference(ref)
    assert rx[0, 2] - fx[0, 2] == pytest.approx((d[0] - c * vel[0]) / GRAVITY)
    assert ry[0, 2] - fy[0, 2] == pytest.approx(-(d[1] - c * vel[1]) / GRAVITY)
    np.testing.assert_array_equal(rx[:, :2], ref.x[:, :2])


def test_yaw_pd_turns_towards_the_deck(cfg, tubes):
    ctl = UAVController(cfg, tubes)
    v = VehicleState.hover([0, 0, 1], yaw=0.0)
    assert ctl.yaw_rate(v, 0.3, 0.0) > 0 and ctl.yaw_rate(v, -0.3, 0.0) < 0
    assert abs(ctl.yaw_rate(v, 3.0, 0.0)) <= cfg.control.max_yaw_rate
    # wrap-around: a deck yaw of +179 deg seen from -179 deg is 2 deg away, not 358
    v2 = VehicleState.hover([0, 0, 1], yaw=np.radians(-179.0))
    assert ctl.yaw_rate(v2, np.radians(179.0), 0.0) < 0
