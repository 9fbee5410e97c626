"""Numerics of the tube-offset term ||x - z_0||^2_{Qe}, Qe = w Q (mpc.tube_offset_weight), on the real tubes.

Prints, per axis and weight w:

* the condition number of the reduced Hessian Z'H_N Z over N = 1..N_max (the offline maps refuse
  > condensed.MAX_REDUCED_HESSIAN_COND = 1e12);
* on seeded landing-like instances (tests/test_mpc_real_tubes.py), every horizon solved by the compiled
  kernel (FastSolver, numba backend), the **verification margins** measured independently of the kernel:
  the largest constraint violation of the returned plans (the kernel accepts <= TOL_PRIMAL = 1e-9), the
  KKT stationarity residual with multipliers fitted by least squares on the rows within 1e-9 of a bound
  (relative to max(1, |H y|, |f|)), the smallest fitted multiplier (relative to 1 + max |mu|; the kernel
  accepts >= -TOL_DUAL = -1e-9; tiny values are weakly active rows), the largest multiplier, and the
  kernel's path counters (verification failures, cold retries and DAQP fallbacks are the places where a
  too-stiff problem would show).

Run: ``PYTHONPATH=src python benchmarks/tube_offset_numerics.py [--instances 100] [--weights 0,1,1000,...]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_mpc_real_tubes import landing_instance  # noqa: E402

from rvhmpc.config import load_config  # noqa: E402
from rvhmpc.mpc.condensed import condense  # noqa: E402
from rvhmpc.mpc.fast import FastSolver  # noqa: E402
from rvhmpc.mpc.types import AxisQP, stage_reference  # noqa: E402
from rvhmpc.tube import cached_tubes  # noqa: E402

ACTIVE = 1e-9  # a row counts as active within this distance of its bound


def reduced_conds(c) -> np.ndarray:
    out = []
    for N in range(1, c.N_max + 1):
        d = c.d(N)
        Vt = np.linalg.svd(c.Phi[N][:, :d])[2]
        Z = Vt[c.n :].T
        out.append(np.linalg.cond(Z.T @ c.H[N - 1, :d, :d] @ Z))
    return np.array(out)


def margins(qp, c, x, r, s, sol) -> tuple[float, float, float, float]:
    """(max violation, relative stationarity residual, min mu / (1 + max|mu|), max |mu|) of one plan."""
    N, n = sol.N, qp.n
    d = c.d(N)
    y = np.r_[sol.z[0], sol.v.ravel()]
    yp = np.zeros(c.D)
    yp[:d] = y
    vals = c.Mv @ yp
    lo, hi = c.lo[N - 1].copy(), c.hi[N - 1].copy()
    lo[c.toff : c.dummy] = qp.E_H @ x - qp.E_h
    viol = float(np.max(np.maximum(lo - vals, vals - hi)))
    rN = stage_reference(r, s, N)
    f = -2.0 * c.PhiQ[:d, : (N + 1) * n] @ rN.ravel()
    f[:n] -= 2.0 * qp.Qe @ x
    g = c.H[N - 1, :d, :d] @ y + f  # = sum_active mu_k sg_k a_k + C' nu at the optimum
    rows, sides = [], []
    for k in range(c.L1 - 1):
        if np.isfinite(lo[k]) and abs(vals[k] - lo[k]) <= ACTIVE:
            rows.append(k)
            sides.append(1.0)
        elif np.isfinite(hi[k]) and abs(hi[k] - vals[k]) <= ACTIVE:
            rows.append(k)
            sides.append(-1.0)
    Aact = (c.Mv[rows, :d] * np.array(sides)[:, None]).T if rows else np.zeros((d, 0))
    M = np.c_[Aact, c.Phi[N][:, :d].T]
    coef = np.linalg.lstsq(M, g, rcond=None)[0]
    scale = max(1.0, float(np.max(np.abs(c.H[N - 1, :d, :d] @ y))), float(np.max(np.abs(f))))
    res = float(np.max(np.abs(M @ coef - g))) / scale
    mu = coef[: len(rows)]
    mmax = float(np.max(np.abs(mu), initial=0.0))
    return viol, res, (float(np.min(mu)) if mu.size else np.inf) / (1.0 + mmax), mmax


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", type=int, default=100)
    ap.add_argument("--weights", default="0,1,10,100,1000,10000,100000")
    ap.add_argument("--seed", type=int, default=2024)
    args = ap.parse_args()
    cfg = load_config()
    tubes = cached_tubes(cfg)
    ws = [float(w) for w in args.weights.split(",")]
    print(
        f"{'axis':<5}{'w':>9}{'cond max':>10}{'horizons':>10}{'max viol':>10}{'stat res':>10}"
        f"{'min mu':>10}{'max |mu|':>10}  kernel paths (verify-failed / cold-retry / DAQP fallback)"
    )
    for a, t in tubes.items():
        for w in ws:
            qp = AxisQP.from_tube(t, cfg.mpc.N_max, w)
            c = condense(qp)
            cond = reduced_conds(c).max()
            fast = FastSolver(qp)
            rng = np.random.default_rng(args.seed)
            worst = np.array([-np.inf, 0.0, np.inf, 0.0])
            count = 0
            hs = list(range(1, qp.N_max + 1))
            for _ in range(args.instances):
                x, r, s = landing_instance(qp, rng)
                for sol in fast.solve(x, r, hs, slope=s):
                    if sol.feasible:
                        v, res, mmin, mmax = margins(qp, c, x, r, s, sol)
                        worst = np.array(
                            [max(worst[0], v), max(worst[1], res), min(worst[2], mmin), max(worst[3], mmax)]
                        )
                        count += 1
            k = fast.counts
            paths = (
                f"{k['kernel-verify-failed']} / {k['kernel-cold-retry']} / "
                f"{k['daqp'] + k['daqp-infeasible'] + k['solver-error']}"
            )
            print(
                f"{a:<5}{w:>9g}{cond:>10.3g}{count:>10d}{worst[0]:>10.1e}{worst[1]:>10.1e}{worst[2]:>10.1e}"
                f"{worst[3]:>10.3g}  {paths}"
            )


if __name__ == "__main__":
    main()
