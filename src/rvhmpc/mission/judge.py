"""The judge of a landing: how a run ended (:class:`~rvhmpc.mission.LandingOutcome`) and the words for it.

The one place where a touchdown is classified and where the touchdown, never-feasible, timeout and abort
messages are written, for a simulation (:class:`~rvhmpc.mission.session.LandingSession` under
:func:`rvhmpc.experiments.simulate`) and a flight (:mod:`rvhmpc.bridge.fly`) alike:

* a touchdown (:class:`~rvhmpc.mission.touchdown.TouchdownReport`) is ``MISSED_DECK`` when a foot struck
  the deck's edge, ``TOUCHDOWN_OUT_OF_TOLERANCE`` when a ``[touchdown]`` criterion fails, else ``LANDED``;
* no touchdown within the schedule's ``t_max`` of the engage is ``NEVER_FEASIBLE`` when the pilot never
  committed (no horizon ever reached the deck), else ``TIMEOUT``;
* a flight stopped before a touchdown (the supervisor, the operator, a PX4 failsafe) is ``ABORTED``.

A :class:`Judgement` carries the outcome, the failed criteria (or the message, when there is no touchdown)
and the message; :func:`landing_result` turns it, with the pilot's log, into the
:class:`~rvhmpc.mission.LandingResult`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rvhmpc.config import MPCConfig, TouchdownConfig
from rvhmpc.mission.records import LandingOutcome, LandingResult, StepRecord
from rvhmpc.mission.touchdown import TouchdownReport

__all__ = [
    "Judgement",
    "aborted",
    "flight_log_outcome",
    "judge_no_touchdown",
    "judge_touchdown",
    "landing_result",
    "touchdown_message",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Judgement:
    """How a landing ended, in words.

    Attributes
    ----------
    outcome : LandingOutcome
    reasons : tuple of str
        The failed ``[touchdown]`` criteria of a touchdown (``off_deck`` for a miss); without a touchdown,
        the message.
    message : str
    touchdown : TouchdownReport or None
    """

    outcome: LandingOutcome
    reasons: tuple[str, ...]
    message: str
    touchdown: TouchdownReport | None = None

    @property
    def success(self) -> bool:
        """Landed within every tolerance."""
        return self.outcome is LandingOutcome.LANDED


def touchdown_message(td: TouchdownReport, how: str | None = None) -> str:
    """The words of a touchdown: where, when, and its figures (``how``: what detected it, if told)."""
    where = "on the deck" if td.on_deck else "ON THE DECK'S EDGE (a miss)"
    if how:
        where += f" ({how})"
    return (
        f"touchdown {where} at t = {td.time:.2f} s: position error {td.position_error:.3f} m, normal speed "
        f"{td.normal_speed:.2f} m/s, tangential {td.tangential_speed:.2f} m/s, attitude error "
        f"{math.degrees(td.attitude_error):.1f} deg"
    )


def judge_touchdown(td: TouchdownReport, tol: TouchdownConfig, how: str | None = None) -> Judgement:
    """The outcome of a touchdown against the criteria ``tol`` (``cfg.touchdown``)."""
    reasons = tuple(r.value for r in td.reasons(tol))
    if not td.on_deck:
        outcome = LandingOutcome.MISSED_DECK
    elif reasons:
        outcome = LandingOutcome.TOUCHDOWN_OUT_OF_TOLERANCE
    else:
        outcome = LandingOutcome.LANDED
    return Judgement(outcome, reasons, touchdown_message(td, how), td)


def judge_no_touchdown(
    committed: bool, t_max: float, mpc: MPCConfig, records: Sequence[StepRecord] = ()
) -> Judgement:
    """No touchdown within ``t_max`` [s] of the engage: never feasible (never committed) or a timeout.

    Parameters
    ----------
    committed : bool
        The pilot committed to a landing at least once.
    t_max : float  [s]
        The schedule's limit (:attr:`~rvhmpc.mission.schedule.Schedule.t_max`).
    mpc : MPCConfig
        For the horizon bound in the never-feasible message.
    records : sequence of StepRecord
        The pilot's log: the last approach state goes in the never-feasible message.
    """
    if committed:
        msg = f"no touchdown within t_max = {t_max} s"
        return Judgement(LandingOutcome.TIMEOUT, (msg,), msg)
    last = next((r for r in reversed(records) if r.phase == "approach"), None)
    where = (
        ""
        if last is None
        else (
            f"; the last approach state was {np.round(last.position - last.deck_position, 2).tolist()} m "
            "from the deck"
        )
    )
    msg = (
        f"never feasible: no horizon N <= {mpc.N_max} ({mpc.N_max * mpc.dt:.2f} s) reached the deck "
        f"within the tightened constraints before t_max = {t_max} s{where}. Start closer (Sec. V-B gives "
        "the feasible initial region), raise mpc.N_max or t_max, or check mission.approach_height"
    )
    log.error(msg)
    return Judgement(LandingOutcome.NEVER_FEASIBLE, (msg,), msg)


def aborted(message: str) -> Judgement:
    """A flight stopped before a touchdown (the supervisor, the operator, a PX4 failsafe, a lost link)."""
    return Judgement(LandingOutcome.ABORTED, (message,), message)


#: Abort reasons of flight logs written before the bridge judged its flights (outcome "aborted").
_LEGACY_ABORTS = {"never-feasible": LandingOutcome.NEVER_FEASIBLE, "landing-timeout": LandingOutcome.TIMEOUT}


def flight_log_outcome(outcome: str, abort_reason: str | None = None) -> LandingOutcome:
    """The outcome of a flight log's summary (``outcome``; ``abort_reason``: its ``abort.reason``).

    Older logs wrote a never-feasible or timed-out flight as ``"aborted"`` with that abort reason.
    """
    if outcome == LandingOutcome.ABORTED.value:
        return _LEGACY_ABORTS.get(abort_reason or "", LandingOutcome.ABORTED)
    return LandingOutcome(outcome)


def landing_result(judgement: Judgement, pilot: Any, trajectory: np.ndarray, **flight: Any) -> LandingResult:
    """The :class:`LandingResult` of ``judgement`` with the pilot's log (``pilot``: a
    :class:`~rvhmpc.mission.LandingPilot`); ``flight``: the flight's extra fields (``abort``,
    ``safe_mode_confirmed``, ``timing``)."""
    tubes: Mapping[str, Any] = pilot.tubes
    return LandingResult(
        judgement.outcome,
        judgement.success,
        judgement.touchdown,
        judgement.reasons,
        tuple(pilot.records),
        judgement.message,
        pilot.cfg,
        tubes,
        trajectory=trajectory,
        time_to_commit=pilot.time_to_commit,
        go_arounds=pilot.go_arounds,
        t_engaged=pilot.t_engaged,
        **flight,
    )
