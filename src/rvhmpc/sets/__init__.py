"""Convex sets for tube design and plotting: H-polytopes and origin-centred ellipsoids."""

from __future__ import annotations

from rvhmpc.sets.ellipsoid import Ellipsoid
from rvhmpc.sets.polytope import ChebyshevBall, Polytope

__all__ = ["ChebyshevBall", "Ellipsoid", "Polytope"]
