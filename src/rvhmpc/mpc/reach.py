"""Cheap infeasibility first: interval reachability bounds that reject horizons before any QP work.

For one axis at state x, horizon N of eq. (7) needs z_0 with x in z_0 + E, z_j in X - E and v_j in
U - K E for j < N, z_{j+1} = A z_j + B v_j and z_N = r_N (eq. 7b-7f). Let box(E) = [-ebox, ebox] be the
bounding box of E (offline LPs) and V = [v_lo, v_hi]. Interval images are interval hulls (centre A c,
radius |A| rho).

*Forward:*  I_0 = [x - ebox, x + ebox] cap [z_lo, z_hi],  T_j = A I_j + B V,  I_{j+1} = T_j cap [z_lo, z_hi].
*Backward from the target* (A invertible): J_N = {r_N},  J_j = (A^{-1} J_{j+1} - A^{-1} B V) cap [z_lo, z_hi].

**Claim.** Horizon N is infeasible if r_N is not in T_{N-1}, if some I_j (j < N) is empty, or if
I_j cap J_j is empty for some j < N. *Proof.* Take any feasible (z, v) of horizon N. z_0 = x - e with e in
E, so z_0 is in [x - ebox, x + ebox]; with z_0 in X - E it is in I_0. If z_j is in I_j (j < N - 1), then
z_{j+1} = A z_j + B v_j is in T_j (an interval image encloses the image of a box) and in X - E, hence in
I_{j+1}; so z_j is in I_j for j < N and r_N = z_N = A z_{N-1} + B v_{N-1} is in T_{N-1}. Backwards,
z_N = r_N is in J_N, and z_j = A^{-1} z_{j+1} - A^{-1} B v_j is in J_j for j < N by the same enclosure
(and z_j in X - E). So z_j is in I_j cap J_j, which is therefore not empty. Contrapositive.

The bounds drop only constraints (the exact tube shape, the coupling of the interval components, the
cost), so they never reject a feasible horizon; they are independent of the cost and hence of any
approach slope. Rounding: a rejection needs a gap larger than ``TOL_REACH * (1 + magnitudes)``, far
above the ~1e-14 relative error of the O(N_max^2 n^2) floating-point operations.
"""

from __future__ import annotations

from rvhmpc.mpc.numba_jit import BOOL, F1, F2, FA2, FLOAT, INT, S1, kernel
from rvhmpc.mpc.tolerances import TOL_REACH

__all__ = ["reach_backward", "reach_bound", "reach_forward"]


@kernel(FLOAT, FLOAT)
def _gap(lo, hi):
    """lo - hi beyond rounding (> 0: the interval [lo, hi] is empty)."""
    return lo - hi - TOL_REACH * (1.0 + abs(lo) + abs(hi))


@kernel(F2, F2, F1, F1, F1, F1, FLOAT, F1, F1)
def _image(M, Bm, lo, hi, v_lo, v_hi, sign_b, c, rad):
    """Centre and radius of the interval hull of M [lo, hi] + sign_b Bm [v_lo, v_hi]."""
    n = M.shape[0]
    for i in range(n):
        ci = 0.0
        ri = 0.0
        for j in range(n):
            a = M[i, j]
            if a != 0.0:
                ci += a * 0.5 * (lo[j] + hi[j])
                ri += abs(a) * 0.5 * (hi[j] - lo[j])
        for k in range(v_lo.shape[0]):
            b = sign_b * Bm[i, k]
            if b != 0.0:
                ci += b * 0.5 * (v_lo[k] + v_hi[k])
                ri += abs(b) * 0.5 * (v_hi[k] - v_lo[k])
        c[i] = ci
        rad[i] = ri


@kernel(F1, F1, F1, F1, F1, F1)
def _clip(c, rad, z_lo, z_hi, lo, hi):
    """[c - rad, c + rad] cap [z_lo, z_hi] into (lo, hi); True if empty beyond rounding (an interval
    inverted only by rounding becomes a point)."""
    empty = False
    for i in range(c.shape[0]):
        lo[i] = max(c[i] - rad[i], z_lo[i])
        hi[i] = min(c[i] + rad[i], z_hi[i])
        if lo[i] > hi[i]:
            if _gap(lo[i], hi[i]) > 0.0:
                empty = True
            else:
                lo[i] = hi[i] = 0.5 * (lo[i] + hi[i])
    return empty


@kernel(F1, F1, F2, F2, F1, F1, F1, F1, F1, INT, S1, FA2, FA2, F1, F1, F1, F1)
def reach_forward(x, rf, A, B, z_lo, z_hi, v_lo, v_hi, ebox, N_max, ok, FL, FH, lo, hi, c, rad):
    """Forward pass: ok[N-1] = 0 where r_N is not in T_{N-1} or some I_j (j < N) is empty, else 1; the
    intervals I_j go to FL, FH ((N_max, n)) for :func:`reach_backward`. O(N_max n^2)."""
    n = x.shape[0]
    for i in range(n):
        c[i] = x[i]
        rad[i] = ebox[i]
    empty = _clip(c, rad, z_lo, z_hi, lo, hi)
    for h in range(N_max):
        if empty:
            ok[h] = 0
            continue
        for i in range(n):  # element loops: a slice assignment compiles numba's shape-error formatting
            FL[h, i] = lo[i]
            FH[h, i] = hi[i]
        _image(A, B, lo, hi, v_lo, v_hi, 1.0, c, rad)
        N = h + 1
        reject = False
        for i in range(n):
            rN = rf[N * n + i]
            if abs(rN - c[i]) - rad[i] > TOL_REACH * (1.0 + abs(rN) + abs(c[i]) + rad[i]):
                reject = True
        ok[h] = 0 if reject else 1
        empty = _clip(c, rad, z_lo, z_hi, lo, hi)


@kernel(INT, F1, F2, F2, F1, F1, F1, F1, FA2, FA2, F1, F1, F1, F1)
def reach_backward(h, rf, Ai, AiB, z_lo, z_hi, v_lo, v_hi, FL, FH, lo, hi, c, rad):
    """Backward pass of horizon index h from r_N against the forward intervals: True if it proves the
    horizon infeasible (some J_j empty or disjoint from I_j). O(N n^2); call only where the forward pass
    kept the horizon."""
    n = lo.shape[0]
    N = h + 1
    for i in range(n):
        lo[i] = hi[i] = rf[N * n + i]
    for j in range(N - 1, -1, -1):
        _image(Ai, AiB, lo, hi, v_lo, v_hi, -1.0, c, rad)
        if _clip(c, rad, z_lo, z_hi, lo, hi):
            return True
        for i in range(n):
            if _gap(max(lo[i], FL[j, i]), min(hi[i], FH[j, i])) > 0.0:
                return True
    return False


@kernel(F1, F1, F2, F2, F2, F2, BOOL, F1, F1, F1, F1, F1, INT, S1, FA2, FA2, F1, F1, F1, F1)
def reach_bound(
    x, rf, A, B, Ai, AiB, backward, z_lo, z_hi, v_lo, v_hi, ebox, N_max, ok, FL, FH, lo, hi, c, rad
):
    """ok[N-1] = 0 if the bounds of the module docstring prove horizon N infeasible, else 1, N = 1..N_max
    (both passes, every horizon).

    Parameters
    ----------
    x : (n,)  state; rf : ((N_max+1) n,) flattened reference (only the r_N enter);
    A, B : dynamics; Ai, AiB : A^{-1}, A^{-1} B (used if ``backward``); z_lo, z_hi, v_lo, v_hi, ebox : the
    tightened boxes and the bounding box of E; ok : (N_max,) int8 output;
    FL, FH : (N_max, n) forward intervals (workspace); lo, hi, c, rad : (n,) workspaces.
    """
    reach_forward(x, rf, A, B, z_lo, z_hi, v_lo, v_hi, ebox, N_max, ok, FL, FH, lo, hi, c, rad)
    if backward:
        for h in range(N_max):
            if ok[h] and reach_backward(h, rf, Ai, AiB, z_lo, z_hi, v_lo, v_hi, FL, FH, lo, hi, c, rad):
                ok[h] = 0
