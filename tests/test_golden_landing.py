"""The refactor kept the landing: `rvhmpc land` gives the v0.1 landing (recorded at commit f2f2425, before
the architecture change) to 1e-6 -- the same horizons, touchdown figures, total cost and axis inputs --
when the features added since are switched off (tests/data/v01_behaviour.toml)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rvhmpc.config import load_config
from rvhmpc.experiments.landing import run_landing

DATA = Path(__file__).parent / "data"


def test_default_landing_matches_v01(tubes):
    pytest.importorskip("rotorpy")
    golden = json.loads((DATA / "golden_v01.json").read_text())["rotorpy"]
    cfg = load_config(DATA / "v01_behaviour.toml")
    res = run_landing(cfg)
    assert res.outcome.value == golden["outcome"]
    assert res.horizons.tolist() == golden["horizons"]
    td = res.touchdown
    for key, value in golden["touchdown"].items():
        assert getattr(td, key) == pytest.approx(value, abs=1e-6), key
    assert res.cumulative_cost == pytest.approx(
        golden["cumulative_cost"], rel=1e-7
    )  # the tube moved by 1e-10
    np.testing.assert_allclose([s.u for s in res.steps], golden["inputs"], atol=1e-6)
    np.testing.assert_allclose([s.thrust for s in res.steps], golden["thrust"], atol=1e-6)
