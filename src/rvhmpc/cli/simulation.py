"""The simulation subcommands: ``land``, ``experiment``, ``example``, ``bench``, ``config``."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rvhmpc.cli.common import (
    EPILOG,
    EXIT_FAILED,
    EXIT_OK,
    UsageError,
    add_method,
    config_of,
    dn,
    log,
    out_dir,
    out_file,
    override,
)


# ------------------------------------------------------------------------------------------ land
def _add_land(sub) -> None:
    p = sub.add_parser("land", help="run one landing simulation and write its report", epilog=EPILOG)
    p.add_argument("--config", help="TOML config file, read over the packaged default")
    add_method(p)
    p.add_argument("--plant", choices=["rotorpy", "linear"], help="override scenario.plant")
    p.add_argument(
        "--dN", type=dn, default=argparse.SUPPRESS, help="override mpc.dN: an integer >= 0, or 'all'"
    )
    p.add_argument("--seed", type=int, help="override scenario.seed")
    p.add_argument(
        "--tube",
        metavar="TUBE.json",
        help="fly this tube file (its W and gain; re-certified on load) instead of the config's",
    )
    p.add_argument("--out", default="out/land", help="report directory (default: out/land)")
    p.add_argument("--no-figures", action="store_true", help="write only the summary")
    p.set_defaults(func=_cmd_land)


def _progress(every: float = 0.5) -> Callable[[Any, Any], None]:
    """A progress line on a terminal (rewritten in place), periodic log lines otherwise."""
    tty = sys.stderr.isatty()
    last = [-1e9]

    def show(step, vehicle) -> None:
        height = vehicle.position[2] - step.record.deck_position[2]
        text = (
            f"t = {vehicle.t:5.2f} s  {step.phase.value:8s} N* = {step.record.N:2d}  height = {height:5.2f} m"
        )
        if tty:
            sys.stderr.write("\r  " + text + " ")
            sys.stderr.flush()
        elif vehicle.t - last[0] >= every:
            last[0] = vehicle.t
            log.info("%s", text)

    return show


def _cmd_land(args: argparse.Namespace) -> int:
    from rvhmpc.experiments.landing import run_landing
    from rvhmpc.tube import cached_tubes, load_tubes

    out = out_dir(args.out)
    cfg = config_of(args)
    scen, mpc = cfg.scenario, cfg.mpc
    if args.plant:
        scen = override(scen, "--plant", plant=args.plant)
    if args.seed is not None:
        scen = override(scen, "--seed", seed=args.seed)
    if "dN" in vars(args):
        mpc = override(mpc, "--dN", dN=args.dN)
    cfg = dataclasses.replace(cfg, scenario=scen, mpc=mpc)
    t0 = time.perf_counter()
    log.info("tubes: %s", f"{args.tube} (re-certified)" if args.tube else "designed or loaded from the cache")
    tubes = load_tubes(args.tube, cfg) if args.tube else cached_tubes(cfg)
    from rvhmpc.config.method import describe_method

    log.info(
        "landing: plant=%s deck=%s dN=%s solver=%s; %s",
        scen.plant,
        cfg.deck.kind,
        "all" if mpc.dN is None else mpc.dN,
        mpc.solver,
        describe_method(cfg),
    )
    result = run_landing(cfg, tubes, on_step=_progress())
    if sys.stderr.isatty():
        sys.stderr.write("\n")
    out.mkdir(parents=True, exist_ok=True)
    summary = result.summary()
    summary["wall_time_s"] = time.perf_counter() - t0
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    if not args.no_figures and result.steps:
        from rvhmpc.report.landing_report import write_landing_report

        files = write_landing_report(result, out)
        log.info("figures: %s", ", ".join(str(f) for f in files))
    log.info("%s: %s", result.outcome.value, result.message)
    log.info("report written to %s (%.1f s)", out, time.perf_counter() - t0)
    return EXIT_OK if result.success else EXIT_FAILED


# ------------------------------------------------------------------------------------------ experiment
def _add_experiment(sub) -> None:
    from rvhmpc.experiments.paper import experiment_names

    p = sub.add_parser(
        "experiment",
        help="run a paper experiment (or the envelope campaign) and write its report",
        epilog=EPILOG,
    )
    p.add_argument("name", choices=experiment_names(), help="which experiment")
    p.add_argument("--runs", type=int, help="runs per configuration (default: the experiment's, e.g. 1000)")
    p.add_argument("--seed", type=int, help="campaign seed (default: the experiment's; 0 for the paper's)")
    p.add_argument("--workers", type=int, help="worker processes (default: the machine's cores)")
    p.add_argument(
        "--scheduler",
        default="processes",
        help="'processes' (local pool, default), 'dask' (LocalCluster) or a Dask address tcp://HOST:PORT",
    )
    p.add_argument("--config", help="TOML config file (default: the packaged one)")
    add_method(p)
    p.add_argument("--out", help="report directory (default: out/experiment-NAME)")
    p.add_argument("--json", help="also write the result (every run) to this JSON file")
    p.add_argument("--report-only", metavar="DIR", help="re-render the report of DIR from its results.json")
    p.add_argument("--scenarios", help="envelope: comma-separated scenarios to run (default: all)")
    p.add_argument(
        "--steps",
        metavar="STEPS.json",
        help="envelope: write every run's step log here (for `rvhmpc tube --w-from`)",
    )
    p.set_defaults(func=_cmd_experiment)


def _experiment_request(args: argparse.Namespace):
    """The request of ``rvhmpc experiment``, every option checked before any work."""
    from rvhmpc.experiments.envelope import SCENARIOS
    from rvhmpc.experiments.paper import ExperimentRequest
    from rvhmpc.experiments.runner import parse_scheduler

    if args.runs is not None and args.runs < 1:
        raise UsageError(f"--runs: must be >= 1, got {args.runs}")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers: must be >= 1, got {args.workers}")
    if args.seed is not None and args.seed < 0:
        raise UsageError(f"--seed: must be >= 0, got {args.seed}")
    scenarios = None
    if args.name != "envelope" and args.steps is not None:
        raise UsageError("--steps: only the envelope experiment has step logs")
    if args.name not in ("envelope", "ablation") and args.scenarios is not None:
        raise UsageError("--scenarios: only the envelope and ablation experiments have scenarios")
    if args.scenarios is not None:
        scenarios = tuple(n.strip() for n in args.scenarios.split(",") if n.strip())
        unknown = [n for n in scenarios if n not in SCENARIOS]
        if unknown or not scenarios:
            raise UsageError(
                f"--scenarios: unknown scenario(s) {unknown or [args.scenarios]}; choose among "
                f"{', '.join(SCENARIOS)}"
            )
    steps = None if args.steps is None else str(out_file(args.steps, "--steps"))
    if args.json:
        out_file(args.json, "--json")
    return ExperimentRequest(
        config_of(args),
        args.runs,
        args.seed,
        parse_scheduler(args.scheduler),
        args.workers,
        progress=True,
        scenarios=scenarios,
        steps_path=steps,
        method=args.method,
    )


def _cmd_experiment(args: argparse.Namespace) -> int:
    import shutil

    from rvhmpc.experiments.paper import get_experiment
    from rvhmpc.report.experiment_report import load_experiment_result, write_experiment_report

    if args.report_only:
        name, result = load_experiment_result(args.report_only)
        if name != args.name:
            raise UsageError(
                f"--report-only: {args.report_only} holds experiment {name!r}, not {args.name!r}"
            )
        out = Path(args.out or args.report_only)
        files = write_experiment_report(name, result, out, write_data=out != Path(args.report_only))
        log.info("report re-rendered: %s", ", ".join(str(f) for f in files))
        return EXIT_OK
    out = out_dir(args.out or f"out/experiment-{args.name}")
    req = _experiment_request(args)
    result = get_experiment(args.name).run(req)
    files = write_experiment_report(args.name, result, out)
    if args.json:
        shutil.copyfile(out / "results.json", args.json)
    if req.steps_path:
        log.info("step log written to %s", req.steps_path)
    log.info("%s: report written to %s (%s)", args.name, out, ", ".join(f.name for f in files))
    return EXIT_OK


# ------------------------------------------------------------------------------------------ example
def _add_example(sub) -> None:
    p = sub.add_parser("example", help="the paper's examples", epilog=EPILOG)
    p.add_argument("name", choices=["double-integrator"], help="which example")
    p.add_argument("--out", default="out/double-integrator", help="output directory")
    p.add_argument("--seed", type=int, default=0, help="disturbance seed")
    p.set_defaults(func=_cmd_example)


def _cmd_example(args: argparse.Namespace) -> int:
    from rvhmpc.experiments.double_integrator import cost_map, double_integrator_example, simulate_example
    from rvhmpc.report.double_integrator_figures import write_example_report

    out = out_dir(args.out)
    ex = double_integrator_example()
    runs = simulate_example(ex, seed=args.seed)
    maps = {g: cost_map(g) for g in (0.05, 0.5, 5.0)}
    files = write_example_report(ex, runs, maps, out)
    log.info("figures: %s", ", ".join(str(f) for f in files))
    return EXIT_OK


# ------------------------------------------------------------------------------------------ bench
def _add_bench(sub) -> None:
    p = sub.add_parser("bench", help="benchmark the solver layers on a replayed landing", epilog=EPILOG)
    p.add_argument("--json", help="write the rows to this JSON file")
    p.add_argument("--config", help="TOML config file, read over the packaged default")
    p.add_argument("--quick", action="store_true", help="fewer steps (a smoke run)")
    p.set_defaults(func=_cmd_bench)


def _cmd_bench(args: argparse.Namespace) -> int:
    import time

    from rvhmpc.experiments.bench import (
        BenchSettings,
        format_bench,
        record_replay,
        run_bench,
        write_json,
    )
    from rvhmpc.tube import cached_tubes

    t0 = time.perf_counter()
    if args.json:
        out_file(args.json, "--json")  # before any work
    cfg = config_of(args)
    tubes = cached_tubes(cfg)
    replay = record_replay(cfg, tubes, n_landings=1 if args.quick else 3)
    settings = BenchSettings(
        dN_values=(1, "all") if args.quick else BenchSettings().dN_values,
        repeats=3,
        max_slow_steps=10 if args.quick else 40,
    )
    res = run_bench(cfg, tubes, replay, settings, cfg_path=args.config)
    sys.stdout.write(format_bench(res))
    if args.json:
        write_json(res, args.json, time.perf_counter() - t0)
        sys.stdout.write(f"rows written to {args.json}\n")
    return 0


# ------------------------------------------------------------------------------------------ config
def _add_config(sub) -> None:
    p = sub.add_parser(
        "config",
        help="print the packaged default configuration (with its comments), or a resolved one",
        epilog=EPILOG,
    )
    p.add_argument("--config", help="print this file read over the default, every field resolved")
    add_method(p)
    p.set_defaults(func=_cmd_config)


def _cmd_config(args: argparse.Namespace) -> int:
    from rvhmpc.config import default_config_text, dump_config

    resolved = args.config or args.method
    text = dump_config(config_of(args)) if resolved else default_config_text()
    sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return EXIT_OK
