"""The paper's controller as one switch (``--method paper``), and every report naming what ran (issue 17).

Truths: Table I and eq. (7) of the paper (the cost without any added term, the reference fixed on the
deck, the tilt reference of the deck's tilt); the QP data of the paper's problem built directly by
``AxisQP.from_tube`` without any term; the departure table as data, each departure detected alone.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from rvhmpc.cli import main
from rvhmpc.config import load_config
from rvhmpc.config.method import (
    ARCHITECTURE,
    DEPARTURES,
    departures,
    describe_method,
    method_name,
    method_overrides,
    method_summary,
)
from rvhmpc.errors import ConfigError
from rvhmpc.mpc.types import AxisQP
from rvhmpc.mpc.vhmpc import RobustVHMPC
from rvhmpc.report._experiment_common import method_lines

DOCS = Path(__file__).resolve().parents[1] / "docs" / "parameters.md"


def _with(cfg, section: str, **values):
    return dataclasses.replace(cfg, **{section: dataclasses.replace(getattr(cfg, section), **values)})


def test_paper_method_is_table_i_and_eq_7():
    cfg = load_config(method="paper")
    m = cfg.mpc
    assert (m.dt, m.N_max, m.dN, m.gamma, m.v_z_land) == (0.05, 30, 1, 0.5, -0.35)  # Table I
    assert cfg.axes["x"].Q == cfg.axes["y"].Q == (2.0, 2.0, 0.8) and cfg.axes["z"].Q == (30.0, 10.0)
    assert cfg.axes["x"].R == cfg.axes["y"].R == (6.0,) and cfg.axes["z"].R == (2.0,)
    # eq. (7): no term beside the stage and input costs; the reference of Sec. IV on the predicted deck
    assert m.tube_offset_weight == 0.0 and m.terminal_tilt_weight == 0.0
    assert cfg.mission.descent == "none" and cfg.control.tilt_reference == "acceleration"
    assert cfg.control.disturbance_observer_tau == 0.0
    assert cfg.control.drag_rate == cfg.control.drag_rate_z == 0.0
    assert departures(cfg) == () and method_name(cfg) == "paper"
    assert describe_method(cfg).startswith("method: paper")


def test_paper_method_solves_the_papers_qp(tubes):
    """The controller of --method paper carries exactly the QP data of eq. (7) built without any term."""
    cfg = load_config(method="paper")
    qps = RobustVHMPC.from_tubes(tubes, cfg.mpc).qps
    for a, t in tubes.items():
        ref = AxisQP.from_tube(t, cfg.mpc.N_max)
        assert not qps[a].has_tube_offset and not qps[a].has_terminal_phase
        for name in ("A", "B", "E_H", "E_h", "z_lo", "z_hi", "v_lo", "v_hi", "Q", "R", "Qe", "Qt"):
            np.testing.assert_array_equal(getattr(qps[a], name), getattr(ref, name), err_msg=f"{a}.{name}")


def test_rvhmpc_method_is_the_default_with_every_departure():
    default, rv = load_config(), load_config(method="rvhmpc")
    assert default == rv and method_overrides("rvhmpc") == {}
    assert departures(rv) == DEPARTURES and method_name(rv) == "rvhmpc"
    summary = method_summary(rv)
    assert [d["name"] for d in summary["departures"]] == [d.name for d in DEPARTURES]
    assert summary["architecture_extensions"] == [name for name, _ in ARCHITECTURE]


@pytest.mark.parametrize("dep", DEPARTURES, ids=lambda d: d.name)
def test_each_departure_is_detected_alone(dep):
    """Paper + one departure's fields at their rvhmpc values: exactly that departure, a partial method."""
    paper, default = load_config(method="paper"), load_config()
    cfg = paper
    for section, table in dep.paper.items():
        cfg = _with(cfg, section, **{f: getattr(getattr(default, section), f) for f in table})
    assert departures(cfg) == (dep,)
    assert method_name(cfg) == "rvhmpc (partial)" and dep.name in describe_method(cfg)


def test_user_file_is_read_over_the_method(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("[mpc]\ntube_offset_weight = 5.0\n")
    cfg = load_config(f, method="paper")
    assert cfg.mpc.tube_offset_weight == 5.0 and [d.name for d in departures(cfg)] == ["tube-offset"]
    with pytest.raises(ConfigError, match="method: unknown method 'bogus'; choose one of paper, rvhmpc"):
        load_config(method="bogus")


def test_cli_method_option(tmp_path, capsys):
    assert main(["config", "--method", "paper"]) == 0
    text = capsys.readouterr().out
    assert "tube_offset_weight = 0.0" in text and 'descent = "none"' in text
    out = tmp_path / "land"
    code = main(["land", "--method", "paper", "--plant", "linear", "--no-figures", "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"]["method"] == "paper" and summary["method"]["departures"] == []
    assert summary["config"]["mpc"]["tube_offset_weight"] == 0.0
    assert code in (0, 1)  # the paper's cost lands ~0.3 m off: the exit code says whether it met tolerance
    assert summary["success"] is (code == 0)
    assert main(["land", "--method", "bogus"]) == 2
    assert "--method: invalid choice: 'bogus'" in capsys.readouterr().err


def test_reports_say_which_controller_ran():
    paper, rv = load_config(method="paper"), load_config()
    assert method_lines(paper).startswith("**Method: paper**")
    text = method_lines(rv)
    assert text.startswith("**Method: rvhmpc**")
    for d in DEPARTURES:
        assert f"`{d.name}`: {d.what}" in text
    for name, _ in ARCHITECTURE:
        assert f"`{name}`" in text


def test_docs_table_lists_every_departure_and_extension():
    """docs/parameters.md's table of departures names each one of the data table, with its fields."""
    text = DOCS.read_text()
    section = text[text.index("## The paper's controller and ours") : text.index("## Chosen by us")]
    for d in DEPARTURES:
        row = next((line for line in section.splitlines() if line.startswith(f"| `{d.name}` |")), None)
        assert row is not None, d.name
        for sec, table in d.paper.items():
            for field in table:
                assert f"{sec}.{field}" in row, (d.name, field)
    for name, _ in ARCHITECTURE:
        assert f"| `{name}` |" in section, name
