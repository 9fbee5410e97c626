"""Micro-benchmark of the fast exact per-horizon solver against a parametrised cvxpy + OSQP baseline.

A closed loop of the three decoupled UAV axes (x, y: 3 states, z: 2 states; Table I weights, dt = 0.05 s,
N_max = 30, box tubes, tightened bounds) lands on a moving deck with the horizon search of eq. (8)/(12)
(Delta N = 1, gamma = 0.5). The recorded sequence of (x, r) -- which activates state, input and tube
constraints and has infeasible short horizons -- is then replayed:

* "all": every horizon 1..30 on every axis at every step (the paper's "All" row);
* "3":   the three candidate horizons of the Delta N = 1 search.

Per replayed step (all three axes) it prints the median and p99 wall time of the fast solver, the same for
the baseline (one cvxpy Parameter problem per axis and horizon, built once, OSQP warm-started; timed on a
subsample of the steps because it is slow), the ratio, where the fast solver's time goes and its offline
memory. Run:  python benchmarks/bench_fast_solver.py [--episodes 10] [--baseline-steps 40] [--repeats 3]
[--backend numba|daqp] (the closed loop is always recorded with the default solver).

This exercises the per-horizon solver (:class:`rvhmpc.mpc.fast.FastSolver`) on box tubes; the whole
controller step on the real tubes, against a DAQP loop, is ``rvhmpc bench``.
"""

from __future__ import annotations

import argparse
import gc
import logging
import time

import numpy as np

from rvhmpc.models import axis_model, dlqr
from rvhmpc.mpc.fast import FastSolver, FastSolverSettings
from rvhmpc.mpc.types import AxisQP

logger = logging.getLogger("bench_fast_solver")

DT = 0.05
N_MAX = 30
GAMMA = 0.5
DELTA_N = 1
G0 = 9.81
TARGETS_MS = {"all": (0.5, 1.5), "3": (0.1, None)}  # median, p99 per step (3 axes)
SPEEDUP_TARGET = 100.0


def make_axis(name: str) -> AxisQP:
    """UAV axis of eq. (11), LQR tube gain, box tube E, bounds tightened by E and K E."""
    if name == "z":
        Q, R, eh = np.diag([30.0, 10.0]), np.array([[2.0]]), np.array([0.1, 0.05])
        z_max, u_max = np.array([np.inf, 1.5]), np.array([4.0])
    else:
        Q, R, eh = np.diag([2.0, 2.0, 0.8]), np.array([[6.0]]), np.array([0.1, 0.05, 0.03])
        z_max, u_max = np.array([np.inf, 2.0, 0.6]), np.array([2.0])
    d = axis_model(name, G0).discretize(DT)
    A, B = d.A, d.B
    K, _ = dlqr(A, B, Q, R)
    n = A.shape[0]
    zt, ut = z_max - eh, u_max - np.abs(K) @ eh
    E_H, E_h = np.vstack([np.eye(n), -np.eye(n)]), np.r_[eh, eh]
    return AxisQP(name, A, B, K, E_H, E_h, -zt, zt, -ut, ut, Q, R, N_MAX)


def reference(axis: str, k: int, deck: dict) -> np.ndarray:
    """(N_max+1, n) target states from step k: deck position/velocity, deck attitude, touchdown speed."""
    t = DT * (k + np.arange(N_MAX + 1))
    p0, v, ang = deck[axis]
    if axis == "z":
        return np.c_[p0 + v * t, np.full_like(t, v - 0.35)]
    return np.c_[p0 + v * t, np.full_like(t, v), np.full_like(t, ang)]


def record(axes: dict[str, AxisQP], episodes: int, seed: int) -> list[tuple[dict, dict, list[int]]]:
    """Closed-loop landings driven by the fast solver; returns (x, r, candidate horizons) per step."""
    rng = np.random.default_rng(seed)
    solvers = {a: FastSolver(q) for a, q in axes.items()}
    steps = []
    for _ in range(episodes):
        deck = {
            "x": (0.0, rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.2)),
            "y": (0.0, rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.2)),
            "z": (0.0, rng.uniform(-0.1, 0.1), 0.0),
        }
        x = {
            "x": np.array([rng.choice([-1, 1]) * rng.uniform(0.5, 1.5), 0.0, 0.0]),
            "y": np.array([rng.choice([-1, 1]) * rng.uniform(0.5, 1.5), 0.0, 0.0]),
            "z": np.array([rng.uniform(0.5, 1.5), 0.0]),
        }
        n_prev = None
        for k in range(200):
            r = {a: reference(a, k, deck) for a in axes}
            if n_prev is None:
                hs = list(range(1, N_MAX + 1))
            else:
                hs = [N for N in range(n_prev - 1 - DELTA_N, n_prev + DELTA_N) if 1 <= N <= N_MAX] or [1]
            sols = {a: solvers[a].solve(x[a], r[a], hs) for a in axes}
            J = [GAMMA * N + sum(sols[a][i].cost for a in axes) for i, N in enumerate(hs)]
            i = int(np.argmin(J))
            if not np.isfinite(J[i]):
                break
            N = hs[i]
            window = [M for M in range(N - DELTA_N, N + DELTA_N + 1) if 1 <= M <= N_MAX]
            steps.append(({a: x[a].copy() for a in axes}, r, hs if n_prev is not None else window))
            for a, qp in axes.items():
                s = sols[a][i]
                u = s.v[0] + qp.K @ (x[a] - s.z[0])
                w = rng.uniform(-1, 1, size=qp.n) * np.r_[5e-4, 2e-3, 0.0][: qp.n]
                x[a] = qp.A @ x[a] + qp.B @ u + w
            n_prev = N
            if N <= 1:
                break
    return steps


class OsqpBaseline:
    """Sparse problem per horizon as a cvxpy Parameter problem (built once), solved by OSQP."""

    def __init__(self, qp: AxisQP) -> None:
        import cvxpy as cp

        self.cp = cp
        self.probs = {}
        n, m = qp.n, qp.m
        Lq, Lr = np.linalg.cholesky(qp.Q), np.linalg.cholesky(qp.R)
        for N in range(1, N_MAX + 1):
            z, v = cp.Variable((N + 1, n)), cp.Variable((N, m))
            xp, rp = cp.Parameter(n), cp.Parameter((N + 1, n))
            cons = [qp.E_H @ (xp - z[0]) <= qp.E_h, z[1:] == z[:-1] @ qp.A.T + v @ qp.B.T, z[N] == rp[N]]
            for i in range(n):
                if np.isfinite(qp.z_hi[i]):
                    cons += [z[:N, i] <= qp.z_hi[i], z[:N, i] >= qp.z_lo[i]]
            cons += [v <= qp.v_hi, v >= qp.v_lo]
            obj = cp.sum_squares((z - rp) @ Lq) + cp.sum_squares(v @ Lr)
            self.probs[N] = (cp.Problem(cp.Minimize(obj), cons), xp, rp)

    def solve(self, x: np.ndarray, r: np.ndarray, horizons: list[int]) -> list[float]:
        out = []
        for N in horizons:
            prob, xp, rp = self.probs[N]
            xp.value, rp.value = x, r[: N + 1]
            prob.solve(solver=self.cp.OSQP, warm_start=True)
            out.append(prob.value if prob.status == "optimal" else np.inf)
        return out


def replay_fast(
    axes, steps, mode: str, repeats: int, backend: str
) -> tuple[np.ndarray, dict[str, FastSolver]]:
    """Per-step wall times [s] of the fast solver (fresh solvers per repeat, replayed in order)."""
    times = []
    all_h = list(range(1, N_MAX + 1))
    settings = FastSolverSettings(backend=backend)
    warm = {a: FastSolver(q, settings) for a, q in axes.items()}  # compile / load the numba cache once
    for a in axes:
        warm[a].solve(steps[0][0][a], steps[0][1][a], all_h)
    for _ in range(repeats):
        solvers = {a: FastSolver(q, settings) for a, q in axes.items()}
        gc.collect()
        for x, r, hs in steps:
            h = all_h if mode == "all" else hs
            t = time.perf_counter()
            for a in axes:
                solvers[a].solve(x[a], r[a], h)
            times.append(time.perf_counter() - t)
    return np.array(times), solvers


def replay_baseline(axes, steps, mode: str, n_steps: int) -> np.ndarray:
    base = {a: OsqpBaseline(q) for a, q in axes.items()}
    all_h = list(range(1, N_MAX + 1))
    idx = np.linspace(0, len(steps) - 1, min(n_steps, len(steps))).astype(int)
    times = []
    for i in idx:
        x, r, hs = steps[i]
        h = all_h if mode == "all" else hs
        t = time.perf_counter()
        for a in axes:
            base[a].solve(x[a], r[a], h)
        times.append(time.perf_counter() - t)
    return np.array(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--baseline-steps", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--backend", choices=("numba", "daqp"), default="numba")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)

    axes = {a: make_axis(a) for a in ("x", "y", "z")}
    steps = record(axes, args.episodes, args.seed)
    print(f"recorded {len(steps)} closed-loop steps ({args.episodes} landings), replayed {args.repeats}x")
    mem = sum(FastSolver(q).nbytes() for q in axes.values())
    print(f"offline memory, 3 axes x 30 horizons: {mem} bytes ({mem / 2**20:.2f} MiB, w/o DAQP internals)")

    for mode, label in (("all", "30 horizons x 3 axes"), ("3", "3 horizons x 3 axes")):
        tf, solvers = replay_fast(axes, steps, mode, args.repeats, args.backend)
        if args.baseline_steps:
            tb = replay_baseline(axes, steps, mode, args.baseline_steps)
        else:
            tb = np.array([np.nan])
        med, p99 = np.median(tf) * 1e3, np.percentile(tf, 99) * 1e3
        bmed, bp99 = np.median(tb) * 1e3, np.percentile(tb, 99) * 1e3
        tmed, tp99 = TARGETS_MS[mode]
        print(f"\n== {label} (per step, backend {next(iter(solvers.values())).backend}) ==")
        print(f"  fast      median {med:8.3f} ms   p99 {p99:8.3f} ms   mean {tf.mean() * 1e3:8.3f} ms")
        print(f"  cvxpy+OSQP median {bmed:8.3f} ms   p99 {bp99:8.3f} ms   ({tb.size} steps)")
        print(f"  speed-up (median) {bmed / med:8.1f}x   (target >= {SPEEDUP_TARGET:.0f}x)")
        verdict = "met" if med <= tmed and (tp99 is None or p99 <= tp99) else "MISSED"
        print(f"  target median <= {tmed} ms" + (f", p99 <= {tp99} ms" if tp99 else "") + f": {verdict}")
        n_calls = len(steps)  # per axis in the last repeat
        print("  where the time goes (last repeat, per step and axis, microseconds):")
        for a, s in solvers.items():
            stage = "  ".join(f"{k}={v / n_calls * 1e6:.1f}" for k, v in s.times.items())
            print(f"    {a}: {stage}")
            total = sum(s.counts.values())
            paths = "  ".join(f"{k}={v / total:.1%}" for k, v in sorted(s.counts.items()))
            print(f"       settled by: {paths}")
            if s.backend == "numba":
                n_h = len(steps) * (N_MAX if mode == "all" else 3)
                print(f"       dual iterations per horizon solve: {s.backend_impl.packed.iters(0) / n_h:.2f}")


if __name__ == "__main__":
    main()
