"""Facet normals H of the tube polytope E = {e : H e <= h} (Sec. IV-B).

The paper samples supporting hyperplanes of the invariant ellipsoid S(P) by rotations in each
coordinate plane: with X = P^{-1} = L L', the boundary point L u, u = cos(a) e_i + sin(a) e_j, has the
outward normal P L u = L^{-T} u. These normals follow the ellipsoid's shape. The plain coordinate-plane
directions u themselves ignore that shape; for a strongly coupled A_cl the resulting polytope family
may contain no RPI set and the one-step LP is then unbounded (see :mod:`rvhmpc.tube.rpi`).
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

__all__ = ["coordinate_plane_directions", "ellipsoid_normals"]

#: Two unit normals closer than this (in norm) are the same facet direction.
DUPLICATE_TOL = 1e-9


def coordinate_plane_directions(n: int, n_rotations: int) -> NDArray[np.float64]:
    """Unit vectors cos(a) e_i + sin(a) e_j, a = 2 pi k / n_rotations, for every plane i < j.

    Returns
    -------
    (p, n) ndarray
        Unique directions (the coordinate axes appear once). For n = 1: [[1], [-1]].
    """
    if n < 1 or n_rotations < 4:
        raise ValueError("n >= 1 and n_rotations >= 4 are required")
    if n == 1:
        return np.array([[1.0], [-1.0]])
    angles = 2 * np.pi * np.arange(n_rotations) / n_rotations
    rows = []
    for i, j in itertools.combinations(range(n), 2):
        for a in angles:
            u = np.zeros(n)
            u[i], u[j] = np.cos(a), np.sin(a)
            rows.append(u)
    return _unique_rows(np.array(rows))


def ellipsoid_normals(P: NDArray[np.float64], n_rotations: int) -> NDArray[np.float64]:
    """Unit outward normals of S(P) at the boundary points L u, u from :func:`coordinate_plane_directions`.

    Parameters
    ----------
    P : (n, n) ndarray
        Shape of the ellipsoid {e : e' P e <= 1}.
    n_rotations : int
        Samples per coordinate plane.

    Returns
    -------
    (p, n) ndarray
    """
    n = P.shape[0]
    L = np.linalg.cholesky(np.linalg.inv(P))
    U = coordinate_plane_directions(n, n_rotations)
    normals = np.linalg.solve(L.T, U.T).T
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return _unique_rows(normals)


def _unique_rows(H: NDArray[np.float64]) -> NDArray[np.float64]:
    keep: list[NDArray[np.float64]] = []
    for row in H:
        if all(np.linalg.norm(row - k) > DUPLICATE_TOL for k in keep):
            keep.append(row)
    return np.array(keep)
