"""Online robust VH-MPC (Sec. III): per-horizon QPs and the horizon search of eq. (7g).

- :class:`AxisQP`, :class:`HorizonSolution`, :class:`HorizonSolver` -- the problem, result and solver
  protocol (:mod:`rvhmpc.mpc.types`);
- :class:`ReferenceSolver` -- Clarabel on the sparse problem (the correct, readable path);
- :class:`FastSolver`, :class:`FastSolverSettings` -- the exact fast layer per horizon
  (:mod:`rvhmpc.mpc.fast`, imported on first access of ``rvhmpc.mpc.FastSolver``);
- :class:`RobustVHMPC`, :class:`StepResult`, :class:`StepStatus` -- the controller; with the fast solver
  its whole step is one compiled call (:mod:`rvhmpc.mpc.engine`);
- :class:`HorizonStatus` -- the per-horizon status code shared by every layer.
"""

from rvhmpc.mpc.reference import ReferenceSolver
from rvhmpc.mpc.result import StepResult, StepStatus
from rvhmpc.mpc.search import candidate_horizons
from rvhmpc.mpc.status import HorizonStatus
from rvhmpc.mpc.types import AxisQP, HorizonSolution, HorizonSolver
from rvhmpc.mpc.vhmpc import RobustVHMPC

__all__ = [
    "AxisQP",
    "FastSolver",
    "FastSolverSettings",
    "HorizonSolution",
    "HorizonSolver",
    "HorizonStatus",
    "ReferenceSolver",
    "RobustVHMPC",
    "StepResult",
    "StepStatus",
    "candidate_horizons",
]


def __getattr__(name: str):
    """``FastSolver`` and ``FastSolverSettings`` are imported on first access (scipy.linalg, not numba)."""
    if name in ("FastSolver", "FastSolverSettings"):
        from rvhmpc.mpc import fast

        return getattr(fast, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
