"""Which assumption gives the paper's moving-deck feasible ranges? (Sec. V-B; issue 17's open difference.)

The paper's moving case (a deck at roll 30 deg, pitch 15 deg moving at (1, 2, 0.5) m/s; the UAV at roll
15 deg, pitch 30 deg moving at (2, -1, 0) m/s) gives x in [-3.74, 1.31] and y in [-2.93, 1.92] m. With
the packaged bounds ours is x in [-2.93, 1.39] and y in [0.02, 3.48]: y = 0 is infeasible. This script
re-runs the first-step feasibility of :mod:`rvhmpc.experiments.paper.feasibility` (variant ``ours``, the
moving case only) under readings of the case the paper's text leaves open, each at several horizontal
velocity bounds |v| <= v_max (the paper does not give one; ours is 4 m/s), and scores each against the
paper's two horizontal ranges (the sum of the four end-point distances, in m):

* ``as stated``: the case as the paper writes it, in our conventions (ENU, eq. (11) tilt states);
* ``roll sign``: both roll angles (deck and UAV) of the opposite sign (a tilt-to-y coupling of the other
  sense: NED's roll, or a_y = +g phi);
* ``pitch sign``: both pitch angles of the opposite sign;
* ``UAV v_y sign``: the UAV's y velocity +1 m/s (a NED/ENU slip of the second component);
* ``deck v_y sign``: the deck's y velocity -2 m/s;
* ``relative v``: the UAV's velocity given relative to the deck (absolute: v_t + v);
* ``UAV angles swapped``: the UAV at roll 30 deg, pitch 15 deg (the names of the two angles exchanged).

Usage::

    python benchmarks/feasibility_conventions.py [--out docs/results/feasibility-conventions]

It writes ``results.json`` and ``report.md`` there (about a minute on two cores).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import os
import time
from pathlib import Path

from rvhmpc.config import load_config
from rvhmpc.experiments.paper import ExperimentRequest
from rvhmpc.experiments.paper.feasibility import CASES, run_feasibility

MOVING = next(c for c in CASES if c.name == "moving")
PAPER_X, PAPER_Y = MOVING.paper[0], MOVING.paper[1]
V_MAX = (4.0, 6.0, 10.0)


def _readings() -> dict[str, object]:
    c = MOVING
    vt, v = c.deck_velocity, c.uav_velocity
    return {
        "as stated": c,
        "roll sign": dataclasses.replace(c, deck_roll_deg=-c.deck_roll_deg, uav_roll_deg=-c.uav_roll_deg),
        "pitch sign": dataclasses.replace(
            c, deck_pitch_deg=-c.deck_pitch_deg, uav_pitch_deg=-c.uav_pitch_deg
        ),
        "UAV v_y sign": dataclasses.replace(c, uav_velocity=(v[0], -v[1], v[2])),
        "deck v_y sign": dataclasses.replace(c, deck_velocity=(vt[0], -vt[1], vt[2])),
        "relative v": dataclasses.replace(c, uav_velocity=tuple(a + b for a, b in zip(vt, v))),
        "UAV angles swapped": dataclasses.replace(
            c, uav_roll_deg=c.uav_pitch_deg, uav_pitch_deg=c.uav_roll_deg
        ),
    }


def _with_v_max(cfg, v_max: float):
    axes = dict(cfg.axes)
    for a in ("x", "y"):
        x_max = list(axes[a].x_max)
        x_max[1] = v_max
        axes[a] = dataclasses.replace(axes[a], x_max=tuple(x_max))
    return dataclasses.replace(cfg, axes=axes)


def _distance(lo: float, hi: float, paper: tuple[float, float]) -> float:
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return math.inf
    return abs(lo - paper[0]) + abs(hi - paper[1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/results/feasibility-conventions")
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    t0 = time.perf_counter()
    rows = []
    for v_max in V_MAX:
        cfg = _with_v_max(load_config(), v_max)
        for name, case in _readings().items():
            res = run_feasibility(ExperimentRequest(cfg=cfg, runs=1), cases=(case,), variants=("ours",))
            r = {row.axis: row for row in res.rows}
            x, y = (r["x"].lo, r["x"].hi), (r["y"].lo, r["y"].hi)
            score = _distance(*x, PAPER_X) + _distance(*y, PAPER_Y)
            rows.append(
                {
                    "reading": name,
                    "v_max": v_max,
                    "x": [float(v) for v in x],
                    "y": [float(v) for v in y],
                    "y0_feasible": bool(r["y"].lo <= 0.0 <= r["y"].hi),
                    "distance_m": float(score),
                }
            )
            logging.getLogger(__name__).info("%s at %.0f m/s: %s", name, v_max, rows[-1])
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    meta = {
        "command": f"python benchmarks/feasibility_conventions.py --out {args.out}",
        "paper": {"x": PAPER_X, "y": PAPER_Y},
        "wall_time_s": round(time.perf_counter() - t0, 1),
        "load_average": round(os.getloadavg()[0], 2),
    }
    (out / "results.json").write_text(json.dumps({**meta, "rows": rows}, indent=2) + "\n")
    (out / "report.md").write_text(_report(rows, meta))


def _interval(v: list[float]) -> str:
    return f"[{v[0]:.2f}, {v[1]:.2f}]"


def _report(rows: list[dict], meta: dict) -> str:
    best = min(rows, key=lambda r: r["distance_m"])
    lines = [
        "# The moving-deck feasible ranges: which reading of the case gives the paper's?",
        "",
        f"Generated by `{meta['command']}` ({meta['wall_time_s']} s, load {meta['load_average']}). Method: "
        "the first-step feasibility of `rvhmpc experiment feasibility` (variant `ours`: the packaged "
        "bounds and tubes of method rvhmpc, whose first step is the paper's problem), the moving case only, "
        "under the readings of the module docstring of `benchmarks/feasibility_conventions.py`, at "
        "horizontal velocity bounds v_max (the paper gives none). Paper: x in "
        f"[{PAPER_X[0]}, {PAPER_X[1]}], y in [{PAPER_Y[0]}, {PAPER_Y[1]}] m. *distance*: the sum of the "
        "four end-point distances to the paper's ranges [m].",
        "",
        "| reading | v_max [m/s] | x [m] | y [m] | y = 0 feasible | distance [m] |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        x = f"[{r['x'][0]:.2f}, {r['x'][1]:.2f}]"
        y = f"[{r['y'][0]:.2f}, {r['y'][1]:.2f}]"
        lines.append(
            f"| {r['reading']} | {r['v_max']:.0f} | {x} | {y} | {'yes' if r['y0_feasible'] else 'no'} | "
            f"{r['distance_m']:.2f} |"
        )
    lines += [
        "",
        f"Closest: **{best['reading']}** at v_max = {best['v_max']:.0f} m/s "
        f"(distance {best['distance_m']:.2f} m): x {_interval(best['x'])}, y {_interval(best['y'])} m.",
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
