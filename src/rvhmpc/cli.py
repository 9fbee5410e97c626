"""The ``rvhmpc`` command: thin wrappers around the library (the only place that parses arguments).

``rvhmpc land``      one landing simulation with its report (the main job)
``rvhmpc tube``      design the three certified tubes and write them to a JSON file
``rvhmpc example``   the paper's double-integrator example (Fig. 2 and Fig. 3)
``rvhmpc bench``     solver benchmark on a replayed landing
``rvhmpc experiment`` the paper's experiments (Tables II and IV, Fig. 3, Sec. V-B, the hardware case,
                     the envelope)
``rvhmpc config``    print the default configuration, or a resolved one
``rvhmpc fly``       land a PX4 vehicle through the MAVLink offboard bridge
``rvhmpc vehicle``   the loopback PX4 stand-in (simulated X500 and deck) for ``rvhmpc fly``
``rvhmpc report``    Figs. 7-9 and the summary of a flight, from its flight log

Exit codes: 0 success (``land``: landed), 1 landing failed, 2 bad input (one line naming the option or
config field and the fix, no traceback), 3 the landing never became feasible.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rvhmpc.errors import RvhmpcError

__all__ = ["EXIT_BAD_INPUT", "EXIT_FAILED", "EXIT_NEVER_FEASIBLE", "EXIT_OK", "build_parser", "main"]

log = logging.getLogger("rvhmpc")

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_NEVER_FEASIBLE = 0, 1, 2, 3

EPILOG = """exit codes: 0 success (land: landed), 1 landing failed, 2 bad input (the message names the
option or config field and the fix), 3 the landing never became feasible"""


class UsageError(RvhmpcError):
    """A command-line option is wrong (exit 2)."""


# ------------------------------------------------------------------------------------------ helpers
def _dn(text: str) -> int | None:
    """``--dN``: an integer >= 0, or "all" (every horizon)."""
    if text.strip().lower() == "all":
        return None
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0 or 'all', got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0 or 'all', got {value}")
    return value


def _out_dir(path: str, option: str = "--out") -> Path:
    """An output directory: refused before any work when it exists as something else."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{option}: {str(p)!r} exists and is not a directory; give a directory path")
    return p


def _out_file(path: str, option: str) -> Path:
    """An output file: refused before any work when it is a directory or its folder cannot be made."""
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"{option}: {str(p)!r} is a directory; give a file path")
    parent = p.parent
    if parent.exists() and not parent.is_dir():
        raise UsageError(f"{option}: {str(parent)!r} is not a directory")
    return p


def _override(section, option: str, **values):
    """``dataclasses.replace`` of a config section for a command-line option; errors name the option."""
    from rvhmpc.errors import ConfigError

    try:
        return dataclasses.replace(section, **values)
    except ConfigError as exc:
        raise UsageError(f"{option}: {exc}") from None


def _config(args: argparse.Namespace):
    from rvhmpc.config import load_config

    return load_config(getattr(args, "config", None), method=getattr(args, "method", None))


def _add_method(p) -> None:
    from rvhmpc.config.method import METHODS

    p.add_argument("--method", choices=METHODS, default=None,
                   help="'paper': the paper's problem and reference (every departure of ours off, "
                        "docs/parameters.md); 'rvhmpc': the packaged default. --config is read over it")


# ------------------------------------------------------------------------------------------ land
def _add_land(sub) -> None:
    p = sub.add_parser("land", help="run one landing simulation and write its report", epilog=EPILOG)
    p.add_argument("--config", help="TOML config file, read over the packaged default")
    _add_method(p)
    p.add_argument("--plant", choices=["rotorpy", "linear"], help="override scenario.plant")
    p.add_argument("--dN", type=_dn, default=argparse.SUPPRESS,
                   help="override mpc.dN: an integer >= 0, or 'all'")
    p.add_argument("--seed", type=int, help="override scenario.seed")
    p.add_argument("--tube", metavar="TUBE.json",
                   help="fly this tube file (its W and gain; re-certified on load) instead of the config's")
    p.add_argument("--out", default="out/land", help="report directory (default: out/land)")
    p.add_argument("--no-figures", action="store_true", help="write only the summary")
    p.set_defaults(func=_cmd_land)


def _progress(every: float = 0.5) -> Callable[[Any, Any], None]:
    """A progress line on a terminal (rewritten in place), periodic log lines otherwise."""
    tty = sys.stderr.isatty()
    last = [-1e9]

    def show(step, vehicle) -> None:
        height = vehicle.position[2] - step.record.deck_position[2]
        text = (f"t = {vehicle.t:5.2f} s  {step.phase.value:8s} N* = {step.record.N:2d}  "
                f"height = {height:5.2f} m")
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

    out = _out_dir(args.out)
    cfg = _config(args)
    scen, mpc = cfg.scenario, cfg.mpc
    if args.plant:
        scen = _override(scen, "--plant", plant=args.plant)
    if args.seed is not None:
        scen = _override(scen, "--seed", seed=args.seed)
    if "dN" in vars(args):
        mpc = _override(mpc, "--dN", dN=args.dN)
    cfg = dataclasses.replace(cfg, scenario=scen, mpc=mpc)
    t0 = time.perf_counter()
    log.info("tubes: %s", f"{args.tube} (re-certified)" if args.tube else "designed or loaded from the cache")
    tubes = load_tubes(args.tube, cfg) if args.tube else cached_tubes(cfg)
    from rvhmpc.config.method import describe_method

    log.info("landing: plant=%s deck=%s dN=%s solver=%s; %s", scen.plant, cfg.deck.kind,
             "all" if mpc.dN is None else mpc.dN, mpc.solver, describe_method(cfg))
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
    p.add_argument("--scheduler", default="processes",
                   help="'processes' (local pool, default), 'dask' (LocalCluster) or a Dask address tcp://HOST:PORT")
    p.add_argument("--config", help="TOML config file (default: the packaged one)")
    _add_method(p)
    p.add_argument("--out", help="report directory (default: out/experiment-NAME)")
    p.add_argument("--json", help="also write the result (every run) to this JSON file")
    p.add_argument("--report-only", metavar="DIR", help="re-render the report of DIR from its results.json")
    p.add_argument("--scenarios", help="envelope: comma-separated scenarios to run (default: all)")
    p.add_argument("--steps", metavar="STEPS.json",
                   help="envelope: write every run's step log here (for `rvhmpc tube --w-from`)")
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
    if args.name != "envelope" and (args.scenarios is not None or args.steps is not None):
        option = "--scenarios" if args.scenarios is not None else "--steps"
        raise UsageError(f"{option}: only the envelope experiment has scenarios and step logs")
    if args.scenarios is not None:
        scenarios = tuple(n.strip() for n in args.scenarios.split(",") if n.strip())
        unknown = [n for n in scenarios if n not in SCENARIOS]
        if unknown or not scenarios:
            raise UsageError(f"--scenarios: unknown scenario(s) {unknown or [args.scenarios]}; choose among "
                             f"{', '.join(SCENARIOS)}")
    steps = None if args.steps is None else str(_out_file(args.steps, "--steps"))
    if args.json:
        _out_file(args.json, "--json")
    return ExperimentRequest(_config(args), args.runs, args.seed, parse_scheduler(args.scheduler),
                             args.workers, progress=True, scenarios=scenarios, steps_path=steps)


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
    out = _out_dir(args.out or f"out/experiment-{args.name}")
    req = _experiment_request(args)
    result = get_experiment(args.name).run(req)
    files = write_experiment_report(args.name, result, out)
    if args.json:
        shutil.copyfile(out / "results.json", args.json)
    if req.steps_path:
        log.info("step log written to %s", req.steps_path)
    log.info("%s: report written to %s (%s)", args.name, out, ", ".join(f.name for f in files))
    return EXIT_OK


# ------------------------------------------------------------------------------------------ tube
def _add_tube(sub) -> None:
    p = sub.add_parser("tube", help="design the certified RPI tubes and write them to JSON", epilog=EPILOG)
    p.add_argument("--config", help="TOML config file, read over the packaged default")
    p.add_argument("--out", default="tube.json", help="output JSON file (default: tube.json)")
    p.add_argument("--w-from", metavar="STEPS.json",
                   help="propose W from the residuals of eq. (11) in a step log (no tube is designed)")
    p.add_argument("--coverage", type=float, default=0.99,
                   help="with --w-from: share of the residual vectors W must hold (default 0.99)")
    p.add_argument("--design", action="store_true",
                   help="with --w-from: design and certify the tubes of that W, write them to --out")
    p.add_argument("--w-in", metavar="TUBE.json",
                   help="with --w-from: measure the coverage of this tube file's W instead of the config's")
    p.add_argument("--gain", choices=["lqr", "min-tube"], help="override tube.gain")
    p.add_argument("--input-share", type=float, help="override tube.input_share (with the min-tube gain)")
    p.add_argument("--no-feasibility", action="store_true",
                   help="skip the feasible region from hover (Sec. V-B) in the guarantee")
    p.set_defaults(func=_cmd_tube)


def _cmd_tube(args: argparse.Namespace) -> int:
    from rvhmpc.experiments.wdata import design_from_data, load_step_log, propose_w
    from rvhmpc.report.tube_report import tube_design_report
    from rvhmpc.report.w_report import format_w_proposal
    from rvhmpc.tube import check_output_path, design_tubes, load_tubes, save_tubes

    if args.design and not args.w_from:
        raise UsageError("--design: designs the tubes of a W from data; give --w-from STEPS.json")
    if not 0.0 < args.coverage <= 1.0:
        raise UsageError(f"--coverage: must be in (0, 1], got {args.coverage}")
    out = check_output_path(_out_file(args.out, "--out"), "--out") if args.design or not args.w_from else None
    cfg = _config(args)
    changes = {k: v for k, v in (("gain", args.gain), ("input_share", args.input_share)) if v is not None}
    cfg = dataclasses.replace(cfg, tube=_override(cfg.tube, "--gain / --input-share", **changes))
    if args.w_from:
        w_in = {a: t.W.w_max for a, t in load_tubes(args.w_in, cfg).items()} if args.w_in else None
        proposals, inside, inside_each = propose_w(cfg, load_step_log(args.w_from), args.coverage, w_in)
        sys.stdout.write(format_w_proposal(cfg, proposals, inside, inside_each))
        if not args.design:
            return EXIT_OK
        sys.stdout.write("\n# tubes of the proposed W\n")
    tubes = design_from_data(cfg, proposals) if args.w_from else design_tubes(cfg)
    sys.stdout.write(tube_design_report(cfg, tubes, feasibility=not args.no_feasibility))
    sys.stdout.write(f"tubes written to {save_tubes(tubes, cfg, out)}\n")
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

    out = _out_dir(args.out)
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
        _out_file(args.json, "--json")  # before any work
    cfg = _config(args)
    tubes = cached_tubes(cfg)
    replay = record_replay(cfg, tubes, n_landings=1 if args.quick else 3)
    settings = BenchSettings(dN_values=(1, "all") if args.quick else BenchSettings().dN_values,
                             repeats=3, max_slow_steps=10 if args.quick else 40)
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
    _add_method(p)
    p.set_defaults(func=_cmd_config)


def _cmd_config(args: argparse.Namespace) -> int:
    from rvhmpc.config import default_config_text, dump_config

    resolved = args.config or args.method
    text = dump_config(_config(args)) if resolved else default_config_text()
    sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return EXIT_OK


# ------------------------------------------------------------------------------------------ fly
def _add_fly(sub) -> None:
    p = sub.add_parser(
        "fly",
        help="land a PX4 vehicle through the MAVLink offboard bridge (docs/flying.md)",
        epilog="exit codes: 0 landed, 1 anything else (aborted, out of tolerance), 2 bad input",
    )
    p.add_argument("--connect", required=True,
                   help="MAVLink URL of the vehicle: udpout:127.0.0.1:14580, udpin:127.0.0.1:14540, "
                        "serial:/dev/ttyAMA0:921600")
    p.add_argument("--deck", default="mavlink:2",
                   help="deck pose source: mavlink:SYSID (on the vehicle link), mavlink:SYSID@URL or "
                        "udp-json:HOST:PORT (default: mavlink:2)")
    p.add_argument("--config", help="TOML config file ([bridge], [supervisor], ...), read over the default")
    _add_method(p)
    p.add_argument("--arm", action="store_true", help="arm the vehicle (in OFFBOARD) if it is disarmed")
    p.add_argument("--log", help="flight log file (JSON lines, docs/flight-log.md)")
    p.add_argument("--lockstep", action="store_true", help="step with the loopback stand-in's clock")
    p.set_defaults(func=_cmd_fly)


def _cmd_fly(args: argparse.Namespace) -> int:
    from rvhmpc.bridge.runner import run_fly

    if args.log:
        _out_file(args.log, "--log")
    result = run_fly(_config(args), args.connect, args.deck, arm=args.arm, log_path=args.log,
                     lockstep=args.lockstep)
    sys.stdout.write(f"{result.outcome.value}: {result.message}\n")
    return result.exit_code


def _add_vehicle(sub) -> None:
    p = sub.add_parser("vehicle", help="loopback PX4 stand-in: the simulated X500 and deck speaking MAVLink",
                       epilog="exit codes: 0 a bridge flew it, 1 no bridge connected, 2 bad input")
    p.add_argument("--listen", default="udpin:127.0.0.1:14580", help="MAVLink URL (default: %(default)s)")
    p.add_argument("--deck", default="mocap",
                   help="deck pose output: mocap (ATT_POS_MOCAP), landing-target or udp-json:HOST:PORT "
                        "(default: mocap)")
    p.add_argument("--config", help="TOML config file ([standin], [deck], ...), read over the default")
    p.add_argument("--lockstep", action="store_true", help="advance when the bridge has answered each tick")
    p.add_argument("--fault", action="append", default=[], metavar="KIND@T[+D]",
                   help="simulate a fault T s after OFFBOARD for D s: state-stop, deck-stop, deck-nan, "
                        "link-drop or state-jump")
    p.add_argument("--duration", type=float, help="override standin.duration [s, simulated]")
    p.add_argument("--result", help="write the outcome (touchdown, modes, setpoints) to this JSON file")
    p.set_defaults(func=_cmd_vehicle)


def _cmd_vehicle(args: argparse.Namespace) -> int:
    from rvhmpc.bridge.runner import run_vehicle
    from rvhmpc.bridge.standin_setup import parse_fault

    if args.result:
        _out_file(args.result, "--result")
    cfg = _config(args)
    if args.duration is not None:
        cfg = dataclasses.replace(cfg, standin=_override(cfg.standin, "--duration", duration=args.duration))
    faults = [parse_fault(f) for f in args.fault]
    result = run_vehicle(cfg, args.listen, args.deck, lockstep=args.lockstep, faults=faults,
                         result_path=args.result)
    sys.stdout.write(f"{result['outcome']}\n")
    return EXIT_OK if result["outcome"] != "no-bridge" else EXIT_FAILED


# ------------------------------------------------------------------------------------------ report
def _add_report(sub) -> None:
    p = sub.add_parser("report", help="Figs. 7-9 and the summary of a flight, from its flight log",
                       epilog=EPILOG)
    p.add_argument("log", help="flight log (rvhmpc fly --log)")
    p.add_argument("--out", default="out/flight", help="report directory (default: %(default)s)")
    p.set_defaults(func=_cmd_report)


def _cmd_report(args: argparse.Namespace) -> int:
    from rvhmpc.bridge.replay import read_landing_result
    from rvhmpc.report.landing_report import write_landing_report

    out = _out_dir(args.out)
    result = read_landing_result(args.log)
    files = write_landing_report(result, out)
    sys.stdout.write("".join(f"{f}\n" for f in files))
    return EXIT_OK


# ------------------------------------------------------------------------------------------ main
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rvhmpc", description=__doc__.splitlines()[0], epilog=EPILOG)
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_land(sub)
    _add_tube(sub)
    _add_example(sub)
    _add_bench(sub)
    _add_experiment(sub)
    _add_config(sub)
    _add_fly(sub)
    _add_vehicle(sub)
    _add_report(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``rvhmpc`` command; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2), already printed
        return int(exc.code or 0)
    os.environ.setdefault("MPLBACKEND", "Agg")  # the commands write figures to files, never to a screen
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO, format="%(levelname)s %(name)s: %(message)s"
    )
    logging.getLogger("matplotlib").setLevel(logging.WARNING)
    try:
        return int(args.func(args) or 0)
    except RvhmpcError as exc:
        sys.stderr.write(f"rvhmpc {args.command}: error: {exc}\n")
        return EXIT_BAD_INPUT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
