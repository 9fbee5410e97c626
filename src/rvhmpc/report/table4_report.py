"""The Table IV report (:mod:`rvhmpc.experiments.paper.table4`): the paper's controller and ours side by
side, each row saying which method ran and how far it is like-for-like with the paper's numbers.

:func:`md_table4` renders a :class:`~rvhmpc.experiments.paper.table4.Table4Result` (the table, the cost
columns and why the paper's is not comparable, where the touchdown errors come from, the traced
landings); :func:`table4_figures` draws the success rate and accuracy per dN (``table4.png``) and the
traced landings' tube offsets (``table4_traces.png``). A result written before the methods (rows without
a method) renders with the method of its configuration.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from rvhmpc.config.method import method_name
from rvhmpc.experiments.paper.common import completed_config, mean_std
from rvhmpc.experiments.paper.table2 import PAPER_TABLE2
from rvhmpc.experiments.paper.table4 import PAPER_TABLE4
from rvhmpc.report._experiment_common import (
    added_fields_line,
    causes_line,
    fail_note,
    header,
    md_table,
    method_lines,
    pct,
    result_config,
)
from rvhmpc.report.experiment_figures import pyplot

__all__ = ["like_for_like", "md_table4", "table4_figures"]


def _method(result: Any, x: Any) -> str:
    """The method of a row, run or trace (the configuration's for results written before the methods)."""
    return x.method or method_name(result_config(result))


def like_for_like(method: str, group: str) -> str:
    """Why the row of ``method`` and delay model ``group`` is, or is not, like-for-like with the paper."""
    if method != "paper":
        return "no: our controller (departures above)"
    if group == "pi5":
        return (
            "closest: the paper's problem with the solve times of the paper's Pi 5 (Table II) as delays; "
            "the paper does not say where its Table IV solved"
        )
    if group == "measured":
        return "the paper's problem; delays = our solve times on this machine, not the paper's"
    return "the paper's problem without delay (the paper's Table IV has delays)"


def _setup(result: Any) -> str:
    s = result.settings
    text = (
        f"RotorPy X500 (the paper: Gazebo with PX4), Table III deck and starts, deck EKF, {s.runs} runs per "
        "(method, delay model, dN), the same starts and seeds for every method and dN. Methods: "
        + ", ".join(f"`{m}`" for m in s.methods)
        + " (below). Delay models: `measured` = each command applied after its measured solve time; `pi5` "
        "= the paper's Raspberry Pi 5 solve times (Table II) as fixed delays (the paper does not say that "
        "its Table IV ran at them). Success: touchdown within every `[touchdown]` tolerance (the paper "
        "does not state its criterion); figures over successful runs. `tube exits`: steps after which the "
        "state left the predicted tube z_k(1) + E (a disturbance outside W)."
    )
    if s.initial_tube_scale != 1.0:
        text += f" Diagnostic: the initial constraint uses {s.initial_tube_scale:g} E (tightening unchanged)."
    for note in result.notes:
        text += f"\n\n{note}"
    return text


def _methods_section(result: Any) -> str:
    configs = result.method_configs or {method_name(result_config(result)): result.config}
    out = [
        "\n## Methods\n",
        f"Configuration of the runs: [`config.toml`](config.toml) (`{method_name(result_config(result))}`; "
        "every field), and one file per method:\n",
    ]
    for m, text in configs.items():
        out.append(f"`{m}` ([`config-{m}.toml`](config-{m}.toml)):\n")
        out.append(method_lines(completed_config(text)[0]))
        out.append(added_fields_line(text))
    return "\n".join(out) + "\n"


def _table(result: Any) -> str:
    rows = [
        [
            _method(result, r),
            r.group,
            r.dN,
            f"{r.delay_ms:.1f}",
            f"{r.landed}/{r.runs}",
            pct(r.success_rate),
            pct(r.paper_success_rate),
            r.landing_time.fmt(2),
            r.paper_landing_time.fmt(2),
            r.accuracy.fmt(3),
            r.paper_accuracy.fmt(2),
            r.total_cost.fmt(0),
            r.cost_per_step.fmt(0),
            r.paper_total_cost.fmt(1),
            r.fallback_steps.fmt(1),
            r.tube_exits.fmt(1),
            like_for_like(_method(result, r), r.group),
        ]
        for r in result.rows
    ]
    head = [
        "method",
        "delay",
        "dN",
        "delay ms",
        "landed",
        "success (ours)",
        "success (paper)",
        "landing s (ours)",
        "landing s (paper)",
        "accuracy m (ours)",
        "accuracy m (paper)",
        "cost (ours)",
        "cost / step (ours)",
        "cost (paper)",
        "fallback steps",
        "tube exits",
        "like-for-like with the paper",
    ]
    return md_table(head, rows)


def _cost_note(result: Any) -> str:
    """Why the paper's cost column is not comparable: the same paper's Table II sum is 10^2 times larger."""
    dt = result_config(result).mpc.dt
    _, t2_time, _, t2_cost = PAPER_TABLE2["1"]
    per_step = 1e3 * t2_cost.mean * dt / t2_time.mean
    lo = min(c.mean for _, _, _, c in PAPER_TABLE4.values() if c.mean is not None)
    hi = max(c.mean for _, _, _, c in PAPER_TABLE4.values() if c.mean is not None)
    lines = [
        "\n## The cost column\n\n",
        "`cost (ours)` is the sum over the landing's steps of the optimal cost J* of eq. (7): the sum of "
        "Table II, whose size docs/results/table2 reproduces (the paper prints Table II's costs x 10^3: "
        f"{t2_cost.mean:g}e3 at dN = 1, for landings from 1 m above and 1 m beside). The paper does not "
        f"define Table IV's `Total Cost`; its {lo:g}-{hi:g} for landings from 3.7 m away cannot be that sum "
        f"(Table II's shorter, closer landings sum to {t2_cost.mean:g}e3), nor its mean per step (Table II: "
        f"{t2_cost.mean:g}e3 over {t2_time.mean / dt:.0f} steps = {per_step:.0f})."
        " No definition of ours reproduces it, so the paper's column is shown as printed and not compared; "
        "`cost / step` (total / steps, over the successful runs) compares our two methods across landing "
        "times.",
    ]
    by = {(_method(result, r), r.group, r.dN): r for r in result.rows}
    pairs = [
        (by[("paper", g, d)], by[("rvhmpc", g, d)])
        for (m, g, d) in by
        if m == "paper" and ("rvhmpc", g, d) in by
    ]
    pairs = [(p, q) for p, q in pairs if p.cost_per_step.n and q.cost_per_step.n]
    if pairs:
        ratio = [q.cost_per_step.mean / p.cost_per_step.mean for p, q in pairs]
        lines.append(
            f" Our method's cost includes its added terms (the tube-offset and terminal-tilt weights): per "
            f"step it is {min(ratio):.2f}-{max(ratio):.2f} times the paper method's over the "
            f"{len(pairs)} rows both landed in."
        )
    return "".join(lines) + "\n"


def _notes(result: Any) -> str:
    """Where the touchdown errors come from, per method, delay model and dN (computed from the runs)."""
    head = [
        "method",
        "delay",
        "dN",
        "touchdowns",
        "position error m",
        "failed on position",
        "plan arrival s",
        "touchdown s",
        "tube exits / run",
    ]
    rows = []
    for r in result.rows:
        m = _method(result, r)
        sel = [x for x in result.runs if _method(result, x) == m and x.group == r.group and x.dN == r.dN]
        if not sel:
            continue
        td = [x for x in sel if math.isfinite(x.position_error)]
        rows.append(
            [
                m,
                r.group,
                r.dN,
                f"{len(td)}/{len(sel)}",
                mean_std([x.position_error for x in td]).fmt(3),
                str(sum("position" in x.reasons.split(";") for x in td)),
                mean_std([x.arrival_time for x in td]).fmt(2),
                mean_std([x.landing_time for x in td]).fmt(2),
                mean_std([x.tube_exits for x in sel]).fmt(1),
            ]
        )
    return "\n## Where the errors come from\n\nEvery touchdown, landed or not.\n\n" + md_table(head, rows)


def _traces(result: Any) -> str:
    if not result.traces:
        return ""
    intro = (
        "The position part of the tube offset x(k) - z_k(0), which the initial constraint x(k) in "
        "z_k(0) + E (eq. 7b) allows up to E's half-width; compare the offset left at the plan's arrival "
        "with the touchdown error.\n"
    )
    lines = ["\n## Traced landings (first start, no delay)\n", intro]
    for tr in result.traces:
        ox = np.abs(np.asarray(tr.offset_x, float))
        at_edge = int(np.sum(ox >= 0.99 * tr.tube_halfwidth_x))
        arrival = next((k for k, n in enumerate(tr.N) if n == 1), None)
        left = f"{ox[arrival]:.3f} m" if arrival is not None else "never arrived"
        lines.append(
            f"- {_method(result, tr)}, dN = {tr.dN}: {tr.outcome}, position error {tr.position_error:.3f} m; "
            f"|x - z0| on x at E's half-width ({tr.tube_halfwidth_x:.3f} m) in {at_edge}/{len(ox)} steps; "
            f"at the plan's arrival {left}; {sum(tr.exits)} steps left the predicted tube."
        )
    return "\n".join(lines) + "\n\n![traces](table4_traces.png)\n"


def md_table4(result: Any) -> str:
    """The report.md of Table IV."""
    outcomes = ", ".join(f"{k}: {v}" for k, v in sorted(result.outcomes.items()))
    return (
        header("table4", dataclasses.replace(result, config=""), _setup(result))
        + _methods_section(result)
        + "\n## Table IV\n\n"
        + _table(result)
        + f"\nOutcomes: {outcomes}.\n"
        + causes_line(result.runs)
        + fail_note(result.runs)
        + _cost_note(result)
        + _notes(result)
        + "\n![Table IV](table4.png)\n"
        + _traces(result)
    )


def _fig_rates(result: Any, path: Path) -> None:
    """Success rate and accuracy per dN, one line per (method, delay model), the paper's dashed."""
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.2))
    keys = list(dict.fromkeys((_method(result, r), r.group) for r in result.rows))
    for i, (m, g) in enumerate(keys):
        rows = [r for r in result.rows if (_method(result, r), r.group) == (m, g)]
        style = dict(color=f"C{i}", marker="o" if m == "paper" else "^", ls="-" if m == "paper" else ":")
        ax1.plot([r.dN for r in rows], [100 * r.success_rate for r in rows], label=f"{m}, delay {g}", **style)
        ax2.errorbar(
            [r.dN for r in rows],
            [r.accuracy.mean for r in rows],
            [r.accuracy.std for r in rows],
            label=f"{m}, delay {g}",
            capsize=2,
            **style,
        )
    first = [r for r in result.rows if (_method(result, r), r.group) == keys[0]]
    ax1.plot(
        [r.dN for r in first], [100 * r.paper_success_rate for r in first], "ks--", label="paper (Gazebo)"
    )
    pa = [np.nan if r.paper_accuracy.mean is None else r.paper_accuracy.mean for r in first]
    ax2.plot([r.dN for r in first], pa, "ks--", label="paper (Gazebo)")
    ax1.set_ylabel("success rate [%]")
    ax1.set_ylim(-5, 105)
    ax2.set_ylabel("position error at touchdown, landed runs [m]")
    for ax in (ax1, ax2):
        ax.set_xlabel(r"$\Delta N$")
        ax.legend(fontsize=7)
    methods = ", ".join(dict.fromkeys(m for m, _ in keys))
    fig.suptitle(f"Table IV with computation delays; methods: {methods}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fig_traces(result: Any, path: Path) -> None:
    """The traced landings: the tube offset x - z0 on x and y, and the chosen N, over time."""
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, tr in enumerate(result.traces):
        c, lab = f"C{i}", f"{_method(result, tr)} dN = {tr.dN}"
        ax1.plot(tr.t, tr.offset_x, "-", color=c, label=f"{lab}: x axis")
        ax1.plot(tr.t, tr.offset_y, "--", color=c, label=f"{lab}: y axis")
        ax2.step(tr.t, tr.N, where="post", color=c, label=lab)
    h = result.traces[0].tube_halfwidth_x
    for v in (h, -h):
        ax1.axhline(v, color="k", lw=0.8, ls=":")
    ax1.set_ylabel(r"$x(k) - z_k(0)$, position [m]")
    ax1.legend(fontsize=7, ncol=2)
    ax1.set_title("Tube offset chosen by the optimiser (dotted: E's half-width)")
    ax2.set_ylabel("chosen N")
    ax2.set_xlabel("t [s]")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def table4_figures(result: Any, out: Path) -> list[Path]:
    """``table4.png``, ``table4_traces.png`` (with traces) and each method's ``config-METHOD.toml``."""
    files = [out / "table4.png"]
    _fig_rates(result, files[0])
    if result.traces:
        files.append(out / "table4_traces.png")
        _fig_traces(result, files[-1])
    for m, text in result.method_configs.items():
        files.append(out / f"config-{m}.toml")
        files[-1].write_text(text)
    return files
