"""The compiled layer compiles each kernel once, at construction, and never inside the control loop."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from rvhmpc.mpc.result import StepStatus
from rvhmpc.mpc.vhmpc import RobustVHMPC

pytest.importorskip("numba")

_MODULES = ("gi_factor", "qp_kernel", "reach", "kernel_views", "search_kernel", "step_kernel")
#: Entry points whose argument types depend on the number of axes (a tuple per axis): one
#: specialization per axis count used in the process.
_PER_AXIS_COUNT = {"control_step", "_copy_inputs"}


def _dispatchers():
    from numba.core.registry import CPUDispatcher

    out = {}
    for mod in _MODULES:
        m = importlib.import_module(f"rvhmpc.mpc.{mod}")
        for name, obj in vars(m).items():
            if isinstance(obj, CPUDispatcher) and obj.__module__ == m.__name__:
                if obj.targetoptions.get("inline", "never") == "never":
                    out[f"{mod}.{name}"] = obj
    return out


def _reference(k: int, slope: bool, dt: float = 0.05):
    """A deck drifting at 0.3 m/s with heave (as in test_mpc_engine), and optionally an approach slope."""
    t = dt * (k + np.arange(31))
    r = {
        "x": np.c_[0.3 * t, np.full_like(t, 0.3), np.full_like(t, 0.05)],
        "y": np.c_[-0.1 * t, np.full_like(t, -0.1), np.zeros_like(t)],
        "z": np.c_[0.1 * np.sin(t), 0.1 * np.cos(t) - 0.35],
    }
    s = None
    if slope:
        s = {a: np.zeros_like(v) for a, v in r.items()}
        s["z"][:, 0] = 0.35 * dt
    return r, s


def test_one_specialization_per_kernel(tubes, axis_qps):
    """Every kernel called from compiled code has exactly one compiled signature (explicit signatures: a
    literal argument such as ``f(x, 0)`` does not compile a second one)."""
    RobustVHMPC(axis_qps, dN=None, u_max={a: t.u_max for a, t in tubes.items()})
    disp = _dispatchers()
    assert len(disp) > 20  # the layer's kernels were found (the test cannot pass vacuously)
    multi = {
        k: d.signatures
        for k, d in disp.items()
        if len(d.signatures) > 1 and k.split(".")[1] not in _PER_AXIS_COUNT
    }
    assert multi == {}
    assert all(d.signatures for k, d in disp.items() if not k.endswith(("_copy_inputs", "control_step")))


def test_no_compilation_after_construction(tubes, axis_qps):
    """After construction, steps (with and without a slope, plans and skipped entries read on request)
    trigger no numba compilation at all (a recorder on numba's compile event)."""
    from numba.core import event

    ctl = RobustVHMPC(axis_qps, dN=1, u_max={a: t.u_max for a, t in tubes.items()})
    x = {"x": np.array([-1.2, 0.0, 0.0]), "y": np.array([0.6, 0.0, 0.0]), "z": np.array([1.4, 0.0])}
    with event.install_recorder("numba:compile") as rec:
        for k in range(6):
            r, s = _reference(k, slope=k % 2 == 1)
            res = ctl.step(x, r, slope=s)
            assert res.status is StepStatus.OPTIMAL
            for a in res.u:
                res.solutions(a)
                dict(res.axis_cost[a])
            x = {a: t.A @ x[a] + t.B @ res.u[a] for a, t in tubes.items()}
    assert [e for e in rec.buffer] == []
    with event.install_recorder("numba:compile") as probe:  # the recorder does see a compilation
        from numba import njit

        njit(lambda v: v + 1)(1)
    assert probe.buffer


def test_fast_solver_is_exported_by_rvhmpc_mpc():
    import rvhmpc.mpc
    from rvhmpc.mpc import fast

    assert rvhmpc.mpc.FastSolver is fast.FastSolver
    assert rvhmpc.mpc.FastSolverSettings is fast.FastSolverSettings
    with pytest.raises(AttributeError, match="NoSuchSolver"):
        rvhmpc.mpc.NoSuchSolver  # noqa: B018
