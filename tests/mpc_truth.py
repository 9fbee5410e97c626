"""Independent truth for the MPC tests: eq. (6)-(7) written from the paper as a SPARSE cvxpy model.

z and v are both variables, the dynamics are equality rows, the tube is the polytope E_H e <= E_h, and the
cost runs against the stage reference r^N_j = r_j + (N - j) s_j of the approach slope, computed here in
numpy (the fast layer condenses it into G_N), plus the tube-offset term ||x - z_0||^2_{Qe} of the AxisQP
(written as a sum of squares of L'(x - z_0) with Qe = L L'; the fast layer condenses it into H_N and Gx_N).
Solved by Clarabel with tight tolerances. Shared by
tests/test_fast_solver.py and tests/test_mpc_*.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import pytest

from rvhmpc.mpc.types import AxisQP

#: agreement required in v_0, z_0 and cost (cost relative to max(1, |J|)).
TOL_AGREE = 1e-6
#: bound shift used to classify a verdict mismatch as near-degenerate.
DEGENERATE_SHIFT = 1e-7
#: a constraint counts as active at distance below this.
ACTIVE_TOL = 1e-6
CLARABEL = {
    "tol_gap_abs": 1e-10,
    "tol_gap_rel": 1e-10,
    "tol_feas": 1e-10,
    "tol_infeas_abs": 1e-10,
    "tol_infeas_rel": 1e-10,
    "max_iter": 300,
}
#: Refined truth for ill-conditioned instances (large multipliers: a 1e-12 constraint violation by the
#: interior-point solution can move v_0 by ~1e-6); used only when the first comparison is off.
CLARABEL_REFINED = {**CLARABEL, "tol_gap_abs": 1e-13, "tol_gap_rel": 1e-13, "tol_feas": 1e-13}


@dataclass(frozen=True)
class Truth:
    status: str
    cost: float
    z: np.ndarray | None
    v: np.ndarray | None


def stage_reference(r: np.ndarray, slope: np.ndarray | None, N: int) -> np.ndarray:
    """r^N_j = r_j + (N - j) s_j, j = 0..N (written again here, independently of rvhmpc.mpc.types)."""
    out = np.array(r[: N + 1], dtype=float)
    if slope is not None:
        for j in range(N + 1):
            out[j] += (N - j) * slope[j]
    return out


class SparseClarabel:
    """The sparse problem in cvxpy (one DPP problem per horizon and bound shift), Clarabel."""

    def __init__(self, qp: AxisQP) -> None:
        self.qp = qp
        self._probs: dict[tuple[int, float], tuple] = {}

    def _problem(self, N: int, shift: float):
        key = (N, shift)
        if key not in self._probs:
            qp = self.qp
            n, m = qp.n, qp.m
            z, v = cp.Variable((N + 1, n)), cp.Variable((N, m))
            xp, rp = cp.Parameter(n), cp.Parameter((N + 1, n))
            cons = [
                qp.E_H @ (xp - z[0]) <= qp.E_h + shift,
                z[1:] == z[:-1] @ qp.A.T + v @ qp.B.T,
                z[N] == rp[N],
            ]
            for i in range(n):
                if np.isfinite(qp.z_hi[i]):
                    cons.append(z[:N, i] <= qp.z_hi[i] + shift)
                if np.isfinite(qp.z_lo[i]):
                    cons.append(z[:N, i] >= qp.z_lo[i] - shift)
            for i in range(m):
                if np.isfinite(qp.v_hi[i]):
                    cons.append(v[:, i] <= qp.v_hi[i] + shift)
                if np.isfinite(qp.v_lo[i]):
                    cons.append(v[:, i] >= qp.v_lo[i] - shift)
            Lq, Lr = np.linalg.cholesky(qp.Q), np.linalg.cholesky(qp.R)
            obj = cp.sum_squares((z - rp) @ Lq) + cp.sum_squares(v @ Lr)
            if np.any(qp.Qe != 0.0):  # ||x - z_0||^2_Qe with Qe = L L' (eigen-factor: Qe may be singular)
                lam, U = np.linalg.eigh(qp.Qe)
                Le = U * np.sqrt(np.maximum(lam, 0.0))
                obj = obj + cp.sum_squares(Le.T @ (xp - z[0]))
            j0 = max(0, N - qp.Nt)
            if qp.has_terminal_phase and j0 < N:  # sum_{N-Nt<=j<N} ||z_j - r_j||^2_Qt (types.py)
                lam, U = np.linalg.eigh(qp.Qt)
                Lt = U * np.sqrt(np.maximum(lam, 0.0))
                obj = obj + cp.sum_squares((z[j0:N] - rp[j0:N]) @ Lt)
            self._probs[key] = (cp.Problem(cp.Minimize(obj), cons), z, v, xp, rp)
        return self._probs[key]

    def solve(self, x, r, N: int, shift: float = 0.0, refined: bool = False, slope=None) -> Truth:
        prob, z, v, xp, rp = self._problem(N, shift)
        xp.value, rp.value = x, stage_reference(r, slope, N)
        try:
            prob.solve(solver=cp.CLARABEL, **(CLARABEL_REFINED if refined else CLARABEL))
        except cp.SolverError:
            return Truth("solver_error", np.inf, None, None)
        if prob.status == "optimal":
            return Truth("optimal", float(prob.value), z.value.copy(), v.value.copy())
        return Truth(prob.status, np.inf, None, None)


@dataclass
class Tally:
    compared: int = 0
    feasible: int = 0
    infeasible: int = 0
    degenerate: int = 0
    refined: int = 0
    mismatches: int = 0
    max_dv0: float = 0.0
    max_dz0: float = 0.0
    max_dcost: float = 0.0
    active_start: int = 0
    active_middle: int = 0
    active_terminal: int = 0
    active_tube: int = 0

    def summary(self) -> str:
        return (
            f"compared={self.compared} feasible={self.feasible} infeasible={self.infeasible} "
            f"degenerate={self.degenerate} refined-truth={self.refined} mismatches={self.mismatches} "
            f"max|dv0|={self.max_dv0:.2e} max|dz0|={self.max_dz0:.2e} max dJ/max(1,|J|)={self.max_dcost:.2e} "
            f"active(start/middle/terminal/tube)="
            f"{self.active_start}/{self.active_middle}/{self.active_terminal}/{self.active_tube}"
        )


def _active_stages(qp: AxisQP, x, z, v) -> tuple[set[int], bool]:
    """Stages j < N with an active state or input bound, and whether a tube row is active."""
    N = v.shape[0]
    near = (np.abs(z[:N] - qp.z_hi) < ACTIVE_TOL) | (np.abs(z[:N] - qp.z_lo) < ACTIVE_TOL)
    near_v = (np.abs(v - qp.v_hi) < ACTIVE_TOL) | (np.abs(v - qp.v_lo) < ACTIVE_TOL)
    stages = set(np.flatnonzero(near.any(1) | near_v.any(1)).tolist())
    tube = bool(np.any(np.abs(qp.E_H @ (x - z[0]) - qp.E_h) < ACTIVE_TOL))
    return stages, tube


def compare(qp, sol, truth_solver: SparseClarabel, x, r, tally: Tally, slope=None) -> None:
    """Compare one HorizonSolution of the fast layer with the truth; asserts on disagreement."""
    N = sol.N
    tr = truth_solver.solve(x, r, N, slope=slope)
    tally.compared += 1
    assert np.isfinite(sol.cost) or not sol.feasible
    if tr.status not in ("optimal", "infeasible"):
        tally.degenerate += 1
        return
    if sol.feasible != (tr.status == "optimal"):
        # near-degenerate iff Clarabel's verdict flips when the bounds move by DEGENERATE_SHIFT
        probe = truth_solver.solve(
            x, r, N, shift=DEGENERATE_SHIFT if not sol.feasible else -DEGENERATE_SHIFT, slope=slope
        )
        if (probe.status == "optimal") == sol.feasible:
            tally.degenerate += 1
            return
        tally.mismatches += 1
        pytest.fail(f"axis {qp.name} N={N}: fast {sol.status}, Clarabel {tr.status}; x={x.tolist()}")
    if not sol.feasible:
        tally.infeasible += 1
        assert sol.z is None and sol.v is None and sol.cost == np.inf and sol.status == "infeasible"
        return
    tally.feasible += 1
    assert sol.z.shape == (N + 1, qp.n) and sol.v.shape == (N, qp.m)
    assert np.all(np.isfinite(sol.z)) and np.all(np.isfinite(sol.v))

    def deviations(tr: Truth) -> tuple[float, float, float]:
        return (
            float(np.max(np.abs(sol.v[0] - tr.v[0]))),
            float(np.max(np.abs(sol.z[0] - tr.z[0]))),
            abs(sol.cost - tr.cost) / max(1.0, abs(tr.cost)),
        )

    dv0, dz0, dJ = deviations(tr)
    if max(dv0, dz0, dJ) > TOL_AGREE:
        tr2 = truth_solver.solve(x, r, N, refined=True, slope=slope)
        if tr2.status == "optimal":
            tally.refined += 1
            dv0, dz0, dJ = deviations(tr2)
    tally.max_dv0, tally.max_dz0 = max(tally.max_dv0, dv0), max(tally.max_dz0, dz0)
    tally.max_dcost = max(tally.max_dcost, dJ)
    assert dv0 <= TOL_AGREE and dz0 <= TOL_AGREE and dJ <= TOL_AGREE, (
        f"axis {qp.name} N={N} ({sol.status}): dv0={dv0:.2e} dz0={dz0:.2e} dJ={dJ:.2e}"
    )
    # the fast plan itself is feasible and consistent (dynamics, terminal equality, tube)
    assert np.allclose(sol.z[1:], sol.z[:-1] @ qp.A.T + sol.v @ qp.B.T, atol=1e-9)
    assert np.allclose(sol.z[N], r[N], atol=1e-9)
    assert np.all(qp.E_H @ (x - sol.z[0]) <= qp.E_h + 1e-8)
    assert np.all(sol.z[:N] <= qp.z_hi + 1e-8) and np.all(sol.z[:N] >= qp.z_lo - 1e-8)
    assert np.all(sol.v <= qp.v_hi + 1e-8) and np.all(sol.v >= qp.v_lo - 1e-8)
    stages, tube = _active_stages(qp, x, sol.z, sol.v)
    tally.active_start += 0 in stages
    tally.active_middle += any(0 < j < N - 1 for j in stages)
    tally.active_terminal += (N - 1) in stages and N > 1
    tally.active_tube += tube
