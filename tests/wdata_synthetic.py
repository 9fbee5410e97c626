"""A synthetic step log: eq. (11) driven by known disturbance rates (its residuals are those rates)."""

from __future__ import annotations

import numpy as np

from rvhmpc.experiments.wdata import AXES, INPUT_INDEX, LANDING_PHASE, STEP_LOG_FORMAT
from rvhmpc.models import axis_model, disturbance_map

#: Standard deviations of the Gaussian disturbance rates per axis: every component disturbed, as on a
#: real plant ([m/s, m/s^2, rad/s] and [m/s, m/s^2]).
SIGMA = {"x": (0.004, 0.04, 0.03), "y": (0.003, 0.03, 0.02), "z": (0.004, 0.05)}


def synthetic_log(runs: int, steps: int, seed: int, dt: float = 0.05) -> tuple[dict, dict[str, np.ndarray]]:
    """A step log of ``runs`` runs of ``steps`` landing steps and the rates that drove each axis.

    The input is a stabilising feedback (LQR-like) plus noise; the rates are drawn i.i.d. Gaussian with
    :data:`SIGMA`. Returns (log, rates per axis in log order).
    """
    rng = np.random.default_rng(seed)
    gains = {"x": np.array([-0.5, -0.9, -3.0]), "y": np.array([0.5, 0.9, -3.0]), "z": np.array([-1.5, -2.5])}
    out, drawn = [], {a: [] for a in AXES}
    for r in range(runs):
        X = {}
        U = np.zeros((steps, 3))
        for a in AXES:
            m = axis_model(a)
            d = m.discretize(dt)
            G = disturbance_map(m.A, dt, "zoh")
            x = np.zeros((steps, m.n))
            x[0, 0] = rng.uniform(-1, 1)
            rates = rng.normal(0.0, SIGMA[a], size=(steps - 1, m.n))
            for k in range(steps - 1):
                u = float(gains[a] @ x[k]) + rng.normal(0.0, 0.1)
                U[k, INPUT_INDEX[a]] = u
                x[k + 1] = d.A @ x[k] + d.B[:, 0] * u + G @ rates[k]
            X[a] = x.tolist()
            drawn[a].append(rates)
        out.append(
            {
                "scenario": f"synthetic{r % 2}",
                "seed": r,
                "delayed": False,
                "t": (np.arange(steps) * dt).tolist(),
                "phase": [LANDING_PHASE] * steps,
                "x": X,
                "u": U.tolist(),
            }
        )
    return {"format": STEP_LOG_FORMAT, "dt": dt, "runs": out}, {a: np.vstack(v) for a, v in drawn.items()}
