"""Touchdown detection on the moving deck and the touchdown quality metrics.

Touchdown happens at the first sample at which any landing-gear foot point lies on or below the deck
plane. With the deck centre ``c``, unit normal ``n`` (deck body z axis) and vehicle pose ``(p, R)``, foot
``i`` at body position ``f_i`` has the signed clearance

.. math::  d_i = n \\cdot (p + R f_i - c).

The deck is a rectangle of ``deck.size`` (length, width along the deck's x and y) around ``c``. A foot
with ``d_i <= 0`` whose position in the deck frame lies on the rectangle is a touchdown; one that lies
just outside it (within ``EDGE_MARGIN`` of an edge) has struck the deck's edge: a miss
(``TouchdownReport.on_deck`` False); one farther out is beside the deck, below the plane's extension,
which is no contact at all.

Detection is sampled: it fires at the first state passed to :meth:`TouchdownDetector.check` that has
penetrated the plane, and the report carries that sample's time and the penetration depth
(``-clearance``), which bounds the sampling error (about ``|v_n| dt``).

Metrics (all at the detection sample; world frame unless stated):

* position error: distance, in the deck plane, of the CoM's projection onto the plane from the deck
  centre, ``|(I - n n^T)(p - c)|``;
* relative velocity: ``v - v_point`` with the velocity of the deck point under the CoM,
  ``v_point = v_c + omega x r``, ``r = (I - n n^T)(p - c)``, where the deck angular velocity
  ``omega`` is computed exactly from the Euler angles and rates (:func:`deck_angular_velocity`);
  split into the normal component ``n . v_rel`` (negative while closing) and the tangential rest;
* attitude error: angle between the vehicle body z axis ``R e_z`` and ``n``.
"""

from __future__ import annotations

import enum
import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rvhmpc.config import Config, TouchdownConfig
from rvhmpc.types import DeckState, VehicleState

__all__ = [
    "TouchdownCriterion",
    "TouchdownDetector",
    "TouchdownReport",
    "deck_angular_velocity",
]

logger = logging.getLogger(__name__)

TIME_MATCH_TOL = 1e-6
"""Largest allowed |vehicle.t - deck.t| [s] in :meth:`TouchdownDetector.check`."""

EDGE_MARGIN = 0.2
"""A foot below the deck plane within this distance outside the deck's edge has struck the edge [m]."""


def deck_angular_velocity(deck: DeckState) -> NDArray[np.float64]:
    """World-frame angular velocity of the deck from its Euler angles and rates (exact).

    For ``R = Rz(psi) Ry(theta) Rx(phi)``, ``dR/dt R^T = hat(omega)`` with

    .. math::  \\omega = \\dot\\phi\\, R_z R_y e_x + \\dot\\theta\\, R_z e_y + \\dot\\psi\\, e_z.

    Parameters
    ----------
    deck : DeckState

    Returns
    -------
    (3,) ndarray  [rad/s]
    """
    _, theta, psi = (float(a) for a in deck.euler)
    dphi, dtheta, dpsi = (float(a) for a in deck.euler_rate)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    axis_roll = np.array([cp * ct, sp * ct, -st])  # Rz Ry e_x
    axis_pitch = np.array([-sp, cp, 0.0])  # Rz e_y
    axis_yaw = np.array([0.0, 0.0, 1.0])
    return dphi * axis_roll + dtheta * axis_pitch + dpsi * axis_yaw


class TouchdownCriterion(str, enum.Enum):
    """Touchdown criteria of the config's ``[touchdown]``; listed by :meth:`TouchdownReport.reasons`."""

    POSITION = "position"
    """Position error above ``touchdown.position``."""
    NORMAL_SPEED = "normal_speed"
    """|normal relative velocity| above ``touchdown.normal_speed``."""
    TANGENTIAL_SPEED = "tangential_speed"
    """Tangential relative speed above ``touchdown.tangential_speed``."""
    ATTITUDE = "attitude"
    """Attitude error above ``touchdown.attitude_deg``."""
    OFF_DECK = "off_deck"
    """The contact was outside the deck surface (``deck.size``): a miss."""


def _readonly(value: ArrayLike) -> NDArray[np.float64]:
    arr = np.array(value, dtype=float)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class TouchdownReport:
    """Touchdown metrics at the first sample on or below the deck plane.

    Attributes
    ----------
    time : float  [s]
        Time of the detecting sample.
    position_error : float  [m]
        In-plane distance of the CoM projection from the deck centre.
    position_offset_deck : (2,) ndarray  [m]
        That offset in deck-frame (x, y) coordinates.
    relative_velocity : (3,) ndarray  [m/s]
        Vehicle velocity minus the velocity of the deck point under the CoM, world frame.
    normal_velocity : float  [m/s]
        ``n . relative_velocity``; negative when the vehicle closes on the deck.
    tangential_velocity : (3,) ndarray  [m/s]
        ``relative_velocity - normal_velocity * n``, world frame.
    attitude_error : float  [rad]
        Angle between the vehicle body z axis and the deck normal.
    clearance : float  [m]
        Smallest signed foot clearance (<= 0); ``-clearance`` is the penetration depth.
    contact_foot : int
        Index of the foot with the smallest clearance.
    on_deck : bool
        The contact lies on the deck surface (False: the deck's edge was struck, a miss).
    """

    time: float
    position_error: float
    position_offset_deck: NDArray[np.float64]
    relative_velocity: NDArray[np.float64]
    normal_velocity: float
    tangential_velocity: NDArray[np.float64]
    attitude_error: float
    clearance: float
    contact_foot: int
    on_deck: bool = True

    @property
    def normal_speed(self) -> float:
        """|normal_velocity| [m/s]."""
        return abs(self.normal_velocity)

    @property
    def tangential_speed(self) -> float:
        """|tangential_velocity| [m/s]."""
        return float(np.linalg.norm(self.tangential_velocity))

    def reasons(self, tol: TouchdownConfig) -> list[TouchdownCriterion]:
        """Criteria that the touchdown fails (empty when it succeeds).

        Parameters
        ----------
        tol : TouchdownConfig
            The success criteria (``cfg.touchdown``).
        """
        checks = (
            (TouchdownCriterion.POSITION, self.position_error, tol.position),
            (TouchdownCriterion.NORMAL_SPEED, self.normal_speed, tol.normal_speed),
            (TouchdownCriterion.TANGENTIAL_SPEED, self.tangential_speed, tol.tangential_speed),
            (TouchdownCriterion.ATTITUDE, self.attitude_error, tol.attitude),
        )
        out = [criterion for criterion, value, limit in checks if value > limit]
        return out if self.on_deck else [TouchdownCriterion.OFF_DECK, *out]

    def evaluate(self, tol: TouchdownConfig) -> bool:
        """True when every criterion of ``tol`` passes (see :meth:`reasons`)."""
        return not self.reasons(tol)


class TouchdownDetector:
    """Detects the first contact of the landing gear with the (moving, tilted) deck plane.

    Parameters
    ----------
    foot_points_body : (k, 3) array_like  [m]
        Landing-gear contact points in the vehicle body frame (FLU), relative to the CoM.
    deck_size : (2,) array_like  [m], optional
        Length and width of the deck surface; None: an unbounded plane (every contact is on the deck).
    """

    def __init__(self, foot_points_body: ArrayLike, deck_size: ArrayLike | None = None) -> None:
        feet = np.array(foot_points_body, dtype=float)
        if feet.ndim != 2 or feet.shape[1] != 3 or feet.shape[0] == 0:
            raise ValueError(f"TouchdownDetector.foot_points_body must have shape (k, 3), got {feet.shape}")
        if not np.all(np.isfinite(feet)):
            raise ValueError("TouchdownDetector.foot_points_body must be finite")
        feet.flags.writeable = False
        self._feet = feet
        self._half = None if deck_size is None else 0.5 * np.asarray(deck_size, dtype=float).reshape(2)

    @classmethod
    def from_config(cls, cfg: Config) -> TouchdownDetector:
        """Detector for the landing-gear feet of ``cfg.vehicle`` on the deck surface of ``cfg.deck.size``."""
        return cls(cfg.vehicle.foot_points, cfg.deck.size)

    @property
    def foot_points_body(self) -> NDArray[np.float64]:
        """(k, 3) ndarray  [m] -- foot points in the body frame (read-only)."""
        return self._feet

    def foot_points_world(self, vehicle: VehicleState) -> NDArray[np.float64]:
        """(k, 3) ndarray  [m] -- foot points in the world frame, ``p + R f_i``."""
        return vehicle.position + self._feet @ vehicle.rotation.T

    def clearances(self, vehicle: VehicleState, deck: DeckState) -> NDArray[np.float64]:
        """(k,) ndarray  [m] -- signed distance of every foot above the deck plane, ``n . (p_i - c)``."""
        return (self.foot_points_world(vehicle) - deck.position) @ deck.normal

    def check(self, vehicle: VehicleState, deck: DeckState) -> TouchdownReport | None:
        """Report if any foot is on or below the deck plane, else ``None``.

        Parameters
        ----------
        vehicle : VehicleState
        deck : DeckState
            Deck state at the same time as ``vehicle`` (to :data:`TIME_MATCH_TOL`).

        Raises
        ------
        ValueError
            If the two states are at different times.
        """
        if abs(vehicle.t - deck.t) > TIME_MATCH_TOL:
            raise ValueError(f"TouchdownDetector.check: vehicle.t = {vehicle.t} s but deck.t = {deck.t} s")
        d = self.clearances(vehicle, deck)
        below = np.flatnonzero(d <= 0.0)
        if below.size == 0:
            return None
        on_deck = True
        foot = int(below[np.argmin(d[below])])
        if self._half is not None:
            xy = ((self.foot_points_world(vehicle)[below] - deck.position) @ deck.rotation)[:, :2]
            outside = np.max(np.abs(xy) - self._half, axis=1)  # > 0: beyond an edge, by that much
            if np.any(outside <= 0.0):
                foot = int(below[outside <= 0.0][np.argmin(d[below][outside <= 0.0])])
            elif np.any(outside <= EDGE_MARGIN):
                on_deck = False
                foot = int(below[np.argmin(outside)])
            else:
                return None  # beside the deck, below the extension of its plane: no contact
        report = self._report(vehicle, deck, float(d[foot]), foot, on_deck)
        logger.debug(
            "touchdown at t=%.3f s: position error %.3f m, v_n %.3f m/s, v_t %.3f m/s, attitude %.2f deg",
            report.time,
            report.position_error,
            report.normal_velocity,
            report.tangential_speed,
            math.degrees(report.attitude_error),
        )
        return report

    def report(self, vehicle: VehicleState, deck: DeckState) -> TouchdownReport:
        """The touchdown figures of ``vehicle`` against ``deck`` whether or not a foot touches (used to
        score the arrival state of the analytical model, which has no landing gear)."""
        d = self.clearances(vehicle, deck)
        foot = int(np.argmin(d))
        return self._report(vehicle, deck, float(d[foot]), foot)

    @staticmethod
    def _report(
        vehicle: VehicleState, deck: DeckState, clearance: float, foot: int, on_deck: bool = True
    ) -> TouchdownReport:
        rot_deck = deck.rotation
        n = rot_deck[:, 2]
        offset = vehicle.position - deck.position
        in_plane = offset - float(n @ offset) * n
        v_point = deck.velocity + np.cross(deck_angular_velocity(deck), in_plane)
        v_rel = vehicle.velocity - v_point
        v_n = float(n @ v_rel)
        b3 = vehicle.thrust_axis
        return TouchdownReport(
            time=vehicle.t,
            position_error=float(np.linalg.norm(in_plane)),
            position_offset_deck=_readonly((rot_deck.T @ in_plane)[:2]),
            relative_velocity=_readonly(v_rel),
            normal_velocity=v_n,
            tangential_velocity=_readonly(v_rel - v_n * n),
            attitude_error=math.atan2(float(np.linalg.norm(np.cross(b3, n))), float(b3 @ n)),
            clearance=clearance,
            contact_foot=foot,
            on_deck=on_deck,
        )
