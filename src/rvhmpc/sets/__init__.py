"""Convex sets for tube design and plotting: H-polytopes and origin-centred ellipsoids.

The public objects are :class:`Polytope`, :class:`Ellipsoid` and :class:`ChebyshevBall`. Behind them,
one module per algorithm, each importing only those below it:

========================  ===============================================================
``polytope``              the :class:`Polytope` class: constructors, queries, operators
``algebra``               ``P + Q``, ``P - Q``, ``M @ P``, ``P & Q``, ``a * P`` as row computations
``vertices``              H to V: half-space intersection (qhull), basic-solution enumeration
``hull``                  V to H: convex hulls (qhull) of points of any affine rank, volume
``chebyshev``             the largest inscribed ball (one LP)
``box``                   closed forms for axis-aligned polytopes
``hrep``                  rows: normalise, snap, merge, drop redundant (one LP per row)
``lp``                    max c.x s.t. A x <= b (HiGHS)
``checks``                argument validation with errors naming the field
``tolerances``            the named tolerances, all relative
``ellipsoid``             :class:`Ellipsoid` S(P) = {x : x' P x <= 1}
========================  ===============================================================
"""

from __future__ import annotations

from rvhmpc.sets.chebyshev import ChebyshevBall
from rvhmpc.sets.ellipsoid import Ellipsoid
from rvhmpc.sets.polytope import Polytope

__all__ = ["ChebyshevBall", "Ellipsoid", "Polytope"]
