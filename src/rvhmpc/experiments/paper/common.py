"""What the paper experiments share: mean +- std figures, JSON round trips of typed results, versions,
the configuration of a result.

Results are frozen dataclasses of floats, ints, strings, tuples and nested dataclasses;
:func:`to_jsonable` / :func:`from_jsonable` turn them into JSON (non-finite floats as the strings
"inf", "-inf", "nan") and back, exactly, so ``--report-only`` re-renders a report from ``results.json``.
"""

from __future__ import annotations

import dataclasses
import enum
import importlib.metadata
import math
import os
import platform
import sys
import types
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Union, get_args, get_origin, get_type_hints

import numpy as np

from rvhmpc.config import Config, default_config_text, dump_config, load_config, parse_config
from rvhmpc.config.loader import MOVED_FIELDS
from rvhmpc.config.method import METHODS, method_overrides
from rvhmpc.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "HORIZON_SETS",
    "completed_config",
    "MeanStd",
    "PaperMeanStd",
    "Spread",
    "config_from_text",
    "config_text",
    "dN_label",
    "from_jsonable",
    "mean_std",
    "parse_dN",
    "software_versions",
    "spread",
    "to_jsonable",
    "with_method",
]

#: The paper's horizon search widths (Tables II and IV); None = all horizons.
HORIZON_SETS: tuple[int | None, ...] = (0, 1, 2, 4, 10, None)


def dN_label(dN: int | None) -> str:
    """ "all" for None, else the integer."""
    return "all" if dN is None else str(dN)


def parse_dN(text: str) -> int | None:
    """Inverse of :func:`dN_label`."""
    return None if text == "all" else int(text)


@dataclass(frozen=True)
class MeanStd:
    """Mean and (population) standard deviation of ``n`` finite values (nan when n = 0)."""

    mean: float
    std: float
    n: int

    def fmt(self, digits: int = 2, scale: float = 1.0) -> str:
        """ "m +- s" with ``digits`` decimals after multiplying by ``scale``; "---" when empty."""
        if self.n == 0:
            return "---"
        return f"{self.mean * scale:.{digits}f} ± {self.std * scale:.{digits}f}"


@dataclass(frozen=True)
class PaperMeanStd:
    """A "mean +- std" figure as printed in the paper (None: the paper prints "---")."""

    mean: float | None
    std: float | None

    def fmt(self, digits: int = 2) -> str:
        if self.mean is None or self.std is None:
            return "---"
        return f"{self.mean:.{digits}f} ± {self.std:.{digits}f}"


def mean_std(values: Sequence[float]) -> MeanStd:
    """Mean +- std over the finite entries of ``values``."""
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], float)
    if arr.size == 0:
        return MeanStd(math.nan, math.nan, 0)
    return MeanStd(float(arr.mean()), float(arr.std()), int(arr.size))


def config_text(cfg: Config) -> str:
    """``cfg`` as TOML (every field): what a result stores of the configuration its runs used."""
    return dump_config(cfg)


def config_from_text(text: str) -> Config:
    """Inverse of :func:`config_text` (an equal :class:`Config`)."""
    return parse_config(tomllib.loads(text))


def completed_config(text: str) -> tuple[Config, tuple[str, ...]]:
    """The configuration of a result written by an older rvhmpc: ``text`` read over the packaged default,
    so each field added since takes its default; and those fields ("section.field"), empty when ``text``
    holds every field.

    Raises
    ------
    ConfigError
        A field of ``text`` that this rvhmpc refuses (named).
    """
    try:
        return config_from_text(text), ()
    except ConfigError:
        pass
    default = tomllib.loads(default_config_text())
    old = tomllib.loads(text)
    moved = {(new, f) for (sec, f), new in MOVED_FIELDS.items() if f in old.get(sec, {})}
    added = tuple(
        f"{sec}.{f}"
        for sec, table in default.items()
        if sec != "axes"
        for f in table
        if f not in old.get(sec, {}) and (sec, f) not in moved
    )
    merged = dict(default)
    for k, v in old.items():
        merged[k] = {**merged[k], **v} if isinstance(v, dict) and isinstance(merged.get(k), dict) else v
    return parse_config(merged), added


def with_method(cfg: Config, name: str) -> Config:
    """``cfg`` with every field of a departure (:data:`rvhmpc.config.method.DEPARTURES`) at method
    ``name``'s value: the paper's value for "paper", the packaged default's for "rvhmpc"; every other field
    of ``cfg`` is kept (an experiment that runs both methods on one configuration).

    Raises
    ------
    ConfigError
        An unknown method, naming ``method`` and the known ones.
    """
    if name not in METHODS:
        raise ConfigError(f"method: unknown name {name!r}; choose one of {', '.join(METHODS)}")
    fields = method_overrides("paper")
    if name != "paper":
        default = load_config()
        fields = {sec: {f: getattr(getattr(default, sec), f) for f in table} for sec, table in fields.items()}
    for section, table in fields.items():
        cfg = dataclasses.replace(cfg, **{section: dataclasses.replace(getattr(cfg, section), **table)})
    return cfg


@dataclass(frozen=True)
class Spread:
    """Median and maximum of ``n`` finite values (nan when n = 0)."""

    median: float
    max: float
    n: int

    def fmt(self, digits: int = 2, scale: float = 1.0) -> str:
        """ "median / max" with ``digits`` decimals after multiplying by ``scale``; "---" when empty."""
        if self.n == 0:
            return "---"
        return f"{self.median * scale:.{digits}f} / {self.max * scale:.{digits}f}"


def spread(values: Sequence[float]) -> Spread:
    """Median and maximum over the finite entries of ``values``."""
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], float)
    if arr.size == 0:
        return Spread(math.nan, math.nan, 0)
    return Spread(float(np.median(arr)), float(arr.max()), int(arr.size))


def software_versions() -> dict[str, str]:
    """Versions of Python and the packages a result depends on, the cores and the machine's load.

    The 1-minute load average (taken when the result is assembled) says how much other work shared the
    cores while wall-clock figures (solve times, measured delays) were taken.
    """
    out = {"python": platform.python_version(), "platform": platform.platform(), "cpus": str(os.cpu_count())}
    if hasattr(os, "getloadavg"):
        out["load average (1 min)"] = f"{os.getloadavg()[0]:.2f}"
    for name in ("rvhmpc", "numpy", "scipy", "numba", "daqp", "highspy", "rotorpy", "dask", "distributed"):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _enc_float(x: float) -> float | str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def to_jsonable(obj: Any) -> Any:
    """JSON-ready form of a (nested) frozen dataclass result."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, enum.Enum):
        return obj.value
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _enc_float(float(obj))
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    return obj


def _dec_float(x: Any) -> float:
    if isinstance(x, str):
        return float(x)  # "inf", "-inf", "nan"
    return float(x)


def from_jsonable(typ: Any, data: Any) -> Any:
    """Rebuild a value of type ``typ`` (dataclass, tuple, optional, scalar) from :func:`to_jsonable`."""
    origin, args = get_origin(typ), get_args(typ)
    if origin in (Union, types.UnionType):
        if data is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        for a in inner:
            try:
                return from_jsonable(a, data)
            except (TypeError, ValueError, KeyError):
                continue
        raise ValueError(f"cannot read {data!r} as {typ}")
    if dataclasses.is_dataclass(typ):
        if not isinstance(data, dict):
            raise TypeError(f"expected a mapping for {typ.__name__}, got {type(data).__name__}")
        hints = get_type_hints(typ)
        # A field missing from older files takes its default (a field without one is an error).
        return typ(
            **{
                f.name: from_jsonable(hints[f.name], data[f.name])
                for f in dataclasses.fields(typ)
                if f.name in data
                or (f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING)
            }
        )
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(from_jsonable(args[0], v) for v in data)
        return tuple(from_jsonable(a, v) for a, v in zip(args, data))
    if origin is dict:
        return {k: from_jsonable(args[1], v) for k, v in data.items()}
    if typ is float:
        return _dec_float(data)
    if typ is int:
        if isinstance(data, bool) or not isinstance(data, int):
            raise TypeError(f"expected an integer, got {data!r}")
        return data
    if typ is bool:
        if not isinstance(data, bool):
            raise TypeError(f"expected a bool, got {data!r}")
        return data
    if typ is str:
        if not isinstance(data, str):
            raise TypeError(f"expected a string, got {data!r}")
        return data
    if typ is Any:
        return data
    raise TypeError(f"unsupported type {typ!r}")
