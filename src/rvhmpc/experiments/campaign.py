"""Table III start positions for replays (:mod:`rvhmpc.experiments.bench`).

Seeded campaigns now run through :mod:`rvhmpc.experiments.runner` (process pool or Dask, seeds from
``SeedSequence.spawn``, failures recorded) and the paper's experiments live in
:mod:`rvhmpc.experiments.paper` (``rvhmpc experiment NAME``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["TABLE_III_X", "TABLE_III_Y", "TABLE_III_Z", "table_iii_offsets"]

#: Table III: initial UAV position ranges relative to the deck [m].
TABLE_III_X, TABLE_III_Y, TABLE_III_Z = (2.5, 3.0), (-1.0, 0.0), 2.5


def table_iii_offsets(seed: int, n: int) -> list[tuple[float, float, float]]:
    """``n`` initial offsets [m] drawn uniformly from Table III's ranges, one child seed each."""
    out = []
    for child in np.random.SeedSequence(seed).spawn(n):
        rng = np.random.default_rng(child)
        out.append((float(rng.uniform(*TABLE_III_X)), float(rng.uniform(*TABLE_III_Y)), TABLE_III_Z))
    return out
