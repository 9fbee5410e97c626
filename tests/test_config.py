"""Config loading: the packaged default holds Table I; bad input names the field."""

from __future__ import annotations

import dataclasses
import math

import pytest

from rvhmpc.config import load_config, parse_config
from rvhmpc.errors import ConfigError

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib
from importlib import resources


def _default_data():
    return tomllib.loads(resources.files("rvhmpc").joinpath("data/default.toml").read_text())


def test_default_config_has_table_i(cfg):
    assert cfg.mpc.dt == 0.05 and cfg.mpc.N_max == 30 and cfg.mpc.dN == 1 and cfg.mpc.gamma == 0.5
    assert cfg.mpc.v_z_land == -0.35
    assert cfg.axes["x"].Q == (2.0, 2.0, 0.8) and cfg.axes["y"].Q == (2.0, 2.0, 0.8)
    assert cfg.axes["z"].Q == (30.0, 10.0)
    assert cfg.axes["x"].R == (6.0,) and cfg.axes["z"].R == (2.0,)
    assert cfg.axes["x"].w_max == (0.0, 0.0, 0.10) and cfg.axes["z"].w_max == (0.0, 0.15)
    assert math.isinf(cfg.axes["x"].x_max[0])


@pytest.mark.parametrize(
    "section, key, value, match",
    [
        ("mpc", "gamma", -1.0, r"mpc\.gamma"),
        ("mpc", "dN", -3, r"mpc\.dN"),
        ("mpc", "dN", "some", r"mpc\.dN: expected an integer or 'all'"),
        ("mpc", "N_max", 10000, r"mpc\.N_max: must be in \[1, 60\]"),
        ("mpc", "deadline_ms", -1.0, r"mpc\.deadline_ms"),
        ("mpc", "N_max", 2.5, r"mpc\.N_max: expected an integer"),
        ("mpc", "solver", "osqp", r"mpc\.solver"),
        ("tube", "disturbance_model", "rk4", r"tube\.disturbance_model"),
        ("scenario", "plant", "gazebo", r"scenario\.plant"),
        ("scenario", "delay", "soon", r"scenario\.delay"),
        ("mpc", "colour", "red", r"mpc: unknown field"),
    ],
)
def test_bad_fields_are_named(section, key, value, match):
    data = _default_data()
    data[section][key] = value
    with pytest.raises(ConfigError, match=match):
        parse_config(data)


def test_dn_all_and_deadline_none():
    data = _default_data()
    data["mpc"]["dN"] = "all"
    data["mpc"]["deadline_ms"] = 2.5
    cfg = parse_config(data)
    assert cfg.mpc.dN is None and cfg.mpc.deadline_ms == 2.5
    assert (
        _default_data()["mpc"]["deadline_ms"] == "none"
        and parse_config(_default_data()).mpc.deadline_ms is None
    )


def test_bad_axis_fields_are_named():
    data = _default_data()
    data["axes"]["x"]["R"] = [0.0]
    with pytest.raises(ConfigError, match=r"axes\.x\.R"):
        parse_config(data)
    data = _default_data()
    data["axes"]["z"]["Q"] = [1.0, 2.0, 3.0]
    data["axes"]["z"]["x_max"] = [1.0, 2.0, 3.0]
    data["axes"]["z"]["w_max"] = [1.0, 2.0, 3.0]
    with pytest.raises(ConfigError, match=r"axes\.z"):
        parse_config(data)
    data = _default_data()
    data["axes"]["x"]["x_max"] = "wide"
    with pytest.raises(ConfigError, match=r"axes\.x\.x_max: expected a list"):
        parse_config(data)
    data = _default_data()
    del data["axes"]["y"]
    with pytest.raises(ConfigError, match="axes"):
        parse_config(data)


def test_file_errors(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[mpc\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(bad)


def test_frozen_and_replace(cfg):
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.mpc.gamma = 1.0  # type: ignore[misc]
    assert dataclasses.replace(cfg.mpc, gamma=2.0).gamma == 2.0
    with pytest.raises(ConfigError, match="dt"):
        dataclasses.replace(cfg.mpc, dt=float("nan"))


# Every field added for the envelope (issue 9): a valid value loads, an invalid one names the field.
NEW_FIELDS = [
    ("deck", "phase", "random", 1.2, "soon"),
    ("deck", "phase", 0.5, None, float("nan")),
    ("deck", "stewart_pitch_deg", 10.0, None, -1.0),
    ("deck", "stewart_period", 5.0, None, 0.0),
    ("deck", "size", [2.0, 1.5], None, [0.0, 1.0]),
    ("deck", "noise_position", 0.05, None, -0.01),
    ("deck", "noise_angle", 0.05, None, -0.01),
    ("ekf", "position_std", "auto", 0.02, 0.0),
    ("ekf", "angle_std", "auto", 0.02, -1.0),
    ("wind", "mean", [3.0, 0.0, 0.0], None, [50.0, 0.0, 0.0]),
    ("wind", "sinusoid_amplitude", [1.5, 0.0, 0.0], None, [0.0, float("inf"), 0.0]),
    ("wind", "sinusoid_frequency", 0.3, None, -0.1),
    ("wind", "gust_amplitude", [4.0, 0.0, 0.0], None, [4.0, 0.0]),
    ("wind", "gust_start", 0.8, None, -1.0),
    ("wind", "gust_duration", 2.0, None, 0.0),
    ("wind", "turbulence", 0.5, None, -0.5),
    ("wind", "turbulence_length", 10.0, None, 0.0),
    ("control", "estimate_while_landing", False, None, "yes"),
    ("control", "disturbance_rate_max", 1.0, None, 0.0),
    ("control", "delay_compensation", 0.12, None, 2.0),
    ("mission", "approach_height", 1.5, None, 0.0),
    ("mission", "approach_speed", 2.0, None, 50.0),
    ("mission", "go_around_steps", 0, None, -1),
    ("mission", "descent", "none", None, "spiral"),
    ("mission", "observe_time", 5.0, None, -1.0),
    ("touchdown", "event", "arrival", None, "bump"),
    ("touchdown", "position", 0.2, None, -1.0),
]


@pytest.mark.parametrize(
    "section, key, valid, valid2, invalid",
    NEW_FIELDS,
    ids=[f"{s}.{k}-{i}" for i, (s, k, *_) in enumerate(NEW_FIELDS)],
)
def test_envelope_fields_load_and_refuse(section, key, valid, valid2, invalid):
    for good in (valid, valid2):
        if good is None:
            continue
        data = _default_data()
        data[section][key] = good
        got = getattr(parse_config(data), section)
        assert getattr(got, key) == (
            None if good in ("auto", "random") else (tuple(good) if isinstance(good, list) else good)
        )
    data = _default_data()
    data[section][key] = invalid
    with pytest.raises(ConfigError, match=rf"{section}\.{key}"):
        parse_config(data)


def test_user_file_is_read_over_the_default(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('[deck]\nphase = "random"\n[wind]\nmean = [2.0, 0.0, 0.0]\n')
    cfg = load_config(f)
    assert cfg.deck.phase is None and cfg.wind.mean == (2.0, 0.0, 0.0) and cfg.mpc.N_max == 30
    f.write_text("[deck]\nphse = 1.0\n")
    with pytest.raises(ConfigError, match=r"deck: unknown field\(s\) \['phse'\]"):
        load_config(f)
    with pytest.raises(ConfigError, match="is a directory"):
        load_config(tmp_path)


def test_schedule_fields_moved_to_mission_are_still_read_from_scenario(tmp_path, caplog):
    """A file of the time when [scenario] held the schedule: its values land in [mission], with a warning;
    a bad one is refused under its new name."""
    f = tmp_path / "old.toml"
    f.write_text("[scenario]\nhover_time = 1.5\nt_max = 7.0\nobserve_time = 2.0\nseed = 3\n")
    with caplog.at_level("WARNING", logger="rvhmpc.config.loader"):
        cfg = load_config(f)
    m = cfg.mission
    assert (m.hover_time, m.t_max, m.observe_time, cfg.scenario.seed) == (1.5, 7.0, 2.0, 3)
    assert "scenario.hover_time is now mission.hover_time" in caplog.text
    assert not hasattr(cfg.scenario, "t_max")
    f.write_text("[scenario]\nt_max = -1.0\n")
    with pytest.raises(ConfigError, match=r"mission\.t_max: must be > 0"):
        load_config(f)


def test_dump_round_trips(cfg, tmp_path):
    from rvhmpc.config import dump_config

    f = tmp_path / "all.toml"
    f.write_text(dump_config(cfg))
    assert load_config(f) == cfg


def test_every_dataclass_field_is_in_the_default_toml_and_has_no_code_default():
    """One source of truth: the packaged TOML holds every default; the dataclasses hold none."""
    from dataclasses import MISSING, fields

    from rvhmpc.config import SECTIONS, AxisConfig

    data = _default_data()
    for name, cls in SECTIONS.items():
        for f in fields(cls):
            assert f.default is MISSING and f.default_factory is MISSING, (
                f"{name}.{f.name} has a code default"
            )
            assert f.name in data[name], f"{name}.{f.name} is missing from default.toml"
    for f in fields(AxisConfig):
        assert f.default is MISSING
