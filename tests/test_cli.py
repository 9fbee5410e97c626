"""The command line: `rvhmpc tube` writes a certified, loadable tube file; errors exit 2 with the field."""

from __future__ import annotations

import json

from rvhmpc.cli import main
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


def test_tube_command_bad_config(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[mpc]\ngamma = "a lot"\n')
    assert main(["tube", "--config", str(bad)]) == 2
    assert "mpc.gamma" in capsys.readouterr().err
