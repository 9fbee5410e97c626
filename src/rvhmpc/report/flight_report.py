"""Figs. 7-9 and the summary of a flight, from its flight log (``rvhmpc report LOG --out DIR``).

An adapter onto :func:`rvhmpc.report.landing_report.write_landing_report`: the landing steps of the log
(the pilot's records with an MPC step, docs/flight-log.md) become the report's step records, times are
counted from the first landing step (as in ``rvhmpc land``), the deck is the bridge's estimate (a flight
has no true deck motion) and the touchdown figures are the bridge's own. To be replaced by the report
entry point that takes step records directly.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from rvhmpc.bridge.flightlog import FlightLog, read_flight_log
from rvhmpc.config import Config, load_config, parse_config

__all__ = ["FlightReportView", "write_flight_report"]

logger = logging.getLogger(__name__)


def _config(header: dict[str, Any]) -> Config:
    """The config the flight ran with (``None`` of the optional fields spelled as their TOML keywords)."""
    data = {k: dict(v) for k, v in header.get("config", {}).items()}
    mpc = data.get("mpc", {})
    for name, word in (("dN", "all"), ("deadline_ms", "none")):
        if name in mpc and mpc[name] is None:
            mpc[name] = word
    try:
        return parse_config(data)
    except (ValueError, TypeError) as exc:
        logger.warning("flight log config unreadable (%s): using the packaged default", exc)
        return load_config()


def _step(rec: dict[str, Any], t0: float) -> SimpleNamespace:
    mpc, deck = rec["mpc"], rec["deck"] or {}
    arr = {a: np.asarray(v, float) for a, v in mpc["x"].items()}
    return SimpleNamespace(
        t=rec["t"] - t0,
        x=arr,
        ref={a: np.asarray(v, float) for a, v in mpc["ref"].items()},
        z={a: (None if v is None else np.asarray(v, float)) for a, v in mpc["z"].items()},
        u=np.asarray(rec["command"]["axis_inputs"], float),
        thrust=float(rec["command"]["thrust"]),
        body_rates=np.asarray(rec["command"]["body_rates"], float),
        N=int(mpc["N"]),
        status=mpc["status"],
        candidates=tuple(mpc["candidates"]),
        cost={int(n): (math.inf if c is None else float(c)) for n, c in mpc["cost"].items()},
        solve_time=float(mpc["solve_time"]),
        position=np.asarray(rec["vehicle"]["position"], float),
        euler=np.asarray(rec["vehicle"]["euler"], float),
        deck_position=np.asarray(deck.get("position", [np.nan] * 3), float),
        deck_euler=np.asarray(deck.get("euler", [np.nan] * 3), float),
    )


@dataclasses.dataclass
class FlightReportView:
    """The attributes of a ``LandingResult`` that the landing report reads, built from a flight log."""

    steps: list[SimpleNamespace]
    touchdown: SimpleNamespace | None
    config: Config
    trajectory: np.ndarray
    outcome: str
    message: str
    tubes: dict[str, Any] = dataclasses.field(default_factory=dict)
    _summary: dict[str, Any] = dataclasses.field(default_factory=dict)

    @classmethod
    def from_log(cls, log: FlightLog) -> FlightReportView:
        recs = [r for r in log.pilot_records() if r.get("mpc") is not None]
        t0 = recs[0]["t"] if recs else 0.0
        steps = [_step(r, t0) for r in recs]
        allrec = [r for r in log.pilot_records() if r.get("deck")]
        traj = np.array([[r["t"] - t0, *r["vehicle"]["position"], *r["deck"]["position"]] for r in allrec])
        s = log.summary or {"outcome": "incomplete", "message": "the flight log has no summary (killed?)"}
        td = s.get("touchdown")
        return cls(
            steps,
            None if td is None else SimpleNamespace(time=td["time_s"] - t0),
            _config(log.header),
            traj.reshape(-1, 7),
            s["outcome"],
            s["message"],
            _summary=s,
        )

    def summary(self) -> dict[str, Any]:
        st = np.array([s.solve_time for s in self.steps]) * 1e3
        td = self._summary.get("touchdown")
        return {
            "outcome": self.outcome,
            "success": self.outcome == "landed",
            "reasons": self._summary.get("failed_criteria") or [],
            "message": self.message,
            "plant": "flight (log)",
            "dN": self.config.mpc.dN,
            "solver": self.config.mpc.solver,
            "touchdown": None if td is None else {**td, "time_s": self.touchdown.time},
            "cumulative_cost": float(
                sum(c for c in (s.cost.get(s.N, math.inf) for s in self.steps) if math.isfinite(c))
            ),
            "steps": len(self.steps),
            "horizons": [s.N for s in self.steps],
            "fallback_steps": sum(s.status != "optimal" for s in self.steps),
            "solve_time_ms": {
                "median": float(np.median(st)) if len(st) else None,
                "p99": float(np.percentile(st, 99)) if len(st) else None,
                "max": float(np.max(st)) if len(st) else None,
            },
        }


def write_flight_report(log_path: str | Path, out_dir: str | Path, with_tubes: bool = True) -> list[Path]:
    """Figs. 7, 8, 9 and ``summary.txt`` of the flight in ``log_path`` (files as ``write_landing_report``).

    Parameters
    ----------
    log_path : str or Path
        A flight log (``rvhmpc fly --log``).
    out_dir : str or Path
    with_tubes : bool
        Draw the tube E around the nominal states (tubes from the cache of the flight's config).
    """
    from rvhmpc.report.landing_report import write_landing_report

    view = FlightReportView.from_log(read_flight_log(log_path))
    if with_tubes:
        from rvhmpc.tube import cached_tubes

        view.tubes = cached_tubes(view.config)
    return write_landing_report(view, out_dir)
