"""Text report of a W proposal from data (``rvhmpc tube --w-from``)."""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from rvhmpc.config import Config
from rvhmpc.models import STATE_NAMES
from rvhmpc.tube.identify import WProposal

__all__ = ["format_w_proposal"]


def _vec(v: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"


def _pct(x: float) -> str:
    return "  n/a" if math.isnan(x) else f"{100 * x:5.1f}%"


def box_coverage_of(p: WProposal) -> float:
    """The vector coverage of the per-component quantile box (NaN when not kept)."""
    return p.inside_component if p.inside_component is not None else float("nan")


def format_w_proposal(
    cfg: Config,
    proposals: Mapping[str, WProposal],
    inside: Mapping[str, Mapping[str, float]],
    inside_each: Mapping[str, Mapping[str, np.ndarray]] | None = None,
) -> str:
    """Per axis: samples, the proposed w_max (rates, ZOH model) and coverages; per scenario the fraction of
    its residuals inside the W in use (and, with ``inside_each``, per component); a TOML snippet with the
    proposal."""
    lines = ["W from data: residuals of eq. (11) after feed-forward, as disturbance rates (ZOH model)", ""]
    for a, p in proposals.items():
        current = p.w_current
        if current is None:
            current = cfg.tube.disturbance_scale * np.asarray(cfg.axes[a].w_max, float)
        lines += [
            f"axis {a} ({', '.join(STATE_NAMES[a])}): {p.samples} residuals",
            f"  in use   w_max = {_vec(current)}  holds {_pct(p.inside_current)} of them",
            *(
                []
                if p.inside_current_each is None
                else [
                    "           per component: "
                    + ", ".join(
                        f"{name} {_pct(f).strip()}" for name, f in zip(STATE_NAMES[a], p.inside_current_each)
                    )
                ]
            ),
            f"  proposed w_max = {_vec(p.w_max)}  (the box of {100 * p.coverage:g} % of the residual "
            f"vectors; holds {_pct(p.inside_proposed)} of them)",
            *(
                []
                if p.w_component is None
                else [
                    f"           per-component {100 * p.coverage:g} % quantiles {_vec(p.w_component)} would "
                    f"hold {_pct(box_coverage_of(p))} of the vectors"
                ]
            ),
        ]
    lines += [
        "",
        "fraction of each scenario's residuals inside the W in use:",
        f"  {'scenario':<14}" + "".join(f"{a:>9}" for a in proposals),
    ]
    for scen, by_axis in sorted(inside.items()):
        lines.append(f"  {scen:<14}" + "".join(f"{_pct(by_axis[a]):>9}" for a in proposals))
    if inside_each:
        names = [f"{a}.{name}" for a in proposals for name in STATE_NAMES[a]]
        lines += ["", "the same per component:", f"  {'scenario':<14}" + "".join(f"{c:>9}" for c in names)]
        for scen, by_axis in sorted(inside_each.items()):
            cells = [f for a in proposals for f in by_axis[a]]
            lines.append(f"  {scen:<14}" + "".join(f"{_pct(f):>9}" for f in cells))
    lines += ["", "# the proposal as config (read over the default):"]
    for a, p in proposals.items():
        lines += [f"[axes.{a}]", f"w_max = {_vec(p.w_max)}"]
    return "\n".join(lines) + "\n"
