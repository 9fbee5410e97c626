"""The flight log: one JSON object per line (a header, one line per control step, events, a summary).

The format is documented in ``docs/flight-log.md``. Lines are written and flushed one by one, so a log
cut short (a killed process, a power loss) is readable up to its last complete line. JSON has no NaN:
non-finite numbers are written as the strings ``"NaN"``, ``"Infinity"`` and ``"-Infinity"`` and read
back as floats by :func:`read_flight_log`, so the log stays strict JSON (``jq`` reads it) and keeps the
NaN that made the supervisor abort.
"""

from __future__ import annotations

import enum
import json
import logging
import math
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = ["FORMAT", "VERSION", "FlightLog", "FlightLogWriter", "read_flight_log"]

logger = logging.getLogger(__name__)

FORMAT = "rvhmpc-flight-log"
"""Value of the header's ``format`` field."""
VERSION = 1
"""Value of the header's ``version`` field; a reader refuses a newer version."""

_NONFINITE = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}


def _plain(obj: Any) -> Any:
    """Recursively turn numpy values, enums, tuples and non-finite floats into strict-JSON data."""
    if isinstance(obj, dict):
        return {str(k.value if isinstance(k, enum.Enum) else k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, enum.Enum):
        return _plain(obj.value)
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        if math.isfinite(f):
            return f
        return "NaN" if math.isnan(f) else ("Infinity" if f > 0 else "-Infinity")
    if obj is None or isinstance(obj, str):
        return obj
    raise TypeError(f"flight log: cannot write a {type(obj).__name__}")


def _restore(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _restore(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_restore(v) for v in obj]
    if isinstance(obj, str) and obj in _NONFINITE:
        return _NONFINITE[obj]
    return obj


class FlightLogWriter:
    """Writes a flight log line by line.

    Parameters
    ----------
    path : str or Path or None
        Output file (parents created); None keeps the lines in memory only (:attr:`lines`).
    header : dict
        Fields of the header line (``type``, ``format``, ``version`` and ``created`` are added).
    """

    def __init__(self, path: str | Path | None, header: dict[str, Any]) -> None:
        self.path = None if path is None else Path(path)
        self.lines: list[dict[str, Any]] = []
        self._fh: IO[str] | None = None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = self.path.open("w", encoding="utf-8")
        created = datetime.now(timezone.utc).isoformat(timespec="seconds")
        self._write({"type": "header", "format": FORMAT, "version": VERSION, "created": created, **header})

    def _write(self, line: dict[str, Any]) -> None:
        plain = _plain(line)
        self.lines.append(plain)
        if self._fh is not None:
            self._fh.write(json.dumps(plain, allow_nan=False, separators=(",", ":")) + "\n")
            self._fh.flush()

    def step(self, record: dict[str, Any]) -> None:
        """One control step (fields in docs/flight-log.md)."""
        self._write({"type": "step", **record})

    def event(self, t: float, kind: str, message: str, **data: Any) -> None:
        """Something that happened at time ``t`` [s]: a mode change, an ACK, an abort, a touchdown, ..."""
        self._write({"type": "event", "t": t, "kind": kind, "message": message, "data": data})
        logger.info("t=%.2f s %s: %s", t, kind, message)

    def summary(self, data: dict[str, Any]) -> None:
        """The last line: how the flight ended and the timing statistics."""
        self._write({"type": "summary", **data})

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class FlightLog:
    """A flight log read back.

    Attributes
    ----------
    header : dict
    steps : tuple of dict
        The step lines, in order (without their ``type``).
    events : tuple of dict
    summary : dict or None
        None when the flight did not end cleanly (the process was killed).
    truncated : bool
        The last line was incomplete and was skipped.
    """

    header: dict[str, Any]
    steps: tuple[dict[str, Any], ...]
    events: tuple[dict[str, Any], ...]
    summary: dict[str, Any] | None
    truncated: bool = False

    def pilot_records(self) -> list[dict[str, Any]]:
        """The pilot's step records (the core of each step, see docs/flight-log.md), where present."""
        return [s["pilot"] for s in self.steps if s.get("pilot") is not None]

    def events_of(self, kind: str) -> list[dict[str, Any]]:
        """The events of one ``kind``."""
        return [e for e in self.events if e.get("kind") == kind]


def read_flight_log(path: str | Path) -> FlightLog:
    """Read a flight log written by :class:`FlightLogWriter`.

    Raises
    ------
    ValueError
        Not a flight log (no header, wrong format or a newer version), or a corrupt line before the last.
    """
    p = Path(path)
    lines = p.read_text(encoding="utf-8").splitlines()
    parsed: list[dict[str, Any]] = []
    truncated = False
    for i, text in enumerate(lines):
        if not text.strip():
            continue
        try:
            parsed.append(_restore(json.loads(text)))
        except json.JSONDecodeError:
            if i == len(lines) - 1:
                truncated = True
                logger.warning("%s: last line incomplete (the writer was interrupted); skipped", p)
                continue
            raise ValueError(f"{p}: line {i + 1} is not JSON") from None
    if not parsed or parsed[0].get("type") != "header" or parsed[0].get("format") != FORMAT:
        raise ValueError(f"{p}: not an rvhmpc flight log (no '{FORMAT}' header line)")
    if int(parsed[0].get("version", 0)) > VERSION:
        raise ValueError(
            f"{p}: flight log version {parsed[0]['version']} is newer than this reader ({VERSION})"
        )
    body = [
        {k: v for k, v in line.items() if k != "type"} | {"_type": line.get("type")} for line in parsed[1:]
    ]
    steps = tuple(_strip(b) for b in body if b["_type"] == "step")
    events = tuple(_strip(b) for b in body if b["_type"] == "event")
    summaries = [_strip(b) for b in body if b["_type"] == "summary"]
    return FlightLog(parsed[0], steps, events, summaries[-1] if summaries else None, truncated)


def _strip(d: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if k != "_type"}
