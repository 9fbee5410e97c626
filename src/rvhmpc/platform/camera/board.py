"""The fiducial board on the deck: markers of several sizes, their corners, their bitmaps.

Marker i (id i of ``camera.dictionary``) is a square of side ``marker_sizes[i]`` centred at
``marker_centers[i]`` on the deck plane, its image's x axis along deck x and its image's y axis along deck
-y (seen from above, the marker reads as printed). Corners are in OpenCV's order: top-left, top-right,
bottom-right, bottom-left.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config.camera import CameraConfig
from rvhmpc.platform.camera._cv import cv2

__all__ = ["QUIET_CELLS", "FiducialBoard"]

#: White cells drawn around each marker's black border in its bitmap (the quiet zone).
QUIET_CELLS = 1
#: Corner offsets of a unit marker in deck (x, y), OpenCV's order.
_UNIT = np.array([[-0.5, 0.5], [0.5, 0.5], [0.5, -0.5], [-0.5, -0.5]])


class FiducialBoard:
    """The markers of ``[camera]`` on the deck plane.

    Parameters
    ----------
    dictionary : str
        ``camera.dictionary`` (e.g. "apriltag_36h11").
    sizes : (M,) array_like  [m]
    centers : (M, 2) array_like  [m]
    """

    def __init__(self, dictionary: str, sizes, centers) -> None:
        cv = cv2()
        self.name = dictionary
        self.dictionary = cv.aruco.getPredefinedDictionary(getattr(cv.aruco, f"DICT_{dictionary.upper()}"))
        self.sizes = np.asarray(sizes, dtype=float)
        self.centers = np.asarray(centers, dtype=float).reshape(-1, 2)
        self.cells = int(self.dictionary.markerSize) + 2  # data bits + the black border
        n = self.sizes.size
        self.corners = np.zeros((n, 4, 3))
        self._bitmaps: dict[tuple[int, ...], NDArray[np.uint8]] = {}
        self.corners[:, :, :2] = self.centers[:, None, :] + self.sizes[:, None, None] * _UNIT[None]

    @classmethod
    def from_config(cls, cam: CameraConfig) -> FiducialBoard:
        return cls(cam.dictionary, cam.marker_sizes, cam.marker_centers)

    @property
    def n_markers(self) -> int:
        return int(self.sizes.size)

    def object_points(self, ids: NDArray[np.int_]) -> NDArray[np.float64]:
        """(4 len(ids), 3) deck-frame corners [m] of the markers ``ids``, in OpenCV's corner order."""
        return self.corners[np.asarray(ids, dtype=int)].reshape(-1, 3)

    def bitmap(
        self, marker_id: int, pixels_per_cell: int, black: int = 0, white: int = 255
    ) -> NDArray[np.uint8]:
        """The marker with its quiet zone, ``pixels_per_cell`` px per cell, in grey levels ``black`` and
        ``white``."""
        key = (int(marker_id), int(pixels_per_cell), int(black), int(white))
        if key not in self._bitmaps:
            cv, ppc = cv2(), key[1]
            img = cv.aruco.generateImageMarker(self.dictionary, key[0], self.cells * ppc, borderBits=1)
            img = cv.copyMakeBorder(img, *(QUIET_CELLS * ppc,) * 4, cv.BORDER_CONSTANT, value=255)
            self._bitmaps[key] = np.where(img >= 128, white, black).astype(np.uint8)
        return self._bitmaps[key]

    def bitmap_extent(self, pixels_per_cell: int) -> NDArray[np.float64]:
        """(4, 2) bitmap coordinates [px] of the whole bitmap's corners (with the quiet zone)."""
        n = (self.cells + 2 * QUIET_CELLS) * pixels_per_cell
        return np.array([[-0.5, -0.5], [n - 0.5, -0.5], [n - 0.5, n - 0.5], [-0.5, n - 0.5]])

    def bitmap_corners(self, pixels_per_cell: int) -> NDArray[np.float32]:
        """(4, 2) bitmap coordinates [px] of the black square's corners (pixel centres at integers)."""
        q = QUIET_CELLS * pixels_per_cell - 0.5
        s = self.cells * pixels_per_cell
        return np.array([[q, q], [q + s, q], [q + s, q + s], [q, q + s]], dtype=np.float32)
