"""The ablation's report (:mod:`rvhmpc.experiments.ablation`): success and accuracy per variant and
scenario, which departures each variant switches off, the failure causes, one figure (``ablation.png``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rvhmpc.config.method import DEPARTURES
from rvhmpc.experiments.envelope import SCENARIOS
from rvhmpc.report._experiment_common import fail_note, header, md_table
from rvhmpc.report.experiment_figures import pyplot

__all__ = ["ablation_figures", "md_ablation"]


def _setup(result: Any) -> str:
    s = result.settings
    t = result.touchdown
    scen = "; ".join(f"`{n}`: {SCENARIOS[n].description}" for n in s.scenarios)
    return (
        f"RotorPy landings of the envelope scenarios ({scen}), {s.runs} runs per (variant, scenario), "
        "every run with the envelope's random deck phase, start and wind direction from its seed; run i "
        "has the same seed in every variant and scenario (paired runs). A variant is the rvhmpc method with "
        "the departures from the paper's problem in its row switched off: `rvhmpc` none (the packaged "
        "default), `no NAME` one, `paper` all (`--method paper`). Success: the first foot touches the deck "
        f"within position {t.position:g} m, normal speed {t.normal_speed:g} m/s, tangential "
        f"speed {t.tangential_speed:g} m/s, attitude {t.attitude_deg:g} deg. With {s.runs} runs a "
        "success count moves by one run in "
        f"{s.runs}: read differences of one or two runs as noise. Regenerate with `rvhmpc experiment "
        f"ablation --runs {s.runs} --scenarios {','.join(s.scenarios)} --seed {result.seed} --workers 1 "
        "--out docs/results/ablation`."
    )


def _variants_section() -> str:
    rows = [
        [
            f"`no {d.name}`",
            ", ".join(f"`{s}.{f} = {v!r}`" for s, tb in d.paper.items() for f, v in tb.items()),
            d.what.replace("|", "\\|"),
        ]
        for d in DEPARTURES
    ]
    return (
        "\n## Variants\n\nEach departure (docs/parameters.md) and the fields that switch it off:\n\n"
        + md_table(["variant", "fields set", "what the departure changes"], rows)
    )


def _summary_table(result: Any) -> str:
    s = result.settings
    by = {(r.variant, r.scenario): r for r in result.rows}
    rows = []
    for v in s.variants:
        cells = [f"`{v}`"]
        for n in s.scenarios:
            r = by[(v, n)]
            cells.append(
                f"{r.landed}/{r.runs} ({r.position_error.fmt(3).split(' / ')[0]} m, "
                f"{r.attitude_error_deg.fmt(1).split(' / ')[0]} deg)"
            )
        cells.append(
            f"{sum(by[(v, n)].landed for n in s.scenarios)}/{sum(by[(v, n)].runs for n in s.scenarios)}"
        )
        rows.append(cells)
    return (
        "\n## Success and accuracy\n\nPer scenario: landed / runs (median position error, median attitude "
        "error over the touchdowns).\n\n" + md_table(["variant", *s.scenarios, "all"], rows)
    )


def _detail_table(result: Any) -> str:
    rows = [
        [
            f"`{r.variant}`",
            r.scenario,
            f"{r.landed}/{r.runs}",
            r.position_error.fmt(3),
            r.attitude_error_deg.fmt(1),
            r.normal_speed.fmt(2),
            r.landing_time.fmt(2),
            r.causes or "",
        ]
        for r in result.rows
    ]
    head = [
        "variant",
        "scenario",
        "landed",
        "position error m (median / max)",
        "attitude error deg (median / max)",
        "normal speed m/s (median / max)",
        "landing s (mean ± std)",
        "failures",
    ]
    return "\n## Every row\n\n" + md_table(head, rows)


def md_ablation(result: Any) -> str:
    """The report.md of the ablation."""
    return (
        header("ablation", result, _setup(result))
        + "The lines above describe the base configuration (`config.toml`, the `rvhmpc` variant); each "
        "other variant switches off the departures of its row.\n"
        + _variants_section()
        + _summary_table(result)
        + _detail_table(result)
        + fail_note(result.runs)
        + "\n![ablation](ablation.png)\n"
    )


def ablation_figures(result: Any, out: Path) -> list[Path]:
    """``ablation.png``: success count and median position error per variant, one bar per scenario."""
    plt = pyplot()
    s = result.settings
    by = {(r.variant, r.scenario): r for r in result.rows}
    x = np.arange(len(s.variants))
    w = 0.8 / len(s.scenarios)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(11, 7), sharex=True)
    for i, n in enumerate(s.scenarios):
        rs = [by[(v, n)] for v in s.variants]
        ax1.bar(x + (i - (len(s.scenarios) - 1) / 2) * w, [r.landed for r in rs], w, label=n)
        ax2.bar(x + (i - (len(s.scenarios) - 1) / 2) * w, [r.position_error.median for r in rs], w, label=n)
    ax1.axhline(s.runs, color="k", lw=0.8, ls=":")
    ax1.set_ylabel(f"landed (of {s.runs})")
    ax2.set_ylabel("median position error [m]")
    ax2.set_xticks(x, s.variants, rotation=20, fontsize=8)
    ax1.legend(fontsize=8, ncol=len(s.scenarios))
    fig.suptitle("Ablation: each departure from the paper switched off (rvhmpc = none, paper = all)")
    fig.tight_layout()
    path = out / "ablation.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]
