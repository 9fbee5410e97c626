"""The landing mission: the pilot (deck estimate -> reference -> controller, phases, step log), the landing
itself -- its schedule (:mod:`~rvhmpc.mission.schedule`), the one session loop of simulation and flight and
its ports (:mod:`~rvhmpc.mission.session`), touchdown on the deck (:mod:`~rvhmpc.mission.touchdown`), the
judge of how it ended (:mod:`~rvhmpc.mission.judge`) -- and the records a landing leaves
(:class:`StepRecord`, :class:`LandingResult`)."""

from rvhmpc.mission.pilot import LandingPilot, PilotStep
from rvhmpc.mission.records import LandingOutcome, LandingResult, Phase, PilotEvent, StepRecord

__all__ = [
    "LandingOutcome",
    "LandingPilot",
    "LandingResult",
    "Phase",
    "PilotEvent",
    "PilotStep",
    "StepRecord",
]
