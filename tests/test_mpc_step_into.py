"""``RobustVHMPC.step_into``: the applied input and N* of ``step``, bit for bit, written in place."""

from __future__ import annotations

import numpy as np
import pytest
from test_mpc_compile import _reference  # the drifting, heaving deck of the compile tests

from rvhmpc.mpc.result import StepStatus
from rvhmpc.mpc.vhmpc import RobustVHMPC

pytest.importorskip("numba")


def _pair(tubes, axis_qps, dN):
    um = {a: t.u_max for a, t in tubes.items()}
    return RobustVHMPC(axis_qps, dN=dN, u_max=um), RobustVHMPC(axis_qps, dN=dN, u_max=um)


@pytest.mark.parametrize("dN, scale, slope", [(1, 1.0, False), (None, 1.0, True), (1, 50.0, False)])
def test_step_into_equals_step(tubes, axis_qps, dN, scale, slope):
    """Same u (bit for bit), N* and N*_{k-1} as ``step`` along a closed loop; scale 50: disturbances far
    outside W, so steps without a plan (the safe input from the kept plan) occur too."""
    ref_ctl, into_ctl = _pair(tubes, axis_qps, dN)
    rng = np.random.default_rng(5)
    x = {"x": np.array([-1.2, 0.0, 0.0]), "y": np.array([0.6, 0.0, 0.0]), "z": np.array([1.4, 0.0])}
    u_out = {a: np.full(t.B.shape[1], np.nan) for a, t in tubes.items()}
    statuses = set()
    for k in range(40):
        r, s = _reference(k, slope and k % 2 == 0)
        res = ref_ctl.step(x, r, slope=s)
        N = into_ctl.step_into(x, r, u_out, slope=s)
        statuses.add(res.status)
        assert N == res.N and into_ctl.N_prev == ref_ctl.N_prev
        for a in u_out:
            assert np.array_equal(u_out[a], res.u[a]), (k, a)
        if res.target_reached:
            break
        for a, t in tubes.items():
            d = rng.uniform(-1, 1, size=t.W.dim) * t.W.w_max * scale
            x[a] = t.A @ x[a] + t.B @ res.u[a] + t.W.G @ d
    assert k >= 10
    if scale > 1.0:
        assert statuses - {StepStatus.OPTIMAL}, statuses


def test_step_into_invalid_input_and_reference_solver(tubes, axis_qps):
    """A NaN state gives the safe input (as ``step``); a non-fast solver goes through ``step``."""
    ref_ctl, into_ctl = _pair(tubes, axis_qps, 1)
    x = {"x": np.array([-1.2, 0.0, 0.0]), "y": np.array([0.6, 0.0, 0.0]), "z": np.array([1.4, 0.0])}
    u_out = {a: np.zeros(t.B.shape[1]) for a, t in tubes.items()}
    r, _ = _reference(0, False)
    res = ref_ctl.step(x, r)
    assert into_ctl.step_into(x, r, u_out) == res.N > 0
    bad = dict(x, z=np.array([np.nan, 0.0]))
    res = ref_ctl.step(bad, r)
    assert res.status is StepStatus.INVALID_INPUT
    assert into_ctl.step_into(bad, r, u_out) == 0 and into_ctl.N_prev is None
    for a in u_out:
        assert np.array_equal(u_out[a], res.u[a])
    one = {"z": axis_qps["z"]}
    slow = RobustVHMPC(one, dN=1, solver="reference", u_max={"z": tubes["z"].u_max})
    uz = np.zeros(1)
    N = slow.step_into(x["z"], r["z"], uz)
    res = RobustVHMPC(one, dN=1, solver="reference", u_max={"z": tubes["z"].u_max}).step(x["z"], r["z"])
    assert N == res.N > 0 and np.array_equal(uz, res.u["z"])


def test_step_into_compiles_nothing(tubes, axis_qps):
    from numba.core import event

    _, ctl = _pair(tubes, axis_qps, None)
    x = {"x": np.array([-1.2, 0.0, 0.0]), "y": np.array([0.6, 0.0, 0.0]), "z": np.array([1.4, 0.0])}
    u_out = {a: np.zeros(t.B.shape[1]) for a, t in tubes.items()}
    with event.install_recorder("numba:compile") as rec:
        for k in range(4):
            r, s = _reference(k, k % 2 == 1)
            assert ctl.step_into(x, r, u_out, slope=s) > 0
    assert list(rec.buffer) == []
