"""The one status code of a per-horizon solve, shared by the compiled kernels and the Python layer.

The kernels write these codes into int8 arrays; :mod:`rvhmpc.mpc.fast` and :mod:`rvhmpc.mpc.vhmpc` read
them. Nothing depends on the numeric order except :func:`is_feasible` (codes below ``INFEASIBLE`` carry a
verified plan). numba freezes the integer values into compiled code: changing a value requires clearing
the on-disk kernel cache (``__pycache__/*.nbi``), which a changed kernel source file does automatically.
"""

from __future__ import annotations

import enum

__all__ = ["HorizonStatus", "is_feasible", "status_text"]


class HorizonStatus(enum.IntEnum):
    """How one horizon of one axis was settled."""

    PENDING = 0
    """Not settled (the compiled kernel hands it to DAQP), or not evaluated."""
    UNCONSTRAINED = 1
    """Optimal with no inequality active (the equality-constrained optimum y0_N is feasible)."""
    OPTIMAL = 2
    """Optimal, verified by the KKT conditions (compiled dual active-set or numpy verification)."""
    OPTIMAL_DAQP = 3
    """Optimal by DAQP's exit flag (fallback path)."""
    INFEASIBLE = 4
    """Proven infeasible: reachability bound, Farkas certificate or DAQP's infeasibility flag."""
    ERROR = 5
    """The solver failed (non-finite plan, DAQP error after a cold retry); treated as infeasible."""
    SKIPPED = 6
    """Not solved because another axis already proved this horizon infeasible (solved on request)."""


_TEXT = {
    HorizonStatus.PENDING: "pending",
    HorizonStatus.UNCONSTRAINED: "unconstrained-optimal",
    HorizonStatus.OPTIMAL: "optimal",
    HorizonStatus.OPTIMAL_DAQP: "optimal",
    HorizonStatus.INFEASIBLE: "infeasible",
    HorizonStatus.ERROR: "solver-error",
    HorizonStatus.SKIPPED: "skipped",
}


def is_feasible(code: int) -> bool:
    """True for the codes that carry a verified optimal plan."""
    return HorizonStatus.UNCONSTRAINED <= code <= HorizonStatus.OPTIMAL_DAQP


def status_text(code: int) -> str:
    """The solver-status text of :class:`rvhmpc.mpc.types.HorizonSolution` for a code."""
    return _TEXT[HorizonStatus(code)]
