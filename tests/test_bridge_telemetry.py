"""MAVLink decoding into project frames (hand-worked ODOMETRY cases), deck sources, URLs, command retries."""

from __future__ import annotations

import math
import socket

import numpy as np
import pytest

pytest.importorskip("pymavlink")

from rvhmpc.bridge import frames
from rvhmpc.bridge.commands import CommandRequest, RequestStatus
from rvhmpc.bridge.link import check_listen_url, mavlink_module
from rvhmpc.bridge.sources import JsonUdpDeckSource, deck_json_line, parse_deck_source
from rvhmpc.bridge.telemetry import Telemetry
from rvhmpc.errors import ConfigError

NAN_COV = [math.nan] + [0.0] * 20
S45 = math.sin(math.pi / 4)


def _wire(msg_fn, system=1, component=1):
    """Encode a message as vehicle ``system`` would and decode it back (a message with a real header)."""
    m = mavlink_module()
    enc = m.MAVLink(None, srcSystem=system, srcComponent=component)
    return m.MAVLink(None).decode(bytearray(msg_fn(enc).pack(enc)))


def _telemetry(**kw):
    tel = Telemetry(lambda t: 7.0 if t is None else t, **kw)
    tel.handle(_wire(lambda e: e.heartbeat_encode(2, 12, 1 | 128, (6 << 16), 4)))
    return tel


def test_mavlink_numbers_used_by_the_decoder_agree_with_pymavlink():
    from rvhmpc.bridge import telemetry as tm

    m = mavlink_module()
    assert (tm.MAV_AUTOPILOT_PX4, tm.MAV_FRAME_LOCAL_NED, tm.MAV_FRAME_BODY_FRD) == (
        m.MAV_AUTOPILOT_PX4,
        m.MAV_FRAME_LOCAL_NED,
        m.MAV_FRAME_BODY_FRD,
    )
    assert (tm.MAV_LANDED_STATE_ON_GROUND, tm.MAV_LANDED_STATE_IN_AIR) == (
        m.MAV_LANDED_STATE_ON_GROUND,
        m.MAV_LANDED_STATE_IN_AIR,
    )
    assert tm.MAV_MODE_FLAG_SAFETY_ARMED == m.MAV_MODE_FLAG_SAFETY_ARMED


def test_heartbeat_decodes_px4_mode_and_arming():
    tel = _telemetry()
    hb = tel.heartbeat
    assert hb.is_px4 and hb.armed and hb.mode.name == "OFFBOARD" and tel.target == (1, 1)
    assert tel.heartbeat_time == 7.0
    # a companion computer's heartbeat (autopilot INVALID) is not the vehicle
    tel.handle(_wire(lambda e: e.heartbeat_encode(18, 8, 0, 0, 4), system=1, component=191))
    assert tel.heartbeat.component == 1


def test_odometry_body_velocity_hand_worked():
    # NED yaw +90 deg = nose east (ENU yaw 0); 1 m/s forward in FRD = 1 m/s east = ENU (1, 0, 0).
    # 2 m north, 1 m east, 3 m up = NED (2, 1, -3) = ENU (1, 2, 3). Yaw rate +0.2 rad/s in FRD (to the
    # right, clockwise seen from above) = -0.2 rad/s in FLU.
    tel = _telemetry()
    q = [S45, 0.0, 0.0, S45]
    tel.handle(
        _wire(
            lambda e: e.odometry_encode(
                1_500_000, 1, 12, 2.0, 1.0, -3.0, q, 1.0, 0.0, 0.0, 0.0, 0.0, 0.2, NAN_COV, NAN_COV, 0, 8
            )
        )
    )
    st = tel.state
    assert tel.state_time == pytest.approx(1.5) and st.t == pytest.approx(1.5)
    np.testing.assert_allclose(st.position, [1.0, 2.0, 3.0], atol=1e-6)
    np.testing.assert_allclose(st.velocity, [1.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(st.euler, [0.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(st.body_rates, [0.0, 0.0, -0.2], atol=1e-6)
    assert not tel.non_finite  # NaN covariances (unknown, per MAVLink) are not NaN states


def test_odometry_with_a_world_velocity_and_bad_frames():
    tel = _telemetry()
    tel.handle(
        _wire(
            lambda e: e.odometry_encode(
                0, 1, 1, 0, 0, -1, [1, 0, 0, 0], 1.0, 2.0, -0.5, 0, 0, 0, NAN_COV, NAN_COV
            )
        )
    )
    np.testing.assert_allclose(tel.state.velocity, [2.0, 1.0, 0.5], atol=1e-6)  # NED (1, 2, -0.5) -> ENU
    tel.handle(
        _wire(
            lambda e: e.odometry_encode(0, 20, 12, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0, 0, 0, 0, NAN_COV, NAN_COV)
        )
    )
    assert "frame_id 20" in tel.take_non_finite()[0]


def test_nan_odometry_never_becomes_a_state():
    tel = _telemetry()
    tel.handle(
        _wire(
            lambda e: e.odometry_encode(
                0, 1, 12, math.nan, 0, 0, [1, 0, 0, 0], 0, 0, 0, 0, 0, 0, NAN_COV, NAN_COV
            )
        )
    )
    assert tel.state is None and "NaN" in tel.take_non_finite()[0]


def test_local_position_and_attitude_quaternion_make_a_state_without_odometry():
    tel = _telemetry()
    tel.handle(_wire(lambda e: e.attitude_quaternion_encode(1000, 1.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0)))
    tel.handle(_wire(lambda e: e.local_position_ned_encode(1010, 1.0, 2.0, -3.0, 0.0, 0.0, -1.0)))
    np.testing.assert_allclose(tel.state.position, [2.0, 1.0, 3.0], atol=1e-6)
    np.testing.assert_allclose(tel.state.velocity, [0.0, 0.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(tel.state.euler, [0.0, 0.0, math.pi / 2], atol=1e-6)  # NED yaw 0 = nose north


def test_deck_messages_from_the_deck_system():
    tel = _telemetry(deck_system=2)
    q_enu = [0.0, 0.0, math.sin(0.05), math.cos(0.05)]  # deck yawed 0.1 rad in ENU
    q_ned = frames.attitude_to_mavlink(q_enu)
    tel.handle(_wire(lambda e: e.att_pos_mocap_encode(2_000_000, q_ned, 1.0, 2.0, -0.3, NAN_COV), system=2))
    m = tel.deck.popleft()
    assert m.t == pytest.approx(2.0)
    np.testing.assert_allclose(m.position, [2.0, 1.0, 0.3], atol=1e-6)
    np.testing.assert_allclose(m.euler, [0.0, 0.0, 0.1], atol=1e-6)
    tel.handle(
        _wire(lambda e: e.landing_target_encode(0, 0, 1, 0, 0, 0, 0, 0, 1, 2, 3, q_ned, 0, 0), system=2)
    )
    assert not tel.deck  # position_valid = 0: not a pose
    tel.handle(
        _wire(
            lambda e: e.landing_target_encode(3_000_000, 0, 1, 0, 0, 0, 0, 0, 1, 2, 3, q_ned, 0, 1), system=2
        )
    )
    np.testing.assert_allclose(tel.deck.popleft().position, [2.0, 1.0, -3.0], atol=1e-6)
    tel.handle(_wire(lambda e: e.att_pos_mocap_encode(0, [math.nan, 0, 0, 0], 0, 0, 0, NAN_COV), system=2))
    assert not frames.measurement_finite(tel.deck.popleft()) and "deck pose" in tel.take_non_finite()[0]


def test_deck_source_specs():
    assert parse_deck_source("mavlink:2").system == 2
    s = parse_deck_source("mavlink:7@udpin:127.0.0.1:14600")
    assert (s.system, s.url) == (7, "udpin:127.0.0.1:14600")
    j = parse_deck_source("udp-json:127.0.0.1:14660")
    assert (j.kind, j.host, j.port) == ("udp-json", "127.0.0.1", 14660)
    for bad, match in (
        ("mocap", "not a deck source"),
        ("mavlink:0", "system id"),
        ("udp-json:1.2.3.4", "HOST:PORT"),
        ("udp-json:0.0.0.0:14660", "reachable from the network"),
    ):
        with pytest.raises(ConfigError, match=f"--deck: .*{match}"):
            parse_deck_source(bad)
    assert parse_deck_source("udp-json:0.0.0.0:14660", allow_remote=True).host == "0.0.0.0"


def test_listening_urls_stay_on_loopback_unless_allowed():
    check_listen_url("udpin:127.0.0.1:14540", "--connect", False)
    check_listen_url("udpout:10.0.0.2:14540", "--connect", False)  # sending is not listening
    check_listen_url("serial:/dev/ttyAMA0:921600", "--connect", False)
    with pytest.raises(ConfigError, match="--connect: .*bridge.allow_remote"):
        check_listen_url("udpin:0.0.0.0:14540", "--connect", False)
    check_listen_url("udpin:0.0.0.0:14540", "--connect", True)
    with pytest.raises(ConfigError, match="--listen: .*not a MAVLink URL"):
        check_listen_url("http://x", "--listen", False)
    with pytest.raises(ConfigError, match="port in 1-65535"):
        check_listen_url("udpin:127.0.0.1:0", "--connect", False)


def test_json_deck_source_parses_orders_and_flags_nan():
    src = JsonUdpDeckSource("127.0.0.1", 0, lambda t: t)
    port = src.sock.getsockname()[1]
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        lines = (
            deck_json_line(1.0, [1, 2, 3], [0, 0, 0, 1])
            + deck_json_line(0.5, [0, 0, 0], [0, 0, 0, 1])
            + deck_json_line(2.0, [math.nan, 0, 0], [0, 0, 0, 1])
        )
        tx.sendto(lines.encode(), ("127.0.0.1", port))
        tx.sendto(b'{"t": 3.0, "p": [1, 2]}\n', ("127.0.0.1", port))
        import time

        time.sleep(0.05)
        got = src.poll()
    finally:
        tx.close()
        src.close()
    assert [m.t for m in got] == [1.0, 2.0]  # the older sample (t = 0.5) is dropped
    np.testing.assert_allclose(got[0].position, [1, 2, 3])
    assert frames.measurement_finite(got[0]) and not frames.measurement_finite(got[1])
    notes = src.take_non_finite()
    assert any("NaN" in n for n in notes) and any("malformed" in n for n in notes)


class _FakeLink:
    def __init__(self):
        self.sent = []

        class _Mav:
            def command_long_send(inner, *a):
                self.sent.append(a)

        self.mav = _Mav()


def test_command_request_resends_and_gives_up():
    link, acks = _FakeLink(), {}
    req = CommandRequest(link, acks, (1, 1), 176, (1, 6, 0), now=0.0, timeout=0.5, retries=2, name="OFFBOARD")
    assert req.poll(0.2) is RequestStatus.PENDING and len(link.sent) == 1
    assert req.poll(0.5) is RequestStatus.PENDING and len(link.sent) == 2
    assert link.sent[1][3] == 1  # confirmation counts the resends
    req.poll(1.0)
    assert req.poll(1.5) is RequestStatus.FAILED and len(link.sent) == 3
    assert "no COMMAND_ACK after 3 attempt(s)" in req.describe()
    req2 = CommandRequest(
        link, acks, (1, 1), 176, (1, 6, 0), now=0.0, timeout=0.5, retries=2, name="OFFBOARD"
    )
    acks[176] = 5  # IN_PROGRESS: keep waiting
    assert req2.poll(0.4) is RequestStatus.PENDING
    acks[176] = 1
    assert req2.poll(0.45) is RequestStatus.FAILED and "TEMPORARILY_REJECTED" in req2.describe()
    req3 = CommandRequest(link, acks, (1, 1), 400, (1,), now=0.0, timeout=0.5, retries=0, name="arm")
    acks[400] = 0
    assert req3.poll(0.1) is RequestStatus.ACCEPTED
