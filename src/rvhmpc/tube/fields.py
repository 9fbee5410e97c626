"""Typed reading of tube-file fields: every bad value becomes a :class:`TubeFileError` that names it.

JSON gives lists, numbers, strings, booleans and null; a tube file needs rectangular float arrays of known
shapes, some of which may hold +-inf (unbounded state bounds), written as the strings "inf" / "-inf"
(or JSON's ``Infinity``). Nothing here trusts a value: booleans are not numbers, numeric strings are not
numbers, ragged lists are not arrays, NaN is never a number, and an int too large for a float is refused.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rvhmpc.errors import TubeFileError

__all__ = ["MAX_MAGNITUDE", "Where"]

#: Largest finite magnitude accepted in a tube file: products of a few such numbers stay finite, and
#: nothing in a tube (models of eq. (11), sets of metres and radians) comes near it.
MAX_MAGNITUDE = 1e100


class _Bad(Exception):
    """A value is not what the field needs (internal; turned into a TubeFileError by :class:`Where`)."""


def _kind(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, Mapping):
        return "an object"
    if isinstance(v, list):
        return "a list"
    if isinstance(v, str):
        return f"the string {v[:20]!r}"
    return type(v).__name__


def _leaf(v: Any, allow_inf: bool) -> float:
    if isinstance(v, str) and v in ("inf", "-inf"):
        f = math.inf if v == "inf" else -math.inf
    elif isinstance(v, (int, float)) and not isinstance(v, bool):
        try:
            f = float(v)
        except OverflowError:
            raise _Bad("a number too large for a float") from None
    else:
        raise _Bad(f"expected a number, got {_kind(v)}")
    if math.isnan(f):
        raise _Bad("NaN is not allowed")
    if math.isinf(f) and not allow_inf:
        raise _Bad("inf is not allowed here (only state and input bounds may be unbounded)")
    if math.isfinite(f) and abs(f) > MAX_MAGNITUDE:
        raise _Bad(f"{f:.3g} is beyond the largest magnitude of a tube file ({MAX_MAGNITUDE:.0e})")
    return f


def _nested(v: Any, depth: int, allow_inf: bool) -> Any:
    if depth == 0:
        return _leaf(v, allow_inf)
    if not isinstance(v, list):
        raise _Bad(f"expected a list, got {_kind(v)}")
    return [_nested(x, depth - 1, allow_inf) for x in v]


@dataclass(frozen=True)
class Where:
    """The file and axis being read, so that every error names them.

    Attributes
    ----------
    source : str
        The file, or ``"<tube data>"``.
    axis : str or None
    """

    source: str
    axis: str | None = None

    def error(self, field: str | None, problem: str) -> TubeFileError:
        """The error for ``field`` (dotted, inside the axis) with ``problem``."""
        return TubeFileError(problem, source=self.source, axis=self.axis, field=field)

    def table(self, value: Any, field: str | None, keys: Collection[str]) -> Mapping[str, Any]:
        """``value`` as a JSON object holding exactly ``keys``."""
        if not isinstance(value, Mapping):
            raise self.error(field, f"expected a JSON object, got {_kind(value)}")
        for k in sorted(keys):
            if k not in value:
                raise self.error(f"{field}.{k}" if field else k, "missing")
        unknown = sorted(str(k) for k in value if k not in keys)
        if unknown:
            raise self.error(field, f"unknown key(s) {unknown}; expected {sorted(keys)}")
        return value

    def array(
        self, value: Any, field: str, shape: Sequence[int | None], allow_inf: bool = False
    ) -> NDArray[np.float64]:
        """A float array of ``shape`` (None = any non-zero length); NaN never, inf only if ``allow_inf``."""
        try:
            arr = np.array(_nested(value, len(shape), allow_inf), dtype=float)
        except _Bad as exc:
            raise self.error(field, str(exc)) from None
        except ValueError:  # ragged nesting
            raise self.error(
                field, f"expected a rectangular {len(shape)}-D array, got ragged lists"
            ) from None
        want = tuple("p" if s is None else s for s in shape)
        if (
            arr.ndim != len(shape)
            or arr.size == 0
            or any(s is not None and s != a for s, a in zip(shape, arr.shape))
        ):
            got = arr.shape if arr.size else "an empty array"
            raise self.error(field, f"expected shape {want}, got {got}")
        return arr

    def number(self, value: Any, field: str, low: float | None = None) -> float:
        """A finite float (>= ``low`` when given)."""
        try:
            f = _leaf(value, allow_inf=False)
        except _Bad as exc:
            raise self.error(field, str(exc)) from None
        if low is not None and f < low:
            raise self.error(field, f"must be >= {low:g}, got {f:g}")
        return f

    def integer(self, value: Any, field: str, low: int = 0) -> int:
        """An integer >= ``low`` (JSON booleans and floats refused)."""
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(field, f"expected an integer, got {_kind(value)}")
        if value < low:
            raise self.error(field, f"must be >= {low}, got {value}")
        return value

    def text(self, value: Any, field: str) -> str:
        """A string."""
        if not isinstance(value, str):
            raise self.error(field, f"expected a string, got {_kind(value)}")
        return value

    def agree(
        self,
        field: str,
        got: NDArray[np.float64],
        want: NDArray[np.float64],
        source: str,
        rtol: float,
        atol: float,
    ) -> None:
        """Refuse ``got`` (the file's copy) unless it equals ``want`` (re-derived from ``source``)."""
        got, want = np.asarray(got, float), np.asarray(want, float)
        if got.shape != want.shape:
            raise self.error(field, f"shape {got.shape} in the file, {want.shape} from {source}")
        close = np.isclose(got, want, rtol=rtol, atol=atol)
        if not np.all(close):
            i = tuple(int(k) for k in np.argwhere(~close)[0])
            at = f"[{', '.join(map(str, i))}] " if got.ndim else ""
            raise self.error(field, f"{at}is {got[i]:.10g} in the file but {want[i]:.10g} from {source}")
