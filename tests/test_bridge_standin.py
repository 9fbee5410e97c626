"""The loopback PX4 stand-in: PX4's offboard and arming rules, its Hold/Land loop, and its MAVLink side."""

from __future__ import annotations

import math
import socket
import threading
import time

import numpy as np
import pytest

from rvhmpc.bridge.commands import MAV_CMD_COMPONENT_ARM_DISARM, MAV_CMD_DO_SET_MODE
from rvhmpc.bridge.px4 import ARM_FORCE_MAGIC, Px4Mode
from rvhmpc.bridge.px4_emulation import (
    MAV_RESULT_ACCEPTED,
    MAV_RESULT_DENIED,
    MAV_RESULT_TEMPORARILY_REJECTED,
    MAV_RESULT_UNSUPPORTED,
    ModeMachine,
    PositionController,
)
from rvhmpc.bridge.standin_setup import FaultKind, parse_deck_output, parse_fault
from rvhmpc.config import load_config
from rvhmpc.errors import ConfigError
from rvhmpc.types import VehicleState

S = load_config().standin
OFFBOARD = (1, 6, 0)
HOLD = (1, 4, 3)
LAND = (1, 4, 6)


def _stream(mm, t0, t1, dt=0.05):
    """Setpoints every ``dt`` from ``t0`` to ``t1`` [s]."""
    for k in range(round((t1 - t0) / dt) + 1):
        mm.setpoint_received(t0 + k * dt)


def test_offboard_needs_a_recent_setpoint_and_falls_back_to_hold_after_com_of_loss_t():
    mm = ModeMachine(S, armed=True)
    assert mm.command(1.0, MAV_CMD_DO_SET_MODE, OFFBOARD) == MAV_RESULT_TEMPORARILY_REJECTED
    _stream(mm, 1.0, 1.4)  # a stream shorter than standin.offboard_min_stream (0.5 s)
    assert mm.command(1.4, MAV_CMD_DO_SET_MODE, OFFBOARD) == MAV_RESULT_TEMPORARILY_REJECTED
    mm.setpoint_received(1.45)
    mm.setpoint_received(1.5)
    assert mm.command(1.5, MAV_CMD_DO_SET_MODE, OFFBOARD) == MAV_RESULT_ACCEPTED
    assert mm.mode is Px4Mode.OFFBOARD and mm.offboard_entered_t == 1.5
    assert mm.update(1.5 + S.com_of_loss_t - 1e-9) is None  # within COM_OF_LOSS_T: still fresh
    assert mm.mode is Px4Mode.OFFBOARD
    assert "offboard lost" in mm.update(1.5 + S.com_of_loss_t + 0.01)
    assert mm.mode is Px4Mode.HOLD and mm.history[-1].why.startswith("offboard lost")
    # a stale stream cannot re-enter OFFBOARD
    assert mm.command(2.5, MAV_CMD_DO_SET_MODE, OFFBOARD) == MAV_RESULT_TEMPORARILY_REJECTED


def test_arming_and_disarming_rules():
    mm = ModeMachine(S, armed=False)
    _stream(mm, 0.0, S.offboard_min_stream)
    assert mm.command(S.offboard_min_stream, MAV_CMD_DO_SET_MODE, OFFBOARD) == MAV_RESULT_ACCEPTED
    assert mm.command(0.55, MAV_CMD_COMPONENT_ARM_DISARM, (1,)) == MAV_RESULT_ACCEPTED and mm.armed
    assert mm.command(0.6, MAV_CMD_COMPONENT_ARM_DISARM, (0,)) == MAV_RESULT_DENIED  # in the air
    mm.on_touchdown(5.0)
    assert mm.command(5.1, MAV_CMD_COMPONENT_ARM_DISARM, (0,)) == MAV_RESULT_ACCEPTED and not mm.armed
    mm2 = ModeMachine(S, armed=False)
    _stream(mm2, 0.0, S.offboard_min_stream)
    assert mm2.command(S.offboard_min_stream, MAV_CMD_DO_SET_MODE, OFFBOARD) == MAV_RESULT_ACCEPTED
    assert (
        mm2.command(5.0, MAV_CMD_COMPONENT_ARM_DISARM, (1,)) == MAV_RESULT_TEMPORARILY_REJECTED
    )  # stream stale
    mm3 = ModeMachine(S, armed=True)
    assert mm3.command(1.0, MAV_CMD_COMPONENT_ARM_DISARM, (0, ARM_FORCE_MAGIC)) == MAV_RESULT_ACCEPTED


def test_other_modes_and_commands():
    mm = ModeMachine(S, armed=True)
    assert mm.command(0.0, MAV_CMD_DO_SET_MODE, (1, 3, 0)) == MAV_RESULT_DENIED  # POSCTL needs an RC
    assert mm.command(0.0, MAV_CMD_DO_SET_MODE, (1, 9, 9)) == MAV_RESULT_DENIED
    assert mm.command(0.0, MAV_CMD_DO_SET_MODE, LAND) == MAV_RESULT_ACCEPTED and mm.mode is Px4Mode.LAND
    assert mm.command(0.0, 21, (0,)) == MAV_RESULT_UNSUPPORTED  # MAV_CMD_NAV_LAND is not emulated
    mm.on_touchdown(3.0)
    assert mm.update(3.0 + S.auto_disarm_time - 0.01) is None and mm.armed
    assert "Disarmed" in mm.update(3.0 + S.auto_disarm_time) and not mm.armed


def test_hold_stops_a_moving_vehicle_and_land_descends_at_the_land_speed(cfg):
    pytest.importorskip("rotorpy")
    from rvhmpc.plants import RotorPyPlant

    p = cfg.vehicle
    start = VehicleState.from_euler(0.0, [0.0, 0.0, 3.0], [2.0, -1.0, -1.0], [0.1, -0.2, 0.3])
    plant = RotorPyPlant.from_config(cfg, initial_state=start)
    v, hold = plant.state, (np.array([0.0, 0.0, 3.0]), 0.3)
    loop = PositionController(p.mass, p.max_thrust, p.max_body_rates)
    excursion = 0.0
    for _ in range(500):  # 5 s at 100 Hz
        v = plant.step(loop.command(v, hold[0], hold[1], 0.01), 0.01)
        excursion = max(excursion, float(np.linalg.norm(v.position - hold[0])))
    assert np.linalg.norm(v.velocity) < 0.1 and np.linalg.norm(v.position - hold[0]) < 0.25
    assert excursion < 1.5 and abs(v.yaw - 0.3) < 0.02
    loop.reset()
    for _ in range(200):
        v = plant.step(loop.command(v, hold[0], hold[1], 0.01, v_z_sp=-S.land_speed), 0.01)
    assert v.velocity[2] == pytest.approx(-S.land_speed, abs=0.03)
    assert np.linalg.norm(v.position[:2] - hold[0][:2]) < 0.1


def test_fault_and_deck_output_specs():
    f = parse_fault("link-drop@6+2")
    assert (f.kind, f.at, f.duration) == (FaultKind.LINK_DROP, 6.0, 2.0)
    assert parse_fault("deck-nan@1.5").duration == 0.0 and math.isinf(parse_fault("deck-stop@3").duration)
    assert parse_fault("state-jump@2+0.5").kind is FaultKind.STATE_JUMP
    assert not f.active(None) and not f.active(5.9) and f.active(6.0) and not f.active(8.0)
    one = parse_fault("deck-nan@1")
    assert one.active(1.2) and not one.active(1.2, fired=True)
    for bad in ("sparks@1", "deck-stop", "deck-stop@-1", "deck-stop@x"):
        with pytest.raises(ConfigError, match="--fault"):
            parse_fault(bad)
    assert parse_deck_output("udp-json:127.0.0.1:14660").port == 14660
    with pytest.raises(ConfigError, match="--deck"):
        parse_deck_output("json")


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_standin_refuses_offboard_without_a_stream_over_mavlink(cfg):
    """A bare MAVLink client (pymavlink, not the bridge): PX4's rule, ACKs and the HEARTBEAT's mode."""
    pytest.importorskip("pymavlink")
    pytest.importorskip("rotorpy")
    import dataclasses

    from rvhmpc.bridge.link import open_link
    from rvhmpc.bridge.runner import run_vehicle

    port = _free_udp_port()
    # PX4's default COM_OF_LOSS_T and offboard_min_stream 0: a real-time stand-in on a loaded machine falls
    # behind the wall clock and catches up in bursts, which stretch or shrink the client's stream in its
    # simulated time (both rules have their own test above)
    standin = dataclasses.replace(
        S, duration=12.0, start_armed=True, offboard_min_stream=0.0, com_of_loss_t=1.0
    )
    fly = dataclasses.replace(cfg, standin=standin)
    out = {}
    th = threading.Thread(
        target=lambda: out.update(r=run_vehicle(fly, f"udpin:127.0.0.1:{port}")), daemon=True
    )
    th.start()
    client = open_link(f"udpout:127.0.0.1:{port}", 1, 191)
    acks, modes = [], []

    def pump(seconds, stream=False):
        t_end = time.perf_counter() + seconds
        while time.perf_counter() < t_end:
            client.mav.heartbeat_send(18, 8, 0, 0, 4)
            if stream:
                client.mav.set_attitude_target_send(0, 1, 1, 128, [1, 0, 0, 0], 0.0, 0.0, 0.0, 0.59)
            client.wait(0.05)
            for m in client.messages():
                if m.get_type() == "COMMAND_ACK":
                    acks.append(m.result)
                elif m.get_type() == "HEARTBEAT":
                    modes.append((m.custom_mode >> 16) & 0xFF)

    try:
        pump(0.5)
        client.mav.command_long_send(1, 1, MAV_CMD_DO_SET_MODE, 0, 1, 6, 0, 0, 0, 0, 0)
        pump(0.3)
        assert acks == [MAV_RESULT_TEMPORARILY_REJECTED]
        pump(0.3, stream=True)
        client.mav.command_long_send(1, 1, MAV_CMD_DO_SET_MODE, 0, 1, 6, 0, 0, 0, 0, 0)
        pump(2.2, stream=True)  # two 1 Hz HEARTBEATs: the second shows the switch
        assert acks[-1] == MAV_RESULT_ACCEPTED and modes[-1] == 6  # HEARTBEAT main mode OFFBOARD
        # the stream stops: Hold after COM_OF_LOSS_T, seen in a later 1 Hz HEARTBEAT. The wait is on the wall
        # clock, which a real-time stand-in on a loaded machine lags: up to 8 s; the rule itself is checked
        # on the stand-in's own clock below
        t_end = time.perf_counter() + 8.0
        while not (modes and modes[-1] == 4) and time.perf_counter() < t_end:
            pump(0.5)
        assert modes[-1] == 4
    finally:
        th.join(timeout=30)
        client.close()
    r = out["r"]
    assert r["offboard_lost_t"] - r["last_setpoint_t"] == pytest.approx(1.0, abs=0.05)
    assert r["setpoints"]["invalid"] == 0 and r["final"]["mode"] == "HOLD"
