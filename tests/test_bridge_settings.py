"""Bridge settings: validation naming the dotted field, TOML tables, PX4 modes checked against pymavlink."""

from __future__ import annotations

import pytest

from rvhmpc.bridge import px4
from rvhmpc.bridge.settings import BridgeSettings, StandInSettings, SupervisorSettings, load_fly_config
from rvhmpc.errors import ConfigError


@pytest.mark.parametrize(
    ("cls", "kwargs", "field"),
    [
        (BridgeSettings, {"hover_thrust": 1.2}, "hover_thrust"),
        (BridgeSettings, {"observe_time": 0.0}, "observe_time"),
        (BridgeSettings, {"rate_limits": (3.8, -1.0, 3.0)}, "rate_limits"),
        (BridgeSettings, {"source_system": 0}, "source_system"),
        (BridgeSettings, {"deadline": float("nan")}, "deadline"),
        (BridgeSettings, {"command_retries": 2.5}, "command_retries"),
        (SupervisorSettings, {"state_max_age": -0.1}, "state_max_age"),
        (SupervisorSettings, {"geofence_max": (6.0, -7.0, 6.0)}, "geofence_max"),
        (SupervisorSettings, {"max_tilt_deg": 95.0}, "max_tilt_deg"),
        (SupervisorSettings, {"abort_mode": "rtl"}, "abort_mode"),
        (SupervisorSettings, {"max_infeasible_steps": -1}, "max_infeasible_steps"),
        (StandInSettings, {"physics_dt": 0.1}, "physics_dt"),
        (StandInSettings, {"deck_system": 1}, "deck_system"),
        (StandInSettings, {"com_of_loss_t": 0.0}, "com_of_loss_t"),
    ],
)
def test_bad_values_name_the_field(cls, kwargs, field):
    with pytest.raises(ConfigError, match=rf"^{field}:"):
        cls(**kwargs)


def _write(tmp_path, extra: str):
    from importlib import resources

    text = resources.files("rvhmpc").joinpath("data/default.toml").read_text()
    p = tmp_path / "fly.toml"
    p.write_text(text + "\n" + extra)
    return p


def test_toml_tables_are_read_and_auto_means_none(tmp_path):
    p = _write(
        tmp_path,
        '[bridge]\nhover_thrust = "auto"\nobserve_time = 12\n'
        '[supervisor]\nabort_mode = "land"\ngeofence_min = [-3, -3, 0]\n'
        "[standin]\nstart_armed = true\n",
    )
    fc = load_fly_config(p)
    assert fc.bridge.hover_thrust is None and fc.bridge.observe_time == 12.0
    assert fc.supervisor.abort_mode == "land" and fc.supervisor.geofence_min == (-3.0, -3.0, 0.0)
    assert fc.standin.start_armed is True
    assert fc.deck_time_offset == -(12.0 + 0.5 + 0.1 + fc.config.scenario.hover_time)  # "auto"
    assert fc.config.mpc.N_max == 30
    assert load_fly_config().bridge == BridgeSettings()


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        ("[bridge]\nhover_thrst = 0.5\n", r"bridge: unknown field\(s\) \['hover_thrst'\]"),
        ('[bridge]\nhover_thrust = "lots"\n', r"bridge.hover_thrust: expected a number or 'auto'"),
        ("[supervisor]\nstate_max_age = 0\n", r"supervisor.state_max_age: must be a positive"),
        ("[supervisor]\ngeofence_min = [1, 2]\n", r"supervisor.geofence_min: expected a list of 3"),
        ("[standin]\nstart_armed = 1\n", r"standin.start_armed: expected true or false"),
    ],
)
def test_toml_errors_name_the_dotted_field(tmp_path, extra, match):
    with pytest.raises(ConfigError, match=match):
        load_fly_config(_write(tmp_path, extra))


def test_missing_config_file_names_the_option(tmp_path):
    with pytest.raises(ConfigError, match="--config"):
        load_fly_config(tmp_path / "nope.toml")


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
        "importlib.import_module('rvhmpc.report.flight_report')\n"
        "bad = [m for m in ('pymavlink', 'rotorpy', 'matplotlib.pyplot') if m in sys.modules]\n"
        "assert not bad and dict(os.environ) == env, (bad, set(os.environ) ^ set(env))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
