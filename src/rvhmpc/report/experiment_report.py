"""Reports of the paper experiments: report.md beside the paper's numbers, results.json, runs.csv, PNGs.

:func:`write_experiment_report` writes, into one directory:

- ``results.json``: the experiment's name and its typed result (every run), which
  :func:`load_experiment_result` reads back exactly, so ``rvhmpc experiment NAME --report-only DIR``
  re-renders without re-running;
- ``runs.csv``: one row per run (seed, start, outcome, every figure; the exception text of a failed run);
- ``config.toml``: the configuration of the runs (every field; what varies per run is in runs.csv);
- ``report.md``: the set-up, the seed, the software versions and the tables with the paper's values
  side by side;
- figures (matplotlib, written to files only; :mod:`rvhmpc.report.experiment_figures`, and
  :mod:`rvhmpc.report.envelope_report` for the envelope campaign).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rvhmpc.errors import RvhmpcError
from rvhmpc.experiments.paper import get_experiment
from rvhmpc.experiments.paper.common import from_jsonable, to_jsonable
from rvhmpc.report import experiment_figures as figs
from rvhmpc.report import experiment_markdown as md
from rvhmpc.report._experiment_common import (
    CONFIG_FILE,
)
from rvhmpc.report.ablation_report import ablation_figures, md_ablation
from rvhmpc.report.envelope_report import envelope_figures, envelope_markdown
from rvhmpc.report.hardware_report import hardware_figures
from rvhmpc.report.table4_report import md_table4, table4_figures

__all__ = ["ExperimentResultError", "load_experiment_result", "write_experiment_report"]


class ExperimentResultError(RvhmpcError):
    """A directory holds no readable experiment result (``--report-only``)."""


FORMAT = "rvhmpc-experiment/1"


def _one_figure(draw: Callable[[Any, Path], None], png: str) -> Callable[[Any, Path], list[Path]]:
    def figures(result: Any, out: Path) -> list[Path]:
        draw(result, out / png)
        return [out / png]

    return figures


#: name -> (markdown of the result, figures written into a directory -> their paths)
_RENDER: dict[str, tuple[Callable[[Any], str], Callable[[Any, Path], list[Path]]]] = {
    "table2": (md.md_table2, _one_figure(figs.fig_table2, "table2.png")),
    "table4": (md_table4, table4_figures),
    "fig3": (md.md_fig3, _one_figure(figs.fig_fig3, "fig3.png")),
    "feasibility": (md.md_feasibility, _one_figure(figs.fig_feasibility, "feasibility.png")),
    "hardware": (md.md_hardware, hardware_figures),
    "envelope": (envelope_markdown, envelope_figures),
    "ablation": (md_ablation, ablation_figures),
}


def _csv_rows(result: Any) -> list[Any]:
    runs = getattr(result, "runs", None)
    return list(runs if runs is not None else result.rows)


def _write_csv(rows: list[Any], path: Path) -> None:
    with path.open("w", newline="") as f:
        if not rows:
            return
        flat = [
            {
                k: (" ".join(map(str, v)) if isinstance(v, (list, tuple)) else v)
                for k, v in to_jsonable(r).items()
            }
            for r in rows
        ]
        w = csv.DictWriter(f, fieldnames=list(flat[0]))
        w.writeheader()
        w.writerows(flat)


def write_experiment_report(
    name: str, result: Any, out: str | Path, *, write_data: bool = True
) -> list[Path]:
    """Write report.md, the figure(s) and (unless ``write_data`` is False) results.json, runs.csv and
    config.toml into ``out``.

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    if write_data:
        data = {"format": FORMAT, "experiment": name, "result": to_jsonable(result)}
        (out / "results.json").write_text(json.dumps(data, indent=1))
        _write_csv(_csv_rows(result), out / "runs.csv")
        files += [out / "results.json", out / "runs.csv"]
        if isinstance(getattr(result, "config", None), str):
            (out / CONFIG_FILE).write_text(result.config)
            files.append(out / CONFIG_FILE)
    if name in _RENDER:
        md, figures = _RENDER[name]
        files += figures(result, out)
        (out / "report.md").write_text(md(result))
        files.append(out / "report.md")
    else:  # a registered experiment without a renderer: its fields as JSON in a code block
        body = json.dumps(
            {k: v for k, v in to_jsonable(result).items() if k not in ("runs", "config")}, indent=1
        )
        (out / "report.md").write_text(f"# rvhmpc experiment `{name}`\n\n```json\n{body}\n```\n")
        files.append(out / "report.md")
    return files


def load_experiment_result(directory: str | Path) -> tuple[str, Any]:
    """Read ``results.json`` of an experiment directory back into its typed result.

    Raises
    ------
    ExperimentResultError
        When the directory has no results.json, or it is not an rvhmpc experiment result of this version.
    """
    path = Path(directory) / "results.json"
    if not path.is_file():
        raise ExperimentResultError(
            f"--report-only: {path} does not exist; give the --out directory of a previous run"
        )
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ExperimentResultError(f"--report-only: {path} is not readable JSON ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        fmt = data.get("format") if isinstance(data, dict) else None
        raise ExperimentResultError(
            f"--report-only: {path} is not an rvhmpc experiment result (format {fmt!r})"
        )
    name = data.get("experiment")
    try:
        return name, from_jsonable(get_experiment(name).result_type, data["result"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ExperimentResultError(
            f"--report-only: {path} does not match this rvhmpc's {name!r} result ({type(exc).__name__}: "
            f"{exc}); "
            "re-run the experiment"
        ) from None
