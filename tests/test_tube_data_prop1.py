"""Proposition 1 with a tube designed from data (``rvhmpc tube --w-from ... --design``), on eq. (11).

The tube's W comes from the residuals of a synthetic step log (:mod:`wdata_synthetic`, every component
disturbed); the plant is the linear model x+ = A x + B u + G d with d drawn uniformly from that W's box
(half of the steps at a vertex, the worst case) on all three axes. Over a sequence of landings (a new
target whenever the plan arrives, N*_{k-1} = 1) every step must be feasible with the guarantee, and the
state must stay in the tube: x(k+1) - z_k(1) in E (the proof's candidate) and x(k) - z_0(k) in E (the
applied plan). The default suite runs a short version; the 10^4-step version is marked slow.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from wdata_synthetic import synthetic_log

from rvhmpc.experiments.wdata import design_from_data, load_step_log, propose_w
from rvhmpc.mpc.vhmpc import RobustVHMPC, StepStatus

AXES = ("x", "y", "z")


def _data_tubes(cfg, tmp_path):
    log, _ = synthetic_log(runs=2, steps=400, seed=11)
    path = tmp_path / "steps.json"
    path.write_text(json.dumps(log))
    proposals, _, _ = propose_w(cfg, load_step_log(path), 0.99)
    return design_from_data(cfg, proposals)


def _target(rng, x) -> dict[str, np.ndarray]:
    return {
        "x": np.array([x["x"][0] + rng.uniform(-1, 1), rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.2)]),
        "y": np.array([x["y"][0] + rng.uniform(-1, 1), rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.2)]),
        "z": np.array([x["z"][0] + rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3)]),
    }


def _inside(t, e) -> bool:
    return bool(np.all(np.asarray(t.E.A) @ e <= np.asarray(t.E.b) + 1e-8))


def _run(cfg, tubes, steps: int, seed: int) -> int:
    rng = np.random.default_rng(seed)
    ctl = RobustVHMPC.from_tubes(tubes, cfg.mpc)
    N1 = cfg.mpc.N_max + 1
    x = {a: np.zeros(tubes[a].n) for a in AXES}
    prev, refs, target = None, 0, None
    for k in range(steps):
        if prev is not None:
            for a in AXES:
                assert _inside(tubes[a], x[a] - prev[a]), f"step {k}: axis {a} left z_(k-1)(1) + E"
        first = k == 0 or ctl.N_prev == 1
        if first:
            target = _target(rng, x)
            ctl.reset()
            refs += 1
        res = ctl.step(x, {a: np.tile(target[a], (N1, 1)) for a in AXES})
        assert res.status is not StepStatus.SAFE_INPUT, f"step {k}: no feasible horizon"
        if not first:
            assert res.status is StepStatus.OPTIMAL and res.guarantee, f"step {k}: {res.status}"
        for a in AXES:
            assert _inside(tubes[a], x[a] - res.z[a][0]), f"step {k}: axis {a}: x - z_0 not in E"
        prev = {a: res.z[a][1] for a in AXES}
        for a in AXES:
            t = tubes[a]
            w = t.W.w_max
            d = rng.choice([-1.0, 1.0], size=w.shape) * w if rng.random() < 0.5 else rng.uniform(-w, w)
            x[a] = t.A @ x[a] + t.B @ np.atleast_1d(res.u[a]) + t.W.G @ d
    return refs


def test_proposition_1_with_the_data_tube_short(cfg, tmp_path):
    tubes = _data_tubes(cfg, tmp_path)
    assert all(t.w_source == "data" and np.all(t.W.w_max > 0) for t in tubes.values())
    assert _run(cfg, tubes, 1500, seed=0) >= 10


@pytest.mark.slow
def test_proposition_1_with_the_data_tube_10k(cfg, tmp_path):
    tubes = _data_tubes(cfg, tmp_path)
    assert _run(cfg, tubes, 10_000, seed=1) >= 60
