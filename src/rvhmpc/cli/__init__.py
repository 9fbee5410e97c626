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
import logging
import os
import sys

from rvhmpc.cli.camera import _add_camera
from rvhmpc.cli.common import EPILOG, EXIT_BAD_INPUT, EXIT_FAILED, EXIT_NEVER_FEASIBLE, EXIT_OK
from rvhmpc.cli.flight import _add_fly, _add_report, _add_vehicle
from rvhmpc.cli.simulation import _add_bench, _add_config, _add_example, _add_experiment, _add_land
from rvhmpc.cli.tube import _add_tube
from rvhmpc.errors import RvhmpcError

__all__ = [
    "EPILOG",
    "EXIT_BAD_INPUT",
    "EXIT_FAILED",
    "EXIT_NEVER_FEASIBLE",
    "EXIT_OK",
    "build_parser",
    "main",
]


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
    _add_camera(sub)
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
