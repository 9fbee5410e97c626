"""What the ``rvhmpc`` subcommands share: exit codes, the usage error, option parsers, the configuration."""

from __future__ import annotations

import argparse
import dataclasses
import logging
from pathlib import Path

from rvhmpc.errors import RvhmpcError

__all__ = [
    "EPILOG",
    "EXIT_BAD_INPUT",
    "EXIT_FAILED",
    "EXIT_NEVER_FEASIBLE",
    "EXIT_OK",
    "UsageError",
    "add_method",
    "config_of",
    "dn",
    "out_dir",
    "out_file",
    "override",
]

log = logging.getLogger("rvhmpc")

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_NEVER_FEASIBLE = 0, 1, 2, 3

EPILOG = """exit codes: 0 success (land: landed), 1 landing failed, 2 bad input (the message names the
option or config field and the fix), 3 the landing never became feasible"""


class UsageError(RvhmpcError):
    """A command-line option is wrong (exit 2)."""


def dn(text: str) -> int | None:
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


def out_dir(path: str, option: str = "--out") -> Path:
    """An output directory: refused before any work when it exists as something else."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{option}: {str(p)!r} exists and is not a directory; give a directory path")
    return p


def out_file(path: str, option: str) -> Path:
    """An output file: refused before any work when it is a directory or its folder cannot be made."""
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"{option}: {str(p)!r} is a directory; give a file path")
    parent = p.parent
    if parent.exists() and not parent.is_dir():
        raise UsageError(f"{option}: {str(parent)!r} is not a directory")
    return p


def override(section, option: str, **values):
    """``dataclasses.replace`` of a config section for a command-line option; errors name the option."""
    from rvhmpc.errors import ConfigError

    try:
        return dataclasses.replace(section, **values)
    except ConfigError as exc:
        raise UsageError(f"{option}: {exc}") from None


def config_of(args: argparse.Namespace):
    from rvhmpc.config import load_config

    return load_config(getattr(args, "config", None), method=getattr(args, "method", None))


def add_method(p) -> None:
    from rvhmpc.config.method import METHODS

    p.add_argument(
        "--method",
        choices=METHODS,
        default=None,
        help="'paper': the paper's problem and reference (every departure of ours off, "
        "docs/parameters.md); 'rvhmpc': the packaged default. --config is read over it",
    )
