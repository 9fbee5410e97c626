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
    assert _default_data()["mpc"]["deadline_ms"] == "none" and parse_config(_default_data()).mpc.deadline_ms is None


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
