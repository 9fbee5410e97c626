"""Seeded landing campaigns on RotorPy: success rate and touchdown errors (a Table IV analogue).

Usage::

    python benchmarks/landing_campaign.py [--runs 20] [--wind none constant sinusoid] [--dN 1]
        [--delay none] [--workers 2] [--json out.json]
    python benchmarks/landing_campaign.py --sec5a --dN 0 1 2 4 10 all --wind none     # Table II analogue

Each run starts from Table III's initial ranges (seeded) on the Table III deck and RotorPy; wind
"constant" is (1.5, 1.0, 0) m/s, "sinusoid" has amplitudes (1.5, 1.0, 0) m/s at 0.5 Hz. With --sec5a:
the linear plant (disturbances in W) on a static deck rolled 15 deg and pitched 30 deg, from Sec. V-A's
initial ranges (the paper's Python simulations, Table II).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import time

from rvhmpc.config import load_config
import math

import numpy as np

from rvhmpc.experiments.campaign import run_campaign, sec5a_offsets
from rvhmpc.tube import cached_tubes

WIND_SPEED = (1.5, 1.0, 0.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--wind", nargs="+", default=["none", "constant", "sinusoid"])
    ap.add_argument("--dN", nargs="+", default=["1"])
    ap.add_argument("--delay", default="none")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json")
    ap.add_argument("--sec5a", action="store_true", help="Table II setting: linear plant, static 15/30 deg deck")
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    cfg = load_config()
    tubes = cached_tubes(cfg)
    rows = []
    print(f"{'wind':<10}{'dN':>5}{'delay':>10}{'success':>9}{'solve ms':>10}{'time s':>14}{'pos err m':>16}{'v_n m/s':>14}{'att deg':>14}{'cost':>16}{'wall s':>8}")
    for wind in args.wind:
        for dN in args.dN:
            sc = dataclasses.replace(
                cfg.scenario, plant="rotorpy", wind=wind, wind_speed=WIND_SPEED if wind != "none" else (0.0, 0.0, 0.0),
                delay=args.delay,
            )
            mpc = dataclasses.replace(cfg.mpc, dN=None if dN == "all" else int(dN))
            c = dataclasses.replace(cfg, scenario=sc, mpc=mpc)
            offsets = None
            if args.sec5a:
                deck = dataclasses.replace(cfg.deck, kind="static", roll_deg=15.0, pitch_deg=30.0)
                c = dataclasses.replace(c, deck=deck, scenario=dataclasses.replace(sc, plant="linear", delay="none"))
                r, p = math.radians(15.0), math.radians(30.0)
                n = np.array([math.cos(r) * math.sin(p), -math.sin(r), math.cos(r) * math.cos(p)])
                offsets = sec5a_offsets(args.seed, args.runs, n)
            t0 = time.perf_counter()
            res = run_campaign(c, tubes, n_runs=args.runs, seed=args.seed, workers=args.workers, offsets=offsets)
            st = res.stats()

            def ms(key: str, fmt: str = "{:.2f}") -> str:
                v = st[key]
                return "-" if v is None else (fmt + " +- " + fmt).format(v["mean"], v["std"])

            print(
                f"{wind:<10}{dN:>5}{args.delay:>10}{100 * st['success_rate']:>8.0f}%"
                f"{np.nanmedian([r.median_solve_ms for r in res.runs]):>10.2f}{ms('time'):>14}"
                f"{ms('position_error', '{:.3f}'):>16}{ms('normal_speed'):>14}{ms('attitude_error_deg', '{:.1f}'):>14}"
                f"{ms('cumulative_cost', '{:.0f}'):>16}{time.perf_counter() - t0:>8.1f}"
            )
            rows.append({"wind": wind, "dN": dN, "delay": args.delay, **st,
                         "runs_detail": [dataclasses.asdict(r) for r in res.runs]})
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1, default=str)


if __name__ == "__main__":
    main()
