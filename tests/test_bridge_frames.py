"""PX4 NED/FRD <-> rvhmpc ENU/FLU: hand-worked cases, an independent quaternion algebra, round trips."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rvhmpc.bridge import frames as fr
from rvhmpc.types import VehicleState

S45 = math.sin(math.radians(45.0))


def _q_mul(a, b):
    """Hamilton product of scalar-first quaternions (written out, independent of scipy)."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def _same_rotation(q1, q2, atol=1e-12):
    q1, q2 = np.asarray(q1, float), np.asarray(q2, float)
    assert min(np.max(np.abs(q1 - q2)), np.max(np.abs(q1 + q2))) < atol, (q1, q2)


def test_world_and_body_vectors_hand_worked():
    np.testing.assert_array_equal(fr.world_to_ned([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0])  # east 1, north 2, up 3
    np.testing.assert_array_equal(fr.world_from_ned([2.0, 1.0, -3.0]), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(fr.body_to_frd([0.1, 0.2, 0.3]), [0.1, -0.2, -0.3])
    np.testing.assert_array_equal(fr.body_from_frd([0.1, -0.2, -0.3]), [0.1, 0.2, 0.3])
    stack = np.arange(12.0).reshape(4, 3)
    np.testing.assert_array_equal(fr.world_from_ned(fr.world_to_ned(stack)), stack)
    with pytest.raises(ValueError, match="v:"):
        fr.world_to_ned([1.0, 2.0])


def test_quaternion_orders():
    q = np.array([0.1, 0.2, 0.3, 0.9])
    np.testing.assert_array_equal(fr.quat_xyzw_to_wxyz(q), [0.9, 0.1, 0.2, 0.3])
    np.testing.assert_array_equal(fr.quat_wxyz_to_xyzw(fr.quat_xyzw_to_wxyz(q)), q)


def test_pure_enu_yaw_of_90_deg_is_the_ned_identity():
    # ENU yaw +90 deg: the nose points north, which is NED yaw 0.
    q_enu = [0.0, 0.0, S45, S45]
    np.testing.assert_allclose(fr.attitude_to_mavlink(q_enu), [1.0, 0.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(fr.euler_to_ned([0.0, 0.0, math.pi / 2]), [0.0, 0.0, 0.0], atol=1e-12)
    # ENU yaw 0 (nose east) is NED yaw +90 deg.
    np.testing.assert_allclose(fr.attitude_to_mavlink([0.0, 0.0, 0.0, 1.0]), [S45, 0.0, 0.0, S45], atol=1e-12)
    np.testing.assert_allclose(fr.attitude_from_mavlink([1.0, 0.0, 0.0, 0.0]), q_enu, atol=1e-12)


def test_nose_down_pitch_in_flu_is_negative_pitch_in_frd():
    # Nose north, pitched nose-down by 10 deg: FLU pitch +10 deg; PX4 pitch (nose up positive) is -10 deg.
    st = VehicleState.from_euler(0.0, np.zeros(3), np.zeros(3), np.radians([0.0, 10.0, 90.0]))
    q_ned = fr.attitude_to_mavlink(st.quaternion)
    h = math.radians(-10.0) / 2
    np.testing.assert_allclose(q_ned, [math.cos(h), 0.0, math.sin(h), 0.0], atol=1e-12)
    nose_enu = st.rotation[:, 0]
    assert nose_enu[2] < 0  # the nose points down (ENU z up)
    r_ned = Rotation.from_quat(fr.quat_wxyz_to_xyzw(q_ned)).as_matrix()
    assert r_ned[2, 0] > 0  # ... and down in NED (z down)
    np.testing.assert_allclose(r_ned[:, 0], fr.world_to_ned(nose_enu), atol=1e-12)


def test_roll_keeps_its_sign():
    # Nose north, right side down by 15 deg: FLU roll +15 (left side up) and FRD roll +15 (right side down).
    st = VehicleState.from_euler(0.0, np.zeros(3), np.zeros(3), np.radians([15.0, 0.0, 90.0]))
    h = math.radians(15.0) / 2
    np.testing.assert_allclose(
        fr.attitude_to_mavlink(st.quaternion), [math.cos(h), math.sin(h), 0.0, 0.0], atol=1e-12
    )
    assert st.rotation[2, 1] > 0  # body +y (left) goes up in ENU
    r_ned = Rotation.from_quat(fr.quat_wxyz_to_xyzw(fr.attitude_to_mavlink(st.quaternion))).as_matrix()
    assert r_ned[2, 1] > 0  # body +y (right) goes down in NED


def test_attitude_map_equals_the_quaternion_product_of_the_two_frame_rotations():
    # T = 180 deg about (1, 1, 0)/sqrt 2; D = 180 deg about x. q_ned = q_T q_enu q_D (Hamilton, scalar-first).
    q_t = np.array([0.0, S45, S45, 0.0])
    q_d = np.array([0.0, 1.0, 0.0, 0.0])
    rng = np.random.default_rng(3)
    for _ in range(50):
        q_enu = rng.normal(size=4)
        q_enu /= np.linalg.norm(q_enu)
        expect = _q_mul(_q_mul(q_t, fr.quat_xyzw_to_wxyz(q_enu)), q_d)
        _same_rotation(fr.attitude_to_mavlink(q_enu), expect)


def test_euler_map_matches_the_quaternion_map_and_pymavlink():
    pq = pytest.importorskip("pymavlink.quaternion")
    rng = np.random.default_rng(4)
    for _ in range(50):
        eul = rng.uniform([-0.8, -0.8, -math.pi], [0.8, 0.8, math.pi])
        st = VehicleState.from_euler(0.0, np.zeros(3), np.zeros(3), eul)
        q_ned = fr.attitude_to_mavlink(st.quaternion)
        # pymavlink's own quaternion class (MAVLink order, NED convention) gives PX4's roll, pitch, yaw.
        ned_euler = np.asarray(pq.Quaternion(list(q_ned)).euler, float)
        expect = fr.euler_to_ned(eul)
        d = np.asarray(ned_euler) - expect
        d[2] = (d[2] + math.pi) % (2 * math.pi) - math.pi
        np.testing.assert_allclose(d, 0.0, atol=1e-9)
        np.testing.assert_allclose(fr.euler_from_ned(expect) - eul, 0.0, atol=1e-12)


def test_body_vectors_map_consistently_with_the_attitude():
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        v_flu = rng.normal(size=3)
        r_enu = Rotation.from_quat(q).as_matrix()
        r_ned = Rotation.from_quat(fr.quat_wxyz_to_xyzw(fr.attitude_to_mavlink(q))).as_matrix()
        np.testing.assert_allclose(r_ned @ fr.body_to_frd(v_flu), fr.world_to_ned(r_enu @ v_flu), atol=1e-12)


def test_vehicle_state_round_trip():
    rng = np.random.default_rng(6)
    for _ in range(20):
        eul = rng.uniform([-0.7, -0.7, -3.0], [0.7, 0.7, 3.0])
        st = VehicleState.from_euler(1.5, rng.normal(size=3), rng.normal(size=3), eul, rng.normal(size=3))
        p, v, q, w = fr.vehicle_state_to_ned(st)
        back = fr.vehicle_state_from_ned(1.5, p, v, q, w)
        for name in ("position", "velocity", "euler", "body_rates"):
            np.testing.assert_allclose(getattr(back, name), getattr(st, name), atol=1e-12, err_msg=name)
        _same_rotation(back.quaternion, st.quaternion)


def test_bad_quaternions_are_refused_with_the_argument_name():
    with pytest.raises(ValueError, match="q_wxyz"):
        fr.attitude_from_mavlink([0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="q_wxyz"):
        fr.attitude_from_mavlink([float("nan"), 0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="q_xyzw"):
        fr.attitude_to_mavlink([1.0, 0.0, 0.0])


def test_deck_pose_from_a_scalar_last_quaternion():
    m = fr.deck_measurement(1.0, [0, 0, 0], [0, 0, math.sin(0.1), math.cos(0.1)])
    assert fr.measurement_finite(m)
    np.testing.assert_allclose(m.euler, [0, 0, 0.2], atol=1e-12)
    q = Rotation.from_euler("xyz", [0.1, -0.2, 0.3]).as_quat()
    np.testing.assert_allclose(fr.deck_measurement(0.0, [1, 2, 3], q).euler, [0.1, -0.2, 0.3], atol=1e-12)
    for bad_q in ([float("nan"), 0, 0, 1], [0, 0, 0, 0]):
        bad = fr.deck_measurement(1.0, [0, 0, 0], bad_q)
        assert not fr.measurement_finite(bad) and np.all(np.isnan(bad.euler))
    assert not fr.measurement_finite(fr.deck_measurement(1.0, [0, float("nan"), 0], [0, 0, 0, 1]))
    assert not fr.measurement_finite(fr.deck_measurement(float("inf"), [0, 0, 0], [0, 0, 0, 1]))
    with pytest.raises(ValueError, match="position needs 3"):
        fr.deck_measurement(0.0, [0, 0], [0, 0, 0, 1])
