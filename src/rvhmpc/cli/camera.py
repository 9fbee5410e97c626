"""The camera subcommand ``camera calibrate``: an OpenCV calibration file from chessboard images."""

from __future__ import annotations

import argparse
import sys

from rvhmpc.cli.common import EXIT_OK, UsageError, out_file


def _add_camera(sub) -> None:
    p = sub.add_parser("camera", help="the onboard camera (docs/camera.md): calibrate it")
    csub = p.add_subparsers(dest="camera_command", required=True)
    c = csub.add_parser(
        "calibrate",
        help="camera matrix and distortion from chessboard images; writes the file camera.calibration "
        "and rvhmpc fly --calibration read",
        epilog="exit codes: 0 written, 2 bad input (no folder, too few views with the chessboard)",
    )
    c.add_argument("folder", help="folder of chessboard images (png, jpg, bmp, tif) from one camera")
    c.add_argument(
        "--pattern",
        default="9x6",
        metavar="COLSxROWS",
        help="inner corners per row and column (a 10 x 7 squares board: 9x6, the default)",
    )
    c.add_argument("--square", type=float, default=0.025, help="square side [m] (default: %(default)s)")
    c.add_argument(
        "--out", default="camera.yaml", help="calibration file, .yaml/.xml/.json (default: %(default)s)"
    )
    c.set_defaults(func=_cmd_calibrate)


def _pattern(text: str) -> tuple[int, int]:
    cols, _, rows = text.lower().partition("x")
    if not (cols.isdigit() and rows.isdigit() and int(cols) >= 2 and int(rows) >= 2):
        raise UsageError(f"--pattern: {text!r} is not COLSxROWS inner corners (>= 2 each), e.g. 9x6")
    return int(cols), int(rows)


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from rvhmpc.platform.camera.calibrate import calibrate_folder

    pattern = _pattern(args.pattern)
    if not args.square > 0:
        raise UsageError(f"--square: must be > 0 m, got {args.square}")
    out = out_file(args.out, "--out")
    out.parent.mkdir(parents=True, exist_ok=True)
    cal = calibrate_folder(args.folder, pattern, args.square)
    cal.intrinsics.write(out)
    K = cal.intrinsics.K
    sys.stdout.write(
        f"{out}: fx {K[0, 0]:.2f} fy {K[1, 1]:.2f} cx {K[0, 2]:.2f} cy {K[1, 2]:.2f} px, "
        f"distortion {' '.join(f'{d:.4f}' for d in cal.intrinsics.dist)}, rms {cal.rms:.3f} px "
        f"({len(cal.used)} views, {len(cal.skipped)} without the chessboard)\n"
    )
    return EXIT_OK
