"""Deck (platform) state shared by the deck models, the EKF, the landing reference and the plants.

Frames: world frame is ENU-like, z up. Attitude is the Euler triple (phi, theta, psi) = (roll, pitch, yaw)
with rotation matrix R = Rz(psi) @ Ry(theta) @ Rx(phi), mapping deck-body vectors into the world frame
(``scipy.spatial.transform.Rotation.from_euler("xyz", [phi, theta, psi])``, extrinsic x-y-z). This is the
paper's "Euler XYZ" convention, for which a positive pitch tilts thrust towards +x and a positive roll
towards -y, as in eq. (11).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = ["DeckMotion", "DeckState", "euler_to_matrix"]


def euler_to_matrix(euler: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrix R = Rz(psi) Ry(theta) Rx(phi).

    Parameters
    ----------
    euler : (3,) ndarray  [rad]
        (phi, theta, psi) = (roll, pitch, yaw).

    Returns
    -------
    (3, 3) ndarray
        Body-to-world rotation.
    """
    phi, theta, psi = (float(a) for a in euler)
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cf, -sf], [0.0, sf, cf]])
    ry = np.array([[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]])
    rz = np.array([[cp, -sp, 0.0], [sp, cp, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


@dataclass(frozen=True)
class DeckState:
    """Pose and rates of the landing deck at time ``t``.

    Attributes
    ----------
    t : float  [s]
    position : (3,) ndarray  [m]
        Deck centre (the touchdown point) in the world frame.
    velocity : (3,) ndarray  [m/s]
    euler : (3,) ndarray  [rad]
        (roll, pitch, yaw), convention of this module.
    euler_rate : (3,) ndarray  [rad/s]
    """

    t: float
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    euler: NDArray[np.float64]
    euler_rate: NDArray[np.float64]

    @property
    def rotation(self) -> NDArray[np.float64]:
        """(3, 3) body-to-world rotation of the deck."""
        return euler_to_matrix(self.euler)

    @property
    def normal(self) -> NDArray[np.float64]:
        """(3,) unit deck normal in the world frame (deck body z axis)."""
        return self.rotation[:, 2]


class DeckMotion(Protocol):
    """A deck whose true pose is known at any time (the ground truth a simulation uses)."""

    def state(self, t: float) -> DeckState:
        """True deck state at time ``t`` [s]."""
        ...
