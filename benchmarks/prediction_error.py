"""The deck EKF's j-step prediction error bound (issue 22), measured on replayed runs, and its check.

For each deck set-up of the envelope (the ``table3``, ``stewart``, ``sea`` and ``noise5x`` scenarios'
``[deck]``), :func:`rvhmpc.experiments.prediction.prediction_errors` replays the deck, its motion-capture
sensor and the EKF of ``--fit-runs`` run seeds (``spawn_seeds(--fit-seed)``) over the landing window and
takes the ``--coverage`` quantile of |r(k + j | k) - r_true(k + j)| per j = 1..N_max and per component
of each axis state; ``--test-runs`` other seeds (``spawn_seeds(--test-seed)``) measure the share of
held-out errors the bound holds. Writes ``OUT/report.md`` (table), ``OUT/prediction_error.png`` (bound
against j), ``OUT/prediction_error.json`` (the bound file) and, with ``--install``, the packaged copy
``src/rvhmpc/data/prediction_error.json`` that every landing's guarantee reads
(:func:`rvhmpc.mission.guarantee.load_prediction_bound`).

Regenerate: ``PYTHONPATH=src python benchmarks/prediction_error.py --out docs/results/prediction-error
--install``
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import shutil
import time
from pathlib import Path

import numpy as np

from rvhmpc.config import load_config
from rvhmpc.experiments.envelope import SCENARIOS
from rvhmpc.experiments.prediction import (
    bound_of,
    held_out_coverage,
    prediction_errors,
    prediction_file_entry,
)
from rvhmpc.experiments.runner import spawn_seeds
from rvhmpc.mission.guarantee import PREDICTION_FORMAT, PREDICTION_RESOURCE

log = logging.getLogger("prediction_error")
SETUPS = ("table3", "stewart", "sea", "noise5x")
LABELS = {
    "x": ("p_x m", "v_x m/s", "theta rad"),
    "y": ("p_y m", "v_y m/s", "phi rad"),
    "z": ("p_z m", "v_z m/s"),
}
PACKAGED = Path(__file__).resolve().parent.parent / "src" / "rvhmpc" / PREDICTION_RESOURCE


def _deck_config(base, name: str):
    deck = SCENARIOS[name].overrides.get("deck", {})
    return dataclasses.replace(base, deck=dataclasses.replace(base.deck, **deck))


def _figure(bounds: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 3.6))
    for name, b in bounds.items():
        j = np.arange(1, len(b["x"]) + 1)
        for ax, (comp, unit, scale) in zip(axes, ((0, "position [m]", 1), (1, "velocity [m/s]", 1),
                                                   (2, "tilt [deg]", np.degrees(1.0)))):  # fmt: skip
            for a, ls in (("x", "-"), ("y", "--"), ("z", ":")):
                if comp < b[a].shape[1]:
                    ax.plot(j, b[a][:, comp] * scale, ls, label=f"{name} {a}")
            ax.set_xlabel("j (steps ahead)")
            ax.set_ylabel(unit)
    axes[0].legend(fontsize=6, ncol=2)
    fig.suptitle("deck EKF: j-step prediction error bound of the landing reference", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default="out/prediction-error")
    p.add_argument("--fit-seed", type=int, default=5001)
    p.add_argument("--fit-runs", type=int, default=12)
    p.add_argument("--test-seed", type=int, default=6001)
    p.add_argument("--test-runs", type=int, default=8)
    p.add_argument("--coverage", type=float, default=0.99)
    p.add_argument("--window", type=float, default=8.0, help="seconds after the engage measured")
    p.add_argument("--install", action="store_true", help="also write the packaged bound file")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    base = load_config()
    fit, test = spawn_seeds(args.fit_seed, args.fit_runs), spawn_seeds(args.test_seed, args.test_runs)
    entries, bounds, rows, t0 = [], {}, [], time.perf_counter()
    for name in SETUPS:
        cfg = _deck_config(base, name)
        b = bound_of(prediction_errors(cfg, fit, args.window), args.coverage)
        held = held_out_coverage(b, prediction_errors(cfg, test, args.window))
        bounds[name] = b
        entries.append(prediction_file_entry(cfg, b, fit, args.window))
        for a in ("x", "y", "z"):
            for c, label in enumerate(LABELS[a]):
                col = b[a][:, c]
                h = held[a][:, c]
                rows.append(
                    f"| {name} ({cfg.deck.kind}) | {label} | "
                    + " | ".join(f"{col[j - 1]:.4f}" for j in (1, 5, 10, 20, 30) if j <= len(col))
                    + f" | {col.max():.4f} | {100 * h.mean():.1f} % | {100 * h.min():.1f} % |"
                )
        log.info("%s: done (%.0f s)", name, time.perf_counter() - t0)
    data = {"format": PREDICTION_FORMAT, "coverage": args.coverage, "decks": entries}
    (out / "prediction_error.json").write_text(json.dumps(data, indent=1))
    if args.install:
        shutil.copyfile(out / "prediction_error.json", PACKAGED)
    _figure(bounds, out / "prediction_error.png")
    cmd = (
        f"PYTHONPATH=src python benchmarks/prediction_error.py --out {args.out} --fit-seed {args.fit_seed} "
        f"--fit-runs {args.fit_runs} --test-seed {args.test_seed} --test-runs {args.test_runs} "
        f"--coverage {args.coverage} --window {args.window}" + (" --install" if args.install else "")
    )
    (out / "command.txt").write_text(cmd + "\n")
    dt = base.mpc.dt
    text = [
        "# The deck EKF's j-step prediction error in the landing reference",
        "",
        f"Regenerate: `{cmd}` ({time.perf_counter() - t0:.0f} s).",
        "",
        f"Per deck set-up (the envelope scenario's `[deck]`), {args.fit_runs} run seeds "
        f"(`spawn_seeds({args.fit_seed})`) replayed over the first {args.window:g} s after the engage: the "
        f"deck of the run's seed, its motion-capture sensor and the deck EKF fed from "
        f"`-mission.observe_time` on, exactly as a landing runs them "
        "(`rvhmpc.experiments.prediction`). At every control step k the reference r(k + j | k) built from "
        "the EKF's prediction is compared with the reference of the true deck r_true(k + j); the bound is "
        f"the {100 * args.coverage:g} % quantile of |error| per j and component over "
        f"{args.fit_runs} x {int(round(args.window / dt))} steps. Held out: the share of "
        f"{args.test_runs} other seeds' errors (`spawn_seeds({args.test_seed})`) inside the bound, "
        "pooled over j (mean) and at the worst j (min). Consecutive steps' errors are correlated, "
        "so the held-out share scatters by more than a binomial count of the samples would say.",
        "",
        "The touchdown bound of every landing's guarantee adds the largest entry over j (column max) to "
        "E's projection, per component (`rvhmpc.mission.guarantee.touchdown_bound`; the packaged copy "
        "of `prediction_error.json`).",
        "",
        "| deck | component | j = 1 | 5 | 10 | 20 | 30 | max over j | held out: mean | held out: min |",
        "|---|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        "![bound against j](prediction_error.png)",
        "",
    ]
    (out / "report.md").write_text("\n".join(text))
    log.info("wrote %s", out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
