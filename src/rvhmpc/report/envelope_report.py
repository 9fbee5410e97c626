"""The envelope campaign's report (issue 9): the table per scenario, the failure causes, a figure each.

:func:`envelope_markdown` renders an :class:`~rvhmpc.experiments.paper.envelope.EnvelopeResult` (success
against issue 9's target, the touchdown figures as median / maximum, landing time, time to commit,
fallback steps, go-arounds, the failure causes counted); :func:`envelope_figures` draws, per scenario, the
four touchdown figures of every run against their ``[touchdown]`` tolerances (``envelope_NAME.png``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from rvhmpc.mission.guarantee import BOUND_KEYS, guarantee_failures, verdict_text
from rvhmpc.report._experiment_common import fail_note, header, md_table, pct
from rvhmpc.report.camera_report import camera_section
from rvhmpc.report.experiment_figures import pyplot

__all__ = ["envelope_figures", "envelope_markdown", "figure_name", "guarantee_section"]


def figure_name(scenario: str) -> str:
    """The file of a scenario's figure."""
    return f"envelope_{scenario}.png"


def _target(row: Any) -> str:
    if not math.isfinite(row.target):
        return "---"
    need = math.ceil(row.target * row.runs - 1e-9)
    return f"{need}/{row.runs}: {'met' if row.meets_target else 'MISSED'}"


def _table(result: Any) -> str:
    rows = [
        [
            r.scenario,
            f"{r.landed}/{r.runs}",
            _target(r),
            r.position_error.fmt(3),
            r.normal_speed.fmt(2),
            r.tangential_speed.fmt(2),
            r.attitude_error_deg.fmt(1),
            r.landing_time.fmt(2),
            r.time_to_commit.fmt(2),
            r.fallback_steps.fmt(1),
            str(r.go_arounds),
        ]
        for r in result.rows
    ]
    return md_table(
        [
            "scenario",
            "landed",
            "target (issue 9)",
            "position error m",
            "normal speed m/s",
            "tangential speed m/s",
            "attitude error deg",
            "landing s",
            "time to commit s",
            "fallback steps / run",
            "go-arounds",
        ],
        rows,
    )


def _causes(result: Any) -> str:
    lines = ["\n## Failure causes\n"]
    for r in result.rows:
        if r.causes:
            lines.append(f"- `{r.scenario}`: " + ", ".join(f"{c.cause}: {c.count}" for c in r.causes))
    if len(lines) == 1:
        lines.append("- none: every run landed.")
    return "\n".join(lines) + "\n"


def _share(v: float) -> str:
    return "---" if not math.isfinite(v) else f"{100 * v:.1f} %"


def _verdict(g: Any, tol: dict[str, float]) -> str:
    if not g.bound:
        return "no runs"
    bound = dict(zip((k for k, _ in BOUND_KEYS), g.bound))
    return verdict_text(guarantee_failures(g.in_w[3], g.in_e, g.prediction_measured, bound, tol, g.delayed))


def guarantee_section(result: Any) -> str:
    """The guarantee table: per scenario the landing steps' residuals in W, x - z_0 in E, the certified
    touchdown bound beside the tolerances and the verdict (:mod:`rvhmpc.mission.guarantee`)."""
    td = result.touchdown
    tol = {k: float(getattr(td, k)) for k, _ in BOUND_KEYS}
    measured = [getattr(r, "guarantee", None) for r in result.rows]
    if not any(g is not None and (g.w_steps or g.bound) for g in measured):
        return (
            "\n## Guarantee\n\nNot measured: the runs of this result were recorded before rvhmpc kept "
            "the guarantee's figures (residuals in W, x - z_0 in E, the touchdown bound); re-run the "
            "campaign to measure them.\n"
        )
    rows = []
    for r in result.rows:
        g = getattr(r, "guarantee", None)
        if g is None:
            continue
        b = ["---"] * 4 if not g.bound else [f"{v:.3g}" for v in g.bound]
        rows.append(
            [r.scenario, str(g.w_steps), *(_share(v) for v in g.in_w), _share(g.in_e), *b, _verdict(g, tol)]
        )
    head = ["scenario", "residual steps", "in W: x", "y", "z", "all axes", "x - z_0 in E"]
    head += [f"bound: {k.replace('_deg', '')} {u}" for k, u in BOUND_KEYS] + ["verdict"]
    tols = ", ".join(f"{k.replace('_deg', '')} {tol[k]:g} {u}" for k, u in BOUND_KEYS)
    return (
        "\n## Guarantee\n\nPer scenario, over every run's landing steps: the share of residual vectors of "
        "eq. (11) inside the tube's W (per axis and on all axes at once), the share of steps with "
        "x - z_0 in E, and the certified touchdown bound (the largest over the runs: E's projection plus the "
        "deck EKF's prediction error bound, docs/results/prediction-error) beside the `[touchdown]` "
        f"tolerances ({tols}). The guarantee holds only with every residual in W (Proposition 1).\n\n"
        + md_table(head, rows)
    )


def _scenarios(result: Any) -> str:
    lines = ["\n## Scenarios\n"]
    lines += [f"- `{r.scenario}`: {r.description} ({r.overrides})." for r in result.rows]
    return "\n".join(lines) + "\n"


def envelope_markdown(result: Any) -> str:
    """report.md of the envelope campaign."""
    td, s = result.touchdown, result.settings
    setup = (
        "RotorPy X500, the base configuration (`config.toml`) changed per scenario as listed below, every "
        "run "
        f"with a random deck phase, {s.runs} runs per scenario, run i of every scenario with the same seed. "
        f"Success: touchdown within every `[touchdown]` tolerance (position {td.position:g} m, normal speed "
        f"{td.normal_speed:g} m/s, tangential speed {td.tangential_speed:g} m/s, attitude "
        f"{td.attitude_deg:g} "
        "deg) on the deck surface. Touchdown figures: median / maximum over the runs that touched down; "
        "times and fallback steps: mean ± std."
    )
    figures = "\n".join(f"![{r.scenario}]({figure_name(r.scenario)})" for r in result.rows)
    landed = sum(r.landed for r in result.rows)
    total = sum(r.runs for r in result.rows)
    return (
        header("envelope", result, setup)
        + "\n## Envelope\n\n"
        + _table(result)
        + f"\nOverall: {landed}/{total} landed ({pct(landed / total if total else math.nan)}).\n"
        + fail_note(result.runs)
        + _causes(result)
        + guarantee_section(result)
        + _scenarios(result)
        + camera_section(result)
        + "\n## Touchdowns per scenario\n\nEach run's touchdown figures against the tolerances (dashed); "
        "a run without a touchdown is an x at the bottom.\n\n" + figures + "\n"
    )


#: (run field, axis label, tolerance field of ``[touchdown]``) of each panel.
_PANELS = (
    ("position_error", "position error [m]", "position"),
    ("normal_speed", "normal speed [m/s]", "normal_speed"),
    ("tangential_speed", "tangential speed [m/s]", "tangential_speed"),
    ("attitude_error_deg", "attitude error [deg]", "attitude_deg"),
)


def _draw(result: Any, row: Any, path: Path) -> None:
    plt = pyplot()
    from matplotlib.ticker import MaxNLocator

    runs = [r for r in result.runs if r.scenario == row.scenario]
    idx = np.arange(len(runs))
    fig, axes = plt.subplots(1, 4, figsize=(15, 3.4))
    for ax, (field, label, tol_field) in zip(axes, _PANELS):
        vals = np.array([getattr(r, field) for r in runs], float)
        ok = np.array([r.success for r in runs], bool)
        has = np.isfinite(vals)
        ax.plot(idx[has & ok], vals[has & ok], "o", color="C2", ms=4, label="landed")
        ax.plot(idx[has & ~ok], vals[has & ~ok], "o", color="C3", ms=4, label="failed")
        ax.plot(idx[~has], np.zeros(int((~has).sum())), "x", color="C3", ms=6, label="no touchdown")
        ax.axhline(getattr(result.touchdown, tol_field), color="k", ls="--", lw=0.8)
        ax.set_ylim(bottom=0.0)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel("run")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=7)
    fig.suptitle(
        f"envelope `{row.scenario}`: {row.landed}/{row.runs} landed ({row.description})", fontsize=10
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def envelope_figures(result: Any, out: Path) -> list[Path]:
    """One figure per scenario into ``out`` (module docstring); returns the files."""
    files = []
    for row in result.rows:
        path = Path(out) / figure_name(row.scenario)
        _draw(result, row, path)
        files.append(path)
    return files
