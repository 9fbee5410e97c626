"""A flight, read back from its log as a :class:`~rvhmpc.mission.LandingResult` (``rvhmpc report LOG``).

The pilot's step records of the log (:meth:`StepRecord.from_dict` of each step's ``pilot`` field) become
the result's records, with times counted from the engage as in ``rvhmpc land`` (t = 0 when the landing
was enabled; the hold before it at negative times). A flight has no true deck motion: the trajectory
is the control steps' vehicle positions against the pilot's deck estimate, and the touchdown is the
bridge's own estimate (:mod:`rvhmpc.bridge.touchdown`). The configuration is the one the flight ran
with (the log's header), the tubes are designed from it (or read from the cache).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import fields
from pathlib import Path
from typing import Any

from rvhmpc.bridge.flightlog import FlightLog, read_flight_log
from rvhmpc.bridge.touchdown import touchdown_from_dict
from rvhmpc.config import SECTIONS, Config, parse_config
from rvhmpc.config.design import AxisConfig
from rvhmpc.errors import ConfigError
from rvhmpc.mission import LandingOutcome, LandingResult, StepRecord
from rvhmpc.mission.judge import flight_log_outcome
from rvhmpc.mission.records import records_trajectory
from rvhmpc.tube.design import AxisTube

__all__ = ["config_from_log", "landing_result_from_log", "read_landing_result"]


def _toml_table(values: Mapping[str, Any], cls: type) -> dict[str, Any]:
    """A section of ``config_to_dict`` back to its TOML form (None as the field's keyword)."""
    out = {}
    for f in fields(cls):
        if f.name in values:
            v = values[f.name]
            out[f.name] = f.metadata["none"] if v is None and "none" in f.metadata else v
    return out


def config_from_log(log: FlightLog) -> Config:
    """The configuration a flight ran with (the header's ``config``).

    Raises
    ------
    ConfigError
        The header has no configuration, or one this version cannot read (naming the field).
    """
    data = log.header.get("config")
    if not isinstance(data, Mapping) or "axes" not in data:
        raise ConfigError("flight log: the header has no 'config' (not written by rvhmpc fly?)")
    toml = {name: _toml_table(data[name], cls) for name, cls in SECTIONS.items() if name in data}
    toml["axes"] = {a: _toml_table(v, AxisConfig) for a, v in data["axes"].items()}
    try:
        return parse_config(toml)
    except ConfigError as exc:
        raise ConfigError(f"flight log config: {exc}") from None


def _outcome(summary: Mapping[str, Any] | None) -> tuple[LandingOutcome, str]:
    if summary is None:
        return LandingOutcome.ABORTED, "the flight log ends without a summary (the bridge was killed?)"
    reason = (summary.get("abort") or {}).get("reason")
    return flight_log_outcome(summary["outcome"], reason), summary["message"]


def landing_result_from_log(log: FlightLog, tubes: Mapping[str, AxisTube] | None = None) -> LandingResult:
    """The :class:`LandingResult` of a flight log (module docstring).

    Parameters
    ----------
    log : FlightLog
    tubes : mapping, optional
        The flight's tubes; default :func:`rvhmpc.tube.cached_tubes` of its configuration.
    """
    cfg = config_from_log(log)
    if tubes is None:
        from rvhmpc.tube import cached_tubes

        tubes = cached_tubes(cfg)
    summary = log.summary or {}
    t0 = summary.get("t_engaged")
    if t0 is None:
        t0 = next((e["t"] for e in log.events_of("engage")), 0.0)
    records = tuple(
        dataclasses.replace(r, t=r.t - t0)
        for r in (StepRecord.from_dict(s["pilot"]) for s in log.steps if s.get("pilot"))
    )
    traj = records_trajectory(records)
    td = summary.get("touchdown")
    td = None if td is None else dataclasses.replace(touchdown_from_dict(td), time=td["time"] - t0)
    outcome, message = _outcome(log.summary)
    reasons = tuple(summary.get("failed_criteria") or ())
    if outcome is not LandingOutcome.LANDED and not reasons:
        reasons = (message,)
    return LandingResult(
        outcome,
        outcome is LandingOutcome.LANDED,
        td,
        reasons,
        records,
        message,
        cfg,
        tubes,
        trajectory=traj,
        time_to_commit=summary.get("time_to_commit"),
        go_arounds=int(summary.get("go_arounds") or 0),
    )


def read_landing_result(path: str | Path, tubes: Mapping[str, AxisTube] | None = None) -> LandingResult:
    """:func:`landing_result_from_log` of the flight log at ``path``.

    Raises
    ------
    ConfigError
        ``path`` is not a readable flight log (naming it), or its configuration cannot be read.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(
            f"LOG: {str(p)!r} is not a file; give a flight log written by `rvhmpc fly --log FILE`"
        )
    try:
        log = read_flight_log(p)
    except (ValueError, UnicodeDecodeError) as exc:
        raise ConfigError(f"LOG: {exc}") from None
    return landing_result_from_log(log, tubes)
