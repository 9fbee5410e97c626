"""Continuous and discrete LTI models, ZOH, LQR and the decoupled UAV axes of eq. (11)."""

from rvhmpc.models.lti import ContinuousLTI, DiscreteLTI, disturbance_map, dlqr, zoh
from rvhmpc.models.uav import AXES, GRAVITY, INPUT_NAMES, STATE_NAMES, axis_model

__all__ = [
    "AXES",
    "GRAVITY",
    "INPUT_NAMES",
    "STATE_NAMES",
    "ContinuousLTI",
    "DiscreteLTI",
    "axis_model",
    "disturbance_map",
    "dlqr",
    "zoh",
]
