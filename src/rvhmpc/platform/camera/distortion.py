"""Lens distortion in the rendered image: the ideal pinhole image resampled through OpenCV's lens model.

A distorted pixel u (full frame) sees the ray of the ideal pixel ``undistort(u)`` (``cv2.undistortPoints``
with the camera matrix as the new one), so the distorted image is the ideal one resampled there
(``cv2.remap``, bilinear). The map of the full frame is computed once per (camera matrix, coefficients,
resolution) and cached; a decimated frame uses its area average (the map is smooth: exact to first order).
Rays whose ideal pixel falls outside the ideal frame are not drawn (the corners of a strong barrel lens
show the background).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from rvhmpc.platform.camera._cv import cv2

__all__ = ["distorted", "has_distortion", "ideal_pixels", "project_distorted"]

#: Points per deck edge sampled to bound the distorted deck outline.
EDGE_SAMPLES = 16


def has_distortion(dist) -> bool:
    """True when ``dist`` (OpenCV coefficients, or None) is not all zero."""
    return dist is not None and bool(np.any(np.asarray(dist, dtype=float) != 0.0))


def project_distorted(K, dist, points_cam: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N, 2) distorted pixels [px] of (N, 3) camera-frame points in front of the camera."""
    cv = cv2()
    p = np.ascontiguousarray(points_cam, dtype=np.float64).reshape(-1, 1, 3)
    uv, _ = cv.projectPoints(p, np.zeros(3), np.zeros(3), np.asarray(K, float), np.asarray(dist, float))
    return uv.reshape(-1, 2)


@lru_cache(maxsize=4)
def _full_map(K_bytes: bytes, dist_bytes: bytes, width: int, height: int) -> NDArray[np.float32]:
    K = np.frombuffer(K_bytes).reshape(3, 3)
    dist = np.frombuffer(dist_bytes)
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    crit = (cv2().TERM_CRITERIA_COUNT | cv2().TERM_CRITERIA_EPS, 20, 1e-6)
    ideal = cv2().undistortPoints(pts, K, dist, None, None, K, crit)
    return ideal.reshape(height, width, 2).astype(np.float32)


def ideal_pixels(K, dist, resolution: tuple[int, int], scale: float = 1.0) -> NDArray[np.float32]:
    """(h, w, 2) ideal full-frame pixels [px] seen by each distorted pixel of the frame decimated by
    ``scale`` (1, 1/2, 1/4, ...)."""
    K = np.ascontiguousarray(K, dtype=np.float64)
    dist = np.ascontiguousarray(dist, dtype=np.float64).ravel()
    full = _full_map(K.tobytes(), dist.tobytes(), int(resolution[0]), int(resolution[1]))
    if scale == 1.0:
        return full
    size = (int(resolution[0] * scale), int(resolution[1] * scale))
    return cv2().resize(full, size, interpolation=cv2().INTER_AREA)


def distorted_roi(K, dist, deck_cam: NDArray[np.float64], size: tuple[int, int], scale: float, pad: int):
    """(u0, v0, u1, v1) [px at ``scale``] bounding the distorted image of the deck outline ``deck_cam``
    ((N, 3) camera-frame corners of a convex polygon in front of the camera), ``pad`` px around it."""
    edges = [a + s * (b - a) for a, b in zip(deck_cam, np.roll(deck_cam, -1, axis=0)) for s in _S]
    uv = project_distorted(K, dist, np.array(edges))
    uv = (uv + 0.5) * scale - 0.5
    lo, hi = np.floor(uv.min(axis=0)) - pad, np.ceil(uv.max(axis=0)) + pad + 1
    u0, v0 = int(max(lo[0], 0)), int(max(lo[1], 0))
    u1, v1 = int(min(hi[0], size[0])), int(min(hi[1], size[1]))
    return (u0, v0, u1, v1) if (u1 > u0 and v1 > v0) else (0, 0, 0, 0)


_S = np.linspace(0.0, 1.0, EDGE_SAMPLES, endpoint=False)


def distorted(
    ideal: NDArray[np.uint8],
    ideal_offset: NDArray[np.int_],
    K,
    dist,
    resolution: tuple[int, int],
    scale: float,
    roi: tuple[int, int, int, int],
    background: int,
) -> NDArray[np.uint8]:
    """The distorted region ``roi`` (u0, v0, u1, v1 at ``scale``) of the frame whose ideal region
    ``ideal`` (top-left pixel ``ideal_offset`` at ``scale``) was rendered."""
    u0, v0, u1, v1 = roi
    if u1 <= u0 or v1 <= v0:
        return np.zeros((0, 0), np.uint8)
    m = ideal_pixels(K, dist, resolution, scale)[v0:v1, u0:u1]
    # ideal full-frame pixels -> pixels of the ideal region at `scale`
    mx = (m[..., 0] + 0.5) * scale - 0.5 - float(ideal_offset[0])
    my = (m[..., 1] + 0.5) * scale - 0.5 - float(ideal_offset[1])
    cv = cv2()
    if ideal.size == 0:
        return np.full((v1 - v0, u1 - u0), background, np.uint8)
    return cv.remap(
        ideal,
        np.ascontiguousarray(mx),
        np.ascontiguousarray(my),
        cv.INTER_LINEAR,
        borderMode=cv.BORDER_CONSTANT,
        borderValue=int(background),
    )
