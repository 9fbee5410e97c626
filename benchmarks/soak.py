"""Soak: 10^5 controller steps on the linear plant; memory flat after warm-up, no exception, no NaN.

The robust VH-MPC of the default configuration (three axes, the fast solver) drives the exact model of
eq. (11) with disturbances drawn uniformly from W; a new random target (position, velocity, tilt) is set
whenever a plan arrives (N* = 1), so the horizon search keeps cycling through every horizon. Memory is
measured with tracemalloc: the traced size after ``--warmup`` steps against the size at the end (target:
within 1 MB); the step time is reported as median / p99.

Usage::

    python benchmarks/soak.py [--steps 100000] [--warmup 10000] [--seed 0] [--out docs/results/soak]

With ``--out`` the figures are also written to ``DIR/soak.json`` and ``DIR/soak.txt`` (the README cites
them).
"""

from __future__ import annotations

import argparse
import json
import os
import time
import tracemalloc
from pathlib import Path

import numpy as np

from rvhmpc.config import load_config
from rvhmpc.mpc import RobustVHMPC, StepStatus
from rvhmpc.tube import cached_tubes

AXES = ("x", "y", "z")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--warmup", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="directory for soak.json and soak.txt")
    args = ap.parse_args()
    cfg = load_config()
    tubes = cached_tubes(cfg)
    mpc = RobustVHMPC.from_tubes(tubes, cfg.mpc)
    rng = np.random.default_rng(args.seed)
    A = {a: tubes[a].A for a in AXES}
    B = {a: tubes[a].B for a in AXES}
    G, w_max = {a: tubes[a].W.G for a in AXES}, {a: tubes[a].W.w_max for a in AXES}
    x = {"x": np.zeros(3), "y": np.zeros(3), "z": np.zeros(2)}
    n_ref = cfg.mpc.N_max + 1

    def new_target() -> dict[str, np.ndarray]:
        t = {
            a: np.array([x[a][0] + rng.uniform(-1.5, 1.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.2)])
            for a in ("x", "y")
        }
        t["z"] = np.array([x["z"][0] + rng.uniform(-1.0, 1.0), rng.uniform(-0.5, 0.0)])
        return {a: np.tile(v, (n_ref, 1)) for a, v in t.items()}

    ref = new_target()
    statuses: dict[str, int] = {}
    times = np.empty(args.steps)
    tracemalloc.start()
    base = None
    for k in range(args.steps):
        if k == args.warmup:
            base = tracemalloc.get_traced_memory()[0]
        t0 = time.perf_counter()
        res = mpc.step(x, ref)
        times[k] = time.perf_counter() - t0
        statuses[res.status.value] = statuses.get(res.status.value, 0) + 1
        for a in AXES:
            u = res.u[a]
            if not np.all(np.isfinite(u)):
                raise AssertionError(f"step {k}: non-finite input on axis {a}")
            d = rng.uniform(-1.0, 1.0, size=len(w_max[a])) * w_max[a]
            x[a] = A[a] @ x[a] + B[a] @ u + G[a] @ d
        if res.N == 1 or res.status is StepStatus.SAFE_INPUT:
            ref = new_target()
            mpc.reset()
    end, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    growth = (end - (base or end)) / 1e6
    ms = times * 1e3
    lines = [
        f"soak: {args.steps} steps ({args.warmup} warm-up), seed {args.seed}",
        f"  memory after warm-up {base / 1e6:.2f} MB, at the end {end / 1e6:.2f} MB: growth {growth:+.3f} MB "
        f"(target within 1 MB): {'OK' if abs(growth) <= 1.0 else 'MISSED'}; peak {peak / 1e6:.2f} MB",
        f"  step time median {np.median(ms):.3f} ms, p99 {np.percentile(ms, 99):.3f} ms, "
        f"max {ms.max():.3f} ms (load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)",
        f"  statuses: {statuses}",
    ]
    print("\n".join(lines))
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "soak.txt").write_text("\n".join(lines) + "\n")
        summary = {
            "command": "python benchmarks/soak.py "
            + f"--steps {args.steps} --warmup {args.warmup} --seed {args.seed} --out {args.out}",
            "steps": args.steps,
            "warmup": args.warmup,
            "seed": args.seed,
            "memory_growth_mb": round(growth, 4),
            "peak_mb": round(peak / 1e6, 3),
            "step_ms": {
                "median": round(float(np.median(ms)), 4),
                "p99": round(float(np.percentile(ms, 99)), 4),
                "max": round(float(ms.max()), 4),
            },
            "load_average": round(os.getloadavg()[0], 2),
            "statuses": statuses,
            "non_finite_inputs": 0,
        }
        (out / "soak.json").write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
