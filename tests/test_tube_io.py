"""Tube files cannot lie: every tampered, truncated or foreign file is refused with a TubeFileError.

The truth the loader is held to is written here from first principles, independent of rvhmpc: the ZOH
model of eq. (11) by the matrix exponential, W_d = (int_0^dt e^{As} ds) Box(w_max), and the RPI
certificate max_{e in E} H_i (A + BK) e + h_W(H_i) <= h_i by one LP per facet (scipy's interior-point
HiGHS, over (e, d) with w = G d, so h_W is an LP too).
"""

from __future__ import annotations

import copy
import dataclasses
import json
import logging
import os

import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from rvhmpc.cli import main
from rvhmpc.config import Config
from rvhmpc.errors import InfeasibleSetError, OutputPathError, TubeFileError
from rvhmpc.models import GRAVITY
from rvhmpc.sets import Polytope
from rvhmpc.tube import (
    FORMAT,
    cache_path,
    cached_tubes,
    certify_rpi,
    check_output_path,
    load_tubes,
    save_tubes,
    tighten,
    tubes_from_dict,
)

FIX = "rvhmpc tube"

# ----------------------------------------------------------------------------- the independent truth

#: Eq. (11): (A, B) of each axis in continuous time.
EQ11 = {
    "x": (np.array([[0, 1, 0], [0, 0, GRAVITY], [0, 0, 0]], float), np.array([[0], [0], [1]], float)),
    "y": (np.array([[0, 1, 0], [0, 0, -GRAVITY], [0, 0, 0]], float), np.array([[0], [0], [1]], float)),
    "z": (np.array([[0, 1], [0, 0]], float), np.array([[0], [1]], float)),
}


def _zoh(A: np.ndarray, B: np.ndarray, dt: float):
    """exp([[A, B, I], [0, 0, 0]] dt) = [[A_d, B_d, G], ...]: the discrete model and the ZOH map of w."""
    n, m = B.shape
    M = np.zeros((2 * n + m, 2 * n + m))
    M[:n, :n], M[:n, n : n + m], M[:n, n + m :] = A, B, np.eye(n)
    F = scipy.linalg.expm(M * dt)
    return F[:n, :n], F[:n, n : n + m], F[:n, n + m :]


def _lp_max(c: np.ndarray, A_ub: np.ndarray, b_ub: np.ndarray, bounds) -> float:
    res = linprog(-c, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs-ipm")
    assert res.status == 0, f"independent LP: {res.message}"
    return float(-res.fun)


def independent_check(tubes, cfg: Config) -> None:
    """The returned tubes are certified RPI for the true model and W, with the true tightened sets."""
    assert set(tubes) == {"x", "y", "z"}
    for a, t in tubes.items():
        independent_axis_check(a, t, cfg)


def independent_axis_check(a: str, t, cfg: Config) -> None:
    """:func:`independent_check` for one axis."""
    tol = cfg.tube.certificate_tol
    A, B, G = _zoh(*EQ11[a], cfg.mpc.dt)
    w_max = cfg.tube.disturbance_scale * np.asarray(cfg.axes[a].w_max, float)
    np.testing.assert_allclose(t.A, A, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(t.B, B, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(t.W.G, G, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(t.W.w_max, w_max)
    A_cl = t.A + t.B @ t.K
    assert np.max(np.abs(np.linalg.eigvals(A_cl))) < 1
    H, h = np.asarray(t.E.A), np.asarray(t.E.b)
    n = H.shape[1]
    for i in range(len(h)):
        s = np.linalg.norm(H[i])
        c = np.concatenate([H[i] @ A_cl, H[i] @ G]) / s  # e+ = A_cl e + G d, |d| <= w_max
        A_ub = np.hstack([H, np.zeros_like(H)])
        bounds = [(None, None)] * n + [(-w, w) for w in w_max]
        assert _lp_max(c, A_ub, h, bounds) <= h[i] / s + tol, f"axis {a}: facet {i} not invariant"
    # X - E and U - K E (eq. 7d-e) are the Pontryagin differences of the boxes.
    free = [(None, None)] * n
    e_hi = np.array([_lp_max(np.eye(n)[j], H, h, free) for j in range(n)])
    e_lo = -np.array([_lp_max(-np.eye(n)[j], H, h, free) for j in range(n)])
    x_max = np.asarray(cfg.axes[a].x_max, float)
    np.testing.assert_allclose(t.z_hi, x_max - e_hi, atol=1e-7)
    np.testing.assert_allclose(t.z_lo, -x_max - e_lo, atol=1e-7)
    u_max = np.asarray(cfg.axes[a].u_max, float)
    k_hi = np.array([_lp_max(k, H, h, free) for k in t.K])
    k_lo = -np.array([_lp_max(-k, H, h, free) for k in t.K])
    np.testing.assert_allclose(t.v_hi, u_max - k_hi, atol=1e-7)
    np.testing.assert_allclose(t.v_lo, -u_max - k_lo, atol=1e-7)


# ----------------------------------------------------------------------------- fixtures and helpers


@pytest.fixture(scope="module")
def pristine(tubes, cfg, tmp_path_factory):
    """The text of a freshly written tube file of the default config."""
    path = save_tubes(tubes, cfg, tmp_path_factory.mktemp("pristine") / "tube.json")
    return path.read_text()


def _write(tmp_path, data) -> str:
    path = tmp_path / "tampered.json"
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return str(path)


def _refused(path, cfg, axis, field, match=None) -> TubeFileError:
    with pytest.raises(TubeFileError) as info:
        load_tubes(path, cfg)
    err = info.value
    assert (err.source, err.axis, err.field) == (str(path), axis, field), str(err)
    assert str(path) in str(err) and FIX in str(err)
    if match is not None:
        assert match in str(err), str(err)
    return err


# ----------------------------------------------------------------------------- a good file


def test_round_trip_is_exact_and_independently_certified(tubes, cfg, pristine, tmp_path):
    loaded = load_tubes(_write(tmp_path, pristine), cfg)
    for a, t in tubes.items():
        for f in ("A", "B", "K", "Q", "R", "x_max", "u_max", "z_lo", "z_hi", "v_lo", "v_hi"):
            np.testing.assert_array_equal(getattr(loaded[a], f), getattr(t, f), err_msg=f"{a}.{f}")
        np.testing.assert_array_equal(loaded[a].E.A, t.E.A)
        np.testing.assert_array_equal(loaded[a].E.b, t.E.b)
        np.testing.assert_array_equal(loaded[a].mrpi.h, t.mrpi.h)
        assert loaded[a].certificate.tol == cfg.tube.certificate_tol
    independent_check(loaded, cfg)
    data = json.loads(pristine)
    assert data["format"] == FORMAT
    assert set(data["axes"]["x"]) >= {"A", "B", "K", "W", "E", "X_minus_E", "U_minus_KE", "certificate"}


def test_default_running_config_is_the_packaged_one(cfg, pristine, tmp_path):
    path = _write(tmp_path, pristine)
    assert set(load_tubes(path)) == {"x", "y", "z"}
    assert set(tubes_from_dict(json.loads(pristine))) == {"x", "y", "z"}


# ----------------------------------------------------------------------------- the tampered files of issue 13


def test_shrunk_tube_with_a_loose_file_tolerance_is_refused(cfg, pristine, tmp_path):
    data = json.loads(pristine)
    ax = data["axes"]["z"]
    ax["E"]["h"] = [0.95 * v for v in ax["E"]["h"]]
    ax["certificate"]["tol"] = 1.0
    _refused(_write(tmp_path, data), cfg, "z", "E.h", "RPI certificate")


def test_untightened_sets_are_refused(cfg, pristine, tmp_path):
    data = json.loads(pristine)
    ax = data["axes"]["x"]
    ax["X_minus_E"] = {
        "lo": [-v if isinstance(v, float) else "-inf" for v in ax["X"]["x_max"]],
        "hi": ax["X"]["x_max"],
    }
    ax["U_minus_KE"] = {"lo": [-v for v in ax["U"]["u_max"]], "hi": ax["U"]["u_max"]}
    _refused(_write(tmp_path, data), cfg, "x", "X_minus_E.lo")
    data["axes"]["x"]["X_minus_E"] = json.loads(pristine)["axes"]["x"]["X_minus_E"]
    _refused(_write(tmp_path, data), cfg, "x", "U_minus_KE.lo")


@pytest.mark.parametrize(
    ("field", "edit"),
    [
        ("W.w_max", lambda W: W.update(w_max=[0.0, 0.3])),
        ("W.G", lambda W: W.update(G=[[2 * v for v in row] for row in W["G"]])),
        ("W.h", lambda W: W.update(h=[0.5 * v for v in W["h"]])),
    ],
)
def test_changed_disturbance_set_is_refused(cfg, pristine, tmp_path, field, edit):
    data = json.loads(pristine)
    edit(data["axes"]["z"]["W"])
    _refused(_write(tmp_path, data), cfg, "z", field)


def test_deleted_axis_is_refused(cfg, pristine, tmp_path):
    data = json.loads(pristine)
    del data["axes"]["y"]
    _refused(_write(tmp_path, data), cfg, "y", None, "missing")


def test_truncated_file_is_refused(cfg, pristine, tmp_path):
    _refused(_write(tmp_path, pristine[: len(pristine) // 2]), cfg, None, None, "truncated")


def test_empty_file_is_refused(cfg, tmp_path):
    _refused(_write(tmp_path, ""), cfg, None, None, "empty")
    _refused(_write(tmp_path, "  \n"), cfg, None, None, "empty")


def test_json_list_is_refused(cfg, pristine, tmp_path):
    _refused(_write(tmp_path, [json.loads(pristine)]), cfg, None, None, "got a list")


def test_missing_key_is_refused(cfg, pristine, tmp_path):
    data = json.loads(pristine)
    del data["axes"]["x"]["K"]
    _refused(_write(tmp_path, data), cfg, "x", "K", "missing")


# ----------------------------------------------------------------------------- every other failure, named


def _edit(pristine, fn):
    data = json.loads(pristine)
    fn(data)
    return data


CASES = {
    "invalid JSON": ("{not json", None, None, "not valid JSON"),
    "not UTF-8": (b"\xff\xfe{}", None, None, "UTF-8"),
    "5000-digit literal": ('{"format": ' + "9" * 5000 + "}", None, None, "not a tube file"),
    "wrong format tag": (
        lambda d: d.update(format="rvhmpc-tube/1"),
        None,
        "format",
        "another rvhmpc version",
    ),
    "no format tag": (lambda d: d.pop("format"), None, "format", "missing"),
    "unknown top key": (lambda d: d.update(extra=1), None, None, "unknown key"),
    "axes not an object": (lambda d: d.update(axes=[1, 2, 3]), None, "axes", "JSON object"),
    "config not an object": (lambda d: d.update(config="default"), None, "config", "JSON object"),
    "unknown axis": (lambda d: d["axes"].update(w=d["axes"]["z"]), None, "axes", "unknown axis"),
    "axis not an object": (lambda d: d["axes"].update(x=[]), "x", None, "JSON object"),
    "unknown axis key": (lambda d: d["axes"]["x"].update(Kx=1), "x", None, "unknown key"),
    "missing sub-key": (lambda d: d["axes"]["z"]["E"].pop("h"), "z", "E.h", "missing"),
    "string for an array": (lambda d: d["axes"]["x"].update(A="eye"), "x", "A", "expected a list"),
    "numeric string": (
        lambda d: d["axes"]["x"]["E"]["h"].__setitem__(0, "0.5"),
        "x",
        "E.h",
        "expected a number",
    ),
    "boolean for a number": (lambda d: d["axes"]["z"].update(dt=True), "z", "dt", "a boolean"),
    "NaN": (lambda d: d["axes"]["z"]["E"]["h"].__setitem__(3, float("nan")), "z", "E.h", "NaN"),
    "inf in K": (lambda d: d["axes"]["z"]["K"][0].__setitem__(0, "-inf"), "z", "K", "inf is not allowed"),
    "huge int": (lambda d: d["axes"]["z"]["B"][0].__setitem__(0, 10**400), "z", "B", "too large"),
    "ragged array": (lambda d: d["axes"]["x"]["A"][0].pop(), "x", "A", "ragged"),
    "transposed K": (
        lambda d: d["axes"]["x"].update(K=np.array(d["axes"]["x"]["K"]).T.tolist()),
        "x",
        "K",
        "shape",
    ),
    "axis of the wrong size": (lambda d: d["axes"].update(z=d["axes"]["x"]), "z", "E.H", "shape"),
    "E.h length": (lambda d: d["axes"]["x"]["E"]["h"].pop(), "x", "E.h", "shape"),
    "empty E": (lambda d: d["axes"]["x"]["E"].update(H=[], h=[]), "x", "E.H", "empty"),
    "unstable K": (lambda d: d["axes"]["z"].update(K=[[0.0, 0.0]]), "z", "K", "Schur"),
    "other K": (
        lambda d: d["axes"]["z"]["K"][0].__setitem__(0, 1.01 * d["axes"]["z"]["K"][0][0]),
        "z",
        "K",
        "LQR",
    ),
    "other A": (lambda d: d["axes"]["x"]["A"][1].__setitem__(2, 0.5), "x", "A", "eq. (11)"),
    "other Q": (lambda d: d["axes"]["x"]["Q"][0].__setitem__(0, 3.0), "x", "Q", "axes.x.Q"),
    "other dt": (lambda d: d["axes"]["x"].update(dt=0.1), "x", "dt", "mpc.dt"),
    "other bound": (lambda d: d["axes"]["x"]["U"].update(u_max=[9.0]), "x", "U.u_max", "axes.x.u_max"),
    "origin outside E": (lambda d: d["axes"]["z"]["E"]["h"].__setitem__(0, -0.01), "z", "E.h", "origin"),
    "zero row": (lambda d: d["axes"]["z"]["E"]["H"].__setitem__(0, [0.0, 0.0]), "z", "E.H", "zero"),
    "E unbounded": (
        lambda d: d["axes"]["z"]["E"].update(H=[[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]], h=[0.1, 0.1, 0.1]),
        "z",
        "E",
        "unbounded",
    ),
    "E grown": (
        lambda d: d["axes"]["z"]["E"].update(h=[1.5 * v for v in d["axes"]["z"]["E"]["h"]]),
        "z",
        "E_box.lo",
        None,
    ),
    "E_box": (lambda d: d["axes"]["z"]["E_box"]["hi"].__setitem__(0, 0.01), "z", "E_box.hi", None),
    "min margin": (
        lambda d: d["axes"]["z"]["certificate"].update(min_margin=0.5),
        "z",
        "certificate.min_margin",
        None,
    ),
    "certificate tol type": (
        lambda d: d["axes"]["z"]["certificate"].update(tol="loose"),
        "z",
        "certificate.tol",
        None,
    ),
    "mrpi": (lambda d: d["axes"]["y"]["mrpi_outer"]["h"].__setitem__(0, 1e-3), "y", "mrpi_outer.h", None),
    "mrpi s": (lambda d: d["axes"]["y"]["mrpi_outer"].update(s=1.5), "y", "mrpi_outer.s", "integer"),
    "ellipsoid": (
        lambda d: d["axes"]["y"]["ellipsoid_P"][0].__setitem__(1, 5.0),
        "y",
        "ellipsoid_P",
        "symmetric",
    ),
    "lp time": (lambda d: d["axes"]["y"].update(lp_time_s=-1), "y", "lp_time_s", ">= 0"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_every_bad_file_is_refused_naming_the_field(cfg, pristine, tmp_path, case):
    edit, axis, field, match = CASES[case]
    if callable(edit):
        edit = json.dumps(_edit(pristine, edit))
    path = tmp_path / "bad.json"
    path.write_bytes(edit if isinstance(edit, bytes) else edit.encode())
    _refused(path, cfg, axis, field, match)


def test_missing_file_and_directory_are_refused(cfg, tmp_path):
    _refused(tmp_path / "nope.json", cfg, None, None, "no such file")
    _refused(tmp_path, cfg, None, None, "directory")


def test_the_running_tolerance_decides_never_the_files(tubes, cfg, tmp_path):
    """A consistent file whose E misses by 5e-7: refused at tol 1e-8 (file tol 1.0), accepted at 1e-5."""
    t = tubes["z"]
    H, h = np.asarray(t.E.A), np.asarray(t.E.b)
    Hn = H / np.linalg.norm(H, axis=1, keepdims=True)
    m, w = t.certificate.margins, t.W.support(Hn)
    # Scaling E by (1 - s) moves margin i to (1 - s)(m_i + w_i) - w_i: the first to reach -5e-7 decides s.
    s = np.min((m + 5e-7) / (m + w))
    E = Polytope(H, (1 - s) * h)
    z_lo, z_hi, v_lo, v_hi = tighten(E, t.K, t.x_max, t.u_max, "z")
    cert = certify_rpi(E, t.A_cl, t.W.support, 1.0)
    assert cert.min_margin == pytest.approx(-5e-7, abs=1e-12)
    bad = dataclasses.replace(t, E=E, z_lo=z_lo, z_hi=z_hi, v_lo=v_lo, v_hi=v_hi, certificate=cert)
    path = save_tubes({**tubes, "z": bad}, cfg, tmp_path / "tube.json")
    _refused(path, cfg, "z", "E.h", "short by 5.000e-07 > tube.certificate_tol = 1.0e-08")
    loose = dataclasses.replace(cfg, tube=dataclasses.replace(cfg.tube, certificate_tol=1e-5))
    loaded = load_tubes(path, loose)
    assert loaded["z"].certificate.min_margin == pytest.approx(-5e-7, abs=1e-12)
    independent_check(loaded, loose)
    with pytest.raises(AssertionError, match="not invariant"):
        independent_check(loaded, cfg)  # the independent check itself sees the miss at 1e-8


def test_a_file_of_another_config_names_the_config_fields(cfg, tubes, tmp_path):
    """A file designed with twice the disturbance is refused by the default config, accepted by its own."""
    big = dataclasses.replace(cfg, tube=dataclasses.replace(cfg.tube, disturbance_scale=2.0))
    path = save_tubes(cached_tubes(big, cache_dir=tmp_path / "cache"), big, tmp_path / "big.json")
    err = _refused(path, cfg, "x", "W.w_max")
    assert "tube.disturbance_scale = 1" in str(err) and "axes.x.w_max" in str(err)
    independent_check(load_tubes(path, big), big)
    assert np.all(load_tubes(path, big)["z"].E.b > tubes["z"].E.b)


# ----------------------------------------------------------------------------- the cache


def test_an_unusable_cache_file_is_a_cache_miss(cfg, tubes, pristine, tmp_path, caplog):
    path = cache_path(cfg, tmp_path)
    path.write_text(pristine[:100])
    with caplog.at_level(logging.WARNING, logger="rvhmpc.tube.io"):
        again = cached_tubes(cfg, cache_dir=tmp_path)
    assert "tube cache unusable" in caplog.text and str(path) in caplog.text
    np.testing.assert_allclose(again["x"].E.b, tubes["x"].E.b, rtol=1e-9)
    load_tubes(path, cfg)  # overwritten with a good file
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # no stray temporary file


def test_an_old_format_cache_is_redesigned(cfg, pristine, tmp_path, caplog):
    data = json.loads(pristine)
    data["format"] = "rvhmpc-tube/1"
    path = cache_path(cfg, tmp_path)
    path.write_text(json.dumps(data))
    with caplog.at_level(logging.WARNING, logger="rvhmpc.tube.io"):
        cached_tubes(cfg, cache_dir=tmp_path)
    assert "format" in caplog.text
    assert json.loads(path.read_text())["format"] == FORMAT


# ----------------------------------------------------------------------------- output paths


def test_check_output_path(tmp_path):
    with pytest.raises(OutputPathError, match=r"--out: .* is a directory"):
        check_output_path(tmp_path, "--out")
    (tmp_path / "f").write_text("")
    with pytest.raises(OutputPathError, match=r"--out: .*'.*f' is a file"):
        check_output_path(tmp_path / "f" / "sub" / "tube.json", "--out")
    assert check_output_path(tmp_path / "new" / "tube.json") == tmp_path / "new" / "tube.json"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_check_output_path_unwritable(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(OutputPathError, match="no permission"):
            check_output_path(ro / "tube.json", "--out")
    finally:
        ro.chmod(0o700)


def test_save_to_a_directory_leaves_nothing_behind(tubes, cfg, tmp_path):
    target = tmp_path / "dir"
    target.mkdir()
    with pytest.raises(OutputPathError, match="is a directory"):
        save_tubes(tubes, cfg, target)
    assert list(tmp_path.iterdir()) == [target] and not list(target.iterdir())


def test_a_failed_write_leaves_nothing_behind(tubes, cfg, tmp_path, monkeypatch):
    def fail(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="No space"):
        save_tubes(tubes, cfg, tmp_path / "tube.json")
    assert list(tmp_path.iterdir()) == []


def test_cli_tube_out_directory_is_refused_before_any_work(tmp_path, capsys, monkeypatch):
    import rvhmpc.tube

    def no_design(cfg):
        raise AssertionError("the design ran before the output path was checked")

    monkeypatch.setattr(rvhmpc.tube, "design_tubes", no_design)
    assert main(["tube", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "is a directory" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- fuzz

_JUNK = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=4),
    st.sampled_from(["inf", "-inf", [], {}, [[]], [1], [[1.0, 2.0]], 10**400, -1, 0]),
    st.floats(allow_nan=True, allow_infinity=True),
)


def _paths(node, prefix=()):
    """Every key / index path of the JSON tree."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for k, v in items:
        yield (*prefix, k)
        yield from _paths(v, (*prefix, k))


def _parent(data, path):
    for k in path[:-1]:
        data = data[k]
    return data


def _mutation(paths, numbers):
    path = st.sampled_from(paths)
    factor = st.one_of(
        st.floats(-2, 2, allow_nan=False),
        st.sampled_from([1e-15, -1e-12, 1e-9, -1e-6, 1e-6, 1e-3, -0.05, 0.05]).map(lambda r: 1 + r),
    )
    return st.one_of(
        st.tuples(st.just("set"), path, _JUNK),
        st.tuples(st.just("delete"), path, st.none()),
        st.tuples(st.just("perturb"), st.sampled_from(numbers), factor),
        st.tuples(st.just("swap"), path, path),
    )


def _apply(data, mutation):
    kind, path, arg = mutation
    try:
        parent = _parent(data, path)
        if kind == "set":
            parent[path[-1]] = copy.deepcopy(arg)
        elif kind == "delete":
            del parent[path[-1]]
        elif kind == "perturb":
            parent[path[-1]] = parent[path[-1]] * arg
        elif path[: len(arg)] != arg and arg[: len(path)] != path:  # not a subtree of the other
            other = _parent(data, arg)
            parent[path[-1]], other[arg[-1]] = other[arg[-1]], parent[path[-1]]
    except (KeyError, IndexError, TypeError):
        pass  # an earlier mutation removed or replaced the path


def _forge(data, t, facets, factor) -> None:
    """Move facets of E and rewrite every derived copy to match, as a careful forger would: only the
    certificate can then tell the forged E from a designed one."""
    h = np.array(t.E.b)
    idx = np.asarray(facets) % len(h)
    h[idx] *= factor
    E = Polytope(t.E.A, h)
    try:
        z_lo, z_hi, v_lo, v_hi = tighten(E, t.K, t.x_max, t.u_max, t.axis)
    except InfeasibleSetError:
        return
    lo, hi = E.bounding_box()
    ax = data["axes"][t.axis]
    ax["E"]["h"] = h.tolist()
    ax["E_box"] = {"lo": lo.tolist(), "hi": hi.tolist()}
    ax["X_minus_E"] = {"lo": _jsonable(z_lo), "hi": _jsonable(z_hi)}
    ax["U_minus_KE"] = {"lo": _jsonable(v_lo), "hi": _jsonable(v_hi)}
    ax["certificate"].update(tol=1.0, min_margin=certify_rpi(E, t.A_cl, t.W.support, 1.0).min_margin)


def _jsonable(v: np.ndarray) -> list:
    return [("inf" if x > 0 else "-inf") if np.isinf(x) else float(x) for x in v]


class _Fuzz:
    """Mutations of the pristine file; each mutated file is refused or independently certified."""

    def __init__(self, pristine: str, tubes, cfg: Config, tmp_path):
        self.text, self.tubes, self.cfg, self.path = pristine, tubes, cfg, tmp_path / "fuzz.json"
        self.data = json.loads(pristine)
        self.paths = list(_paths(self.data))
        self.numbers = [p for p in self.paths if isinstance(_parent(self.data, p)[p[-1]], float)]
        self.accepted = 0
        self._certified: set[bytes] = set()

    def check(self, text: str) -> None:
        self.path.write_text(text)
        try:
            tubes = load_tubes(self.path, self.cfg)
        except TubeFileError:
            return
        self.accepted += 1
        assert set(tubes) == {"x", "y", "z"}
        for a, t in tubes.items():
            key = a.encode() + b"".join(np.asarray(v).tobytes() for v in (t.E.A, t.E.b, t.K, t.A, t.B))
            if key not in self._certified:  # the truth of the same arrays is checked once
                independent_axis_check(a, t, self.cfg)
                self._certified.add(key)

    def strategy(self):
        muts = st.lists(_mutation(self.paths, self.numbers), min_size=1, max_size=3)
        cut = st.integers(0, len(self.text) - 1)
        factor = st.one_of(
            st.floats(0.5, 1.5),
            st.sampled_from([1 - 1e-4, 1 - 1e-5, 1 - 3e-6, 1 - 1e-6, 1 - 1e-7, 1 + 1e-6, 1.001]),
        )
        facets = st.lists(st.integers(0, 41), min_size=1, max_size=42, unique=True)
        forge = st.tuples(st.sampled_from(["x", "y", "z"]), facets, factor)
        return st.one_of(
            st.tuples(st.just("cut"), cut),
            st.tuples(st.just("edit"), muts),
            st.tuples(st.just("forge"), forge),
        )

    def run(self, case) -> None:
        kind, arg = case
        if kind == "cut":
            self.check(self.text[:arg])
            return
        data = copy.deepcopy(self.data)
        if kind == "forge":
            axis, facets, factor = arg
            _forge(data, self.tubes[axis], facets, factor)
        else:
            for m in arg:
                _apply(data, m)
        self.check(json.dumps(data))


def _fuzz(pristine, tubes, cfg, tmp_path_factory, n: int, derandomize: bool) -> _Fuzz:
    fz = _Fuzz(pristine, tubes, cfg, tmp_path_factory.mktemp("fuzz"))
    opts = {"max_examples": n, "deadline": None, "derandomize": derandomize, "database": None}
    settings(**opts, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])(
        given(fz.strategy())(fz.run)
    )()
    fz.check(pristine)  # and the untouched file is accepted
    assert fz.accepted >= 1
    return fz


def test_fuzz_loader_refuses_or_certifies(pristine, tubes, cfg, tmp_path_factory):
    _fuzz(pristine, tubes, cfg, tmp_path_factory, n=100, derandomize=True)


@pytest.mark.slow
def test_fuzz_loader_refuses_or_certifies_long(pristine, tubes, cfg, tmp_path_factory):
    _fuzz(pristine, tubes, cfg, tmp_path_factory, n=1000, derandomize=False)
