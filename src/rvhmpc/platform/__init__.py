"""Landing deck: true motion models, the EKF motion predictor and the landing reference.

Data flow: a :class:`DeckMotion` (e.g. :func:`table_iii_deck`) gives the true pose; the plant measures it;
:class:`DeckEKF` filters the measurements and predicts N_max steps ahead; :func:`landing_reference`
turns the predicted :class:`DeckState` sequence into the per-axis references of the MPC.
"""

from rvhmpc.platform.deck import (
    DOF_NAMES,
    MotionBounds,
    MultiSineDeck,
    PeriodicDeck,
    bretschneider_spectrum,
    motion_bounds,
    sample_states,
    sea_state_deck,
    static_deck,
    stewart_pitch_deck,
    table_iii_deck,
)
from rvhmpc.platform.ekf import DeckEKF, EKFConfig, EKFUpdate, UpdateStatus, wrap_angle
from rvhmpc.platform.factory import make_deck
from rvhmpc.platform.reference import (
    LandingReference,
    axis_from_tilt,
    landing_reference,
    normal_rate,
    reference_from_deck,
    tilt_from_axis,
)
from rvhmpc.platform.state import DeckMotion, DeckState, euler_to_matrix

__all__ = [
    "DOF_NAMES",
    "DeckEKF",
    "DeckMotion",
    "DeckState",
    "EKFConfig",
    "EKFUpdate",
    "LandingReference",
    "MotionBounds",
    "MultiSineDeck",
    "PeriodicDeck",
    "UpdateStatus",
    "axis_from_tilt",
    "bretschneider_spectrum",
    "euler_to_matrix",
    "landing_reference",
    "make_deck",
    "motion_bounds",
    "normal_rate",
    "reference_from_deck",
    "sample_states",
    "sea_state_deck",
    "static_deck",
    "stewart_pitch_deck",
    "table_iii_deck",
    "tilt_from_axis",
    "wrap_angle",
]
