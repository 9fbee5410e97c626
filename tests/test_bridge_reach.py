"""Every field of [bridge], [supervisor] and [standin] reaches its component (tests/test_config_reach.py's
BEHAVIOUR table points here): each is set away from its default and the component built from the config
behaves as that value says, not as the default would.

Units where the component can be built alone (the supervisor, the setpoint map, the command requests,
the clocks, the stand-in's world), two short lockstep flights for the flight sequence's timings, and
real-time and bare-client runs of the stand-in for its rates and timeouts.
"""

from __future__ import annotations

import dataclasses
import gc
import logging
import os
import socket
import sys
import threading
import time
from collections import deque

import numpy as np
import pytest

from rvhmpc.bridge.abort import SafeModeRequest, mode_request
from rvhmpc.bridge.clock import LinkTimeout, Tick
from rvhmpc.bridge.fly import Bridge
from rvhmpc.bridge.px4 import Px4Mode
from rvhmpc.bridge.supervisor import AbortReason, Supervisor, check_setpoint
from rvhmpc.types import Command, VehicleState


def _replace(cfg, **sections):
    return dataclasses.replace(
        cfg, **{k: dataclasses.replace(getattr(cfg, k), **v) for k, v in sections.items()}
    )


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ---------------------------------------------------------------------------------------- [supervisor]
_T = 10.0
_LEVEL = VehicleState.hover([0.0, 0.0, 2.0])


def _tilted(deg: float) -> VehicleState:
    return VehicleState.from_euler(0.0, [0, 0, 2], np.zeros(3), [np.radians(deg), 0.0, 0.0])


# field -> (perturbed value, the check's inputs: state, state age, deck age, heartbeat age, infeasible steps)
SUPERVISOR = {
    "state_max_age": (0.5, (_LEVEL, 0.3, 0.0, 0.0, 0)),
    "deck_max_age": (0.6, (_LEVEL, 0.0, 0.4, 0.0, 0)),
    "link_timeout": (5.0, (_LEVEL, 0.0, 0.0, 3.0, 0)),
    "geofence_min": ((-1.0, -6.0, -0.5), (VehicleState.hover([-2.0, 0.0, 2.0]), 0.0, 0.0, 0.0, 0)),
    "geofence_max": ((6.0, 6.0, 3.0), (VehicleState.hover([0.0, 0.0, 4.0]), 0.0, 0.0, 0.0, 0)),
    "max_tilt_deg": (20.0, (_tilted(30.0), 0.0, 0.0, 0.0, 0)),
    "max_body_rate": (
        2.0,
        (VehicleState.from_euler(0.0, [0, 0, 2], np.zeros(3), np.zeros(3), [0, 3.0, 0]), 0.0, 0.0, 0.0, 0),
    ),
    "max_infeasible_steps": (6, (_LEVEL, 0.0, 0.0, 0.0, 5)),
}


def _verdict(cfg, state, age, deck_age, hb_age, infeasible):
    sup = Supervisor.from_config(cfg)
    for _ in range(infeasible):
        sup.record_step(True)
    return sup.check(_T, state, _T - age, _T - deck_age, _T - hb_age)


@pytest.mark.parametrize("name", sorted(SUPERVISOR))
def test_supervisor_limits(cfg, name):
    """The same inputs break the default limit and pass the perturbed one, or the other way round."""
    value, inputs = SUPERVISOR[name]
    default, perturbed = _verdict(cfg, *inputs), _verdict(_replace(cfg, supervisor={name: value}), *inputs)
    assert default.ok != perturbed.ok, name


def test_a_camera_flight_uses_the_camera_deck_age(cfg):
    """supervisor.camera_deck_max_age replaces deck_max_age when the deck is measured by the camera: a deck
    pose 1.0 s old aborts a motion-capture flight (0.25 s) and passes a camera flight (2.5 s), and fails it
    again with camera_deck_max_age = 0.5 s."""
    old = 1.0

    def ok(c, camera):
        return Supervisor.from_config(c, camera=camera).check(_T, _LEVEL, _T, _T - old, _T).ok

    assert not ok(cfg, False) and ok(cfg, True)
    assert not ok(_replace(cfg, supervisor={"camera_deck_max_age": 0.5}), True)


def test_supervisor_abort_mode_land_and_the_stand_ins_land_speed(cfg, tubes, tmp_path, fly_pair):
    """supervisor.abort_mode = "land": the deck stream stops mid-descent, the bridge commands LAND and the
    stand-in descends at standin.land_speed (0.4 m/s, not PX4's 0.7)."""
    obs, hover = 3.0, 0.5
    engage = obs + 0.5 + 0.1 + hover
    c = _replace(
        cfg,
        mission={"hover_time": hover},
        bridge={"observe_time": obs},
        supervisor={"abort_mode": "land"},
        standin={
            "land_speed": 0.4,
            "duration": engage + 2.6,
            "deck_time_offset": -engage,
            "lockstep_timeout": 0.5,
        },
    )
    r, v, log = fly_pair(c, tubes, tmp_path, faults=[f"deck-stop@{0.6 + hover + 0.5}"])
    (ev,) = log.events_of("abort")
    assert (
        ev["data"]["reason"] == "deck-stale" and ev["data"]["commanding"] == "LAND" and r.safe_mode_confirmed
    )
    land = next(m for m in v["modes"] if m["mode"] == "LAND")
    assert land["t"] <= ev["t"] + 0.1 and v["final"]["mode"] == "LAND" and v["touchdown"] is None
    assert v["final"]["velocity"][2] == pytest.approx(-0.4, abs=0.06)  # 0.7 m/s with the default


# ---------------------------------------------------------------------------------------- [bridge]
def _bridge(cfg) -> Bridge:
    return Bridge(cfg, pilot=None, link=None, telemetry=None, clock=None, log=None, arm=False)


def test_hover_thrust_maps_the_hover_command(cfg):
    mg = cfg.vehicle.hover_thrust
    hover = Command(mg, np.zeros(3), np.zeros(3))
    assert _bridge(cfg).setpoint(hover).thrust == pytest.approx(mg / cfg.vehicle.max_thrust)  # "auto"
    assert _bridge(_replace(cfg, bridge={"hover_thrust": 0.4})).setpoint(hover).thrust == pytest.approx(0.4)


def test_setpoint_and_attitude_lead_shape_the_bridges_setpoint(cfg):
    """bridge.setpoint = "attitude" adds the attitude the rates reach over bridge.attitude_lead; a longer
    lead turns the target further from the measured attitude (rates mode: no attitude)."""
    from scipy.spatial.transform import Rotation

    from rvhmpc.bridge.frames import attitude_from_mavlink

    cmd = Command(cfg.vehicle.hover_thrust, [0.4, -0.3, 0.1], np.zeros(3))
    st = VehicleState.hover([0.0, 0.0, 2.0])
    assert _bridge(_replace(cfg, bridge={"setpoint": "rates"})).setpoint(cmd, st).q_wxyz is None

    def turn(lead):
        c = _replace(cfg, bridge={"setpoint": "attitude", "attitude_lead": lead})
        q = _bridge(c).setpoint(cmd, st).q_wxyz
        return (
            Rotation.from_quat(st.quaternion).inv() * Rotation.from_quat(attitude_from_mavlink(q))
        ).magnitude()

    assert turn((0.2, 0.2, 0.4)) > turn((0.1, 0.1, 0.2)) > 0.0


def test_rate_limits_saturate_the_setpoint_and_bound_the_pre_send_check(cfg):
    cmd = Command(cfg.vehicle.hover_thrust, [2.0, -2.0, 0.5], np.zeros(3))
    b = _bridge(_replace(cfg, bridge={"rate_limits": (1.0, 1.0, 0.2)}))
    sp = b.setpoint(cmd)
    np.testing.assert_allclose(sp.rates_frd, [1.0, 1.0, -0.2])  # FRD: pitch and yaw change sign
    assert sp.saturated and check_setpoint(sp, b.rate_limits) is None
    np.testing.assert_allclose(_bridge(cfg).setpoint(cmd).rates_frd, [2.0, 2.0, -0.5])  # within 220 deg/s
    assert check_setpoint(_bridge(cfg).setpoint(cmd), b.rate_limits).reason is AbortReason.BAD_SETPOINT


def test_deadline_counts_misses(cfg):
    def misses(c) -> int:
        stats = _bridge(c).timing
        stats.record(Tick(0, 0.0, 100.0, 100.0), 100.1, None)  # a step that ended 0.1 s after its slot
        return stats.misses

    assert misses(cfg) == 1 and misses(_replace(cfg, bridge={"deadline": 0.2})) == 0  # "period" = 0.05 s


class _FakeLink:
    def __init__(self) -> None:
        self.sent: list[tuple] = []
        self.mav = self

    def command_long_send(self, *args) -> None:
        self.sent.append(args)


class _FakeTelemetry:
    def __init__(self) -> None:
        self.acks: dict[int, int] = {}
        self.target = (1, 1)
        self.heartbeat = None
        self.heartbeat_time = None


def test_command_timeout_and_retries(cfg):
    """An unanswered mode request: resent every command_timeout, failed after command_retries resends."""

    def timeline(c) -> list[tuple[float, str, int]]:
        link = _FakeLink()
        req = mode_request(link, _FakeTelemetry(), Px4Mode.OFFBOARD, 0.0, c.bridge)
        return [(t, req.poll(t).value, len(link.sent)) for t in np.arange(0.1, 3.05, 0.1).round(2)]

    fast = timeline(_replace(cfg, bridge={"command_timeout": 0.2, "command_retries": 1}))
    assert next(t for t, s, _ in fast if s == "failed") == 0.4 and fast[-1][2] == 2
    default = timeline(cfg)  # 0.5 s, 4 resends: five sends, failed at 2.5 s
    assert next(t for t, s, _ in default if s == "failed") == 2.5 and default[-1][2] == 5


def test_abort_timeout_bounds_the_safe_mode_request(cfg):
    def done_at(c) -> float:
        sm = SafeModeRequest(_FakeLink(), _FakeTelemetry(), Px4Mode.HOLD, 0.0, c.bridge)
        return next(t for t in np.arange(0.05, 10.0, 0.05).round(2) if sm.step(t))

    assert done_at(_replace(cfg, bridge={"abort_timeout": 1.0})) == pytest.approx(1.05)
    assert done_at(cfg) == pytest.approx(5.05)


def test_lockstep_timeout_of_the_bridge(cfg):
    from rvhmpc.bridge.runner import _clock
    from rvhmpc.bridge.telemetry import Telemetry

    tel = Telemetry(lambda t: 0.0, lockstep=True)
    clock = _clock(
        _replace(cfg, bridge={"lockstep_timeout": 0.2}), None, tel, lambda dt: time.sleep(dt), True
    )
    with pytest.raises(LinkTimeout, match="for 0.2 s"):
        clock.next_tick()
    assert isinstance(tel.ticks, deque)


# ---------------------------------------------------------------------------------------- flights
@pytest.fixture
def fly_pair():
    pytest.importorskip("pymavlink")
    pytest.importorskip("rotorpy")
    from test_bridge_flight import _fly_pair

    return _fly_pair


def test_the_flight_sequence_timings(cfg, tubes, tmp_path, fly_pair):
    """One lockstep flight with every timing of the sequence away from its default: bridge.observe_time (3 s
    from the first input to the stream), stream_lead_time (0.3 s to the OFFBOARD request),
    touchdown_idle_time (0.25 s of zero thrust), disarm_after_touchdown (false: no disarm request, the
    stand-in disarms after standin.auto_disarm_time = 0.5 s), standin.linger_after_disarm (0.3 s),
    standin.physics_dt (25 ms touchdown checks) and standin.deck_system (7, read as --deck mavlink:7)."""
    obs, lead, hover = 3.0, 0.3, 0.5
    engage = obs + lead + 0.1 + hover
    c = _replace(
        cfg,
        mission={"hover_time": hover},
        bridge={
            "observe_time": obs,
            "stream_lead_time": lead,
            "touchdown_idle_time": 0.25,
            "disarm_after_touchdown": False,
        },
        standin={
            "auto_disarm_time": 0.5,
            "linger_after_disarm": 0.3,
            "physics_dt": 0.025,
            "deck_system": 7,
            "offboard_min_stream": lead,  # the stand-in holds the bridge to its own lead
            "duration": 20.0,
            "deck_time_offset": -engage,
        },
    )
    r, v, log = fly_pair(c, tubes, tmp_path, deck_src="mavlink:7")
    phases = {e["data"]["phase"]: e["t"] for e in log.events_of("phase")}
    (inputs,) = log.events_of("inputs")
    assert phases["stream"] - inputs["t"] == pytest.approx(obs)
    assert phases["offboard"] - phases["stream"] == pytest.approx(lead)
    assert log.events_of("engage")[0]["t"] == pytest.approx(engage)
    assert phases["done"] - phases["touchdown"] == pytest.approx(0.25)
    assert not log.events_of("disarm") and r.exit_code == 0
    td = v["touchdown"]["time_s"]
    assert td / 0.025 == pytest.approx(round(td / 0.025), abs=1e-6) and v["outcome"] == "landed"
    disarm = next(m for m in v["modes"] if m["why"].startswith("landed: auto disarm"))
    assert 0.5 <= disarm["t"] - td <= 0.5 + cfg.mpc.dt + 1e-9
    assert 0.3 <= v["sim_time"] - disarm["t"] <= 0.3 + 2 * cfg.mpc.dt + 1e-9


def test_the_bridge_identifies_itself_and_listens_where_allowed(
    tmp_path, capsys, monkeypatch, tubes, tmp_path_factory
):
    """bridge.source_system / source_component are the ids of its messages; bridge.allow_remote lets it
    listen on a non-loopback address; bridge.heartbeat_timeout is how long it waits for a vehicle."""
    pytest.importorskip("pymavlink")
    from rvhmpc.bridge.link import open_link
    from rvhmpc.cli import main

    cache = os.environ.get("RVHMPC_CACHE_DIR") or str(tmp_path_factory.getbasetemp().parent / "rvhmpc-cache")
    monkeypatch.setenv("RVHMPC_CACHE_DIR", cache)  # the session's tubes
    conf = tmp_path / "c.toml"
    conf.write_text("[bridge]\nsource_system = 5\nsource_component = 190\nheartbeat_timeout = 0.7\n")
    port = _free_udp_port()
    fake = open_link(f"udpin:127.0.0.1:{port}", 1, 1, option="--listen")
    seen: list[tuple[int, int]] = []
    stop = threading.Event()

    def vehicle():
        while not stop.is_set():
            if fake.wait(0.05):
                seen.extend((m.get_srcSystem(), m.get_srcComponent()) for m in fake.messages())
                fake.mav.heartbeat_send(2, 3, 0, 0, 3)  # not PX4: the bridge stops there (exit 2)

    th = threading.Thread(target=vehicle, daemon=True)
    th.start()
    try:
        assert main(["fly", "--connect", f"udpout:127.0.0.1:{port}", "--config", str(conf)]) == 2
    finally:
        stop.set()
        th.join(timeout=2)
        fake.close()
    assert seen and set(seen) == {(5, 190)}
    capsys.readouterr()
    remote = f"udpin:0.0.0.0:{_free_udp_port()}"
    assert main(["fly", "--connect", remote]) == 2
    assert "would listen on 0.0.0.0" in capsys.readouterr().err
    conf.write_text("[bridge]\nallow_remote = true\nheartbeat_timeout = 0.7\n")
    assert main(["fly", "--connect", remote, "--config", str(conf)]) == 2
    assert "no HEARTBEAT from a vehicle on" in (err := capsys.readouterr().err) and "within 0.7 s" in err


# ---------------------------------------------------------------------------------------- [standin]
def test_deck_time_offset_shifts_the_stand_ins_deck(cfg):
    pytest.importorskip("rotorpy")
    from rvhmpc.bridge.standin_setup import build_world
    from rvhmpc.platform import make_deck

    w = build_world(_replace(cfg, standin={"deck_time_offset": 7.3}))
    np.testing.assert_array_equal(w.deck.state(1.0).position, make_deck(cfg).state(8.3).position)
    assert w.deck.state(1.0).t == 1.0
    np.testing.assert_allclose(w.start.position - w.deck.state(0.0).position, cfg.scenario.initial_offset)


def test_the_stand_in_flies_the_configs_wind(cfg):
    pytest.importorskip("rotorpy")
    from rvhmpc.bridge.standin_setup import build_world

    def drift(c) -> float:
        w = build_world(c)
        hover = Command(c.vehicle.hover_thrust, np.zeros(3), np.zeros(3))
        for _ in range(20):
            v = w.plant.step(hover, 0.05)
        return float(v.velocity[0])

    assert abs(drift(cfg)) < 0.01 and drift(_replace(cfg, wind={"mean": (4.0, 0.0, 0.0)})) > 0.05


def _bare_client(port: int, seconds: float) -> list:
    from rvhmpc.bridge.link import open_link

    client = open_link(f"udpout:127.0.0.1:{port}", 1, 191)
    got = []
    try:
        t_end = time.perf_counter() + seconds
        while time.perf_counter() < t_end:
            client.mav.heartbeat_send(18, 8, 0, 0, 4)
            client.wait(0.02)
            got.extend(client.messages())
    finally:
        client.close()
    return got


def test_real_time_rates_and_physics_step(cfg):
    """In real time the stand-in publishes ODOMETRY at standin.state_rate and the deck at deck_rate, on a
    clock of standin.physics_dt steps (message stamps, so a loaded machine cannot blur them)."""
    pytest.importorskip("pymavlink")
    pytest.importorskip("rotorpy")
    from rvhmpc.bridge.runner import run_vehicle

    c = _replace(cfg, standin={"state_rate": 20.0, "deck_rate": 10.0, "physics_dt": 0.025, "duration": 1.5})
    port = _free_udp_port()
    th = threading.Thread(target=run_vehicle, args=(c, f"udpin:127.0.0.1:{port}"), daemon=True)
    th.start()
    try:
        msgs = _bare_client(port, 2.5)
        th.join(timeout=10)
    finally:
        gc.unfreeze()  # the stand-in froze this process's heap
    odo = np.array([m.time_usec for m in msgs if m.get_type() == "ODOMETRY"]) * 1e-6
    deck = np.array([m.time_usec for m in msgs if m.get_type() == "ATT_POS_MOCAP"]) * 1e-6
    assert len(odo) > 10 and len(deck) > 5
    assert np.median(np.diff(odo)) == pytest.approx(0.05) and np.median(np.diff(deck)) == pytest.approx(0.1)
    assert np.allclose(odo / 0.025, np.round(odo / 0.025), atol=1e-6)


def test_start_armed_lockstep_timeout_connect_timeout_and_duration(cfg, caplog):
    """standin.start_armed: the first HEARTBEAT is armed; lockstep_timeout: a client that never answers the
    ticks is waited for that long once (logged), then the stand-in runs on to standin.duration;
    connect_timeout: with no client at all it gives up after that long."""
    pytest.importorskip("pymavlink")
    pytest.importorskip("rotorpy")
    from rvhmpc.bridge.runner import run_vehicle

    c = _replace(cfg, standin={"start_armed": True, "lockstep_timeout": 0.3, "duration": 0.5})
    port, out = _free_udp_port(), {}
    th = threading.Thread(
        target=lambda: out.update(r=run_vehicle(c, f"udpin:127.0.0.1:{port}", lockstep=True)), daemon=True
    )
    switch = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)
    try:
        with caplog.at_level(logging.WARNING, logger="rvhmpc.bridge.standin"):
            th.start()
            msgs = _bare_client(port, 1.5)
            th.join(timeout=10)
    finally:
        sys.setswitchinterval(switch)
        gc.unfreeze()
    beats = [m for m in msgs if m.get_type() == "HEARTBEAT"]
    assert beats and beats[0].base_mode & 128  # armed from the start
    assert "no lockstep reply for 0.3 s at t=0.00 s" in caplog.text
    r = out["r"]
    assert r["partner_lost_t"] == 0.0 and r["sim_time"] == pytest.approx(0.5) and r["outcome"] == "airborne"
    caplog.clear()
    c2 = _replace(cfg, standin={"connect_timeout": 0.3})
    with caplog.at_level(logging.ERROR, logger="rvhmpc.bridge.standin"):
        assert run_vehicle(c2, f"udpin:127.0.0.1:{_free_udp_port()}")["outcome"] == "no-bridge"
    assert "no bridge connected within 0.3 s" in caplog.text
