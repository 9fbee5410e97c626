"""The outcome of one :meth:`DeckEKF.update <rvhmpc.platform.ekf.DeckEKF.update>` call.

:class:`UpdateStatus` says whether a deck measurement was fused or why not (NaN, outlier gate, stale
time); :class:`EKFUpdate` carries it with the innovation and its squared Mahalanobis distance. Both are
re-exported by :mod:`rvhmpc.platform.ekf` and :mod:`rvhmpc.platform`.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

__all__ = ["EKFUpdate", "UpdateStatus"]


class UpdateStatus(str, Enum):
    """Outcome of :meth:`~rvhmpc.platform.ekf.DeckEKF.update`. Values compare equal to their strings
    (``status == "nan"``)."""

    ACCEPTED = "accepted"
    """Measurement fused."""
    INITIALIZED = "initialized"
    """First accepted measurement: the filter was initialised at it."""
    REINITIALIZED = "reinitialized"
    """Too many consecutive outliers: the pose was re-initialised at this measurement."""
    NAN = "nan"
    """Rejected: the measurement contains NaN or inf; the filter only predicted."""
    OUTLIER = "outlier"
    """Rejected: the Mahalanobis gate failed; the filter only predicted."""
    STALE = "stale"
    """Rejected: the measurement time is older than the filter time; nothing changed."""


_ACCEPTING = (UpdateStatus.ACCEPTED, UpdateStatus.INITIALIZED, UpdateStatus.REINITIALIZED)


@dataclass(frozen=True, eq=False)
class EKFUpdate:
    """Result of one :meth:`~rvhmpc.platform.ekf.DeckEKF.update` call.

    Attributes
    ----------
    t : float  [s]
        Measurement time.
    status : UpdateStatus
    mahalanobis2 : float  [-]
        Squared Mahalanobis distance of the innovation summed over the six DOFs, per DOF for the most
        plausible bank member (NaN when not computed: NaN measurement, first measurement, stale).
    innovation : (6,) ndarray  [m, m, m, rad, rad, rad]
        z - (c + y) of the selected members before the update (angles wrapped); NaN when not computed.
    """

    t: float
    status: UpdateStatus
    mahalanobis2: float
    innovation: NDArray[np.float64]

    @property
    def accepted(self) -> bool:
        """True if the measurement was fused (including (re-)initialisation)."""
        return self.status in _ACCEPTING

    @property
    def reason(self) -> str | None:
        """Rejection reason (``"nan"``, ``"outlier"``, ``"stale"``) or None if accepted."""
        return None if self.accepted else self.status.value
