"""The refactor kept the landing: `rvhmpc land` gives the v0.1 landing (recorded at commit f2f2425, before
the architecture change) -- the same horizons, touchdown figures, total cost and axis inputs -- when the
features added since are switched off (tests/data/v01_behaviour.toml).

Why a recording: the v0.1 code no longer exists, so there is no second computation of its landing to
compare with in the same run. Why these tolerances: the recording embeds the tube of the machine that made
it, and the tube depends on the machine. Its facets come from the Kothare LMI, solved by Clarabel to
tolerance with OpenBLAS kernels chosen per CPU: across kernels the facet normals move by ~1.5e-7 and the
offsets by ~5e-7 (relative). Measured (issue 21) with tubes designed under OpenBLAS' Haswell, SkylakeX
and Sandybridge kernels, the landing stays within 8e-8 m / m/s / rad of the recording in every touchdown
figure, 5e-8 (relative) in the total cost, 3e-7 in the axis inputs and 3.2e-7 N in the thrust. The
tolerances are about 10x those spreads. A change of behaviour moves these numbers by far more: a 0.1 %
change of the x position weight Q_1[0] moves the total cost by 8e-5 (relative) and the touchdown position
error by 7e-5 m.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rvhmpc.config import load_config
from rvhmpc.experiments.landing import run_landing

DATA = Path(__file__).parent / "data"
#: Tolerances: ~10x the cross-machine spread measured above.
TOUCHDOWN_ABS = 1e-6
COST_REL = 5e-7
INPUT_ABS = 3e-6


def test_default_landing_matches_v01(tubes):
    pytest.importorskip("rotorpy")
    golden = json.loads((DATA / "golden_v01.json").read_text())["rotorpy"]
    cfg = load_config(DATA / "v01_behaviour.toml")
    res = run_landing(cfg)
    assert res.outcome.value == golden["outcome"]
    assert res.horizons.tolist() == golden["horizons"]
    td = res.touchdown
    for key, value in golden["touchdown"].items():
        assert getattr(td, key) == pytest.approx(value, abs=TOUCHDOWN_ABS), key
    assert res.cumulative_cost == pytest.approx(golden["cumulative_cost"], rel=COST_REL)
    np.testing.assert_allclose([s.u for s in res.steps], golden["inputs"], atol=INPUT_ABS)
    np.testing.assert_allclose([s.thrust for s in res.steps], golden["thrust"], atol=INPUT_ABS)
