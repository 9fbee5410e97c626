"""Does the camera see the deck? The approach rule of ``deck.sensor = "camera"``.

The pilot heads for ``mission.approach_height`` above the predicted deck centre and starts at
``scenario.initial_offset``: from both (level vehicle, level deck, the deck's heading) the deck centre
must project inside the image with a margin of :data:`VIEW_MARGIN` of its half-size, or the landing
cannot be measured. :func:`check_camera_view` refuses an approach point out of view (a
:class:`~rvhmpc.errors.ConfigError` naming the fields to change) and warns about a start out of view.
"""

from __future__ import annotations

import logging

import numpy as np
from numpy.typing import ArrayLike

from rvhmpc.config import Config
from rvhmpc.config.camera import CameraConfig
from rvhmpc.errors import ConfigError
from rvhmpc.platform.camera.geometry import mount_rotation

__all__ = ["VIEW_MARGIN", "check_camera_view", "view_margin"]

log = logging.getLogger(__name__)

#: Fraction of the image half-size kept free around the deck centre's projection.
VIEW_MARGIN = 0.2


def view_margin(cam: CameraConfig, K: np.ndarray, offset: ArrayLike) -> float:
    """Smallest normalised distance of the deck centre's image to the image border (1 at the centre, 0 on
    the border, < 0 outside or behind) from a level vehicle at ``offset`` [m] from the deck centre."""
    R_wc = mount_rotation(cam.mount_euler_deg)  # level vehicle, yaw 0: body = world
    p_wc = np.asarray(offset, dtype=float) + np.asarray(cam.mount_offset, dtype=float)
    x = R_wc.T @ (-p_wc)
    if x[2] <= 0:
        return -1.0
    u = K[:2, :2] @ (x[:2] / x[2]) + K[:2, 2]
    half = np.array(cam.resolution, dtype=float) / 2.0
    return float(np.min(1.0 - np.abs(u - (half - 0.5)) / half))


def check_camera_view(cfg: Config, K: np.ndarray) -> None:
    """Refuse an approach point from which the camera does not see the deck (module docstring).

    Raises
    ------
    ConfigError
        Naming ``mission.approach_height`` and ``camera.mount_euler_deg`` / ``camera.fov_deg``.
    """
    cam = cfg.camera
    m = view_margin(cam, K, (0.0, 0.0, cfg.mission.approach_height))
    if m < VIEW_MARGIN:
        raise ConfigError(
            f"mission.approach_height: from {cfg.mission.approach_height} m above the deck the camera sees "
            f"the deck centre at margin {m:.2f} (< {VIEW_MARGIN}): tilt the camera less "
            "(camera.mount_euler_deg) or widen it (camera.fov_deg)"
        )
    m = view_margin(cam, K, cfg.scenario.initial_offset)
    if m < VIEW_MARGIN:
        log.warning(
            "the camera does not see the deck from the start scenario.initial_offset = %s (margin "
            "%.2f): the deck EKF gets no measurement until it does",
            list(cfg.scenario.initial_offset),
            m,
        )
