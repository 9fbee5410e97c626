"""Validation of array arguments, with errors that name the offending field and entry."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["as_float_array", "check_box_bounds", "check_finite", "points"]


def as_float_array(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """Copy ``value`` into a new float array.

    Raises
    ------
    ValueError
        Naming ``name`` if ``value`` is not numeric.
    """
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array: {exc}") from exc


def check_finite(arr: NDArray[np.float64], name: str) -> None:
    """Raise a ValueError naming ``name`` and the first NaN or inf entry of ``arr``."""
    bad = ~np.isfinite(arr)
    if np.any(bad):
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        kind = "NaN" if np.isnan(arr[idx]) else "inf"
        where = ", ".join(str(i) for i in idx)
        raise ValueError(f"{name} must be finite, but {name}[{where}] is {kind}")


def points(value: ArrayLike, n: int, name: str) -> tuple[NDArray[np.float64], bool]:
    """Validate one or several finite vectors of R^n (points or directions).

    Parameters
    ----------
    value : (n,) or (k, n) array_like
    n : int
        Dimension of the ambient space.
    name : str
        Field name used in error messages.

    Returns
    -------
    X : (k, n) ndarray
        ``k = 1`` for a single vector.
    single : bool
        True if ``value`` was a single vector of shape (n,).
    """
    X = as_float_array(value, name)
    single = X.ndim == 1
    if single:
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] != n:
        raise ValueError(f"{name} must have shape ({n},) or (k, {n}), got {np.shape(value)}")
    check_finite(X, name)
    return X, single


def check_box_bounds(lo: ArrayLike, hi: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate the bounds of a box {x : lo <= x <= hi}.

    Parameters
    ----------
    lo, hi : (n,) array_like
        ``lo`` may hold -inf and ``hi`` +inf; ``lo[j] == hi[j]`` is allowed (a flat box).

    Returns
    -------
    lo, hi : (n,) ndarray
        Float copies.

    Raises
    ------
    ValueError
        On NaN, a shape mismatch, ``lo[j] = +inf``, ``hi[j] = -inf`` or ``lo[j] > hi[j]`` (the message
        names the field and index).
    """
    lo_arr = as_float_array(lo, "lo")
    hi_arr = as_float_array(hi, "hi")
    if lo_arr.ndim != 1 or lo_arr.shape[0] < 1:
        raise ValueError(f"lo must have shape (n,) with n >= 1, got shape {lo_arr.shape}")
    if hi_arr.shape != lo_arr.shape:
        raise ValueError(f"hi must have the shape of lo {lo_arr.shape}, got shape {hi_arr.shape}")
    for name, arr in (("lo", lo_arr), ("hi", hi_arr)):
        if np.any(np.isnan(arr)):
            j = int(np.flatnonzero(np.isnan(arr))[0])
            raise ValueError(f"{name} must not be NaN, but {name}[{j}] is")
    if np.any(lo_arr == np.inf):
        j = int(np.flatnonzero(lo_arr == np.inf)[0])
        raise ValueError(f"lo[{j}] is +inf; a lower bound must be < +inf")
    if np.any(hi_arr == -np.inf):
        j = int(np.flatnonzero(hi_arr == -np.inf)[0])
        raise ValueError(f"hi[{j}] is -inf; an upper bound must be > -inf")
    if np.any(lo_arr > hi_arr):
        j = int(np.flatnonzero(lo_arr > hi_arr)[0])
        raise ValueError(f"lo[{j}] = {lo_arr[j]} > hi[{j}] = {hi_arr[j]}; a box needs lo <= hi")
    return lo_arr, hi_arr
