"""What one step of the controller decided: :class:`StepStatus` and :class:`StepResult`.

The per-horizon tables of a step (costs, feasibility, solver status, every evaluated horizon's plan) are
built lazily, on first access: a control loop that reads only ``u`` pays nothing for them.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rvhmpc.mpc.types import HorizonSolution

__all__ = ["LazyMapping", "StepResult", "StepStatus"]


class StepStatus(enum.Enum):
    """Outcome of one controller step."""

    OPTIMAL = "optimal"
    """The best horizon of the nominal window (eq. 7g) was applied (of those evaluated before the deadline,
    if one was hit)."""
    FALLBACK_WIDENED = "fallback-widened"
    """Every candidate was infeasible; a widened window gave a feasible horizon (no guarantee)."""
    SAFE_INPUT = "safe-input"
    """No horizon was feasible; the safe input was applied (:class:`rvhmpc.mpc.vhmpc.RobustVHMPC`)."""
    INVALID_INPUT = "invalid-input"
    """x, r or the slope contained NaN or inf; nothing was solved and the safe input was applied."""
    SOLVER_ERROR = "solver-error"
    """The per-horizon solver raised or returned malformed results; the safe input was applied."""


class LazyMapping(Mapping):
    """A read-only mapping whose content is computed by ``factory()`` on first access."""

    __slots__ = ("_data", "_factory")

    def __init__(self, factory: Callable[[], dict]) -> None:
        self._factory = factory
        self._data: dict | None = None

    def _get(self) -> dict:
        if self._data is None:
            self._data = self._factory()
            self._factory = None
        return self._data

    def __getitem__(self, key: Any) -> Any:
        return self._get()[key]

    def __iter__(self) -> Iterator:
        return iter(self._get())

    def __len__(self) -> int:
        return len(self._get())

    def __repr__(self) -> str:
        return repr(self._get())


@dataclass(frozen=True)
class StepResult:
    """Everything one step of the controller decided.

    Attributes
    ----------
    N : int
        Chosen horizon N*_k (0 when no horizon was applied).
    u : dict of str -> (m_i,) ndarray
        Applied input per axis, within U; always finite.
    z, v : dict of str -> ndarray or None
        Nominal plan per axis for the chosen N ((N+1, n_i) and (N, m_i)).
    candidates : tuple of int
        The nominal window of eq. (7g).
    evaluated : tuple of int
        Every horizon evaluated (the window, plus any widening), ascending.
    cost : mapping of int -> float
        gamma N + sum_i J_i per evaluated N (eq. 13, the pick); inf when infeasible.
    axis_cost : mapping of str -> mapping of int -> float
        J_i per axis and evaluated N: the per-horizon QP's objective (eq. 6 without gamma N, including the
        tube-offset term ||x_i - z_i(0)||^2_{Qe} when ``mpc.tube_offset_weight`` > 0; with 0 exactly the
        paper's J_i).
    feasible : mapping of int -> bool
    status : StepStatus
    fallback_used : bool
    guarantee : bool
        True only when Proposition 1 covers this step: the previous step applied a plan with
        N*_{k-1} >= 2 (so N*_{k-1} - 1 >= 1 is a candidate) and this step applied the best horizon of the
        nominal window with no deadline hit. False on a first step, after the target was reached
        (N*_{k-1} = 1), on fallbacks, safe or invalid inputs, solver errors and deadline hits.
    target_reached : bool
        The previous plan had N = 1: its nominal state reached the target at this step.
    solver_status : mapping of str -> mapping of int -> str
    solve_time : float  [s]
        Wall time of the whole step (all axes, all horizons, result assembly).
    deadline_hit : bool
        The search stopped at ``deadline_ms`` before evaluating every candidate.
    order : tuple of int
        The horizons in the order they were evaluated.
    """

    N: int
    u: dict[str, NDArray[np.float64]]
    z: dict[str, NDArray[np.float64] | None]
    v: dict[str, NDArray[np.float64] | None]
    candidates: tuple[int, ...]
    evaluated: tuple[int, ...]
    cost: Mapping[int, float]
    axis_cost: Mapping[str, Mapping[int, float]]
    feasible: Mapping[int, bool]
    status: StepStatus
    fallback_used: bool
    guarantee: bool
    target_reached: bool
    solver_status: Mapping[str, Mapping[int, str]] = field(default_factory=dict)
    solve_time: float = 0.0
    deadline_hit: bool = False
    order: tuple[int, ...] = ()
    _solution: Callable[[str, int], HorizonSolution] | None = field(default=None, repr=False, compare=False)

    @classmethod
    def _make(cls, **fields) -> StepResult:
        """Construct without the frozen dataclass' per-field ``object.__setattr__`` (every field given);
        the result is identical to ``StepResult(**fields)`` (used on the controller's hot path)."""
        obj = object.__new__(cls)
        obj.__dict__.update(fields)
        return obj

    @property
    def J(self) -> float:
        """gamma N* + sum_i J_i at the chosen horizon (inf if none)."""
        return self.cost.get(self.N, float("inf"))

    def solution(self, axis: str, N: int) -> HorizonSolution:
        """The per-horizon solution (plan, cost, status) of ``axis`` at an evaluated horizon N."""
        if N not in self.evaluated:
            raise ValueError(f"N: horizon {N} was not evaluated at this step (evaluated: {self.evaluated})")
        if self._solution is None:
            raise ValueError("this step solved nothing (invalid input or solver error)")
        return self._solution(axis, N)

    def solutions(self, axis: str) -> list[HorizonSolution]:
        """Every evaluated horizon's solution of ``axis``, ascending in N."""
        return [self.solution(axis, N) for N in self.evaluated]
