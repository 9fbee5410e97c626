"""The min-tube gain (tube.gain): a certified E smaller than LQR's, within its input share."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from rvhmpc.config import default_config_text, load_config, parse_config
from rvhmpc.errors import ConfigError, TubeFileError
from rvhmpc.tube import design_axis_tube, load_tubes, save_tubes
from rvhmpc.tube.design import CERTIFICATE_MARGIN_TOLS


def _default_data():
    try:
        import tomllib
    except ModuleNotFoundError:  # pragma: no cover
        import tomli as tomllib
    return tomllib.loads(default_config_text())


def _min_tube_cfg(share: float = 0.5):
    cfg = load_config()
    return dataclasses.replace(cfg, tube=dataclasses.replace(cfg.tube, gain="min-tube", input_share=share))


@pytest.fixture(scope="module")
def min_cfg():
    return _min_tube_cfg()


@pytest.fixture(scope="module")
def min_tubes(min_cfg):
    return {a: design_axis_tube(a, min_cfg.axes[a], min_cfg.mpc, min_cfg.tube) for a in "xyz"}


@pytest.fixture(scope="module")
def tight_x():
    """The x axis at input share 0.1: the share is active (at 0.5 K E uses 0.45 of the 3.8 rad/s)."""
    cfg = _min_tube_cfg(0.1)
    return design_axis_tube("x", cfg.axes["x"], cfg.mpc, cfg.tube)


def _independent_margin(t) -> float:
    """min over facets of h_i - max_{e in E} H_i A_cl e - h_W(H_i), by the vertices of E and W."""
    V, H, h = t.E.vertices(), np.asarray(t.E.A), np.asarray(t.E.b)
    reach = np.max(V @ (H @ t.A_cl).T, axis=0) + np.max(t.W.vertices() @ H.T, axis=0)
    return float(np.min((h - reach) / np.linalg.norm(H, axis=1)))


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_min_tube_is_certified_and_smaller_than_lqr(tubes, min_tubes, axis):
    t, lqr = min_tubes[axis], tubes[axis]
    assert t.gain == "min-tube" and lqr.gain == "lqr"
    assert t.certificate.ok and _independent_margin(t) >= 0.999 * CERTIFICATE_MARGIN_TOLS * 1e-8
    half = t.E_bounds()[1]
    half_lqr = lqr.E_bounds()[1]
    assert half[0] < 0.5 * half_lqr[0], f"position half-width {half[0]:.4g} vs LQR {half_lqr[0]:.4g}"
    # the gain is not the LQR one, and the closed loop is stable
    assert not np.allclose(t.K, lqr.K) and max(abs(np.linalg.eigvals(t.A_cl))) < 1.0


@pytest.mark.parametrize("share", [0.5, 0.1])
def test_input_share_holds_on_e(share, min_tubes, tight_x):
    for t in (min_tubes["x"], min_tubes["z"]) if share == 0.5 else (tight_x,):
        axis = t.axis
        ke = np.max(np.abs(t.E.vertices() @ t.K.T), axis=0)  # independent of the LP: E's vertices
        assert np.all(ke <= share * t.u_max + 1e-6), (axis, ke, share * t.u_max)
        np.testing.assert_allclose(t.v_hi, t.u_max - ke, atol=1e-5)  # vertex enumeration vs LP
        assert np.all(t.v_hi >= (1 - share) * t.u_max - 1e-9)


def test_a_tighter_share_gives_a_larger_tube(min_tubes, tight_x):
    t = tight_x
    assert t.E_bounds()[1][0] > min_tubes["x"].E_bounds()[1][0]
    assert np.max(np.abs(t.E.vertices() @ t.K.T)) <= 0.1 * 3.8 + 1e-6


def test_min_tube_file_round_trip_and_tampered_gain(min_tubes, min_cfg, tmp_path):
    path = save_tubes(min_tubes, min_cfg, tmp_path / "t.json")
    back = load_tubes(path, min_cfg)
    for a in "xyz":
        np.testing.assert_array_equal(back[a].K, min_tubes[a].K)
        assert back[a].gain == "min-tube" and back[a].input_share == 0.5
    # the file's gain is its own: the default (LQR) running config flies it too
    assert load_tubes(path, load_config())["x"].gain == "min-tube"
    data = json.loads(path.read_text())
    data["axes"]["x"]["K"][0][0] *= 0.5  # a different gain: E is no longer RPI for it
    path.write_text(json.dumps(data))
    with pytest.raises(TubeFileError, match=r"axes\.x\.E"):
        load_tubes(path, min_cfg)
    data = json.loads(save_tubes(min_tubes, min_cfg, tmp_path / "u.json").read_text())
    data["axes"]["z"]["gain"]["input_share"] = 0.01  # K E uses more than this
    (tmp_path / "u.json").write_text(json.dumps(data))
    with pytest.raises(TubeFileError, match=r"gain\.input_share"):
        load_tubes(tmp_path / "u.json", min_cfg)
    data["axes"]["z"]["gain"] = {"kind": "lqr", "input_share": None}  # claims LQR: K must be LQR's
    (tmp_path / "u.json").write_text(json.dumps(data))
    with pytest.raises(TubeFileError, match=r"axes\.z\.K"):
        load_tubes(tmp_path / "u.json", min_cfg)


@pytest.mark.parametrize(
    "key, value, match",
    [
        ("gain", "fastest", r"tube\.gain: must be one of"),
        ("input_share", 0.0, r"tube\.input_share: must be a number in \(0, 1\)"),
        ("input_share", 1.0, r"tube\.input_share"),
        ("input_share", "half", r"tube\.input_share"),
    ],
)
def test_bad_gain_fields_are_named(key, value, match):
    data = _default_data()
    data["tube"][key] = value
    with pytest.raises(ConfigError, match=match):
        parse_config(data)


def test_valid_gain_fields_parse():
    data = _default_data()
    data["tube"].update(gain="min-tube", input_share=0.3)
    cfg = parse_config(data)
    assert cfg.tube.gain == "min-tube" and cfg.tube.input_share == 0.3
