"""Named tolerances of the fast exact layer, shared by the compiled kernels and the numpy/DAQP path.

Every verdict of the fast layer rests on one of these; they are absolute in the units of the constrained
quantity unless the text says "relative". numba freezes them into compiled code (see
:mod:`rvhmpc.mpc.status` on the cache).
"""

from __future__ import annotations

__all__ = [
    "DAQP_PRIMAL_TOL",
    "ITER_FACTOR",
    "ITER_MIN",
    "REFACTOR_EVERY",
    "TOL_ADD",
    "TOL_CERT",
    "TOL_DEP",
    "TOL_DROP",
    "TOL_DUAL",
    "TOL_PRIMAL",
    "TOL_RATIO",
    "TOL_REACH",
]

#: KKT verification: constraint violation, and distance of an active row from its bound.
TOL_PRIMAL = 1e-9
#: KKT verification: multiplier sign, relative to 1 + max |mu| of the horizon.
TOL_DUAL = 1e-9
#: A Farkas certificate proves infeasibility only if its margin exceeds TOL_CERT * (1 + scale), where
#: scale sums the magnitudes of the margin's terms (a bound on its rounding error).
TOL_CERT = 1e-9
#: The reachability bound rejects a horizon only if r_N lies outside the reach interval by more than
#: TOL_REACH * (1 + |r_N| + interval magnitude) (rounding of the interval arithmetic).
TOL_REACH = 1e-9
#: Dual iteration: a row is added when violated by more than this (tighter than TOL_PRIMAL so that the
#: rebuilt plan passes the verification).
TOL_ADD = 1e-11
#: The step direction counts as zero (row dependent on the active normals) when ||d2|| <= TOL_DEP ||d||.
TOL_DEP = 1e-10
#: Dual step ratio test: only components r_j > TOL_RATIO (1 + max |r|) limit the dual step.
TOL_RATIO = 1e-13
#: Warm start: multipliers below -TOL_DROP (1 + max |mu|) are dropped before the dual iteration.
TOL_DROP = 1e-13
#: DAQP ``primal_tol`` (its default 1e-6 is too loose for the 1e-9 verification).
DAQP_PRIMAL_TOL = 1e-10
#: Refactorise the Goldfarb-Idnani factors from scratch after this many add/drop updates of a horizon.
REFACTOR_EVERY = 400
#: Iteration limit of the dual method per horizon: ITER_FACTOR * (2 rows + d) + ITER_MIN.
ITER_FACTOR = 4
ITER_MIN = 20
