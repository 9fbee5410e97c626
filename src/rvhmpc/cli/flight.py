"""The flight subcommands: ``fly`` (the PX4 bridge), ``vehicle`` (the loopback stand-in), ``report``."""

from __future__ import annotations

import argparse
import dataclasses
import sys

from rvhmpc.cli.common import (
    EPILOG,
    EXIT_FAILED,
    EXIT_OK,
    add_method,
    config_of,
    out_dir,
    out_file,
    override,
)


# ------------------------------------------------------------------------------------------ fly
def _add_fly(sub) -> None:
    p = sub.add_parser(
        "fly",
        help="land a PX4 vehicle through the MAVLink offboard bridge (docs/flying.md)",
        epilog="exit codes: 0 landed, 1 anything else (aborted, out of tolerance), 2 bad input",
    )
    p.add_argument(
        "--connect",
        required=True,
        help="MAVLink URL of the vehicle: udpout:127.0.0.1:14580, udpin:127.0.0.1:14540, "
        "serial:/dev/ttyAMA0:921600",
    )
    p.add_argument(
        "--deck",
        default="mavlink:2",
        help="deck pose source: mavlink:SYSID (on the vehicle link), mavlink:SYSID@URL, "
        "udp-json:HOST:PORT or camera:INDEX|FILE|URL|standin://HOST:PORT (default: mavlink:2)",
    )
    p.add_argument(
        "--calibration",
        metavar="FILE",
        help="camera calibration (OpenCV FileStorage: camera_matrix, distortion_coefficients) for "
        "--deck camera:...; overrides camera.calibration",
    )
    p.add_argument("--config", help="TOML config file ([bridge], [supervisor], ...), read over the default")
    add_method(p)
    p.add_argument("--arm", action="store_true", help="arm the vehicle (in OFFBOARD) if it is disarmed")
    p.add_argument("--log", help="flight log file (JSON lines, docs/flight-log.md)")
    p.add_argument("--lockstep", action="store_true", help="step with the loopback stand-in's clock")
    p.add_argument(
        "--allow-unsafe-params",
        action="store_true",
        help="fly although a PX4 parameter makes the failsafe unsafe (e.g. COM_OF_LOSS_T above "
        "bridge.max_offboard_loss_t); logged as a warning (bridge.allow_unsafe_params)",
    )
    p.set_defaults(func=_cmd_fly)


def _cmd_fly(args: argparse.Namespace) -> int:
    from rvhmpc.bridge.runner import run_fly

    if args.log:
        out_file(args.log, "--log")
    cfg = config_of(args)
    if args.allow_unsafe_params:
        bridge = override(cfg.bridge, "--allow-unsafe-params", allow_unsafe_params=True)
        cfg = dataclasses.replace(cfg, bridge=bridge)
    if args.calibration is not None:
        cfg = dataclasses.replace(
            cfg, camera=override(cfg.camera, "--calibration", calibration=args.calibration)
        )
    result = run_fly(cfg, args.connect, args.deck, arm=args.arm, log_path=args.log, lockstep=args.lockstep)
    sys.stdout.write(f"{result.outcome.value}: {result.message}\n")
    return result.exit_code


def _add_vehicle(sub) -> None:
    p = sub.add_parser(
        "vehicle",
        help="loopback PX4 stand-in: the simulated X500 and deck speaking MAVLink",
        epilog="exit codes: 0 a bridge flew it, 1 no bridge connected, 2 bad input",
    )
    p.add_argument("--listen", default="udpin:127.0.0.1:14580", help="MAVLink URL (default: %(default)s)")
    p.add_argument(
        "--deck",
        default="mocap",
        help="deck pose output: mocap (ATT_POS_MOCAP), landing-target or udp-json:HOST:PORT (default: mocap)",
    )
    p.add_argument("--config", help="TOML config file ([standin], [deck], ...), read over the default")
    p.add_argument("--lockstep", action="store_true", help="advance when the bridge has answered each tick")
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="KIND@T[+D]",
        help="simulate a fault T s after OFFBOARD for D s: state-stop, deck-stop, deck-nan, "
        "link-drop or state-jump",
    )
    p.add_argument("--duration", type=float, help="override standin.duration [s, simulated]")
    p.add_argument(
        "--camera",
        metavar="tcp:HOST:PORT",
        help="serve the frames of the vehicle's camera ([camera]) for rvhmpc fly --deck camera:standin://HOST:PORT",
    )
    p.add_argument("--result", help="write the outcome (touchdown, modes, setpoints) to this JSON file")
    p.set_defaults(func=_cmd_vehicle)


def _cmd_vehicle(args: argparse.Namespace) -> int:
    from rvhmpc.bridge.runner import run_vehicle
    from rvhmpc.bridge.standin_setup import parse_fault

    if args.result:
        out_file(args.result, "--result")
    cfg = config_of(args)
    if args.duration is not None:
        cfg = dataclasses.replace(cfg, standin=override(cfg.standin, "--duration", duration=args.duration))
    faults = [parse_fault(f) for f in args.fault]
    result = run_vehicle(
        cfg,
        args.listen,
        args.deck,
        lockstep=args.lockstep,
        faults=faults,
        result_path=args.result,
        camera=args.camera,
    )
    sys.stdout.write(f"{result['outcome']}\n")
    return EXIT_OK if result["outcome"] != "no-bridge" else EXIT_FAILED


# ------------------------------------------------------------------------------------------ report
def _add_report(sub) -> None:
    p = sub.add_parser(
        "report", help="Figs. 7-9 and the summary of a flight, from its flight log", epilog=EPILOG
    )
    p.add_argument("log", help="flight log (rvhmpc fly --log)")
    p.add_argument("--out", default="out/flight", help="report directory (default: %(default)s)")
    p.set_defaults(func=_cmd_report)


def _cmd_report(args: argparse.Namespace) -> int:
    from rvhmpc.bridge.replay import read_landing_result
    from rvhmpc.report.landing_report import write_landing_report

    out = out_dir(args.out)
    result = read_landing_result(args.log)
    files = write_landing_report(result, out)
    sys.stdout.write("".join(f"{f}\n" for f in files))
    return EXIT_OK
