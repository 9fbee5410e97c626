"""Offline tube design (Sec. IV-B): invariant ellipsoid, facet normals, one-step RPI LP, certificate."""

from rvhmpc.tube.certificate import RPICertificate, certify_rpi
from rvhmpc.tube.design import AxisTube, design_axis_tube, design_tubes, tighten
from rvhmpc.tube.disturbance import BoxImage
from rvhmpc.tube.ellipsoid import InvariantEllipsoid, invariant_ellipsoid
from rvhmpc.tube.io import cached_tubes, load_tubes, save_tubes, tubes_from_dict, tubes_to_dict
from rvhmpc.tube.mrpi import MRPIOuter, mrpi_outer
from rvhmpc.tube.normals import coordinate_plane_directions, ellipsoid_normals
from rvhmpc.tube.rpi import OneStepResult, UnboundedTubeError, one_step_rpi

__all__ = [
    "AxisTube",
    "BoxImage",
    "InvariantEllipsoid",
    "MRPIOuter",
    "OneStepResult",
    "RPICertificate",
    "UnboundedTubeError",
    "cached_tubes",
    "certify_rpi",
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
