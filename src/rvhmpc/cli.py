"""Command-line interface: thin wrappers around the library.

``rvhmpc tube``      design the three certified tubes and write them to a JSON file
``rvhmpc land``      one landing simulation with its report (the main job)
``rvhmpc example``   the paper's double-integrator example (Fig. 2 and Fig. 3)
``rvhmpc bench``     solver benchmark on a replayed landing
``rvhmpc config``    print the default configuration
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
from importlib import resources

from rvhmpc.errors import RvhmpcError

__all__ = ["main"]

log = logging.getLogger("rvhmpc")


def _cmd_tube(args: argparse.Namespace) -> int:
    from rvhmpc.config import load_config
    from rvhmpc.report.tube_report import format_tube_report
    from rvhmpc.tube import design_tubes, save_tubes

    cfg = load_config(args.config)
    tubes = design_tubes(cfg)
    sys.stdout.write(format_tube_report(tubes))
    path = save_tubes(tubes, cfg, args.out)
    sys.stdout.write(f"tubes written to {path}\n")
    return 0


def _cmd_config(args: argparse.Namespace) -> int:
    sys.stdout.write(resources.files("rvhmpc").joinpath("data/default.toml").read_text())
    return 0


def _add_land(sub) -> None:
    p = sub.add_parser("land", help="run one landing simulation and write its report")
    p.add_argument("--config", help="TOML config file (default: the packaged one)")
    p.add_argument("--plant", choices=["rotorpy", "linear"], help="override scenario.plant")
    p.add_argument("--dN", help="override mpc.dN (an integer, or 'all')")
    p.add_argument("--seed", type=int, help="override scenario.seed")
    p.add_argument("--out", default="out/land", help="report directory (default: out/land)")
    p.add_argument("--no-figures", action="store_true", help="write only the summary")
    p.set_defaults(func=_cmd_land)


def _cmd_land(args: argparse.Namespace) -> int:
    from rvhmpc.experiments.landing import run_landing_cli

    return run_landing_cli(args)


def _cmd_example(args: argparse.Namespace) -> int:
    from rvhmpc.experiments.double_integrator import run_example_cli

    return run_example_cli(args)


def _cmd_bench(args: argparse.Namespace) -> int:
    import time

    from rvhmpc.config import load_config
    from rvhmpc.experiments.bench import (
        BenchSettings,
        check_output_path,
        format_bench,
        record_replay,
        run_bench,
        write_json,
    )
    from rvhmpc.tube import cached_tubes

    t0 = time.perf_counter()
    check_output_path(args.json)  # before any work
    cfg = load_config(args.config)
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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rvhmpc", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("tube", help="design the certified RPI tubes and write them to JSON")
    p.add_argument("--config", help="TOML config file (default: the packaged one)")
    p.add_argument("--out", default="tube.json", help="output JSON file (default: tube.json)")
    p.set_defaults(func=_cmd_tube)

    _add_land(sub)

    p = sub.add_parser("example", help="the paper's examples")
    p.add_argument("name", choices=["double-integrator"], help="which example")
    p.add_argument("--out", default="out/double-integrator", help="output directory")
    p.add_argument("--seed", type=int, default=0, help="disturbance seed")
    p.set_defaults(func=_cmd_example)

    p = sub.add_parser("bench", help="benchmark the solver layers on a replayed landing")
    p.add_argument("--json", help="write the rows to this JSON file")
    p.add_argument("--config", help="TOML config file (default: the packaged one)")
    p.add_argument("--quick", action="store_true", help="fewer steps (a smoke run)")
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("config", help="print the default configuration (TOML)")
    p.add_argument("--dump", action="store_true", help="(default) print the packaged config")
    p.set_defaults(func=_cmd_config)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``rvhmpc`` command."""
    args = build_parser().parse_args(argv)
    os.environ.setdefault("MPLBACKEND", "Agg")  # the commands write figures to files, never to a screen
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO, format="%(levelname)s %(name)s: %(message)s"
    )
    logging.getLogger("matplotlib").setLevel(logging.WARNING)
    try:
        return int(args.func(args) or 0)
    except (RvhmpcError, ValueError, FileNotFoundError) as exc:
        sys.stderr.write(f"rvhmpc {args.command}: error: {exc}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
