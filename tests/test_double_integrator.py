"""Fig. 2 asserted, not only drawn: robust VH-MPC reaches the target in its tube, VH-MPC loses
feasibility and nominal MPC does not attain the target, all under the same disturbance sequence."""

from __future__ import annotations

import numpy as np
import pytest

from rvhmpc.experiments import double_integrator as di


@pytest.fixture(scope="module")
def example():
    return di.double_integrator_example()


@pytest.mark.parametrize("seed", [0, 3])
def test_fig2_outcomes(example, seed):
    runs = di.simulate_example(example, seed=seed)
    rob, vh, nom = runs["robust VH-MPC"], runs["VH-MPC"], runs["nominal MPC"]
    # Robust VH-MPC reaches r: its last nominal plan ended at r and the state is in r + E.
    assert rob.reached and rob.infeasible_at is None
    e = rob.x[-1] - di.TARGET
    assert np.all(example.E.A @ e <= example.E.b + 1e-9)
    # ... and never left X, with every nominal state in X - E.
    assert all(example.X.contains(x, tol=1e-9) for x in rob.x)
    q = example.qp_robust
    assert np.all(rob.z0 >= q.z_lo - 1e-9) and np.all(rob.z0 <= q.z_hi + 1e-9)
    # VH-MPC becomes infeasible on the same disturbances.
    assert vh.infeasible_at is not None and not vh.reached
    # Nominal MPC settles away from the non-equilibrium target.
    assert not nom.reached
    assert np.linalg.norm(nom.x[-1] - di.TARGET) > 0.3


def test_cost_map_records_every_horizon():
    steps = di.cost_map(gamma=0.5, k_max=15)
    assert len(steps) >= 5
    first = steps[0]
    assert first.evaluated == tuple(range(1, 31))  # first step searches every horizon
    assert any(not f for f in first.feasible.values())  # short horizons are infeasible
    for s in steps[1:]:
        assert set(s.candidates) <= set(s.cost)
        assert s.N in s.candidates


def test_example_cli_writes_figures(tmp_path):
    from matplotlib.image import imread

    from rvhmpc.cli import main

    assert main(["example", "double-integrator", "--out", str(tmp_path)]) == 0
    for name in ("fig2_double_integrator.png", "fig3_cost_per_horizon.png"):
        img = imread(tmp_path / name)
        assert img.shape[0] > 300 and img.shape[1] > 500
    assert (tmp_path / "summary.json").is_file()
