"""The paper's Fig. 2 and Fig. 3 examples.

Fig. 2: a double integrator from x0 = [2.5, 0] to the non-equilibrium target r = [1, 1] under bounded
disturbances, with three controllers on the same disturbance sequence:
- robust VH-MPC (this package: tube, tightened sets, terminal equality, horizon search);
- VH-MPC (terminal equality, untightened constraints, z_0 = x): loses feasibility when a disturbance
  pushes it out of X while its plan rides the constraint boundary;
- nominal fixed-horizon MPC tracking r (no terminal equality, no tube): cannot attain a target that is
  not an equilibrium.

Fig. 3: cost gamma N + J of every evaluated horizon at every step, with the chosen horizon and the
infeasible ones, for a few values of gamma, on a 3-state system (the UAV x axis) with a constant reference.

The example's bounds (ours; the paper does not list them): dt = 0.1 s, X = {0 <= p <= 3, |v| <= 1.5},
U = {|u| <= 1}, W = {|w| <= [0.002, 0.01]} per step, Q = diag(1, 1), R = 1, gamma = 0.5, N_max = 60, dN = 2.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import AxisConfig, load_config
from rvhmpc.models import ContinuousLTI, dlqr
from rvhmpc.mpc.reference import ReferenceSolver
from rvhmpc.mpc.types import AxisQP
from rvhmpc.mpc.vhmpc import RobustVHMPC, StepResult, StepStatus
from rvhmpc.sets import Polytope
from rvhmpc.tube.design import design_rpi_set, tighten
from rvhmpc.tube.disturbance import BoxImage

__all__ = [
    "DIExample",
    "DIRun",
    "P_MAX",
    "P_MIN",
    "TARGET",
    "U_MAX",
    "V_MAX",
    "X0",
    "cost_map",
    "double_integrator_example",
    "simulate_example",
]

log = logging.getLogger(__name__)

DT = 0.1
X0 = np.array([2.5, 0.0])
TARGET = np.array([1.0, 1.0])
P_MIN, P_MAX, V_MAX, U_MAX = 0.0, 3.0, 1.5, 1.0
W_MAX = np.array([0.002, 0.01])
N_MAX = 60


@dataclass(frozen=True)
class DIExample:
    """The example's problem data: tube and the three controllers' QP data."""

    qp_robust: AxisQP
    qp_plain: AxisQP
    E: Polytope
    X: Polytope
    W: BoxImage
    K: NDArray[np.float64]


@dataclass
class DIRun:
    """One controller's closed-loop run.

    Attributes
    ----------
    name : str
    x : (k+1, 2) ndarray
        States.
    z0 : (k, 2) ndarray
        Nominal initial states (robust VH-MPC; equals x otherwise).
    steps : list of StepResult
    reached : bool
        Terminal state within ``z_N + E`` of the target (robust) or within 1e-6 (others).
    infeasible_at : int or None
        First step whose nominal window had no feasible horizon.
    """

    name: str
    x: NDArray[np.float64]
    z0: NDArray[np.float64]
    steps: list[StepResult] = field(default_factory=list)
    reached: bool = False
    infeasible_at: int | None = None


def double_integrator_example() -> DIExample:
    """Build the Fig. 2 problem (see the module docstring for the numbers)."""
    sys_d = ContinuousLTI(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]])).discretize(DT)
    Q, R = np.eye(2), np.eye(1)
    K, _ = dlqr(sys_d.A, sys_d.B, Q, R)
    W = BoxImage(np.eye(2), W_MAX)
    E = design_rpi_set(sys_d.A + sys_d.B @ K, W, load_config().tube, name="double integrator").E
    # X is not symmetric in p: shift p by its centre to use the symmetric-box tightening.
    centre = 0.5 * (P_MIN + P_MAX)
    half = np.array([0.5 * (P_MAX - P_MIN), V_MAX])
    z_lo, z_hi, v_lo, v_hi = tighten(E, K, half, np.array([U_MAX]), "double-integrator")
    shift = np.array([centre, 0.0])
    common = dict(name="di", A=sys_d.A, B=sys_d.B, K=K, E_H=np.asarray(E.A), E_h=np.asarray(E.b), Q=Q, R=R)
    qp_robust = AxisQP(**common, z_lo=z_lo + shift, z_hi=z_hi + shift, v_lo=v_lo, v_hi=v_hi, N_max=N_MAX)
    qp_plain = AxisQP(
        **common,
        z_lo=np.array([P_MIN, -V_MAX]),
        z_hi=np.array([P_MAX, V_MAX]),
        v_lo=np.array([-U_MAX]),
        v_hi=np.array([U_MAX]),
        N_max=N_MAX,
    )
    X = Polytope.box([P_MIN, -V_MAX], [P_MAX, V_MAX])
    return DIExample(qp_robust, qp_plain, E, X, W, K)


def _disturbances(seed: int, n: int) -> NDArray[np.float64]:
    """Seeded disturbances in W: a mix of vertices (worst case) and interior points."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(-1, 1, size=(n, 2))
    at_vertex = rng.random(n) < 0.5
    w[at_vertex] = np.sign(w[at_vertex])
    return w * W_MAX


def simulate_example(
    ex: DIExample, seed: int = 0, gamma: float = 0.5, dN: int = 2, k_max: int = 80
) -> dict[str, DIRun]:
    """Run the three controllers of Fig. 2 on the same disturbance sequence."""
    w = _disturbances(seed, k_max)
    r = np.tile(TARGET, (N_MAX + 1, 1))
    A, B = ex.qp_robust.A, ex.qp_robust.B
    runs: dict[str, DIRun] = {}

    robust = RobustVHMPC(ex.qp_robust, gamma=gamma, dN=dN, solver="reference", u_max={"di": [U_MAX]})
    plain = RobustVHMPC(
        ex.qp_plain,
        gamma=gamma,
        dN=dN,
        solver=lambda qp: ReferenceSolver(qp, tube=False),
        u_max={"di": [U_MAX]},
    )
    for name, ctl in (("robust VH-MPC", robust), ("VH-MPC", plain)):
        x = X0.copy()
        xs, z0s, steps = [x.copy()], [], []
        run = DIRun(name, np.empty((0, 2)), np.empty((0, 2)))
        for k in range(k_max):
            res = ctl.step(x, r)
            if res.target_reached:
                run.reached = True
                break
            if res.status is not StepStatus.OPTIMAL:
                run.infeasible_at = k
                break
            steps.append(res)
            z0s.append(res.z["di"][0])
            x = A @ x + B @ res.u["di"] + w[k]
            xs.append(x.copy())
        run.x, run.z0, run.steps = np.array(xs), np.array(z0s), steps
        runs[name] = run

    nominal = ReferenceSolver(ex.qp_plain, tube=False, terminal=False)
    N_nom = 20
    x = X0.copy()
    xs = [x.copy()]
    run = DIRun("nominal MPC", np.empty((0, 2)), np.empty((0, 2)))
    for k in range(k_max):
        sol = nominal.solve(x, r, [N_nom])[0]
        if not sol.feasible:
            run.infeasible_at = k
            break
        u = np.clip(sol.v[0], -U_MAX, U_MAX)
        x = A @ x + B @ u + w[k]
        xs.append(x.copy())
    run.x = np.array(xs)
    run.z0 = run.x[:-1]
    run.reached = bool(np.min(np.linalg.norm(run.x - TARGET, axis=1)) < 0.05)
    runs["nominal MPC"] = run
    return runs


def cost_map(gamma: float, dN: int = 2, seed: int = 0, k_max: int = 60) -> list[StepResult]:
    """Fig. 3 analogue: the UAV x axis (3 states) to a constant reference, recording every step."""
    from rvhmpc.tube.design import design_axis_tube

    ax = AxisConfig(
        Q=(2.0, 2.0, 0.8), R=(6.0,), x_max=(np.inf, 3.0, 0.6), u_max=(3.0,), w_max=(0.0, 0.0, 0.1)
    )
    cfg = load_config()
    t = design_axis_tube("x", ax, cfg.mpc, cfg.tube)
    qp = AxisQP.from_tube(t, 30)
    ctl = RobustVHMPC(qp, gamma=gamma, dN=dN, solver="reference", u_max={"x": t.u_max})
    rng = np.random.default_rng(seed)
    Wv = t.W.vertices()
    x = np.array([1.5, 0.0, 0.0])
    r = np.tile([0.0, 0.0, 0.3], (31, 1))  # a constant, non-equilibrium target (tilted)
    out = []
    for _ in range(k_max):
        res = ctl.step(x, r)
        out.append(res)
        if res.target_reached:
            break
        x = t.A @ x + t.B @ res.u["x"] + Wv[rng.integers(len(Wv))] * rng.uniform(0, 1)
    return out
