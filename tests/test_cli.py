"""The command line: every user error exits 2 with one line naming the option or config field and the fix,
checked before any work and without a traceback; the exit codes are documented."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from rvhmpc.cli import EPILOG, build_parser, main
from rvhmpc.tube import FORMAT, load_tubes


def test_tube_command_writes_file(tmp_path, capsys):
    out = tmp_path / "tube.json"
    assert main(["tube", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    for axis in ("axis x", "axis y", "axis z"):
        assert axis in text
    assert "CERTIFIED" in text and "mRPI" in text
    tubes = load_tubes(out)
    assert set(tubes) == {"x", "y", "z"}
    assert json.loads(out.read_text())["format"] == FORMAT


def _toml(tmp_path, text: str):
    f = tmp_path / "c.toml"
    f.write_text(text)
    return str(f)


HOSTILE = [
    ("land --out an existing file", lambda p: ["land", "--out", str(_file(p))], "--out"),
    ("tube --out a directory", lambda p: ["tube", "--out", str(p)], "--out"),
    ("example --out a file", lambda p: ["example", "double-integrator", "--out", str(_file(p))], "--out"),
    ("bench --json a directory", lambda p: ["bench", "--quick", "--json", str(p)], "--json"),
    (
        "N_max = 10000",
        lambda p: ["tube", "--config", _toml(p, "[mpc]\nN_max = 10000\n"), "--out", str(p / "t.json")],
        "mpc.N_max",
    ),
    ("--dN abc", lambda p: ["land", "--dN", "abc", "--out", str(p / "o")], "--dN"),
    ("--dN -1", lambda p: ["land", "--dN", "-1", "--out", str(p / "o")], "--dN"),
    ("--dN 1000", lambda p: ["land", "--dN", "1000", "--out", str(p / "o")], "--dN: dN: 1000 >= N_max"),
    ("--config a directory", lambda p: ["land", "--config", str(p), "--out", str(p / "o")], "is a directory"),
    (
        "--config missing",
        lambda p: ["land", "--config", str(p / "nope.toml"), "--out", str(p / "o")],
        "does not exist",
    ),
    (
        "touchdown.position = -1",
        lambda p: ["land", "--config", _toml(p, "[touchdown]\nposition = -1.0\n"), "--out", str(p / "o")],
        "touchdown.position",
    ),
    (
        "Q = 0",
        lambda p: [
            "tube",
            "--config",
            _toml(p, "[axes.x]\nQ = [0.0, 0.0, 0.0]\n"),
            "--out",
            str(p / "t.json"),
        ],
        "axes.x.Q",
    ),
    ("not TOML", lambda p: ["land", "--config", _toml(p, "[mpc\n"), "--out", str(p / "o")], "not valid TOML"),
    (
        "unknown field",
        lambda p: ["land", "--config", _toml(p, "[mpc]\ngama = 1.0\n"), "--out", str(p / "o")],
        "gama",
    ),
    ("--plant gazebo", lambda p: ["land", "--plant", "gazebo", "--out", str(p / "o")], "--plant"),
]


def _file(p):
    f = p / "exists.txt"
    f.write_text("x")
    return f


@pytest.mark.parametrize("case", HOSTILE, ids=[c[0] for c in HOSTILE])
def test_hostile_input_exits_2_naming_the_option(case, tmp_path, capsys):
    _, argv, needle = case
    rc = main(argv(tmp_path))
    err = capsys.readouterr().err
    assert rc == 2, err
    assert needle in err and "Traceback" not in err
    lines = [ln for ln in err.strip().splitlines() if ln.startswith("rvhmpc") or "error" in ln]
    assert lines, err
    assert not list(tmp_path.glob(".*.tmp")) and not list(tmp_path.glob("*.tmp")), "a stray temporary file"


def test_exit_codes_are_documented():
    text = build_parser().format_help()
    for code in ("0", "1", "2", "3"):
        assert code in EPILOG
    assert "never" in text and "bad input" in text


def test_console_script_exit_code_and_no_traceback(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "rvhmpc.cli", "land", "--dN", "abc", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "--dN" in proc.stderr and "Traceback" not in proc.stderr
