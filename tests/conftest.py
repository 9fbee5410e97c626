"""Shared fixtures: the default config and its tubes (designed once per session, cached on disk)."""

from __future__ import annotations

import os

import matplotlib
import pytest

matplotlib.use("Agg")


@pytest.fixture(scope="session")
def cfg():
    from rvhmpc.config import load_config

    return load_config()


@pytest.fixture(scope="session")
def tubes(cfg, tmp_path_factory):
    from rvhmpc.tube import cached_tubes

    cache = os.environ.get("RVHMPC_CACHE_DIR") or str(tmp_path_factory.getbasetemp().parent / "rvhmpc-cache")
    return cached_tubes(cfg, cache_dir=cache)


@pytest.fixture(scope="session")
def axis_qps(cfg, tubes):
    from rvhmpc.mpc.types import AxisQP

    return {a: AxisQP.from_tube(t, cfg.mpc.N_max) for a, t in tubes.items()}
