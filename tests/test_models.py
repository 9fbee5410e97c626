"""Models against closed forms: ZOH of the double integrator and of eq. (11), LQR against Riccati."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from rvhmpc.models import ContinuousLTI, DiscreteLTI, axis_model, disturbance_map, dlqr, zoh
from rvhmpc.models.uav import GRAVITY


def test_zoh_double_integrator_closed_form():
    h = 0.05
    Ad, Bd = zoh([[0, 1], [0, 0]], [[0], [1]], h)
    np.testing.assert_allclose(Ad, [[1, h], [0, 1]], atol=1e-14)
    np.testing.assert_allclose(Bd, [[h**2 / 2], [h]], atol=1e-14)


def test_zoh_matches_scipy_cont2discrete():
    rng = np.random.default_rng(0)
    A, B = rng.normal(size=(4, 4)), rng.normal(size=(4, 2))
    Ad, Bd = zoh(A, B, 0.1)
    ref = scipy.signal.cont2discrete((A, B, np.eye(4), np.zeros((4, 2))), 0.1, method="zoh")
    np.testing.assert_allclose(Ad, ref[0], atol=1e-12)
    np.testing.assert_allclose(Bd, ref[1], atol=1e-12)


def test_uav_x_axis_closed_form():
    h, g = 0.05, GRAVITY
    d = axis_model("x").discretize(h)
    np.testing.assert_allclose(d.A, [[1, h, g * h**2 / 2], [0, 1, g * h], [0, 0, 1]], atol=1e-14)
    np.testing.assert_allclose(d.B.ravel(), [g * h**3 / 6, g * h**2 / 2, h], atol=1e-14)


def test_uav_y_axis_sign_and_z_axis():
    h, g = 0.05, GRAVITY
    dy = axis_model("y").discretize(h)
    assert dy.A[1, 2] == pytest.approx(-g * h)  # positive roll accelerates towards -y (eq. 11b)
    dz = axis_model("z").discretize(h)
    np.testing.assert_allclose(dz.B.ravel(), [h**2 / 2, h], atol=1e-15)
    with pytest.raises(ValueError, match="axis"):
        axis_model("w")


def test_disturbance_map_modes():
    A = axis_model("z").A
    np.testing.assert_allclose(disturbance_map(A, 0.1, "zoh"), [[0.1, 0.005], [0, 0.1]], atol=1e-15)
    np.testing.assert_allclose(disturbance_map(A, 0.1, "euler"), 0.1 * np.eye(2))
    np.testing.assert_allclose(disturbance_map(A, 0.1, "discrete"), np.eye(2))
    with pytest.raises(ValueError, match="mode"):
        disturbance_map(A, 0.1, "rk4")


def test_dlqr_satisfies_riccati_and_stabilises():
    d = axis_model("x").discretize(0.05)
    Q, R = np.diag([2.0, 2.0, 0.8]), np.array([[6.0]])
    K, P = dlqr(d.A, d.B, Q, R)
    A, B = d.A, d.B
    res = A.T @ P @ A - A.T @ P @ B @ np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A) + Q - P
    assert np.max(np.abs(res)) < 1e-8 * np.max(np.abs(P))
    assert max(abs(np.linalg.eigvals(A + B @ K))) < 1
    # Scalar closed form: x+ = x + u, Q = R = 1 -> P = (1 + sqrt 5) / 2, K = -P / (1 + P).
    K1, P1 = dlqr([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    p = (1 + np.sqrt(5)) / 2
    assert P1[0, 0] == pytest.approx(p)
    assert K1[0, 0] == pytest.approx(-p / (1 + p))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(A=np.ones((2, 3)), B=np.ones((2, 1))), "A: must be square"),
        (dict(A=np.eye(2), B=np.ones((3, 1))), "B: must have 2 rows"),
        (dict(A=[[np.nan, 0], [0, 1]], B=[[0], [1]]), "A: contains NaN"),
    ],
)
def test_bad_shapes_and_nan(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ContinuousLTI(**kwargs)


def test_dlqr_rejects_unstabilisable_and_bad_weights():
    with pytest.raises(ValueError):
        dlqr([[2.0, 0], [0, 1]], [[0.0], [1.0]], np.eye(2), [[1.0]])  # unstable mode not reachable
    with pytest.raises(ValueError, match="R: must be symmetric positive definite"):
        dlqr(np.eye(2), [[0.0], [1.0]], np.eye(2), [[0.0]])
    with pytest.raises(ValueError, match="Q: expected shape"):
        dlqr(np.eye(2), [[0.0], [1.0]], np.eye(3), [[1.0]])


def test_discrete_step_and_dt_validation():
    d = DiscreteLTI([[1, 0.1], [0, 1]], [[0.005], [0.1]], 0.1)
    np.testing.assert_allclose(d.step([0, 1], [2.0], [0.0, 0.5]), [0.11, 1.7])
    with pytest.raises(ValueError, match="dt"):
        DiscreteLTI(np.eye(2), np.ones((2, 1)), 0.0)
