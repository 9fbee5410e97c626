"""First landing after a fresh install against a warm one: ``rvhmpc land --no-figures`` twice.

Both runs are subprocesses with ``NUMBA_CACHE_DIR`` (numba's compiled kernels, which numba also uses for
``cache=True`` functions) and ``RVHMPC_CACHE_DIR`` (the designed tubes) pointing into one new temporary
directory, so the first run really starts cold -- it designs the tubes and compiles every kernel -- and
the second finds both caches filled. Prints the wall time and the CPU time (user + system of the child)
of each run and their ratios. On a machine shared with other jobs the wall times scale with the load;
the CPU times do not.

Usage::

    python benchmarks/first_run.py [--config FILE] [--keep DIR] [--json FILE]

``--json FILE`` writes the figures (seconds; ``load_average``: the 1-minute load average before and after
the runs) for the documents that quote them (docs/results/bench/first_run.json, read by
tests/test_numbers.py).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

logger = logging.getLogger("first_run")


def _land_command() -> list[str]:
    exe = shutil.which("rvhmpc")
    if exe:
        return [exe]
    return [sys.executable, "-c", "import sys; from rvhmpc.cli import main; sys.exit(main())"]


def _run(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    """(wall s, CPU s of the child) of one run; raises if it fails."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({out.returncode}): {out.stderr.strip()[-2000:]}")
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", help="TOML config file passed to rvhmpc land")
    ap.add_argument("--keep", help="use (and keep) this directory instead of a temporary one; must not exist")
    ap.add_argument("--json", help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.keep and Path(args.keep).exists():
        ap.error(f"--keep: {args.keep} exists; give a new directory so that the first run is cold")
    tmp = None
    root = Path(args.keep) if args.keep else Path(tmp := tempfile.mkdtemp(prefix="rvhmpc-first-run-"))
    load0 = os.getloadavg()[0]
    try:
        env = dict(os.environ, NUMBA_CACHE_DIR=str(root / "numba"), RVHMPC_CACHE_DIR=str(root / "tubes"))
        extra = ["--config", args.config] if args.config else []
        times = {}
        for name in ("first", "warm"):
            cmd = [*_land_command(), "land", "--no-figures", "--out", str(root / f"land-{name}"), *extra]
            times[name] = _run(cmd, env)
            logger.info("%-5s landing: %6.1f s wall, %6.1f s CPU", name, *times[name])
        (fw, fc), (ww, wc) = times["first"], times["warm"]
        load = (load0, os.getloadavg()[0])
        logger.info(
            "ratio first / warm: %.1fx wall, %.1fx CPU (load average %.1f before, %.1f after)",
            fw / ww,
            fc / wc,
            *load,
        )
        if args.json:
            fig = {k: {"wall_s": round(w, 2), "cpu_s": round(c, 2)} for k, (w, c) in times.items()}
            fig |= {"ratio_cpu": round(fc / wc, 2), "ratio_wall": round(fw / ww, 2), "load_average": load}
            Path(args.json).write_text(json.dumps(fig, indent=1) + "\n")
    finally:
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
