"""Merge envelope campaigns run one scenario at a time into one report.

``rvhmpc experiment envelope`` seeds run i of every scenario with ``spawn_seeds(seed, runs)[i]`` whatever
scenarios are selected, so campaigns of single scenarios with the same ``--seed``, ``--runs`` and
``--config`` are the one campaign of them all, split (a long campaign that can be stopped between
scenarios); a part with fewer runs has the first runs of the longer one. This checks that (same seed and
base configuration), concatenates the rows and runs in the order given and writes the report of the whole
(``report.md``, ``results.json``, ``runs.csv``, the figures); when the parts' run counts differ, the
report's set-up says so (each row's ``landed`` column gives its count).

    PYTHONPATH=src python benchmarks/merge_envelope.py --out DIR PART_DIR [PART_DIR ...]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from rvhmpc.report.experiment_report import load_experiment_result, write_experiment_report


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True)
    p.add_argument("parts", nargs="+")
    args = p.parse_args(argv)
    results = []
    for d in args.parts:
        name, res = load_experiment_result(d)
        if name != "envelope":
            raise SystemExit(f"{d}: not an envelope result ({name!r})")
        results.append(res)
    first = results[0]
    for d, r in zip(args.parts, results):
        if (r.seed, r.config) != (first.seed, first.config):
            raise SystemExit(f"{d}: another seed or base configuration than {args.parts[0]}")
    merged = dataclasses.replace(
        first,
        settings=dataclasses.replace(
            first.settings, scenarios=tuple(s for r in results for s in r.settings.scenarios)
        ),
        rows=tuple(row for r in results for row in r.rows),
        runs=tuple(run for r in results for run in r.runs),
        wall_time_s=sum(r.wall_time_s for r in results),
    )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    files = write_experiment_report("envelope", merged, out)
    counts = [r.settings.runs for r in results]
    if len(set(counts)) > 1:
        report = out / "report.md"
        said = ", ".join(
            f"{n} ({', '.join(s for r in results if r.settings.runs == n for s in r.settings.scenarios)})"
            for n in sorted(set(counts), reverse=True)
        )
        old = f"{first.settings.runs} runs per scenario"
        text = report.read_text().replace(old, f"{said} runs per scenario")
        report.write_text(text)
    for f in files:
        print(f)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
