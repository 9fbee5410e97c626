"""Frames of the camera: the pinhole projection, the camera mount on the body, Euler angles of a matrix.

Frames: world (z up), body FLU, deck (the board on its plane z = 0), camera (OpenCV: x right, y down, z
along the optical axis). ``R_ab`` maps b-frame vectors into frame a; ``p_a_b`` is b's origin in a.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rvhmpc.rotations import euler_to_matrix

__all__ = ["DOWN", "matrix_to_euler", "mount_rotation", "project"]

#: Body-from-camera rotation of a camera looking straight down with the image top towards the body's
#: front: camera x = body -y (right), camera y = body -x (image down = rear), camera z = body -z.
DOWN = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def mount_rotation(mount_euler_deg: ArrayLike) -> NDArray[np.float64]:
    """(3, 3) body-from-camera rotation: the mount's (roll, pitch, yaw) [deg] applied to :data:`DOWN`."""
    return euler_to_matrix(np.radians(np.asarray(mount_euler_deg, dtype=float))) @ DOWN


def matrix_to_euler(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """(roll, pitch, yaw) [rad] of R = Rz(psi) Ry(theta) Rx(phi) (the inverse of ``euler_to_matrix``)."""
    theta = -math.asin(max(-1.0, min(1.0, float(R[2, 0]))))
    return np.array([math.atan2(R[2, 1], R[2, 2]), theta, math.atan2(R[1, 0], R[0, 0])])


def project(K: NDArray[np.float64], points_cam: NDArray[np.float64]) -> NDArray[np.float64]:
    """Ideal pinhole projection u = K [x/z, y/z, 1] of (N, 3) camera-frame points -> (N, 2) [px]
    (OpenCV's pixel convention: the centre of the top-left pixel is (0, 0))."""
    p = np.asarray(points_cam, dtype=float)
    uv = p[:, :2] / p[:, 2:3]
    return uv @ K[:2, :2].T + K[:2, 2]
