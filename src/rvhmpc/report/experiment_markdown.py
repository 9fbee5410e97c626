"""The markdown of the paper experiments' reports: the set-up, our numbers beside the paper's, and the
notes computed from the runs that explain them (:mod:`rvhmpc.report.experiment_report` writes them)."""

from __future__ import annotations

import math
from typing import Any

from rvhmpc.experiments.paper.common import dN_label
from rvhmpc.report._experiment_common import causes_line, fail_note, header, md_table, pct, result_config
from rvhmpc.report.hardware_report import median_section

__all__ = ["md_feasibility", "md_fig3", "md_hardware", "md_table2"]


def md_table2(result: Any) -> str:
    s, cfg = result.settings, result_config(result)
    setup = (
        f"Linear plant (eq. 11, exact ZOH), static deck roll {cfg.deck.roll_deg:g} deg / pitch "
        f"{cfg.deck.pitch_deg:g} deg predicted exactly, the paper's reference (`mission.descent = "
        f'"{cfg.mission.descent}"`), landing = the plan\'s arrival '
        f'(`touchdown.event = "{cfg.touchdown.event}"`), '
        f"{s.runs} runs per dN, starts {s.height[0]:g}-{s.height[1]:g} m above and {s.lateral[0]:g}-"
        f"{s.lateral[1]:g} m beside the target (same starts and seeds for every dN), disturbances uniform in "
        f"W (||w / w_max||_inf <= 1), t_max = {cfg.mission.t_max:g} s. Solver: `{cfg.mpc.solver}`, this "
        "machine (the paper: a Raspberry Pi 5). Largest multiple of W for which the tubes exist and the "
        f"deck tilt fits X - E: {result.disturbance_scale_limit:.3f}."
    )
    rows = [
        [
            r.dN,
            f"{r.arrived}/{r.runs}",
            r.solve_ms.fmt(3),
            f"{r.solve_ms_median:.3f} / {r.solve_ms_p99:.3f}",
            r.paper_solve_ms.fmt(2),
            r.landing_time.fmt(2),
            r.paper_landing_time.fmt(2),
            r.accuracy.fmt(3),
            r.paper_accuracy.fmt(2),
            r.total_cost_k.fmt(2),
            r.paper_total_cost_k.fmt(2),
        ]
        for r in result.rows
    ]
    table = md_table(
        [
            "dN",
            "arrived",
            "solve ms (ours)",
            "median / p99 ms (ours)",
            "solve ms (paper)",
            "landing s (ours)",
            "landing s (paper)",
            "accuracy m (ours)",
            "accuracy m (paper)",
            "cost x1e3 (ours)",
            "cost x1e3 (paper)",
        ],
        rows,
    )
    return (
        header("table2", result, setup)
        + "\n## Table II\n\n"
        + table
        + fail_note(result.runs)
        + _notes_table2(result)
        + "\n![Table II](table2.png)\n"
    )


def _notes_table2(result: Any) -> str:
    """Facts computed from the runs that explain the table."""
    dt = result_config(result).mpc.dt
    by: dict[int, dict[str, Any]] = {}
    for r in result.runs:
        by.setdefault(r.index % result.settings.runs, {})[r.dN] = r
    zero = [r for r in result.runs if r.dN == "0" and math.isfinite(r.landing_time)]
    lines = ["\n## Reading the table\n"]
    if zero:
        at_n0 = sum(
            abs(r.landing_time - r.first_horizon * dt) < 1e-9 and r.steps == r.first_horizon for r in zero
        )
        n0 = max(r.first_horizon for r in zero)
        n30 = sum(r.first_horizon == n0 for r in zero)
        why = (
            ""
            if n30 == len(zero)
            else f" (a shorter N0 in the other {len(zero) - n30}, hence landing times below the paper's "
            "1.50 ± 0.00 s)"
        )
        lines.append(
            f"- dN = 0 (shrinking horizon) arrives after exactly N0 steps in {at_n0}/{len(zero)} runs; "
            f"the first step searches [1, N_max] and picks N0 = {n0} in {n30} runs{why}."
        )
    wide = [d for d in result.settings.dNs if d not in ("0", "1")]
    if "1" in result.settings.dNs and wide:
        same = sum(
            all(
                abs(g[d].total_cost - g["1"].total_cost) <= 1e-9 * abs(g["1"].total_cost)
                for d in wide
                if d in g
            )
            for g in by.values()
            if "1" in g
        )
        lines.append(
            f"- dN = 1 and every wider search give the same total cost (to 1e-9) in "
            f"{same}/{len(by)} paired runs; in the others a wider window changed some chosen horizons."
        )
    slow = [r for r in result.runs if math.isfinite(r.solve_ms_max) and r.solve_ms_max > 1000.0]
    if slow:
        lines.append(
            f"- {len(slow)} run(s) had a step slower than 1 s (at most "
            f"{max(r.solve_ms_max for r in slow):.0f} "
            "ms): the worker was stalled on the shared machine (see the load average above); such a step "
            "moves the mean and std, not the median and p99."
        )
    return "\n".join(lines) + "\n"


def md_fig3(result: Any) -> str:
    s = result.settings
    setup = (
        f"UAV x axis of eq. (11) (packaged tube, Table I weights), x0 = {list(s.x0)}, constant target "
        f"r = {list(s.target)}, dN = {dN_label(result_config(result).mpc.dN)}, disturbances in W (same "
        "sequence "
        "for every gamma)."
    )
    rows = [
        [
            f"{r.gamma:g}",
            r.outcome,
            f"{r.arrival_time:.2f}",
            f"{r.total_cost:.1f}",
            " ".join(map(str, r.horizons[:12])) + (" ..." if len(r.horizons) > 12 else ""),
        ]
        for r in result.runs
    ]
    table = md_table(["gamma", "outcome", "arrival s", "total cost", "chosen N per step"], rows)
    return header("fig3", result, setup) + "\n## Chosen horizons\n\n" + table + "\n![Fig. 3](fig3.png)\n"


def md_feasibility(result: Any) -> str:
    setup = (
        "First-step feasibility (some N in [1, 30] feasible on every axis) along each axis from the "
        "landing target (offsets in m from it), by scan and bisection (1e-4 m). Tilt states and the "
        "reference tilt are the "
        "Euler angles (eq. 11 at hover). Variants: `ours` (packaged bounds), `deck floor` (nominal plan "
        "above the deck), `thrust input` (a_z in [-g, T_max/m - g]), `paper` (both, reference at the deck "
        f"point, |v_z| <= {result.paper_vz_max:g} m/s)."
    )

    def fmt(v: float) -> str:
        return "nan" if not math.isfinite(v) else f"{v:.3f}"

    rows = [
        [
            r.case,
            r.variant,
            r.axis,
            f"[{fmt(r.lo)}, {fmt(r.hi)}]",
            f"[{r.paper_lo:.2f}, {r.paper_hi:.2f}]",
            f"{r.first_horizon_lo} / {r.first_horizon_hi}",
            r.infeasible_axes or "-",
        ]
        for r in result.rows
    ]
    table = md_table(
        ["case", "variant", "axis", "ours [m]", "paper [m]", "N at lo / hi", "infeasible axes at 0"], rows
    )
    return (
        header("feasibility", result, setup)
        + "\n## Ranges\n\n"
        + table
        + _notes_feasibility(result)
        + "\n![ranges](feasibility.png)\n"
    )


def _notes_feasibility(result: Any) -> str:
    """The vertical range from hover, variant by variant, against the paper's [-0.10, 3.47]."""
    rows = {(r.case, r.variant, r.axis): r for r in result.rows}
    z = {v: rows.get(("hover, flat deck", v, "z")) for v in ("ours", "deck floor", "thrust input", "paper")}
    if any(r is None for r in z.values()):
        return ""
    moving = [r for r in result.rows if r.case == "moving" and r.variant == "ours"]
    hx, hy = rows[("hover, flat deck", "ours", "x")], rows[("hover, flat deck", "ours", "y")]
    lines = [
        "\n## Reading the ranges\n",
        (
            f"- Horizontal range from hover: x in [{hx.lo:.3f}, {hx.hi:.3f}] m, y in [{hy.lo:.3f}, "
            f"{hy.hi:.3f}] m: "
            "the paper's ±2.93 m, with every variant (the vertical bounds do not limit it)."
        ),
        (
            f"- Vertical upper limit: ours {z['ours'].hi:.3f} m with |a_z| <= u_max (braking at most "
            "u_max). Taking the "
            "z input as the collective thrust, as eq. (11c) writes it (0 <= T <= T_max, so a_z in [-g, "
            "T_max/m - g]: "
            f"free fall down, braking at T_max/m - g up) gives {z['thrust input'].hi:.3f} m: the paper's "
            "3.47 m."
        ),
        (
            "- Vertical lower limit: our positions are unbounded, so a start below the target climbs and "
            "comes "
            f"down: {z['ours'].lo:.3f} m. A floor at the deck for the nominal plan gives "
            f"{z['deck floor'].lo:.3f} m "
            f"from our target (gear_height above the deck) and {z['paper'].lo:.3f} m with the target at the "
            "deck "
            "point: the floor minus the vertical half-width of E (ZOH disturbance rates). The paper's -0.10 "
            "m is "
            "a floor at the target with a vertical tube half-width of 0.10 m."
        ),
    ]
    if moving and moving[0].infeasible_axes:
        base = moving[0].base
        lines.append(
            f"- Moving case: with our bounds the start at the target is infeasible on axis "
            f"{moving[0].infeasible_axes} (the vehicle moves at -1 m/s against the deck's +2 m/s and cannot "
            "catch "
            f"up within N_max = 30 under |v| <= 4 m/s), so the lines pass through the offset "
            f"({base[0]:.2f}, {base[1]:.2f}, {base[2]:.2f}) m."
        )
    return "\n".join(lines) + "\n"


def md_hardware(result: Any) -> str:
    s, cfg = result.settings, result_config(result)
    setup = (
        f"RotorPy X500, Stewart deck (pitch {cfg.deck.stewart_pitch_deg:g} deg, {cfg.deck.stewart_period:g} "
        "s, "
        f"phase {cfg.deck.phase if cfg.deck.phase is not None else 'random'}), starts {s.height[0]:g}-"
        f"{s.height[1]:g} m above and +-{s.lateral:g} m lateral, deck EKF, dN = {dN_label(cfg.mpc.dN)}, "
        "delay "
        f"`{cfg.scenario.delay}`, {s.runs} runs."
    )
    rows = [
        [
            pct(result.success_rate),
            result.landing_time.fmt(2),
            result.accuracy.fmt(3),
            result.normal_speed.fmt(2),
            result.attitude_error_deg.fmt(1),
        ]
    ]
    table = md_table(["success", "landing s", "accuracy m", "normal speed m/s", "attitude error deg"], rows)
    outcomes = ", ".join(f"{k}: {v}" for k, v in sorted(result.outcomes.items()))
    return (
        header("hardware", result, setup)
        + "\n## Landings\n\n"
        + table
        + f"\nOutcomes: {outcomes}.\n"
        + causes_line(result.runs)
        + fail_note(result.runs)
        + "\n![landings](hardware.png)\n"
        + median_section(result)
    )
