"""Markdown pieces shared by the experiment reports (:mod:`rvhmpc.report.experiment_report`,
:mod:`rvhmpc.report.envelope_report`): tables, the header with the set-up and the environment, failures."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from rvhmpc.config import Config
from rvhmpc.config.method import ARCHITECTURE, departures, method_name
from rvhmpc.experiments.paper import get_experiment
from rvhmpc.experiments.paper.common import completed_config

__all__ = [
    "CONFIG_FILE",
    "added_fields_line",
    "causes_line",
    "fail_note",
    "header",
    "md_table",
    "method_lines",
    "pct",
    "result_config",
]

#: The configuration of a result's runs, written beside its report (``rvhmpc land --config`` reads it).
CONFIG_FILE = "config.toml"


def md_table(head: list[str], rows: list[list[str]]) -> str:
    """A markdown table."""
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def pct(x: float | None) -> str:
    """A fraction as a percentage; "---" when undefined."""
    return "---" if x is None or not math.isfinite(x) else f"{100 * x:.1f} %"


def result_config(result: Any) -> Config:
    """The configuration stored in ``result.config`` (TOML); a result of an older rvhmpc has the fields
    added since at their defaults (:func:`~rvhmpc.experiments.paper.common.completed_config`)."""
    return completed_config(result.config)[0]


def added_fields_line(text: str) -> str:
    """For a configuration of an older rvhmpc: which fields it lacks (read at their defaults); else ""."""
    added = completed_config(text)[1]
    if not added:
        return ""
    by: dict[str, list[str]] = {}
    for name in added:
        sec, field = name.split(".", 1)
        by.setdefault(sec, []).append(field)
    default = completed_config(text)[0]
    parts = [
        f"`{sec}.*`"
        if len(fields) == len(dataclasses.fields(getattr(default, sec)))
        else f"`{sec}.{{{', '.join(fields)}}}`"
        for sec, fields in by.items()
    ]
    return (
        f"Written by an older rvhmpc: its configuration lacks {len(added)} fields added since, read here at "
        f"their packaged defaults ({', '.join(parts)}); the runs are not re-run with this code.\n"
    )


def header(name: str, result: Any, setup: str) -> str:
    """Title, summary, set-up, seed, configuration file, wall time and environment."""
    seed = getattr(result, "seed", None)
    lines = [
        f"# rvhmpc experiment `{name}`\n",
        get_experiment(name).summary + ".\n",
        "## Set-up\n",
        setup.strip() + "\n",
    ]
    if seed is not None:
        lines.append(
            f"Seed: `{seed}` (run i of each configuration seeded by `SeedSequence({seed}).spawn(n)[i]`).\n"
        )
    if getattr(result, "config", None):
        lines.append(method_lines(result_config(result)))
        lines.append(f"Configuration of the runs: [`{CONFIG_FILE}`]({CONFIG_FILE}) (every field).\n")
        if added_fields_line(result.config):
            lines.append(added_fields_line(result.config))
    versions = ", ".join(f"{k} {v}" for k, v in result.versions.items())
    lines.append(f"Wall time: {result.wall_time_s:.1f} s. Environment: {versions}.\n")
    return "\n".join(lines)


def method_lines(cfg: Config) -> str:
    """Which controller ran: the method, each departure from the paper's problem with what it changes,
    and the architecture extensions both methods keep (:mod:`rvhmpc.config.method`)."""
    found = departures(cfg)
    if not found:
        out = ["**Method: paper** (the paper's problem of eq. 7 and its reference; no departure)."]
    else:
        out = [f"**Method: {method_name(cfg)}**. Departures from the paper's problem:\n"]
        out += [f"- `{d.name}`: {d.what}" for d in found]
        out.append("")
    out.append(
        "Extensions of the paper's architecture in both methods: "
        + ", ".join(f"`{name}`" for name, _ in ARCHITECTURE)
        + " (docs/parameters.md).\n"
    )
    return "\n".join(out)


def causes_line(runs: tuple) -> str:
    """Counts of the failed tolerance criteria (or outcomes) of the runs that did not land."""
    counts: dict[str, int] = {}
    for r in runs:
        if not r.success:
            counts[r.reasons or r.outcome] = counts.get(r.reasons or r.outcome, 0) + 1
    if not counts:
        return ""
    return (
        "Failure causes: "
        + ", ".join(f"{k.replace(';', ' + ')}: {v}" for k, v in sorted(counts.items()))
        + ".\n"
    )


def fail_note(runs: tuple) -> str:
    """How many runs raised, and the first exception."""
    errs = [r for r in runs if getattr(r, "error", "")]
    if not errs:
        return ""
    return f"\n{len(errs)} run(s) raised and count as failures; first: `{errs[0].error}`.\n"
