"""Issue 19's defects of the bridge, each against the PX4 stand-in (lockstep over UDP on 127.0.0.1):

* the stream lead is met by setpoints sent, and OFFBOARD is retried on TEMPORARILY_REJECTED within
  ``bridge.offboard_retry_s``;
* a disarm that comes with the touchdown (COM_DISARM_LAND = 0) ends a landing, it does not abort it;
* ``--deck mavlink:N`` with the vehicle's own id is a named error;
* the udp-json ``"frame"`` key is honoured and a deck pose in the wrong frame is refused by name;
* the stand-in's ODOMETRY in both velocity frames (LOCAL_NED as PX4 >= 1.14, BODY_FRD as older PX4);
* PX4 parameters read before taking control: an unsafe COM_OF_LOSS_T refused unless overridden,
  MPC_THR_HOVER used for ``hover_thrust = "auto"``.

The short flights observe 3 s and hold 0.5 s (OFFBOARD at 3.5 s, the engage at 4.1 s).
"""

from __future__ import annotations

import dataclasses
import json
import math
import socket
import time

import numpy as np
import pytest

pytest.importorskip("pymavlink")
pytest.importorskip("rotorpy")

from test_bridge_flight import _fly_pair  # noqa: E402

from rvhmpc.bridge.outcome import BridgeInputError  # noqa: E402
from rvhmpc.bridge.runner import run_fly  # noqa: E402
from rvhmpc.errors import ConfigError  # noqa: E402

OBS, HOVER, DT = 3.0, 0.5, 0.05
ENGAGE = OBS + 0.5 + 2 * DT + HOVER


def _replace(cfg, **sections):
    return dataclasses.replace(
        cfg, **{k: dataclasses.replace(getattr(cfg, k), **v) for k, v in sections.items()}
    )


def _short(cfg, duration=ENGAGE + 4.0, **sections):
    base = {
        "mission": {"hover_time": HOVER},
        "bridge": {"observe_time": OBS, "lockstep_timeout": 1.0},
        "standin": {"duration": duration, "deck_time_offset": -ENGAGE, "lockstep_timeout": 0.5},
    }
    for k, v in sections.items():
        base[k] = {**base.get(k, {}), **v}
    return _replace(cfg, **base)


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _offboard_entries(vehicle):
    return [m["t"] for m in vehicle["modes"] if m["mode"] == "OFFBOARD" and m["why"] == "MAV_CMD_DO_SET_MODE"]


# ------------------------------------------------------------------------------------------ OFFBOARD
def test_the_stream_lead_is_met_by_setpoints_sent(cfg, tubes, tmp_path):
    """The stand-in wants standin.offboard_min_stream = 0.5 s of stream before OFFBOARD, as the bridge's
    own stream_lead_time says: the request must follow the setpoint that completes the lead (before the
    fix it went out before that step's setpoint, 10 setpoints over 0.45 s, and was refused)."""
    r, v, log = _fly_pair(_short(cfg), tubes, tmp_path)
    phases = {e["data"]["phase"]: e["t"] for e in log.events_of("phase")}
    sent = [
        s["t"] for s in log.steps if s["setpoint"] and s["setpoint"]["sent"] and s["t"] <= phases["offboard"]
    ]
    assert sent[-1] - sent[0] == pytest.approx(cfg.bridge.stream_lead_time) and len(sent) == 11
    assert _offboard_entries(v) == [pytest.approx(phases["offboard"])]  # the first request is accepted
    assert r.exit_code == 0 and v["outcome"] == "landed"


def test_offboard_is_retried_when_temporarily_rejected(cfg, tubes, tmp_path):
    """Two TEMPORARILY_REJECTED answers, then ACCEPTED: the bridge asks again every command_timeout and
    flies (before the fix: "aborted (refused) ... after 1 attempt(s)")."""
    c = _short(cfg, duration=OBS + 3.0, standin={"offboard_rejects": 2})
    r, v, log = _fly_pair(c, tubes, tmp_path)
    phases = {e["data"]["phase"]: e["t"] for e in log.events_of("phase")}
    entered = _offboard_entries(v)
    assert entered and entered[0] == pytest.approx(phases["offboard"] + 2 * cfg.bridge.command_timeout)
    assert "fly" in phases and not [e for e in log.events_of("abort") if e["data"]["reason"] == "refused"]


def test_offboard_retries_end_after_the_window(cfg, tubes, tmp_path):
    c = _short(cfg, duration=OBS + 4.0, standin={"offboard_rejects": 1000}, bridge={"offboard_retry_s": 1.0})
    r, v, log = _fly_pair(c, tubes, tmp_path)
    (ev,) = log.events_of("abort")
    assert ev["data"]["reason"] == "refused" and "bridge.offboard_retry_s = 1 s" in ev["message"]
    assert "3 request(s)" in ev["message"]  # at 0, 0.5 and 1.0 s
    assert ev["t"] - log.events_of("phase")[1]["t"] > 1.0 - 1e-9 and not _offboard_entries(v)
    assert r.exit_code == 1 and v["final"]["mode"] == "HOLD"


# ------------------------------------------------------------------------------------------ touchdown
def test_a_disarm_with_the_touchdown_is_a_landing(cfg, tubes, tmp_path):
    """COM_DISARM_LAND = 0: the stand-in disarms at the touchdown and says so in the same tick as
    ON_GROUND. The landing is judged (landed, with its touchdown record), not aborted as "the vehicle
    disarmed". The stand-in also sends the older BODY_FRD odometry velocity here."""
    c = _short(cfg, standin={"auto_disarm_time": 0.0, "odometry_velocity": "body"})
    r, v, log = _fly_pair(c, tubes, tmp_path)
    (disarm,) = [m for m in v["modes"] if m["why"].startswith("landed: auto disarm")]
    assert v["outcome"] == "landed" and disarm["t"] == v["touchdown"]["time_s"]  # at the touchdown
    assert r.exit_code == 0 and r.touchdown is not None and r.success, r.message
    assert log.summary["touchdown"] is not None and not log.events_of("stop")
    (td,) = log.events_of("touchdown")
    assert abs(td["t"] - v["touchdown"]["time_s"]) <= 2 * DT
    assert r.touchdown.position_error == pytest.approx(v["touchdown"]["position_error_m"], abs=0.05)


# ------------------------------------------------------------------------------------------ deck id
def test_the_deck_system_id_must_differ_from_the_vehicles(cfg, tubes, tmp_path):
    port = _free_udp_port()
    with pytest.raises(ConfigError, match=r"--deck mavlink:1: system 1 is the vehicle.*--deck mavlink:2"):
        run_fly(cfg, f"udpout:127.0.0.1:{port}", "mavlink:1", tubes=tubes)  # before any connection
    # a bridge with another id of its own still finds the vehicle's HEARTBEAT on the deck's id
    c = _short(cfg, duration=2.0, bridge={"source_system": 5})
    with pytest.raises(ConfigError, match=r"--deck mavlink:1: system 1 is the vehicle \(its HEARTBEAT"):
        _fly_pair(c, tubes, tmp_path, deck_src="mavlink:1")


# ------------------------------------------------------------------------------------------ udp-json
def test_a_ned_json_deck_stream_with_its_frame_key_lands(cfg, tubes, tmp_path):
    port = _free_udp_port()
    out, src = f"udp-json-ned:127.0.0.1:{port}", f"udp-json:127.0.0.1:{port}"
    r, v, log = _fly_pair(_short(cfg), tubes, tmp_path, deck_out=out, deck_src=src)
    assert r.exit_code == 0 and v["outcome"] == "landed", r.message


def test_a_deck_stream_in_the_wrong_frame_is_refused_by_name(cfg, tubes, tmp_path):
    """NED poses with w-first quaternions and no "frame" key, read as ENU/xyzw: the deck seems rolled
    ~90 deg. Before the fix the bridge took control and approached for mission.t_max ("never-feasible")."""
    port = _free_udp_port()
    out, src = f"udp-json-ned-unlabelled:127.0.0.1:{port}", f"udp-json:127.0.0.1:{port}"
    r, v, log = _fly_pair(_short(cfg, duration=3.0), tubes, tmp_path, deck_out=out, deck_src=src)
    (ev,) = log.events_of("abort")
    assert ev["data"]["reason"] == "deck-implausible" and ev["data"]["commanding"] is None
    assert "another frame (NED?)" in ev["message"] and ev["t"] < 1.0
    assert r.exit_code == 1 and r.abort.reason.value == "deck-implausible" and v["offboard_entered_t"] is None


def test_json_frames_parse_to_the_same_pose(cfg):
    from scipy.spatial.transform import Rotation

    from rvhmpc.bridge import frames
    from rvhmpc.bridge.sources import JsonUdpDeckSource, deck_json_line

    p = np.array([0.3, -0.2, 0.1])
    q = Rotation.from_euler("xyz", [0.1, -0.05, 1.2]).as_quat()
    q_ned, p_ned = frames.attitude_to_mavlink(q), frames.world_to_ned(p)
    src = JsonUdpDeckSource("127.0.0.1", _free_udp_port(), lambda t: t)
    try:
        lines = [
            deck_json_line(0.0, p, q),
            deck_json_line(1.0, p, q, "ENU"),
            deck_json_line(2.0, p_ned, q_ned, "NED"),
            json.dumps(
                {
                    "t": 3.0,
                    "p": p_ned.tolist(),
                    "q": frames.quat_wxyz_to_xyzw(q_ned).tolist(),
                    "frame": "ned",
                    "q_order": "xyzw",
                }
            ),
        ]
        ms = [src._parse(line) for line in lines]
        for m in ms:
            np.testing.assert_allclose(m.position, p, atol=1e-12)
            np.testing.assert_allclose(m.euler, [0.1, -0.05, 1.2], atol=1e-9)
        assert src._parse('{"t": 4, "p": [0, 0, 0], "q": [0, 0, 0, 1], "frame": "NWU"}') is None
        assert src._parse('{"t": 5, "p": [0, 0, 0], "q": [0, 0, 0, 1], "q_order": "zyxw"}') is None
        notes = src.take_non_finite()
        assert len(notes) == 2 and "frame 'NWU'" in notes[0] and "q_order 'zyxw'" in notes[1]
    finally:
        src.close()


def test_deck_pose_sanity_check(cfg):
    from rvhmpc.bridge.supervisor import deck_pose_problem
    from rvhmpc.types import DeckMeasurement

    bs = cfg.bridge

    def problem(z, roll_deg, pitch_deg=0.0):
        m = DeckMeasurement(0.0, np.array([0.0, 0.0, z]), np.radians([roll_deg, pitch_deg, 0.3]))
        return deck_pose_problem(m, bs.deck_max_tilt_deg, bs.deck_height_range)

    assert problem(0.3, 15.0) is None and problem(-0.3, 0.0, -15.0) is None
    assert "points down" in problem(0.0, 180.0) and "points down" in problem(0.0, 100.0)
    assert "tilt 40.0 deg beyond bridge.deck_max_tilt_deg = 30 deg" in problem(0.0, 40.0)
    assert "height 2.00 m outside bridge.deck_height_range" in problem(2.0, 0.0)
    bs = dataclasses.replace(bs, deck_max_tilt_deg=45.0, deck_height_range=(-3.0, 3.0))  # the fields reach it
    assert problem(0.0, 40.0) is None and problem(2.0, 0.0) is None and math.isclose(bs.deck_max_tilt_deg, 45)


# ------------------------------------------------------------------------------------------ parameters
def test_px4_parameters_are_checked(cfg):
    from rvhmpc.bridge.params import check_params
    from rvhmpc.bridge.telemetry import MAV_PARAM_TYPE_INT32, param_from_wire, param_to_wire

    assert param_from_wire(param_to_wire(5, MAV_PARAM_TYPE_INT32), MAV_PARAM_TYPE_INT32) == 5.0
    assert param_to_wire(5, MAV_PARAM_TYPE_INT32) != 5.0  # PX4's byte-wise encoding, not a float cast
    bs = cfg.bridge
    ok = {"COM_OF_LOSS_T": 0.3, "COM_OBL_RC_ACT": 5, "MPC_THR_HOVER": 0.61}
    c = check_params(ok, (), bs)
    assert not c.problems and not c.warnings and c.hover_thrust == 0.61
    c = check_params({**ok, "COM_OF_LOSS_T": 1.0, "COM_OBL_RC_ACT": 0}, (), bs)
    assert "COM_OF_LOSS_T = 1 s" in c.problems[0] and "set COM_OF_LOSS_T to 0.3 s" in c.problems[0]
    assert "COM_OBL_RC_ACT = 0" in c.warnings[0]
    assert not check_params(
        {**ok, "COM_OF_LOSS_T": 1.0}, (), dataclasses.replace(bs, max_offboard_loss_t=1.0)
    ).problems
    c = check_params({}, ("COM_OF_LOSS_T",), bs)
    assert "could not be read within bridge.param_timeout" in c.problems[0] and c.hover_thrust is None


def test_an_unsafe_com_of_loss_t_is_refused(cfg, tubes, tmp_path):
    """PX4's default COM_OF_LOSS_T = 1.0 s: refused before anything is commanded, naming the parameter,
    its value and what to set."""
    c = _short(cfg, duration=1.0, standin={"com_of_loss_t": 1.0})
    with pytest.raises(
        BridgeInputError, match=r"COM_OF_LOSS_T = 1 s.*set COM_OF_LOSS_T to 0\.3 s.*--allow-unsafe-params"
    ):
        _fly_pair(c, tubes, tmp_path)


def test_the_override_flies_with_a_warning_and_mpc_thr_hover_is_used(cfg, tubes, tmp_path, caplog):
    """bridge.allow_unsafe_params: the same vehicle is flown, the log says it is unsafe. The simulated
    vehicle is 10 % heavier than [vehicle]: its MPC_THR_HOVER (0.651) replaces hover_thrust = "auto"
    (0.592, the linear-curve guess) in the setpoints."""
    c = _short(
        cfg,
        duration=OBS + 1.0,
        standin={"com_of_loss_t": 1.0},
        bridge={"allow_unsafe_params": True},
        plant={"mass_scale": 1.1},
    )
    with caplog.at_level("WARNING", logger="rvhmpc.bridge.params"):
        r, v, log = _fly_pair(c, tubes, tmp_path)
    (ev,) = log.events_of("params")
    assert (
        ev["data"]["values"]["COM_OF_LOSS_T"] == pytest.approx(1.0)
        and "UNSAFE, flying anyway" in ev["message"]
    )
    assert any("unsafe PX4 parameter" in rec.getMessage() for rec in caplog.records)
    assert "offboard" in {e["data"]["phase"] for e in log.events_of("phase")}  # it took control
    hover = ev["data"]["values"]["MPC_THR_HOVER"]
    assert hover == pytest.approx(1.1 * cfg.vehicle.hover_thrust / cfg.vehicle.max_thrust, rel=1e-6)
    first = next(s["setpoint"]["thrust"] for s in log.steps if s["setpoint"] and s["setpoint"]["sent"])
    assert first == pytest.approx(hover, abs=0.02)


def test_a_vehicle_that_does_not_answer_parameters_is_refused(cfg, tubes):
    """A PX4 HEARTBEAT but no PARAM_VALUE within bridge.param_timeout: the failsafe is unknown."""
    import threading

    from rvhmpc.bridge.link import open_link

    port = _free_udp_port()
    fake = open_link(f"udpin:127.0.0.1:{port}", 1, 1, option="--listen")
    stop = threading.Event()

    def vehicle():
        while not stop.is_set():
            if fake.wait(0.05):
                list(fake.messages())
                fake.mav.heartbeat_send(2, 12, 128, 6 << 16, 4)  # PX4, armed, OFFBOARD

    th = threading.Thread(target=vehicle, daemon=True)
    th.start()
    c = _replace(cfg, bridge={"param_timeout": 0.3})
    t0 = time.perf_counter()
    try:
        with pytest.raises(BridgeInputError, match=r"within bridge.param_timeout = 0\.3 s"):
            run_fly(c, f"udpout:127.0.0.1:{port}", tubes=tubes)
    finally:
        stop.set()
        th.join(timeout=2)
        fake.close()
    assert time.perf_counter() - t0 < 30


def test_allow_unsafe_params_option(monkeypatch):
    import rvhmpc.bridge.runner as runner
    from rvhmpc.cli import main
    from rvhmpc.mission import LandingOutcome

    seen = []

    class _R:
        outcome, message, exit_code = LandingOutcome.ABORTED, "stub", 1

    monkeypatch.setattr(
        runner, "run_fly", lambda cfg, *a, **k: seen.append(cfg.bridge.allow_unsafe_params) or _R
    )
    main(["fly", "--connect", "udpout:127.0.0.1:14580", "--allow-unsafe-params"])
    main(["fly", "--connect", "udpout:127.0.0.1:14580"])
    assert seen == [True, False]


# ------------------------------------------------------------------------------------------ attitude
def test_attitude_setpoint_turns_the_measured_attitude_by_the_rates_over_the_lead(cfg):
    from scipy.spatial.transform import Rotation

    from rvhmpc.bridge import frames
    from rvhmpc.bridge.px4_emulation import attitude_rates
    from rvhmpc.bridge.setpoint import RateSetpoint, attitude_setpoint
    from rvhmpc.types import VehicleState

    st = VehicleState.from_euler(0.0, [0, 0, 1], np.zeros(3), [0.1, -0.2, 0.7])
    rates_frd = np.array([0.5, -0.4, 0.2])
    sp = attitude_setpoint(RateSetpoint(0.6, rates_frd), st, (0.18, 0.18, 0.38))
    turn = frames.body_from_frd(rates_frd) * [0.18, 0.18, 0.38]
    want = Rotation.from_quat(st.quaternion) * Rotation.from_rotvec(turn)
    got = Rotation.from_quat(frames.attitude_from_mavlink(sp.q_wxyz))
    assert (want.inv() * got).magnitude() < 1e-9 and sp.thrust == 0.6 and sp.q_wxyz[0] >= 0
    # the stand-in's attitude loop turns towards it at MC_ROLL_P = 6.5, MC_YAW_P = 2.8
    np.testing.assert_allclose(attitude_rates(st, want.as_matrix()), turn * [6.5, 6.5, 2.8], rtol=0.05)
    np.testing.assert_allclose(attitude_rates(st, st.rotation), 0.0, atol=1e-12)


def test_attitude_setpoints_land(cfg, tubes, tmp_path):
    """bridge.setpoint = "attitude": SET_ATTITUDE_TARGET with the attitude, the stand-in's attitude loop
    flies it, and the landing is within [touchdown] (its figures in docs/results/bridge-kill)."""
    c = _short(cfg, bridge={"setpoint": "attitude"})
    r, v, log = _fly_pair(c, tubes, tmp_path)
    assert r.exit_code == 0 and v["outcome"] == "landed", r.message
    assert v["setpoints"]["attitude"] > 20 and v["setpoints"]["invalid"] == 0
    assert all("q_wxyz" in s["setpoint"] for s in log.steps if s["setpoint"] and s["setpoint"]["thrust"] > 0)


def test_kill_rows_classify_what_the_vehicle_did(cfg):
    """The kill table's verdicts (docs/results/bridge-kill), from stand-in results."""
    from rvhmpc.bridge.kill_table import kill_row

    def vehicle(td=None, failed=(), mode="HOLD"):
        track = [[9.9, 1.6, 1.2, 1.0], [10.0, 1.5, 1.1, 1.0], [10.5, 0.9, 0.4, 1.5], [11.0, 0.8, 0.3, 0.1]]
        final = {"mode": mode}
        return {
            "track": track,
            "offboard_lost_t": 11.0,
            "touchdown": td,
            "failed_criteria": list(failed),
            "final": final,
            "outcome": "airborne",
        }

    row = kill_row(cfg, vehicle(), 10.0)
    assert (
        row["outcome"] == "hold in the air" and row["hold_after_s"] == 1.0 and row["min_clearance_m"] == 0.3
    )
    assert row["max_speed_mps"] == 1.5
    td = {"time_s": 10.6, "on_deck": True}
    assert kill_row(cfg, vehicle(td), 10.0)["outcome"] == "touchdown within [touchdown]"
    assert (
        "CRASH: touchdown out of tolerance (attitude)"
        == kill_row(cfg, vehicle(td, ["attitude"]), 10.0)["outcome"]
    )
    assert kill_row(cfg, vehicle({**td, "on_deck": False}), 10.0)["outcome"] == "CRASH: missed the deck"


# ------------------------------------------------------------------------------------------ signing
def _key(tmp_path, name, hexdigits):
    p = tmp_path / name
    p.write_text(hexdigits + "\n")
    return str(p)


KEY_A, KEY_B = "11" * 32, "22" * 32


def test_signing_key_files(tmp_path):
    from rvhmpc.bridge.link import read_signing_key

    assert read_signing_key(_key(tmp_path, "a", KEY_A), "bridge.signing_key") == bytes.fromhex(KEY_A)
    raw = tmp_path / "raw"
    raw.write_bytes(bytes(range(32)))
    assert read_signing_key(raw, "bridge.signing_key") == bytes(range(32))
    with pytest.raises(ConfigError, match=r"^bridge.signing_key: .* holds 5 bytes; a MAVLink 2 key is 32"):
        read_signing_key(_key(tmp_path, "short", "abcd"), "bridge.signing_key")
    with pytest.raises(ConfigError, match=r"^standin.signing_key: cannot read"):
        read_signing_key(tmp_path / "missing", "standin.signing_key")


def test_a_wrong_key_never_moves_the_vehicle(cfg, tubes, tmp_path):
    """The stand-in signs with key A, the bridge with key B: neither accepts a packet of the other, the
    bridge finds no vehicle, the vehicle never arms and receives no setpoint (it counts the dropped
    packets)."""
    c = _short(
        cfg,
        duration=2.0,
        standin={"signing_key": _key(tmp_path, "a", KEY_A), "connect_timeout": 4.0},
        bridge={"signing_key": _key(tmp_path, "b", KEY_B), "heartbeat_timeout": 2.0},
    )
    port = _free_udp_port()
    out: dict = {}
    import threading

    from rvhmpc.bridge.runner import run_vehicle

    th = threading.Thread(target=lambda: out.update(v=run_vehicle(c, f"udpin:127.0.0.1:{port}")), daemon=True)
    th.start()
    with pytest.raises(BridgeInputError, match=r"no HEARTBEAT from a vehicle"):  # it never answers
        run_fly(c, f"udpout:127.0.0.1:{port}", tubes=tubes)
    th.join(timeout=30)
    v = out["v"]
    assert v["outcome"] == "no-bridge" and v["rejected_packets"] > 0 and v["setpoints"]["received"] == 0
    assert not any(m["armed"] for m in v["modes"])


def test_a_signed_flight_lands(cfg, tubes, tmp_path):
    key = _key(tmp_path, "a", KEY_A)
    c = _short(cfg, standin={"signing_key": key}, bridge={"signing_key": key})
    r, v, log = _fly_pair(c, tubes, tmp_path)
    assert r.exit_code == 0 and v["outcome"] == "landed" and v["rejected_packets"] == 0, r.message


def test_unsigned_deck_packets_are_counted_and_ignored(tmp_path):
    """A separate MAVLink deck link with signing on: an unsigned ATT_POS_MOCAP is dropped and counted, a
    signed one is read."""
    from rvhmpc.bridge.link import open_link
    from rvhmpc.bridge.sources import DeckSourceSpec, MavlinkDeckSource

    port = _free_udp_port()
    key = bytes.fromhex(KEY_A)
    src = MavlinkDeckSource(
        DeckSourceSpec("mavlink", system=2, url=f"udpin:127.0.0.1:{port}"),
        lambda t: t or 0.0,
        1,
        191,
        False,
        key,
    )
    unsigned = open_link(f"udpout:127.0.0.1:{port}", 2, 1)
    signed = open_link(f"udpout:127.0.0.1:{port}", 2, 1, signing_key=key)
    try:
        cov = [math.nan] + [0.0] * 20

        def receive():
            got = []
            for _ in range(20):
                src.link.wait(0.05)
                got += src.poll()
            return got

        unsigned.mav.att_pos_mocap_send(1000, [1, 0, 0, 0], 0.1, 0.2, -0.3, cov)
        assert receive() == [] and src.link.rejected == 1
        signed.mav.att_pos_mocap_send(2000, [1, 0, 0, 0], 0.1, 0.2, -0.3, cov)
        (m,) = receive()
        np.testing.assert_allclose(m.position, [0.2, 0.1, 0.3]) and src.link.rejected == 1
    finally:
        for link in (unsigned, signed):
            link.close()
        src.close()


# ------------------------------------------------------------------------------------------ kill
@pytest.mark.slow
@pytest.mark.parametrize("setpoint", ["rates", "attitude"])
def test_a_bridge_killed_at_1_m_with_the_safe_com_of_loss_t_holds_in_the_air(cfg, tubes, setpoint):
    """One cell of the kill table (docs/results/bridge-kill) per setpoint mode, re-flown: silenced when the
    vehicle is 1.0 m above the deck, COM_OF_LOSS_T = bridge.max_offboard_loss_t: Hold within it, in the
    air, clear of the deck. (Two flights each, ~1 min.)"""
    from rvhmpc.bridge.kill_table import ENGAGE as K_ENGAGE
    from rvhmpc.bridge.kill_table import _kill_time, flight_config, fly_pair, kill_row
    from rvhmpc.bridge.standin_setup import FaultKind, VehicleFault

    loss = cfg.bridge.max_offboard_loss_t
    _, ref = fly_pair(flight_config(cfg, setpoint, loss, K_ENGAGE + 10.0), tubes)
    assert ref["outcome"] == "landed"
    t_kill = _kill_time(ref["track"], 1.0, K_ENGAGE)
    fault = VehicleFault(FaultKind.LINK_DROP, round(t_kill - ref["offboard_entered_t"], 6), math.inf)
    _, v = fly_pair(flight_config(cfg, setpoint, loss, t_kill + 6.0), tubes, (fault,))
    row = kill_row(cfg, v, t_kill)
    assert row["outcome"] == "hold in the air" and row["hold_after_s"] <= loss + 1e-9
    assert row["min_clearance_m"] > 0.3 and v["touchdown"] is None
