"""What the camera sees of the board: each marker warped into the image by its homography.

A plane maps into a pinhole image by a homography, so warping a marker's bitmap with
``cv2.warpPerspective`` of the homography that takes its four bitmap corners to its four projected
corners renders it exactly (up to the bitmap's sampling: each marker is drawn from the bitmap whose cell
size is the power of two just above its projected cell size, a mip-map). The deck surface is a white
polygon on a darker background (the sea); the image smears along the board's image motion during the
exposure (a line kernel) and gets Gaussian pixel noise. Lens distortion (``dist``, OpenCV's model) resamples
the ideal image through the lens (:mod:`~rvhmpc.platform.camera.distortion`) before the noise is added.

Only the region of interest around the deck's image is drawn (``roi=True``): the rest of a frame is
the uniform background, on which the detector finds nothing; the full frame is drawn with ``roi=False``.
When the region is larger than ``max_roi`` pixels, it is drawn at half (a quarter, ...) resolution: the
image an onboard detector would decimate by area averaging before searching large markers (the pixel
noise then averages down by the same factor). These are the two economies that keep a frame within
10 ms on one core (benchmarks/bench_camera.py); a real pipeline takes the region from its last detection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from rvhmpc.platform.camera._cv import cv2
from rvhmpc.platform.camera.board import QUIET_CELLS, FiducialBoard
from rvhmpc.platform.camera.distortion import distorted, distorted_roi, has_distortion, project_distorted
from rvhmpc.platform.camera.geometry import project

__all__ = ["BACKGROUND", "BLACK", "NEAR", "ROI_PAD", "WHITE", "Frame", "render_frame"]

#: Grey levels of the background (sea), the deck surface and marker white, and marker black.
BACKGROUND, WHITE, BLACK = 70, 210, 25
#: Points closer to the camera plane than this [m] are not drawn (the near plane).
NEAR = 0.02
#: Margin around the deck's image in the region of interest [px].
ROI_PAD = 12
#: Largest bitmap cell [px] (closer markers are magnified with bilinear interpolation).
MAX_PIXELS_PER_CELL = 32


@dataclass(eq=False)
class Frame:
    """One rendered image.

    Attributes
    ----------
    image : (h, w) uint8 ndarray
        The region of interest (the whole frame with ``roi=False``), at resolution ``scale``.
    offset : (2,) int ndarray  [px]
        Top-left pixel of ``image`` in the full frame at resolution ``scale`` (u, v).
    scale : float
        Resolution of ``image`` relative to the full frame (1, 1/2, 1/4, ...).
    corners : dict of int -> (4, 2) ndarray  [px]
        True projected corners (full-frame pixels) of each drawn marker.
    blur : (2,) ndarray  [px]
        Image motion of the board centre during the exposure.
    """

    image: NDArray[np.uint8]
    offset: NDArray[np.int_]
    scale: float = 1.0
    corners: dict[int, NDArray[np.float64]] = field(default_factory=dict)
    blur: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))


def _clip_near(poly: NDArray[np.float64]) -> NDArray[np.float64]:
    """Sutherland-Hodgman clip of a convex camera-frame polygon (N, 3) to z >= NEAR."""
    out = []
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        ina, inb = a[2] >= NEAR, b[2] >= NEAR
        if ina:
            out.append(a)
        if ina != inb:
            s = (NEAR - a[2]) / (b[2] - a[2])
            out.append(a + s * (b - a))
    return np.array(out).reshape(-1, 3)


def _roi(deck_uv: NDArray[np.float64], width: int, height: int, roi: bool) -> tuple[int, int, int, int]:
    if not roi:
        return 0, 0, width, height
    if deck_uv.shape[0] < 3:
        return 0, 0, 0, 0
    lo = np.floor(deck_uv.min(axis=0)) - ROI_PAD
    hi = np.ceil(deck_uv.max(axis=0)) + ROI_PAD + 1
    u0, v0 = int(max(lo[0], 0)), int(max(lo[1], 0))
    u1, v1 = int(min(hi[0], width)), int(min(hi[1], height))
    return (u0, v0, u1, v1) if (u1 > u0 and v1 > v0) else (0, 0, 0, 0)


def _draw_marker(canvas, board: FiducialBoard, i: int, uv: NDArray[np.float64], side: float) -> None:
    """Warp marker ``i`` to its projected corners ``uv`` (canvas pixels), drawing only its bounding box."""
    cv = cv2()
    ppc = int(min(MAX_PIXELS_PER_CELL, 2 ** max(0, math.ceil(math.log2(max(side / board.cells, 1.0))))))
    bmp = board.bitmap(i, ppc, BLACK, WHITE)
    H = cv.getPerspectiveTransform(board.bitmap_corners(ppc), uv.astype(np.float32))
    # the quiet zone's outline: the black square's corners pushed out by one cell on the deck plane
    q = QUIET_CELLS / board.cells
    e = cv.perspectiveTransform(board.bitmap_extent(ppc)[None], H)[0] if q else uv
    h_c, w_c = canvas.shape
    x0, y0 = max(int(e[:, 0].min()), 0), max(int(e[:, 1].min()), 0)
    x1, y1 = min(int(e[:, 0].max()) + 2, w_c), min(int(e[:, 1].max()) + 2, h_c)
    if x1 <= x0 or y1 <= y0:
        return
    H[0] -= x0 * H[2]
    H[1] -= y0 * H[2]
    sub = np.ascontiguousarray(canvas[y0:y1, x0:x1])
    cv.warpPerspective(
        bmp, H, (x1 - x0, y1 - y0), dst=sub, flags=cv.INTER_LINEAR, borderMode=cv.BORDER_TRANSPARENT
    )
    canvas[y0:y1, x0:x1] = sub


def _draw_markers(frame: Frame, board: FiducialBoard, K, R_cd, t_cd, size, min_side: float) -> None:
    """Draw every marker in front of the camera, in the image and at least ``min_side`` px long."""
    corners_c = board.corners @ R_cd.T + t_cd  # (M, 4, 3)
    front = np.all(corners_c[:, :, 2] >= NEAR, axis=1)
    uv_all = project(K, np.where(front[:, None, None], corners_c, 1.0).reshape(-1, 3)).reshape(-1, 4, 2)
    sides = np.linalg.norm(uv_all - np.roll(uv_all, 1, axis=1), axis=2)  # (M, 4)
    inside = np.all((uv_all >= -0.5) & (uv_all <= np.array(size) - 0.5), axis=2).any(axis=1)
    for i in np.flatnonzero(front & inside & (sides.min(axis=1) >= min_side)):
        _draw_marker(frame.image, board, int(i), uv_all[i] - frame.offset, float(sides[i].mean()))
        frame.corners[int(i)] = from_scaled(uv_all[i], frame.scale)


def _blur(canvas: NDArray[np.uint8], blur: NDArray[np.float64]) -> NDArray[np.uint8]:
    length = float(np.hypot(*blur))
    if length < 0.5:
        return canvas
    n = 2 * int(math.ceil(length / 2.0)) + 1
    kernel = np.zeros((n, n), np.float32)
    c = (n - 1) / 2.0
    steps = max(2, int(math.ceil(2 * length)))
    for s in np.linspace(-0.5, 0.5, steps):
        kernel[int(round(c + s * blur[1])), int(round(c + s * blur[0]))] += 1.0
    return cv2().filter2D(canvas, -1, kernel / kernel.sum(), borderType=cv2().BORDER_REPLICATE)


def render_frame(
    board: FiducialBoard,
    K: NDArray[np.float64],
    resolution: tuple[int, int],
    R_cd: NDArray[np.float64],
    t_cd: NDArray[np.float64],
    deck_size: tuple[float, float],
    *,
    rng: np.random.Generator | None = None,
    pixel_noise: float = 0.0,
    blur: NDArray[np.float64] | None = None,
    min_marker_pixels: float = 8.0,
    roi: bool = True,
    max_roi: int = 480,
    noise_bank: NDArray[np.int16] | None = None,
    dist: NDArray[np.float64] | None = None,
) -> Frame:
    """Render the board seen by a pinhole camera (with lens distortion ``dist``).

    Parameters
    ----------
    board : FiducialBoard
    K : (3, 3) ndarray  [px]
        Camera matrix.
    resolution : (int, int)  [px]
        Width and height of the full frame.
    R_cd : (3, 3) ndarray
        Camera-from-deck rotation.
    t_cd : (3,) ndarray  [m]
        Deck origin in the camera frame.
    deck_size : (float, float)  [m]
        Length and width of the white deck surface (centred at the deck origin).
    rng : numpy.random.Generator, optional
        Source of the pixel noise (required when ``pixel_noise > 0``).
    pixel_noise : float  [grey levels]
        Standard deviation of the Gaussian noise added to each pixel.
    blur : (2,) ndarray  [px], optional
        Image motion during the exposure (a line kernel of this extent); default none.
    min_marker_pixels : float  [px]
        Markers with a shorter projected side are not drawn.
    roi : bool
        Draw only the region around the deck (module docstring).
    max_roi : int  [px]
        Largest side of the region at full resolution before it is drawn at half resolution (again...).
    noise_bank : (H, W) int16 ndarray, optional
        Unit-variance noise x 64 (:func:`noise_bank`): each frame adds a random crop of it (cheaper than
        drawing fresh noise); default fresh Gaussian noise.
    dist : (n,) ndarray, optional
        OpenCV distortion coefficients (k1, k2, p1, p2[, k3, ...]); default none (the ideal pinhole).

    Returns
    -------
    Frame
    """
    if has_distortion(dist):
        frame = _render_distorted(
            board, K, resolution, R_cd, t_cd, deck_size, dist, blur, min_marker_pixels, roi, max_roi
        )
        return _noisy(frame, pixel_noise, rng, noise_bank)
    deck_c = _clip_near(_deck_outline(deck_size) @ R_cd.T + t_cd)
    deck_uv = project(K, deck_c) if deck_c.shape[0] else np.zeros((0, 2))
    scale = _scale(deck_uv, resolution, max_roi) if roi else 1.0
    K = scaled_camera_matrix(K, scale)
    width, height = int(resolution[0] * scale), int(resolution[1] * scale)
    deck_uv = to_scaled(deck_uv, scale)
    u0, v0, u1, v1 = _roi(deck_uv, width, height, roi)
    off = np.array([u0, v0])
    canvas = np.full((v1 - v0, u1 - u0), BACKGROUND, np.uint8)
    frame = Frame(canvas, off, scale, blur=(np.zeros(2) if blur is None else np.asarray(blur, float)) * scale)
    if canvas.size == 0:
        return frame
    if deck_uv.shape[0] >= 3:
        pts = np.round((deck_uv - off) * 16).astype(np.int32)
        cv2().fillConvexPoly(canvas, pts, WHITE, lineType=cv2().LINE_AA, shift=4)
    _draw_markers(frame, board, K, R_cd, t_cd, (width, height), min_marker_pixels * scale)
    canvas = _blur(canvas, frame.blur)
    frame.image = canvas
    return _noisy(frame, pixel_noise, rng, noise_bank)


def _noisy(frame: Frame, pixel_noise: float, rng, bank) -> Frame:
    if pixel_noise > 0 and frame.image.size:
        if rng is None:
            raise ValueError("rng: pixel_noise > 0 needs a generator")
        frame.image = _add_noise(frame.image, pixel_noise * frame.scale, rng, bank)
    return frame


def _deck_outline(deck_size: tuple[float, float]) -> NDArray[np.float64]:
    L, W = deck_size
    return np.array([[-L / 2, W / 2, 0.0], [L / 2, W / 2, 0.0], [L / 2, -W / 2, 0.0], [-L / 2, -W / 2, 0.0]])


def _render_distorted(board, K, resolution, R_cd, t_cd, deck_size, dist, blur, min_px, roi, max_roi) -> Frame:
    """The ideal frame (no noise) resampled through the lens: the distorted region around the deck."""
    ideal = render_frame(
        board,
        K,
        resolution,
        R_cd,
        t_cd,
        deck_size,
        blur=blur,
        min_marker_pixels=min_px,
        roi=roi,
        max_roi=max_roi,
    )
    s = ideal.scale
    size = (int(resolution[0] * s), int(resolution[1] * s))
    deck_c = _clip_near(_deck_outline(deck_size) @ R_cd.T + t_cd)
    if not roi:
        r = (0, 0, *size)
    elif deck_c.shape[0] >= 3:
        r = distorted_roi(K, dist, deck_c, size, s, ROI_PAD)
    else:
        r = (0, 0, 0, 0)
    image = distorted(ideal.image, ideal.offset, K, dist, resolution, s, r, BACKGROUND)
    corners = {i: project_distorted(K, dist, board.corners[i] @ R_cd.T + t_cd) for i in ideal.corners}
    return Frame(image, np.array(r[:2]), s, corners, ideal.blur)


def noise_bank(resolution: tuple[int, int], rng: np.random.Generator) -> NDArray[np.int16]:
    """(height + 64, width + 64) Gaussian noise of standard deviation 64 (int16), for ``render_frame``."""
    w, h = resolution
    return np.round(rng.standard_normal((h + 64, w + 64)) * 64.0).astype(np.int16)


def _add_noise(canvas, std: float, rng: np.random.Generator, bank: NDArray[np.int16] | None):
    h, w = canvas.shape
    if bank is None or bank.shape[0] < h + 1 or bank.shape[1] < w + 1:
        noisy = canvas + rng.standard_normal(canvas.shape, dtype=np.float32) * np.float32(std)
        return np.clip(noisy + 0.5, 0, 255).astype(np.uint8)
    dy, dx = rng.integers(0, bank.shape[0] - h + 1), rng.integers(0, bank.shape[1] - w + 1)
    n = bank[dy : dy + h, dx : dx + w]
    if rng.integers(2):  # a flip doubles the distinct patterns
        n = n[::-1, ::-1]
    noisy = canvas + n * np.float32(std / 64.0)
    return np.clip(noisy + 0.5, 0, 255).astype(np.uint8)


def scaled_camera_matrix(K: NDArray[np.float64], scale: float) -> NDArray[np.float64]:
    """Camera matrix of the image decimated by ``scale`` (pixel centres stay at integers)."""
    S = np.array([[scale, 0.0, 0.5 * scale - 0.5], [0.0, scale, 0.5 * scale - 0.5], [0.0, 0.0, 1.0]])
    return S @ K


def to_scaled(uv: NDArray[np.float64], scale: float) -> NDArray[np.float64]:
    """Full-frame pixels -> pixels of the image decimated by ``scale``."""
    return (np.asarray(uv, dtype=float) + 0.5) * scale - 0.5


def from_scaled(uv: NDArray[np.float64], scale: float) -> NDArray[np.float64]:
    """Pixels of the image decimated by ``scale`` -> full-frame pixels."""
    return (np.asarray(uv, dtype=float) + 0.5) / scale - 0.5


def _scale(deck_uv: NDArray[np.float64], resolution: tuple[int, int], max_roi: int) -> float:
    if deck_uv.shape[0] < 3:
        return 1.0
    lo = np.clip(deck_uv.min(axis=0), 0, resolution)
    hi = np.clip(deck_uv.max(axis=0), 0, resolution)
    side, scale = float(np.max(hi - lo)), 1.0
    while side * scale > max_roi and scale > 1.0 / 8:
        scale /= 2.0
    return scale
