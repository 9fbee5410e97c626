"""The hardware case's figures (:mod:`rvhmpc.experiments.paper.hardware`): the landings' scatter and the
paper's Figs. 7-9 of the campaign's median run.

A result keeps one row per run, not its steps, so :func:`median_landing` flies the median run again
(the landed run with the median touchdown position error): the run's configuration
(:func:`~rvhmpc.experiments.paper.rotorpy_runs.run_config`: the result's configuration with the run's
seed) from the run's start. With a fixed delay the landing is the campaign's; with ``scenario.delay =
"measured"`` each command waits for this machine's solve time again, so the touchdown can differ a
little, and :func:`median_section` prints both.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from rvhmpc.experiments.landing import run_landing
from rvhmpc.experiments.paper.rotorpy_runs import LandingParams, run_config
from rvhmpc.mission import LandingResult
from rvhmpc.report._experiment_common import result_config
from rvhmpc.report._landing_common import stamp_method
from rvhmpc.report.experiment_figures import fig_hardware, pyplot
from rvhmpc.report.fig7_trajectory import plot_trajectory_3d
from rvhmpc.report.fig8_states import plot_states
from rvhmpc.report.fig9_cost import plot_cost_per_horizon
from rvhmpc.tube import cached_tubes

__all__ = ["FIGURES", "hardware_figures", "median_landing", "median_run", "median_section"]

#: The median run's figures: file name, the paper's figure, the plot.
FIGURES = (
    ("hardware_fig7_trajectory.png", "Fig. 7", plot_trajectory_3d),
    ("hardware_fig8_states.png", "Fig. 8", plot_states),
    ("hardware_fig9_cost.png", "Fig. 9", plot_cost_per_horizon),
)
_FLOWN: dict[tuple[str, int], LandingResult] = {}


def median_run(result: Any) -> Any | None:
    """The landed run with the median position error (the lower of the two middle ones); None if none
    landed."""
    ok = sorted((r for r in result.runs if r.success), key=lambda r: (r.position_error, r.index))
    return ok[(len(ok) - 1) // 2] if ok else None


def median_landing(result: Any) -> LandingResult | None:
    """The median run flown again (module docstring); memoised per result and run."""
    run = median_run(result)
    if run is None:
        return None
    key = (result.config, run.index)
    if key not in _FLOWN:
        p = LandingParams(run.group, run.dN, run.delay, (run.start_x, run.start_y, run.start_z))
        cfg = run_config(result_config(result), p, run.seed)
        _FLOWN[key] = run_landing(cfg, cached_tubes(cfg), initial_offset=np.array(p.offset))
    return _FLOWN[key]


def median_section(result: Any) -> str:
    """The report's section on the median run: which run, the campaign's and the re-flight's touchdown."""
    run, res = median_run(result), median_landing(result)
    if run is None or res is None:
        return ""
    td = res.touchdown
    again = (
        f"{td.position_error:.3f} m, attitude error {math.degrees(td.attitude_error):.1f} deg"
        if td
        else "none"
    )
    start = f"({run.start_x:.2f}, {run.start_y:.2f}, {run.start_z:.2f}) m"
    figs = "\n".join(f"![{paper}]({name})" for name, paper, _ in FIGURES)
    return (
        "\n## Figs. 7-9 of the median run\n\n"
        f"Run {run.index} (seed {run.seed}, start {start}), "
        f"the landed run with the median position error: {run.position_error:.3f} m, attitude error "
        f"{run.attitude_error_deg:.1f} deg in the campaign. Flown again for its steps (delay "
        f"`{run.delay}`): {res.outcome.value}, touchdown position error {again}. Fig. 7 draws the deck "
        "surface the landing is scored on (`deck.size`).\n\n" + figs + "\n"
    )


def hardware_figures(result: Any, out: Path) -> list[Path]:
    """``hardware.png`` (every run) and the median run's Figs. 7-9 (:data:`FIGURES`)."""
    files = [out / "hardware.png"]
    fig_hardware(result, files[0])
    res = median_landing(result)
    if res is None:
        return files
    plt = pyplot()
    for name, _, make in FIGURES:
        fig = make(res)
        stamp_method(fig, res.config)
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        files.append(out / name)
    return files
