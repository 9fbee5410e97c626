"""Named tolerances of the polytope algorithms.

Every tolerance is relative to the scale of the data it is compared with (a unit-normalised row, the
largest coordinate of a bounded set, or 1), so the algorithms behave the same for a tube of centimetres
and a constraint box of metres.
"""

from __future__ import annotations

__all__ = [
    "AFFINE_RANK_TOL",
    "BASIS_DET_TOL",
    "CONTAINS_TOL",
    "EMPTY_BOX_TOL",
    "FACET_MERGE_TOL",
    "FULL_DIM_TOL",
    "INVERTIBLE_COND",
    "MAX_VERTEX_BASES",
    "REDUNDANCY_TOL",
    "SNAP_TOL",
    "VERTEX_FEAS_TOL",
    "VERTEX_MERGE_TOL",
]

CONTAINS_TOL = 1e-7
"""Default containment tolerance, a distance along each unit-normalised row of ``A``."""

EMPTY_BOX_TOL = 1e-9
"""A box with lo_j > hi_j by at most this (relative) amount is a degenerate point, not empty."""

REDUNDANCY_TOL = 1e-9
"""A row is redundant when the others keep ``A_i x`` within this (relative) amount of ``b_i``."""

FULL_DIM_TOL = 1e-8
"""Chebyshev radius (relative to the set's scale) above which a polytope is full-dimensional."""

VERTEX_MERGE_TOL = 1e-8
"""Points closer than this (relative to the set's scale) are one vertex."""

VERTEX_FEAS_TOL = 1e-9
"""Feasibility tolerance (relative) of candidate vertices in the enumeration fallback."""

BASIS_DET_TOL = 1e-10
"""Smallest |det| of n unit-normalised rows treated as a vertex-defining basis."""

AFFINE_RANK_TOL = 1e-10
"""Singular values of centred vertices below this (relative) value span no dimension."""

SNAP_TOL = 1e-12
"""Entries of a unit-normalised row below this magnitude are rounded to zero (keeps boxes boxes)."""

FACET_MERGE_TOL = 1e-9
"""Unit-normalised rows closer than this (normal and offset, relative) are one half-space."""

INVERTIBLE_COND = 1e10
"""A square map with a condition number below this is inverted exactly in ``M @ P``."""

MAX_VERTEX_BASES = 200_000
"""Largest number of row subsets the vertex-enumeration fallback tries before reducing rows first."""
