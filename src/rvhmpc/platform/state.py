"""The deck-motion protocol. The deck state type lives in :mod:`rvhmpc.types` (re-exported here)."""

from __future__ import annotations

from typing import Protocol

from rvhmpc.rotations import euler_to_matrix
from rvhmpc.types import DeckState

__all__ = ["DeckMotion", "DeckState", "euler_to_matrix"]


class DeckMotion(Protocol):
    """A deck whose true pose is known at any time (the ground truth a simulation uses)."""

    def state(self, t: float) -> DeckState:
        """True deck state at time ``t`` [s]."""
        ...
