"""Online robust VH-MPC (Sec. III): per-horizon QPs and the horizon search of eq. (7g).

- :class:`AxisQP`, :class:`HorizonSolution`, :class:`HorizonSolver` -- the problem, result and solver
  protocol (:mod:`rvhmpc.mpc.types`);
- :class:`ReferenceSolver` -- Clarabel on the sparse problem (the correct, readable path);
- :class:`FastSolver` -- the exact fast layer (:mod:`rvhmpc.mpc.fast`, imported on first use);
- :class:`RobustVHMPC`, :class:`StepResult`, :class:`StepStatus` -- the controller.
"""

from rvhmpc.mpc.reference import ReferenceSolver
from rvhmpc.mpc.types import AxisQP, HorizonSolution, HorizonSolver
from rvhmpc.mpc.vhmpc import RobustVHMPC, StepResult, StepStatus, candidate_horizons

__all__ = [
    "AxisQP",
    "HorizonSolution",
    "HorizonSolver",
    "ReferenceSolver",
    "RobustVHMPC",
    "StepResult",
    "StepStatus",
    "candidate_horizons",
]
