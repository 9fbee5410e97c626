"""Cost of the tube-offset term: the whole controller step with w = mpc.tube_offset_weight beside w = 0.

The replay of ``rvhmpc bench`` (seeded Table III landings, RotorPy if installed, recorded once with the
default controller, or with ``--replay-weight``) is stepped by two fast controllers, w = 0 (the paper's
cost) and w (default 1000), **interleaved step by step** (the order alternates every step) so that
machine noise hits both alike; the replay is repeated ``--repeats`` times, each controller reset before
each repetition. Printed per dN: median / p99 / max step time [ms] of the last repetition, the ratio of
the medians (median over the repetitions, with its spread), horizons evaluated per step and how they were
settled (kernel paths per
step).

Run: ``PYTHONPATH=src python benchmarks/bench_tube_offset.py [--weight 1000] [--landings 3] [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from rvhmpc.config import load_config
from rvhmpc.experiments.bench import record_replay
from rvhmpc.mpc.vhmpc import RobustVHMPC
from rvhmpc.tube import cached_tubes


def _settled(ctl) -> dict[str, int]:
    out: dict[str, int] = {}
    for c in ctl.engine.counts().values():
        for k, v in c.items():
            out[k] = out.get(k, 0) + v
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weight", type=float, default=1000.0)
    ap.add_argument("--landings", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--dN", default="1,all")
    ap.add_argument(
        "--replay-weight",
        type=float,
        default=None,
        help="tube_offset_weight of the controller flying the replay (default: config)",
    )
    args = ap.parse_args()
    cfg = load_config()
    tubes = cached_tubes(cfg)
    rcfg = (
        cfg
        if args.replay_weight is None
        else dataclasses.replace(cfg, mpc=dataclasses.replace(cfg.mpc, tube_offset_weight=args.replay_weight))
    )
    replay = record_replay(rcfg, tubes, n_landings=args.landings)
    print(
        f"replay: {len(replay)} steps (flown with w = {rcfg.mpc.tube_offset_weight:g}); w = 0 against "
        f"w = {args.weight:g}, {args.repeats} repetitions"
    )
    head = (
        f"{'dN':>4}{'w':>8}{'horizons':>10}{'median ms':>11}{'p99 ms':>9}{'max ms':>9}{'x w=0':>8}"
        f"{'spread':>13}"
    )
    print(head + "  settled per step")
    for dN in args.dN.split(","):
        d = None if dN == "all" else int(dN)
        ctls = [
            RobustVHMPC.from_tubes(tubes, dataclasses.replace(cfg.mpc, dN=d, tube_offset_weight=w))
            for w in (0.0, args.weight)
        ]
        reps = []
        for _ in range(args.repeats):
            times: list[list[float]] = [[], []]
            evals: list[list[int]] = [[], []]
            c0 = [_settled(c) for c in ctls]
            for c in ctls:
                c.reset()
            for k, (x, r) in enumerate(replay):
                for i in (0, 1) if k % 2 == 0 else (1, 0):
                    t0 = time.perf_counter()
                    res = ctls[i].step(x, r)
                    times[i].append(1e3 * (time.perf_counter() - t0))
                    evals[i].append(len(res.evaluated))
            settled = [
                {k: (v - c0[i].get(k, 0)) / len(replay) for k, v in _settled(c).items()}
                for i, c in enumerate(ctls)
            ]
            reps.append((times, evals, settled))
        ratios = [float(np.median(t[1]) / np.median(t[0])) for t, _, _ in reps]
        times, evals, settled = reps[-1]
        for i, w in enumerate((0.0, args.weight)):
            t = np.asarray(times[i])
            ratio = (
                f"{np.median(ratios):>8.2f}{min(ratios):>7.2f}-{max(ratios):<5.2f}"
                if i
                else f"{1.0:>8.2f}{'':>13}"
            )
            top = ", ".join(f"{k} {v:.1f}" for k, v in sorted(settled[i].items(), key=lambda kv: -kv[1]) if v)
            print(
                f"{dN:>4}{w:>8g}{np.mean(evals[i]):>10.1f}{np.median(t):>11.3f}{np.percentile(t, 99):>9.3f}"
                f"{t.max():>9.3f}{ratio}  {top}"
            )


if __name__ == "__main__":
    main()
