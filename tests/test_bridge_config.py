"""The flight's config sections ([bridge], [supervisor], [standin]): validation naming the dotted field, TOML
tables read over the default, "auto" spelled as None, PX4 modes and numbers checked against pymavlink."""

from __future__ import annotations

import dataclasses

import pytest

from rvhmpc.bridge import px4
from rvhmpc.config import load_config
from rvhmpc.errors import ConfigError


@pytest.mark.parametrize(
    ("section", "kwargs", "field"),
    [
        ("bridge", {"hover_thrust": 1.2}, "hover_thrust"),
        ("bridge", {"observe_time": 0.0}, "observe_time"),
        ("bridge", {"rate_limits": (3.8, -1.0, 3.0)}, "rate_limits"),
        ("bridge", {"source_system": 0}, "source_system"),
        ("bridge", {"deadline": float("nan")}, "deadline"),
        ("bridge", {"command_retries": 2.5}, "command_retries"),
        ("bridge", {"touchdown_idle_time": -1.0}, "touchdown_idle_time"),
        ("supervisor", {"state_max_age": -0.1}, "state_max_age"),
        ("supervisor", {"geofence_max": (6.0, -7.0, 6.0)}, "geofence_max"),
        ("supervisor", {"max_tilt_deg": 95.0}, "max_tilt_deg"),
        ("supervisor", {"abort_mode": "rtl"}, "abort_mode"),
        ("supervisor", {"max_infeasible_steps": -1}, "max_infeasible_steps"),
        ("standin", {"physics_dt": 0.1}, "physics_dt"),
        ("standin", {"deck_system": 1}, "deck_system"),
        ("standin", {"com_of_loss_t": 0.0}, "com_of_loss_t"),
        ("standin", {"deck_time_offset": float("inf")}, "deck_time_offset"),
        ("standin", {"auto_disarm_time": -1.0}, "auto_disarm_time"),
    ],
)
def test_bad_values_name_the_field(cfg, section, kwargs, field):
    with pytest.raises(ConfigError, match=rf"^{field}:"):
        dataclasses.replace(getattr(cfg, section), **kwargs)


def test_the_stand_in_defaults_are_px4s(cfg):
    """The stand-in emulates PX4's default parameters (PX4 v1.14 - v1.16 parameter files), but for
    COM_OF_LOSS_T, set as docs/flying.md asks: PX4's default is more than the bridge accepts."""
    s = cfg.standin
    assert px4.COM_OF_LOSS_T_DEFAULT > cfg.bridge.max_offboard_loss_t >= s.com_of_loss_t == 0.3
    assert (s.land_speed, s.auto_disarm_time) == (
        px4.MPC_LAND_SPEED_DEFAULT,
        px4.COM_DISARM_LAND_DEFAULT,
    )
    assert cfg.bridge.hover_thrust is None and cfg.bridge.rate_limits is None and cfg.bridge.deadline is None


def _write(tmp_path, extra: str):
    p = tmp_path / "fly.toml"
    p.write_text(extra)
    return p


def test_toml_tables_are_read_over_the_default_and_auto_means_none(tmp_path, cfg):
    p = _write(
        tmp_path,
        "[bridge]\nhover_thrust = 0.4\nobserve_time = 12\nrate_limits = [1, 2, 3]\n"
        '[supervisor]\nabort_mode = "land"\ngeofence_min = [-3, -3, 0]\n'
        "[standin]\nstart_armed = true\ndeck_time_offset = -3\n",
    )
    c = load_config(p)
    assert (
        c.bridge.hover_thrust == 0.4 and c.bridge.observe_time == 12.0 and c.bridge.rate_limits == (1, 2, 3)
    )
    assert c.bridge.deadline is None  # "period", from the default
    assert c.supervisor.abort_mode == "land" and c.supervisor.geofence_min == (-3.0, -3.0, 0.0)
    assert c.standin.start_armed is True and c.standin.deck_time_offset == -3.0
    assert c.mpc == cfg.mpc and c.supervisor.state_max_age == cfg.supervisor.state_max_age
    back = load_config(_write(tmp_path, '[bridge]\nhover_thrust = "auto"\nrate_limits = "auto"\n'))
    assert back.bridge.hover_thrust is None and back.bridge.rate_limits is None


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        ("[bridge]\nhover_thrst = 0.5\n", r"bridge: unknown field\(s\) \['hover_thrst'\]"),
        ('[bridge]\nhover_thrust = "lots"\n', r"bridge.hover_thrust: expected a number or 'auto'"),
        ("[supervisor]\nstate_max_age = 0\n", r"supervisor.state_max_age: must be a positive"),
        ("[supervisor]\ngeofence_min = [1, 2]\n", r"supervisor.geofence_min: expected 3 entries"),
        ("[standin]\nstart_armed = 1\n", r"standin.start_armed: expected true or false"),
        ('[standin]\ndeck_time_offset = "later"\n', r"standin.deck_time_offset: expected a number"),
        ('[bridge]\ndeadline = "never"\n', r"bridge.deadline: expected a number or 'period'"),
    ],
)
def test_toml_errors_name_the_dotted_field(tmp_path, extra, match):
    with pytest.raises(ConfigError, match=match):
        load_config(_write(tmp_path, extra))


def test_custom_modes_round_trip_and_agree_with_pymavlink():
    mavutil = pytest.importorskip("pymavlink.mavutil")
    for mode in px4.Px4Mode:
        cm = px4.encode_custom_mode(mode)
        assert px4.decode_custom_mode(cm) is mode
    # pymavlink's own PX4 table: the same (main, sub) pairs and the same decoding of custom_mode
    names = {
        "HOLD": "LOITER",
        "FOLLOW_TARGET": "FOLLOWME",
        "OFFBOARD": "OFFBOARD",
        "LAND": "LAND",
        "POSCTL": "POSCTL",
        "MISSION": "MISSION",
        "RTL": "RTL",
        "TAKEOFF": "TAKEOFF",
        "MANUAL": "MANUAL",
        "ALTCTL": "ALTCTL",
        "ACRO": "ACRO",
        "STABILIZED": "STABILIZED",
    }
    for ours, theirs in names.items():
        mode = px4.Px4Mode[ours]
        _, main, sub = mavutil.px4_map[theirs]
        assert (main, sub) == mode.value, ours
        assert mavutil.interpret_px4_mode(0, px4.encode_custom_mode(mode)) == theirs
    assert px4.decode_custom_mode((3 << 16) | (2 << 24)) is px4.Px4Mode.POSCTL  # position "slow" sub mode
    assert px4.decode_custom_mode(9 << 16) is None and px4.mode_name(9 << 16) == "main 9 / sub 0"


def test_protocol_numbers_agree_with_pymavlink():
    mavutil = pytest.importorskip("pymavlink.mavutil")
    m = mavutil.mavlink
    assert px4.TypeMask.ATTITUDE_IGNORE == m.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
    assert px4.TypeMask.THROTTLE_IGNORE == m.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
    assert px4.TypeMask.BODY_ROLL_RATE_IGNORE == m.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
    assert px4.TypeMask.BODY_PITCH_RATE_IGNORE == m.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
    assert px4.TypeMask.BODY_YAW_RATE_IGNORE == m.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
    assert px4.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED == m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


def test_importing_the_bridge_has_no_side_effects():
    """No pymavlink or RotorPy import and no environment change until a link or a stand-in is made."""
    import subprocess
    import sys

    code = (
        "import os, sys, pkgutil, importlib, rvhmpc.bridge as b\n"
        "env = dict(os.environ)\n"
        "for m in pkgutil.iter_modules(b.__path__): importlib.import_module('rvhmpc.bridge.' + m.name)\n"
        "bad = [m for m in ('pymavlink', 'rotorpy', 'matplotlib.pyplot') if m in sys.modules]\n"
        "assert not bad and dict(os.environ) == env, (bad, set(os.environ) ^ set(env))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
