"""The landing mission: the pilot (deck estimate -> reference -> controller, phases, step log) and the
records a landing leaves (:class:`StepRecord`, :class:`LandingResult`)."""

from rvhmpc.mission.pilot import LandingPilot, Phase, PilotStep
from rvhmpc.mission.records import LandingOutcome, LandingResult, StepRecord

__all__ = ["LandingOutcome", "LandingPilot", "LandingResult", "Phase", "PilotStep", "StepRecord"]
