"""Offline tube design (Sec. IV-B): invariant ellipsoid, facet normals, one-step RPI LP, certificate."""

from rvhmpc.tube.certificate import RPICertificate, certify_rpi
from rvhmpc.tube.design import AxisProblem, AxisTube, axis_problem, design_axis_tube, design_tubes, tighten
from rvhmpc.tube.disturbance import BoxImage
from rvhmpc.tube.ellipsoid import InvariantEllipsoid, invariant_ellipsoid
from rvhmpc.tube.io import (
    FORMAT,
    cache_path,
    cached_tubes,
    check_output_path,
    load_tubes,
    save_tubes,
    tubes_from_dict,
    tubes_to_dict,
)
from rvhmpc.tube.mrpi import MRPIOuter, mrpi_outer
from rvhmpc.tube.normals import coordinate_plane_directions, ellipsoid_normals
from rvhmpc.tube.rpi import OneStepResult, UnboundedTubeError, one_step_rpi

__all__ = [
    "FORMAT",
    "AxisProblem",
    "AxisTube",
    "BoxImage",
    "InvariantEllipsoid",
    "MRPIOuter",
    "OneStepResult",
    "RPICertificate",
    "UnboundedTubeError",
    "axis_problem",
    "cache_path",
    "cached_tubes",
    "certify_rpi",
    "check_output_path",
    "coordinate_plane_directions",
    "design_axis_tube",
    "design_tubes",
    "ellipsoid_normals",
    "invariant_ellipsoid",
    "load_tubes",
    "mrpi_outer",
    "one_step_rpi",
    "save_tubes",
    "tighten",
    "tubes_from_dict",
    "tubes_to_dict",
]
