"""Cheap infeasibility first: an interval reachability bound that rejects short horizons before any QP work.

For one axis at state x, horizon N of eq. (7) needs z_0 with x in z_0 + E, z_j in X - E and v_j in
U - K E for j < N, z_{j+1} = A z_j + B v_j and z_N = r_N (eq. 7b-7f). Let box(E) = [-ebox, ebox] be the
bounding box of E (offline LPs) and define the intervals

    I_0 = [x - ebox, x + ebox]  intersected with  [z_lo, z_hi]
    T_j = A I_j + B [v_lo, v_hi]          (interval hull: centre A c + B c_v, radius |A| rho + |B| rho_v)
    I_{j+1} = T_j  intersected with  [z_lo, z_hi].

**Claim.** If r_N is not in T_{N-1}, horizon N is infeasible. *Proof.* Take any feasible (z, v) of horizon
N. z_0 = x - e with e in E, so z_0 is in [x - ebox, x + ebox], and z_0 is in X - E, so z_0 is in I_0.
If z_j is in I_j (j < N - 1) then z_{j+1} = A z_j + B v_j is in T_j (interval arithmetic encloses the image
of a box) and in X - E, hence in I_{j+1}. So z_{N-1} is in I_{N-1} and r_N = z_N = A z_{N-1} + B v_{N-1}
is in T_{N-1}. Contrapositive. Likewise an empty I_j proves every N > j infeasible. The bound drops only
constraints (the exact tube shape, the coupling between stages, the cost), so it never rejects a feasible
horizon; it is independent of the cost and hence of any approach slope. Rounding: a rejection needs a
violation larger than ``TOL_REACH * (1 + |r_N| + |centre| + radius)``, far above the ~1e-14 relative error of
the O(N_max n^2) floating-point operations.
"""

from __future__ import annotations

from rvhmpc.mpc.numba_jit import jit
from rvhmpc.mpc.tolerances import TOL_REACH

__all__ = ["reach_bound"]


@jit
def _fix(lo, hi, i):
    """True if interval i is empty beyond rounding; an interval inverted by rounding becomes a point."""
    if lo[i] <= hi[i]:
        return False
    if lo[i] - hi[i] > TOL_REACH * (1.0 + abs(lo[i]) + abs(hi[i])):
        return True
    lo[i] = hi[i] = 0.5 * (lo[i] + hi[i])
    return False


@jit
def reach_bound(x, rf, A, B, z_lo, z_hi, v_lo, v_hi, ebox, N_max, ok, lo, hi, c, rad):
    """ok[N-1] = 0 if the interval bound proves horizon N infeasible, else 1, for N = 1..N_max.

    Parameters
    ----------
    x : (n,)  state; rf : ((N_max+1) n,) flattened reference (only r_N is used);
    A, B, z_lo, z_hi, v_lo, v_hi, ebox : the axis' data (see the module docstring);
    ok : (N_max,) int8 output; lo, hi, c, rad : (n,) workspaces.
    """
    n = x.shape[0]
    m = v_lo.shape[0]
    empty = False
    for i in range(n):
        lo[i] = max(x[i] - ebox[i], z_lo[i])
        hi[i] = min(x[i] + ebox[i], z_hi[i])
        empty |= _fix(lo, hi, i)
    for h in range(N_max):
        if empty:
            ok[h] = 0
            continue
        N = h + 1
        reject = False
        for i in range(n):
            ci = 0.0
            ri = 0.0
            for j in range(n):
                a = A[i, j]
                if a != 0.0:
                    ci += a * 0.5 * (lo[j] + hi[j])
                    ri += abs(a) * 0.5 * (hi[j] - lo[j])
            for k in range(m):
                b = B[i, k]
                if b != 0.0:
                    ci += b * 0.5 * (v_lo[k] + v_hi[k])
                    ri += abs(b) * 0.5 * (v_hi[k] - v_lo[k])
            c[i] = ci
            rad[i] = ri
            rN = rf[N * n + i]
            if abs(rN - ci) - ri > TOL_REACH * (1.0 + abs(rN) + abs(ci) + ri):
                reject = True
        ok[h] = 0 if reject else 1
        for i in range(n):  # I_N = T_{N-1} intersected with X - E
            lo[i] = max(c[i] - rad[i], z_lo[i])
            hi[i] = min(c[i] + rad[i], z_hi[i])
            empty |= _fix(lo, hi, i)
