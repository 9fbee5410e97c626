"""A tube from the RotorPy residuals: W from data per coverage, its tube per gain, the guarantee.

Flies a few RotorPy landings (``rvhmpc experiment envelope --steps``), proposes a W holding the stated
share of the residual vectors (``rvhmpc tube --w-from STEPS --coverage C``), then tries to design and
certify its tube with the LQR gain and with the min-tube gain at a few input shares
(``rvhmpc tube --w-from STEPS --coverage C --design [--gain min-tube --input-share S]``), and writes
``OUT/report.md`` (W per component, E's box, U - KE, the touchdown bound beside ``[touchdown]``, or why no
tube exists), ``OUT/command.txt`` and, for every design that exists, its tube file ``OUT/tube-*.json``.

Run (about 5 min of CPU)::

    PYTHONPATH=src python benchmarks/tube_from_data.py --out docs/results/tube-from-data
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from rvhmpc.config import load_config
from rvhmpc.errors import RvhmpcError
from rvhmpc.experiments.wdata import load_step_log, propose_w
from rvhmpc.models import STATE_NAMES
from rvhmpc.report.tube_report import touchdown_bound
from rvhmpc.tube import design_axis_tube, save_tubes

COVERAGES = (0.99, 0.9)
GAINS = (("lqr", None), ("min-tube", 0.5), ("min-tube", 0.9))
# The paper's W and today's E (docs/parameters.md), for comparison.
PAPER = "paper W: x/y [0, 0, 0.1], z [0, 0.15]; LQR E: x/y +-0.417 m, +-0.464 m/s, +-0.115 rad; z +-0.044 m"


def _vec(v) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in np.ravel(v)) + "]"


def _steps(args) -> Path:
    path = Path(args.steps)
    if not path.exists():
        from rvhmpc.cli import main as cli

        cmd = ["experiment", "envelope", "--runs", str(args.runs), "--scenarios", args.scenarios,
               "--steps", str(path), "--workers", "1", "--out", str(path.parent / "envelope")]  # fmt: skip
        if cli(cmd) != 0:
            raise SystemExit(f"the envelope run failed: rvhmpc {' '.join(cmd)}")
    return path


def _design_rows(cfg, proposals, coverage: float, out: Path) -> list[str]:
    """One row per (gain, axis): E's half-widths and U - KE, or why the axis has no tube; the touchdown
    bound and a tube file when all three axes have one."""
    rows = []
    for gain, share in GAINS:
        tube = dataclasses.replace(cfg.tube, gain=gain, **({} if share is None else {"input_share": share}))
        c = dataclasses.replace(cfg, tube=tube)
        label = gain if share is None else f"{gain} {share:g}"
        t0 = time.perf_counter()
        tubes = {}
        for a in ("x", "y", "z"):
            try:
                t = design_axis_tube(a, c.axes[a], c.mpc, c.tube, proposals[a].w_max)
            except RvhmpcError as exc:
                rows.append(f"| {coverage:g} | {label} | {a} | no tube: {str(exc).split(';')[0]} | | |")
                continue
            tubes[a] = t
            rows.append(f"| {coverage:g} | {label} | {a} | {_vec(t.E_bounds()[1])} | {_vec(t.v_hi)} | |")
        if len(tubes) == 3:
            name = f"tube-{coverage:g}-{label.replace(' ', '-')}.json"
            save_tubes(tubes, c, out / name)
            b = touchdown_bound(tubes)
            rows.append(
                f"| {coverage:g} | {label} | all | `{name}` | | {b['position']:.3g} m, "
                f"{b['tangential_speed']:.3g} m/s, {b['normal_speed']:.3g} m/s, {b['attitude_deg']:.3g} deg |"
            )
        print(f"{coverage} {label}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/results/tube-from-data")
    ap.add_argument("--steps", default="/tmp/tube-from-data/steps.json", help="step log (flown if missing)")
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--scenarios", default="table3,wind")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = load_config()
    log = load_step_log(_steps(args))
    td = cfg.touchdown
    lines = [
        "# A tube from the RotorPy residuals",
        "",
        f"Regenerate: `PYTHONPATH=src python benchmarks/tube_from_data.py --out {args.out}` (flies "
        f"`rvhmpc experiment envelope --runs {args.runs} --scenarios {args.scenarios} --steps STEPS "
        "--workers 1` when the step log is missing).",
        "",
        f"{len(log['runs'])} landings; {PAPER}. Tolerances ([touchdown]): position {td.position} m, "
        f"tangential speed {td.tangential_speed} m/s, normal speed {td.normal_speed} m/s, attitude "
        f"{td.attitude_deg} deg. The touchdown bound is E's projection (the deck prediction error is not "
        "in it).",
        "",
    ]
    table = ["| coverage | gain | axis | E half-widths | U - KE (hi) | touchdown bound (pos, tang., normal, "
             "tilt) |", "|---|---|---|---|---|---|"]  # fmt: skip
    for coverage in COVERAGES:
        proposals, _, _ = propose_w(cfg, log, coverage)
        lines.append(f"W holding {100 * coverage:g} % of the residual vectors (rates, ZOH model):")
        lines.append("")
        for a, p in proposals.items():
            names = ", ".join(STATE_NAMES[a])
            lines.append(
                f"- {a} ({names}): w_max = {_vec(p.w_max)}, holds {100 * p.inside_proposed:.1f} % of "
                f"{p.samples} vectors (per-component {100 * coverage:g} % quantiles {_vec(p.w_component)} "
                f"hold {100 * p.inside_component:.1f} %)"
            )
        lines.append("")
        table += _design_rows(cfg, proposals, coverage, out)
    lines += table
    (out / "report.md").write_text("\n".join(lines) + "\n")
    (out / "command.txt").write_text(f"PYTHONPATH=src python benchmarks/tube_from_data.py --out {args.out}\n")
    print(json.dumps({"report": str(out / "report.md")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
