"""Proposition 1 with the disturbance estimator in the loop (the x axis of eq. 11, the linear plant).

The plant is eq. (11) with an unknown, slowly varying acceleration a(t) on the velocity (a wind) and a
tilt-rate disturbance w(t), both held over each period (ZOH):  p' = v, v' = g theta + a, theta' = u + w.
The controller folds the estimate d_hat of a into its tilt state, theta_hat = theta + d_hat / g (as
:mod:`rvhmpc.control` does), and the project's :class:`DisturbanceEstimator` updates d_hat once per period,
its change bounded by ``rate_max dt``. In the coordinates x_hat = (p, v, theta_hat) the model error is

    [0, a - d_hat, w] held over the period (ZOH map G_d)   plus   [0, 0, Delta d_hat / g] at the sample,

so a tube whose W covers G_d Box([0, eps, w_max]) + {[0, 0, Delta] : |Delta| <= rate_max dt / g} keeps
Proposition 1: whenever the estimator's error |a - d_hat| stays within eps (a property of the estimator
and of how fast a changes, checked along the run), N*_{k-1} - 1 stays feasible and x_hat(k+1) stays in
z_k(1) + E. The test designs that tube with the library (``design_rpi_set``), runs 10^4 steps with the
fast solver and checks both the assumption and the claim at every step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rvhmpc.config import load_config
from rvhmpc.constants import GRAVITY
from rvhmpc.control.estimator import DisturbanceEstimator
from rvhmpc.models import axis_model, dlqr, zoh
from rvhmpc.mpc.types import AxisQP
from rvhmpc.mpc.vhmpc import RobustVHMPC, StepStatus
from rvhmpc.tube.design import design_rpi_set, tighten
from rvhmpc.tube.disturbance import BoxImage

DT = 0.05
EPS = 0.15  # [m/s^2] the estimator's error budget (the v-row of W)
W_TILT = 0.05  # [rad/s] tilt-rate noise of the plant
RATE_MAX = 0.5  # [m/s^3] bound on the estimate's change rate
TAU = 0.3  # [s] estimator time constant
STEPS = 10_000


def _tube():
    cfg = load_config()
    m = axis_model("x")
    Ad, Bd = zoh(m.A, m.B, DT)
    _, Gd = zoh(m.A, np.eye(3), DT)
    K, _ = dlqr(Ad, Bd, np.diag(cfg.axes["x"].Q), np.diag(cfg.axes["x"].R))
    # a box in discrete coordinates that contains G_d Box([0, EPS, W_TILT]) + the estimate's jump
    w_box = np.abs(Gd) @ np.array([0.0, EPS, W_TILT]) + np.array([0.0, 0.0, RATE_MAX * DT / GRAVITY])
    W = BoxImage(np.eye(3), w_box)
    E = design_rpi_set(Ad + Bd @ K, W, cfg.tube, name="estimator test").E
    x_max, u_max = np.array([math.inf, 4.0, 0.7]), np.array([3.8])
    z_lo, z_hi, v_lo, v_hi = tighten(E, K, x_max, u_max, "x")
    qp = AxisQP(
        "x",
        Ad,
        Bd,
        K,
        E.A,
        E.b,
        z_lo,
        z_hi,
        v_lo,
        v_hi,
        np.diag(cfg.axes["x"].Q),
        np.diag(cfg.axes["x"].R),
        30,
    )
    return Ad, Bd, Gd, E, qp, u_max


@pytest.mark.parametrize("seed", [0])
def test_proposition_1_holds_with_the_estimator(seed):
    Ad, Bd, Gd, E, qp, u_max = _tube()
    rng = np.random.default_rng(seed)
    ctl = RobustVHMPC(qp, gamma=0.5, dN=1, solver="fast", u_max={"x": u_max})
    est = DisturbanceEstimator(DT, TAU, np.zeros(3), bound=3.0, rate_max=RATE_MAX)
    # the wind: a = A1 sin(w1 t) + A2 sin(w2 t + phi); |a_dot| <= 0.13 m/s^3, so |a - d_hat| <~ a_dot tau
    A1, w1, A2, w2, ph = 0.6, 0.15, 0.3, 0.2, rng.uniform(0, 2 * np.pi)

    def wind(t: float) -> float:
        return A1 * math.sin(w1 * t) + A2 * math.sin(w2 * t + ph)

    x = np.array([1.5, 0.0, 0.0])  # the plant's state (p, v, theta)
    est.d_hat[0] = wind(0.0)  # converged before the landing starts (the hold phase)
    est.update(np.array([x[1], 0, 0]), np.array([GRAVITY * x[2], 0, GRAVITY]))
    ref_target = np.zeros(3)
    worst_err, refs, checked = 0.0, 0, 0
    prev_plan = None
    for k in range(STEPS):
        t = k * DT
        if k > 0:
            est.update(np.array([x[1], 0, 0]), np.array([GRAVITY * x[2], 0, GRAVITY]))
        x_hat = x + np.array([0.0, 0.0, est.d_hat[0] / GRAVITY])
        worst_err = max(worst_err, abs(wind(t) - est.d_hat[0]))
        if prev_plan is not None:
            e = x_hat - prev_plan
            assert np.all(E.A @ e <= E.b + 1e-8), f"step {k}: x_hat left z_(k-1)(1) + E"
            checked += 1
        first = k == 0 or ctl.N_prev == 1
        if first:  # a new target (a new landing) when the plan arrives: p within 1 m, moving, tilted
            ref_target = np.array(
                [x_hat[0] + rng.uniform(-1.0, 1.0), rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.2)]
            )
            ctl.reset()
            refs += 1
        res = ctl.step(x_hat, np.tile(ref_target, (31, 1)))
        if not first:
            assert res.status is StepStatus.OPTIMAL and res.guarantee, (
                f"step {k}: {res.status} (N*-1 infeasible)"
            )
        assert res.status is not StepStatus.SAFE_INPUT, f"step {k}: no feasible horizon at all"
        prev_plan = res.z["x"][1]
        u_held = float(res.u["x"][0])
        w_t = rng.uniform(-W_TILT, W_TILT)
        x = Ad @ x + Bd[:, 0] * u_held + Gd @ np.array([0.0, wind(t), w_t])
    assert checked == STEPS - 1 and refs > 50
    # the assumption the tube rests on held along the run (it is what makes the claim non-vacuous)
    assert worst_err <= EPS, f"estimator error {worst_err:.3f} exceeded the budget {EPS}"


def test_estimator_converges_on_a_wind_step(cfg):
    """A step of 1 m/s^2 (x) and -0.5 m/s^2 (z) on the linear plant at t = 1 s: the estimate follows the
    discrete first-order response d_k = a (1 - (1 - alpha)^k), alpha = dt / tau, and settles on the step."""
    from rvhmpc.plants import LinearPlant
    from rvhmpc.types import Command, VehicleState

    a = np.array([1.0, 0.0, -0.5])

    def dist(t):
        on = t >= 1.0 - 1e-9
        return (np.array([0.0, a[0] * on, 0.0]), np.zeros(3), np.array([0.0, a[2] * on]))

    plant = LinearPlant.from_config(cfg, disturbance=dist, initial_state=VehicleState.hover([0, 0, 2.0]))
    tau = cfg.control.disturbance_observer_tau
    # the linear plant has no drag: the estimator knows none (the drag feed-forward is a RotorPy matter)
    est = DisturbanceEstimator(
        DT, tau, np.zeros(3), cfg.control.disturbance_max, cfg.control.disturbance_rate_max
    )
    alpha = DT / tau
    hold = Command(20.0, np.zeros(3), np.zeros(3))
    history = []
    for k in range(int(8 * tau / DT) + 20):
        x = plant.exact_axis_states()
        est.update(np.array([x["x"][1], x["y"][1], x["z"][1]]), np.array([GRAVITY * x["x"][2], 0.0, GRAVITY]))
        history.append(est.d_hat.copy())
        plant.step(hold, DT)
    history = np.array(history)
    k0 = 21  # the first estimate that has seen a whole period of the step
    for j in (5, 30, 60):
        expected = a * (1 - (1 - alpha) ** (j + 1))
        np.testing.assert_allclose(history[k0 + j], expected, atol=1e-9)
    np.testing.assert_allclose(history[-1], a, rtol=2e-3)
    assert np.all(history[:k0, [0, 2]] == 0.0)  # nothing before the step
