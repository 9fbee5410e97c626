"""The design subcommand ``tube``: certified RPI tubes, from the configuration or from logged residuals."""

from __future__ import annotations

import argparse
import dataclasses
import sys

from rvhmpc.cli.common import (
    EPILOG,
    EXIT_OK,
    UsageError,
    config_of,
    out_file,
    override,
)


# ------------------------------------------------------------------------------------------ tube
def _add_tube(sub) -> None:
    p = sub.add_parser("tube", help="design the certified RPI tubes and write them to JSON", epilog=EPILOG)
    p.add_argument("--config", help="TOML config file, read over the packaged default")
    p.add_argument("--out", default="tube.json", help="output JSON file (default: tube.json)")
    p.add_argument(
        "--w-from",
        metavar="STEPS.json",
        help="propose W from the residuals of eq. (11) in a step log (no tube is designed)",
    )
    p.add_argument(
        "--coverage",
        type=float,
        default=0.99,
        help="with --w-from: share of the residual vectors W must hold (default 0.99)",
    )
    p.add_argument(
        "--design",
        action="store_true",
        help="with --w-from: design and certify the tubes of that W, write them to --out",
    )
    p.add_argument(
        "--w-in",
        metavar="TUBE.json",
        help="with --w-from: measure the coverage of this tube file's W instead of the config's",
    )
    p.add_argument("--gain", choices=["lqr", "min-tube"], help="override tube.gain")
    p.add_argument("--input-share", type=float, help="override tube.input_share (with the min-tube gain)")
    p.add_argument(
        "--no-feasibility",
        action="store_true",
        help="skip the feasible region from hover (Sec. V-B) in the guarantee",
    )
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
    out = check_output_path(out_file(args.out, "--out"), "--out") if args.design or not args.w_from else None
    cfg = config_of(args)
    changes = {k: v for k, v in (("gain", args.gain), ("input_share", args.input_share)) if v is not None}
    cfg = dataclasses.replace(cfg, tube=override(cfg.tube, "--gain / --input-share", **changes))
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
