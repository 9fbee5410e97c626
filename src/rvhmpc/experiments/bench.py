"""``rvhmpc bench``: wall time of the whole controller step on replayed landings, against peers in the
same run.

What is measured: seeded closed-loop landings (RotorPy if installed, else the linear plant) are recorded
once (axis states x(k) and references r(k + j)); every row then replays those steps.

- ``fast``: the whole step of :class:`rvhmpc.mpc.vhmpc.RobustVHMPC` with ``solver="fast"`` (one compiled
  call: 3 axes, the window of eq. 7g with its own evolution for the given dN, proofs, pick, input) by
  :meth:`~rvhmpc.mpc.vhmpc.RobustVHMPC.step_into`, which returns what the DAQP loop returns, (N*, u);
- ``fast-step``: the same step by :meth:`~rvhmpc.mpc.vhmpc.RobustVHMPC.step` (a second controller), which
  also builds the :class:`~rvhmpc.mpc.result.StepResult` (its per-horizon tables, lazily);
- ``daqp-loop``: the peer a careful engineer would write: a Python loop over persistent, warm-started
  ``daqp.Model`` objects (one per axis and horizon, the same condensed QPs), solving the horizons the fast
  step evaluated, then the eq. (13) pick and the input;
- ``acados``: when ``acados_template`` is importable (optional; not on PyPI as a complete install); else
  skipped with a note;
- ``reference`` (Clarabel, sparse) and ``cvxpy`` (cvxpy + OSQP, one parametrised problem per horizon):
  slow baselines, timed on an evenly spaced subset of the steps.

``fast`` and ``daqp-loop`` are **interleaved step by step** (machine noise hits both alike) and the replay
is repeated ``repeats`` times; each ratio is reported as its median over the repetitions with the min-max
spread. The first control step of a fresh process is measured in a subprocess (construction, which loads
the compiled kernels, is timed separately). Where a target of issue 12 is missed, the report says which
part of the step bounds it (compiled call vs Python wrapper, and how the horizons were settled).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rvhmpc.config import Config
from rvhmpc.experiments.bench_peers import CvxpySolver, DaqpLoop, acados_note
from rvhmpc.mpc.reference import ReferenceSolver
from rvhmpc.mpc.types import AxisQP
from rvhmpc.mpc.vhmpc import RobustVHMPC
from rvhmpc.tube.design import AxisTube

__all__ = [
    "BenchResult",
    "BenchRow",
    "BenchSettings",
    "CvxpySolver",
    "format_bench",
    "record_replay",
    "run_bench",
]

log = logging.getLogger(__name__)

DN_VALUES: tuple[int | str, ...] = (0, 1, 2, 4, 10, "all")
#: Issue 12 targets per control step (3 axes): (median, p99) [ms] and the speed-up over the DAQP loop.
TARGETS = {"all": (0.2, 0.5, 4.0), 1: (0.05, 0.2, 2.0)}
Replay = Sequence[tuple[Mapping[str, np.ndarray], Mapping[str, np.ndarray]]]


@dataclass(frozen=True)
class BenchSettings:
    """What :func:`run_bench` measures.

    Attributes
    ----------
    dN_values : tuple of int or "all"
    repeats : int            replays of the interleaved fast / daqp-loop rows (ratios: spread over these).
    max_slow_steps : int     steps timed for the reference and cvxpy rows (0: skip them).
    first_step : bool        measure the first step of a fresh process (a subprocess).
    """

    dN_values: tuple[int | str, ...] = DN_VALUES
    repeats: int = 3
    max_slow_steps: int = 40
    first_step: bool = True

    def __post_init__(self) -> None:
        if self.repeats < 1:
            raise ValueError(f"repeats: must be >= 1, got {self.repeats}")
        for d in self.dN_values:
            if d != "all" and not (isinstance(d, int) and d >= 0):
                raise ValueError(f"dN_values: each must be an integer >= 0 or 'all', got {d!r}")


@dataclass(frozen=True)
class BenchRow:
    """One row: per control step (3 axes), over the last repetition; ``ratio`` = row median / fast median
    (median over repetitions), ``ratio_lo``/``ratio_hi`` its spread."""

    solver: str
    dN: int | str
    horizons: float
    qps: float
    steps: int
    median_ms: float
    p99_ms: float
    max_ms: float
    ratio: float
    ratio_lo: float
    ratio_hi: float


@dataclass(frozen=True)
class StepProfile:
    """Where the fast step's time goes (medians per step) and how horizons were settled (per step)."""

    dN: int | str
    compiled_ms: float
    wrapper_ms: float
    settled: dict[str, float]


@dataclass(frozen=True)
class BenchResult:
    """Everything :func:`run_bench` measured."""

    rows: tuple[BenchRow, ...]
    profiles: tuple[StepProfile, ...]
    replay_steps: int
    fast_offline_bytes: int
    first_step: dict[str, float] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    verdicts: tuple[str, ...] = ()

    def to_json(self) -> dict:
        return dataclasses.asdict(self)


def record_replay(
    cfg: Config, tubes: Mapping[str, AxisTube], n_landings: int = 3, seed: int = 0
) -> list[tuple]:
    """States and references of seeded closed-loop landings (Table III starts), as (x, r) per step."""
    from rvhmpc.experiments.campaign import table_iii_offsets
    from rvhmpc.experiments.landing import run_landing

    try:
        import rotorpy  # noqa: F401

        plant = "rotorpy"
    except ImportError:
        plant = "linear"
    cfg = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, plant=plant))
    steps = []
    for i, off in enumerate(table_iii_offsets(seed, n_landings)):
        c = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, seed=seed + i))
        res = run_landing(c, tubes, initial_offset=np.array(off))
        steps += [(s.x, s.ref) for s in res.steps]
    log.info("replay: %d steps from %d %s landings", len(steps), n_landings, plant)
    return steps


def _stats(ms: Sequence[float]) -> tuple[float, float, float]:
    t = np.asarray(ms)
    return float(np.median(t)), float(np.percentile(t, 99)), float(np.max(t))


def _interleaved(cfg: Config, qps, u_max, replay: Replay, dN, repeats: int):
    """fast (``step_into``), fast-step (``step``, a second controller) and daqp-loop, step by step,
    ``repeats`` times; per-step times [ms] and the profile of the ``step_into`` controller."""
    d = None if dN == "all" else int(dN)
    ctl = RobustVHMPC(qps, gamma=cfg.mpc.gamma, dN=d, solver="fast", u_max=u_max)
    full = RobustVHMPC(qps, gamma=cfg.mpc.gamma, dN=d, solver="fast", u_max=u_max)
    loop = DaqpLoop(qps, cfg.mpc.gamma, u_max)
    u_out = {a: np.zeros(qp.m) for a, qp in qps.items()}
    reps = []
    eng = ctl.engine
    for _ in range(repeats):
        ctl.reset()
        full.reset()
        tf, td, ts, ev, comp = [], [], [], [], []
        c0 = _settled(eng)
        for x, r in replay:
            k0 = eng.stats.times["kernel"]
            t0 = time.perf_counter()
            ctl.step_into(x, r, u_out)
            t1 = time.perf_counter()
            evaluated = tuple(sorted(ctl.last_record.order.tolist()))
            t2 = time.perf_counter()
            loop.step(x, r, evaluated)
            t3 = time.perf_counter()
            full.step(x, r)
            t4 = time.perf_counter()
            tf.append(1e3 * (t1 - t0))
            td.append(1e3 * (t3 - t2))
            ts.append(1e3 * (t4 - t3))
            comp.append(1e3 * (eng.stats.times["kernel"] - k0))
            ev.append(evaluated)
        settled = {k: (v - c0.get(k, 0)) / len(replay) for k, v in _settled(eng).items()}
        reps.append((tf, td, ev, comp, settled, ts))
    return reps, eng.nbytes()


def _settled(engine) -> dict[str, int]:
    out: dict[str, int] = {}
    for c in engine.counts().values():
        for k, v in c.items():
            out[k] = out.get(k, 0) + v
    return out


def _slow_rows(qps, replay: Replay, evaluated, dN, med_fast: float, max_steps: int) -> list[BenchRow]:
    idx = np.unique(np.linspace(0, len(replay) - 1, min(max_steps, len(replay))).astype(int))
    rows = []
    for name, cls in (("reference", ReferenceSolver), ("cvxpy", CvxpySolver)):
        solvers = {a: cls(qp) for a, qp in qps.items()}
        if name == "cvxpy":  # build every problem outside the timed loop
            x0, r0 = replay[idx[0]]
            for a in qps:
                solvers[a].solve(x0[a], r0[a], range(1, next(iter(qps.values())).N_max + 1))
        st = []
        for i in idx:
            x, r = replay[i]
            t0 = time.perf_counter()
            for a in qps:
                solvers[a].solve(x[a], r[a], evaluated[i])
            st.append(1e3 * (time.perf_counter() - t0))
        m, p, mx = _stats(st)
        nh = float(np.mean([len(evaluated[i]) for i in idx]))
        rows.append(
            BenchRow(name, dN, nh, len(qps) * nh, len(st), m, p, mx, m / med_fast, m / med_fast, m / med_fast)
        )
    return rows


def _first_step(cfg_path: str | None, replay: Replay, dN, processes: int = 3) -> dict[str, float]:
    """The first control step of a fresh process (``processes`` subprocesses; medians of their figures)
    against the first step of a new controller in the same, by then warm, process."""
    x0, r0 = replay[0]
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        inp = Path(tmp) / "step.json"
        inp.write_text(
            json.dumps(
                {
                    "x": {a: v.tolist() for a, v in x0.items()},
                    "r": {a: np.asarray(v).tolist() for a, v in r0.items()},
                    "config": cfg_path,
                    "dN": dN,
                }
            )
        )
        code = "from rvhmpc.experiments.bench_peers import first_step_probe as f; f()"
        env = dict(os.environ, RVHMPC_BENCH_INPUT=str(inp))
        for _ in range(processes):
            out = subprocess.run(
                [sys.executable, "-c", code],
                capture_output=True,
                text=True,
                env=env,
                timeout=900,
                check=False,
            )
            if out.returncode != 0:
                log.warning("first-step probe failed: %s", out.stderr.strip().splitlines()[-1:])
                continue
            runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    if not runs:
        return {}
    out = {k: float(np.median([r_[k] for r_ in runs])) for k in runs[0]}
    out["processes"] = float(len(runs))
    return out


def run_bench(
    cfg: Config,
    tubes: Mapping[str, AxisTube],
    replay: Replay,
    settings: BenchSettings = BenchSettings(),
    cfg_path: str | None = None,
) -> BenchResult:
    """Time the rows of the module docstring on ``replay`` for each dN of ``settings``."""
    qps = {a: AxisQP.from_tube(t, cfg.mpc.N_max) for a, t in tubes.items()}
    u_max = {a: t.u_max for a, t in tubes.items()}
    rows: list[BenchRow] = []
    profiles: list[StepProfile] = []
    notes = [acados_note()]
    nbytes = 0
    for dN in settings.dN_values:
        reps, nbytes = _interleaved(cfg, qps, u_max, replay, dN, settings.repeats)
        tf, td, ev, comp, settled, ts = reps[-1]
        ratios = [float(np.median(r[1]) / np.median(r[0])) for r in reps]
        sratios = [float(np.median(r[5]) / np.median(r[0])) for r in reps]
        nh = float(np.mean([len(e) for e in ev]))
        mf, pf, xf = _stats(tf)
        rows.append(BenchRow("fast", dN, nh, len(qps) * nh, len(tf), mf, pf, xf, 1.0, 1.0, 1.0))
        ms_, ps_, xs_ = _stats(ts)
        rows.append(
            BenchRow(
                "fast-step",
                dN,
                nh,
                len(qps) * nh,
                len(ts),
                ms_,
                ps_,
                xs_,
                float(np.median(sratios)),
                min(sratios),
                max(sratios),
            )
        )
        md, pd, xd = _stats(td)
        rows.append(
            BenchRow(
                "daqp-loop",
                dN,
                nh,
                len(qps) * nh,
                len(td),
                md,
                pd,
                xd,
                float(np.median(ratios)),
                min(ratios),
                max(ratios),
            )
        )
        cm = float(np.median(comp))
        profiles.append(StepProfile(dN, cm, float(np.median(np.asarray(tf) - np.asarray(comp))), settled))
        if settings.max_slow_steps > 0:
            rows += _slow_rows(qps, replay, ev, dN, mf, settings.max_slow_steps)
        log.info("dN=%s done", dN)
    first = _first_step(cfg_path, replay, "all") if settings.first_step else {}
    res = BenchResult(tuple(rows), tuple(profiles), len(replay), int(nbytes), first, tuple(notes))
    return dataclasses.replace(res, verdicts=tuple(_verdicts(res)))


def _verdicts(res: BenchResult) -> list[str]:
    """Issue 12's targets against the measured rows; a missed target names what bounds it."""
    out = []
    for dN, (tmed, tp99, tratio) in TARGETS.items():
        fast = next((r for r in res.rows if r.solver == "fast" and r.dN == dN), None)
        peer = next((r for r in res.rows if r.solver == "daqp-loop" and r.dN == dN), None)
        prof = next((p for p in res.profiles if p.dN == dN), None)
        if fast is None or peer is None:
            continue
        ok = fast.median_ms <= tmed and fast.p99_ms <= tp99 and peer.ratio >= tratio
        line = (
            f"dN={dN}: median {fast.median_ms:.3f} ms (target {tmed}), p99 {fast.p99_ms:.3f} ms (target "
            f"{tp99}), {peer.ratio:.2f}x the DAQP loop (target {tratio}x): {'met' if ok else 'MISSED'}"
        )
        if not ok and prof is not None:
            line += (
                f"; bound by the compiled call {prof.compiled_ms:.3f} ms + Python wrapper "
                f"{prof.wrapper_ms:.3f} ms per step (median)"
            )
        out.append(line)
    if res.first_step:
        f = res.first_step
        ratio = f["first_ms"] / f["warm_ms"]
        out.append(
            f"first step of a fresh process {f['first_ms']:.3f} ms vs the first step of a new "
            f"controller in a warm process {f['warm_ms']:.3f} ms ({ratio:.2f}x, target <= 2x: "
            f"{'met' if ratio <= 2.0 else 'MISSED'}); the same step re-solved warm "
            f"{f.get('resolve_ms', float('nan')):.3f} ms; construction {f['construct_s']:.2f} s "
            "(loads the compiled kernels)"
        )
    out.append(
        f"offline data {res.fast_offline_bytes / 1e6:.2f} MB (target < 10 MB: "
        f"{'met' if res.fast_offline_bytes < 10e6 else 'MISSED'})"
    )
    return out


def format_bench(res: BenchResult) -> str:
    """The rows, the profile and the verdicts as text."""
    head = (
        f"{'solver':<11}{'dN':>5}{'horizons':>10}{'QPs':>7}{'steps':>7}{'median ms':>11}{'p99 ms':>10}"
        f"{'max ms':>10}{'x fast':>9}{'spread':>14}"
    )
    lines = [head, "-" * len(head)]
    for r in res.rows:
        spread = f"{r.ratio_lo:.2f}-{r.ratio_hi:.2f}" if r.solver in ("daqp-loop", "fast-step") else ""
        lines.append(
            f"{r.solver:<11}{r.dN!s:>5}{r.horizons:>10.1f}{r.qps:>7.1f}{r.steps:>7d}{r.median_ms:>11.3f}"
            f"{r.p99_ms:>10.3f}{r.max_ms:>10.3f}{r.ratio:>9.2f}{spread:>14}"
        )
    lines.append("")
    lines.append(
        "fast step profile (median per step): compiled call | Python wrapper | horizons settled by (per step)"
    )
    for p in res.profiles:
        top = ", ".join(f"{k} {v:.1f}" for k, v in sorted(p.settled.items(), key=lambda kv: -kv[1]) if v)
        lines.append(f"  dN={p.dN!s:>4}: {p.compiled_ms:.3f} ms | {p.wrapper_ms:.3f} ms | {top}")
    lines += [f"note: {n}" for n in res.notes if n]
    lines += [f"target: {v}" for v in res.verdicts]
    return "\n".join(lines) + "\n"


def check_output_path(path: str | None) -> None:
    """Raise ValueError naming ``--json`` if ``path`` cannot be written (checked before any work)."""
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"--json: {path} is a directory; give a file name")
    if not p.parent.exists():
        raise ValueError(f"--json: the directory {p.parent} does not exist")


def write_json(res: BenchResult, path: str, wall_s: float) -> None:
    payload = res.to_json()
    payload["wall_time_s"] = wall_s
    Path(path).write_text(
        json.dumps(
            payload, indent=1, default=lambda o: None if isinstance(o, float) and math.isnan(o) else str(o)
        )
    )
