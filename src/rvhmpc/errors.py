"""Exception types of rvhmpc; each message names the offending field and the fix."""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "InfeasibleSetError",
    "OutputPathError",
    "RvhmpcError",
    "TubeCertificateError",
    "TubeFileError",
]


class RvhmpcError(Exception):
    """Base class of every error raised on purpose by rvhmpc."""


class ConfigError(RvhmpcError, ValueError):
    """A configuration field is missing, of the wrong type or out of range."""


class InfeasibleSetError(RvhmpcError, ValueError):
    """A tightened constraint set (X - E or U - K E) is empty."""


class TubeCertificateError(RvhmpcError):
    """A tube failed its robust-positive-invariance certificate."""


class OutputPathError(RvhmpcError, ValueError):
    """An output path cannot be written (a directory where a file is expected, an unwritable parent)."""


#: The fix named by every :class:`TubeFileError`.
TUBE_FILE_FIX = "re-run `rvhmpc tube` (with the config you run) to write a fresh, certified tube file"


class TubeFileError(RvhmpcError, ValueError):
    """A tube file (or tube data) is unreadable, malformed, or disagrees with the running configuration.

    Parameters
    ----------
    problem : str
        What is wrong, e.g. ``"expected finite numbers, got NaN at [3]"``.
    source : str
        The file (or ``"<tube data>"`` for an in-memory mapping).
    axis : str or None
        "x", "y" or "z" when the problem is in one axis.
    field : str or None
        The field inside the axis (``"E.h"``) or at the top level (``"format"``).
    fix : str
        What to do about it.

    Attributes
    ----------
    source, axis, field, problem, fix : as above
    """

    def __init__(
        self,
        problem: str,
        *,
        source: str = "<tube data>",
        axis: str | None = None,
        field: str | None = None,
        fix: str = TUBE_FILE_FIX,
    ) -> None:
        self.problem = problem
        self.source = source
        self.axis = axis
        self.field = field
        self.fix = fix
        where = ".".join(p for p in (f"axes.{axis}" if axis else None, field) if p)
        super().__init__(f"tube file {source!r}: {where + ': ' if where else ''}{problem}; {fix}")

    def __reduce__(self):  # keyword-only arguments: pickle (multiprocessing, xdist) needs them spelled out
        return (_rebuild_tube_file_error, (self.problem, self.source, self.axis, self.field, self.fix))


def _rebuild_tube_file_error(
    problem: str, source: str, axis: str | None, field: str | None, fix: str
) -> TubeFileError:
    return TubeFileError(problem, source=source, axis=axis, field=field, fix=fix)
