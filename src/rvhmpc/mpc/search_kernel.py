"""The search order of the compiled step and the pick of eq. (13) (exact floating point).

:func:`next_horizon` walks the window of eq. (7g) from its centre outwards, then the fallback widening;
:func:`best` is the pick: the evaluated horizon of least joint cost gamma N + sum_i J_i, ties to the
shorter one, in the same order of operations as the Python layer, so the two agree bit for bit (no
fast-math here). Called from :func:`rvhmpc.mpc.step_kernel.control_step`.
"""

from __future__ import annotations

import numpy as np

from rvhmpc.mpc.kernel_views import I_FALLBACK
from rvhmpc.mpc.numba_jit import F1, F2, FLOAT, I1, I2, INT, S2, kernel_exact
from rvhmpc.mpc.status import HorizonStatus

__all__ = ["best", "centre", "joint_cost", "next_horizon", "window"]

_PENDING = int(HorizonStatus.PENDING)
_INFEASIBLE = int(HorizonStatus.INFEASIBLE)


@kernel_exact(I2, F2, INT, FLOAT)
def joint_cost(status, cost, h, gamma):
    """gamma N + sum_i J_i(N) in the order of eq. (13)'s Python reference (inf if an axis is infeasible)."""
    s = 0.0
    for a in range(status.shape[0]):
        st = status[a, h]
        if st == _PENDING or st >= _INFEASIBLE:
            return np.inf
        s += cost[a, h]
    return gamma * (h + 1) + s


@kernel_exact(I1, I2, F2, FLOAT, F1)
def best(evalm, status, cost, gamma, jcost):
    """Eq. (13): the evaluated horizon of least joint cost (ties: the shorter); -1 if none is feasible."""
    best_h = -1
    best_c = np.inf
    for h in range(evalm.shape[0]):
        if evalm[h]:
            jc = joint_cost(status, cost, h, gamma)
            jcost[h] = jc
            if jc < best_c:
                best_c = jc
                best_h = h
    return best_h


@kernel_exact(I1, INT, INT, I1, I2, F2, FLOAT, F1, I1)
def next_horizon(sq, c, Nm, evalm, status, cost, gamma, jcost, info):
    """The next horizon of the search: the window [lo, hi] of eq. (7g) from its centre ``c`` outwards
    (c, c+1, c-1, c+2, ...), then, while no evaluated horizon is feasible, the fallback widening one step
    on each side. Returns N, 0 (nothing at this position) or -1 (the search is over). ``sq`` (5,) int64:
    the search position (iteration, phase: 1 window / 2 widening, side, lo, hi), updated in place."""
    it, lo, hi = sq[0], sq[3], sq[4]
    if sq[1] == 1:
        if it < 2 * (hi - lo) + 1:
            sq[0] = it + 1
            d = (it + 1) // 2
            N = c + d if it % 2 == 1 else c - d
            return N if lo <= N <= hi else 0
        sq[1] = 2
    if sq[2] == 0:
        if best(evalm, status, cost, gamma, jcost) >= 0 or (lo <= 1 and hi >= Nm):
            return -1
        info[I_FALLBACK] = 1
        sq[2] = 1
        N = lo - 1
    elif sq[2] == 1:
        sq[2] = 2
        N = hi + 1
    else:
        sq[2] = 0
        sq[3], sq[4] = max(1, lo - 1), min(Nm, hi + 1)
        return 0
    return N if 1 <= N <= Nm else 0


@kernel_exact(INT, INT, INT)
def window(n_prev, dN, Nm):
    """Eq. (7g): [N*_{k-1} - 1 - dN, N*_{k-1} - 1 + dN] cap [1, N_max]; everything on a first step (n_prev
    = 0) or in all-horizons mode (dN < 0); [1, max(1, dN)] when N*_{k-1} = 1."""
    if n_prev <= 0 or dN < 0:
        return 1, Nm
    return max(1, n_prev - 1 - dN), min(Nm, max(n_prev - 1 + dN, 1))


@kernel_exact(INT, INT, INT, S2)
def centre(n_prev, lo, hi, reach_ok):
    """N*_{k-1} - 1 in the window, or on a first step the shortest horizon no axis' bound rejects."""
    if n_prev > 0:
        return min(max(n_prev - 1, lo), hi)
    for h in range(lo - 1, hi):
        if reach_ok[:, h].min() > 0:
            return h + 1
    return lo
