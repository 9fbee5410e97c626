"""Fast exact per-horizon solver: the :class:`rvhmpc.mpc.types.HorizonSolver` front end of the fast layer.

Every returned plan is the exact optimum of the convex QP of eq. (6)-(7) (condensed, see
:mod:`rvhmpc.mpc.condensed`), certified by its KKT conditions or by DAQP, and every "infeasible" is proven
(the reachability bound of :mod:`rvhmpc.mpc.reach`, a Farkas certificate, or DAQP's infeasibility flag);
nothing is approximated or guessed. The work is done by a backend (:mod:`rvhmpc.mpc.backends`):

* "numba" (default): the compiled Goldfarb-Idnani kernel (:mod:`rvhmpc.mpc.qp_kernel`), warm-started from
  each horizon's last active set, with DAQP for any horizon it cannot settle;
* "daqp": numpy verification of stored active sets and DAQP (:mod:`rvhmpc.mpc.daqp_backend`), also used
  when numba cannot be imported.

The controller (:class:`rvhmpc.mpc.vhmpc.RobustVHMPC`) does not go through this class for ``solver="fast"``:
it runs the whole step in one compiled call (:mod:`rvhmpc.mpc.engine`) built on the same kernel.
"""

from __future__ import annotations

import importlib
import logging
import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from time import perf_counter

import numpy as np
from numpy.typing import NDArray

from rvhmpc.mpc.condensed import condense
from rvhmpc.mpc.status import is_feasible, status_text
from rvhmpc.mpc.types import AxisQP, HorizonSolution, check_slope

__all__ = ["FastSolver", "FastSolverSettings"]

logger = logging.getLogger(__name__)

_HORIZON_CACHE_SIZE = 256


@dataclass(frozen=True)
class FastSolverSettings:
    """Tuning of :class:`FastSolver` (none of it changes the answer, only how fast it is found).

    Attributes
    ----------
    backend : {"numba", "daqp"}
        See the module docstring; "numba" falls back to "daqp" (with a warning) if numba is missing.
    direct_max : int
        "daqp" backend: with at most this many horizons left after certificates, skip the batched
        verification and warm start DAQP directly.
    certificates : bool
        Keep and re-check Farkas certificates of infeasible horizons.
    reach_bound : bool
        "numba" backend: reject horizons by the interval reachability bound before any QP work.
    daqp_iter_limit : int
        DAQP ``iter_limit``.
    """

    backend: str = "numba"
    direct_max: int = 4
    certificates: bool = True
    reach_bound: bool = True
    daqp_iter_limit: int = 2000


def _make_backend(qp: AxisQP, cond, s: FastSolverSettings):
    if s.backend not in ("numba", "daqp"):
        raise ValueError(f"settings.backend: expected 'numba' or 'daqp', got {s.backend!r}")
    if s.backend == "numba":
        try:
            backends = importlib.import_module("rvhmpc.mpc.backends")
            importlib.import_module("rvhmpc.mpc.step_kernel")
            return backends.NumbaBackend(qp, cond, s.reach_bound, s.certificates, s.daqp_iter_limit)
        except ImportError as exc:  # numba missing or broken
            logger.warning("axis %s: numba backend unavailable (%s); using the DAQP backend", qp.name, exc)
    from rvhmpc.mpc.daqp_backend import DaqpBackend

    return DaqpBackend(qp, cond, s.direct_max, s.certificates, s.daqp_iter_limit)


class FastSolver:
    """Exact per-horizon solver of one axis (see the module docstring).

    Parameters
    ----------
    qp : AxisQP
    settings : FastSolverSettings, optional

    Attributes
    ----------
    qp : AxisQP
    cond : rvhmpc.mpc.condensed.CondensedAxis
    backend_impl : Backend
        The backend object (its ``stats`` hold counters and stage timers).

    Notes
    -----
    Warm starts are per horizon and persist across calls; they change only speed, never the result. A
    solver instance is not thread safe.
    """

    def __init__(self, qp: AxisQP, settings: FastSolverSettings | None = None) -> None:
        self.qp = qp
        self.settings = settings or FastSolverSettings()
        self.cond = condense(qp)
        self.backend_impl = _make_backend(qp, self.cond, self.settings)
        self._hcache: dict[tuple, NDArray[np.intp]] = {}
        self._prep = 0.0

    @property
    def backend(self) -> str:
        """The backend in use ("numba" or "daqp")."""
        return self.backend_impl.name

    @property
    def counts(self) -> Counter:
        """How horizons were settled since the last :meth:`reset_stats` (a fresh Counter)."""
        out = Counter(self.backend_impl.stats.counts)
        if self.backend == "numba":
            out.update(self.backend_impl.kernel_counts())
        return out

    @property
    def times(self) -> dict[str, float]:
        """Cumulative wall time [s] per stage ("prep" plus the backend's stages)."""
        return {"prep": self._prep, **self.backend_impl.stats.times}

    def reset_stats(self) -> None:
        self.backend_impl.stats.reset()
        self._prep = 0.0
        if self.backend == "numba":
            self.backend_impl.packed.counts(0)[:] = 0

    def reset_warm_start(self) -> None:
        """Forget active sets, certificates and DAQP working sets: the solver is as constructed, and the
        next results are bit for bit those of a new solver (warm starts change only speed and ~1e-12 of
        rounding, never a verdict)."""
        self.backend_impl.reset_warm_start()

    def nbytes(self) -> int:
        """Bytes of offline data and warm-start buffers (DAQP internals excluded)."""
        extra = 0 if self.backend == "daqp" else self.cond.nbytes()
        return int(self.backend_impl.nbytes() + extra)

    def _select(self, horizons: Sequence[int]) -> NDArray[np.intp]:
        key = tuple(horizons)
        hs = self._hcache.get(key)
        if hs is None:
            hs = np.array([int(N) for N in key], dtype=np.intp)
            if hs.size and (hs.min() < 1 or hs.max() > self.cond.N_max):
                raise ValueError(f"horizons: each must be in [1, N_max={self.cond.N_max}], got {list(key)}")
            hs = hs - 1
            if len(self._hcache) >= _HORIZON_CACHE_SIZE:
                self._hcache.clear()
            self._hcache[key] = hs
        return hs

    def solve(
        self,
        x: NDArray[np.float64],
        r: NDArray[np.float64],
        horizons: Sequence[int],
        slope: NDArray[np.float64] | None = None,
    ) -> list[HorizonSolution]:
        """Solve the per-horizon problem for every N in ``horizons`` (returned in this order).

        Parameters
        ----------
        x : (n,) ndarray
            Measured state x(k).
        r : (>= N_max + 1, n) ndarray
            Reference; row j is r(k + j).
        horizons : sequence of int
            Candidate horizons in [1, N_max].
        slope : (N_max + 1, n) ndarray, optional
            Approach slope s: horizon N is solved against r^N_j = r_j + (N - j) s_j (see
            :class:`rvhmpc.mpc.types.HorizonSolver`). None = zeros.

        Raises
        ------
        ValueError
            If shapes are wrong, an input is not finite or a horizon is out of range.
        """
        t0 = perf_counter()
        hs = self._select(horizons)
        if hs.size == 0:
            return []
        n, Nm = self.cond.n, self.cond.N_max
        x = np.array(x, dtype=float)  # a private writable copy: one compiled signature for every input
        r = np.asarray(r, dtype=float)
        if x.shape != (n,):
            raise ValueError(f"x: expected shape ({n},), got {x.shape}")
        if r.ndim != 2 or r.shape[1] != n or r.shape[0] < Nm + 1:
            raise ValueError(f"r: expected shape ({Nm + 1}, {n}) (row j is r(k + j)), got {r.shape}")
        rf = np.array(r[: Nm + 1], order="C").reshape(-1)
        sf = (
            None
            if slope is None
            else np.array(check_slope(slope, Nm, n, self.qp.name), order="C").reshape(-1)
        )
        if not math.isfinite(float(x.sum()) + float(rf.sum()) + (0.0 if sf is None else float(sf.sum()))):
            raise ValueError("x, r, slope: inputs must be finite")
        self._prep += perf_counter() - t0
        res = self.backend_impl.solve(hs, x, rf, sf)
        out = []
        for i, (h, s) in enumerate(zip(hs.tolist(), res.status.tolist())):
            N = h + 1
            if is_feasible(s):
                out.append(
                    HorizonSolution(
                        N,
                        True,
                        float(res.cost[i]),
                        res.Z[i, : N + 1].copy(),
                        res.U[i, :N].copy(),
                        status_text(s),
                        float(res.times[i]),
                    )
                )
            else:
                out.append(
                    HorizonSolution(N, False, math.inf, None, None, status_text(s), float(res.times[i]))
                )
        return out
