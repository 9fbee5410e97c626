"""TOML loading, validation and dumping of :class:`Config`."""

from __future__ import annotations

import dataclasses
import logging
import math
import sys
from dataclasses import fields
from importlib import resources
from pathlib import Path
from typing import Any, Mapping, get_args, get_origin, get_type_hints

from rvhmpc.config.design import AxisConfig
from rvhmpc.config.method import method_overrides
from rvhmpc.config.root import SECTIONS, Config
from rvhmpc.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["config_to_dict", "default_config_text", "dump_config", "load_config", "parse_config"]

DEFAULT_RESOURCE = "data/default.toml"

log = logging.getLogger(__name__)


def _coerce(value: Any, typ: Any, where: str, none: str | None = None) -> Any:
    origin = get_origin(typ)
    args = get_args(typ)
    if none is not None and type(None) in args:  # Optional field: TOML spells None as a keyword
        if isinstance(value, str) and value.strip().lower() == none:
            return None
        inner = next(a for a in args if a is not type(None))
        try:
            return _coerce(value, inner, where)
        except ConfigError:
            raise ConfigError(f"{where}: expected {_type_word(inner)} or {none!r}, got {value!r}") from None
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        if isinstance(value, str):
            if value.strip().lower() not in ("inf", "+inf", "-inf"):
                raise ConfigError(f"{where}: expected a number, got the string {value!r}")
        return float(value)
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if typ is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if typ is str:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return str(value)
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if origin is tuple:
        args = get_args(typ)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{where}: expected {len(args)} entries, got {len(value)}")
        return tuple(_coerce(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    raise TypeError(f"unsupported config type {typ!r}")  # pragma: no cover


def _type_word(typ: Any) -> str:
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(typ, str(typ))


def _build(cls: type, table: Any, where: str) -> Any:
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where}: expected a table")
    hints = get_type_hints(cls)
    names = {f.name for f in fields(cls)}
    unknown = set(table) - names
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {sorted(unknown)}; known: {sorted(names)}")
    kwargs = {}
    for f in fields(cls):
        if f.name not in table:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(f"{where}.{f.name}: missing (required)")
            continue
        kwargs[f.name] = _coerce(table[f.name], hints[f.name], f"{where}.{f.name}", f.metadata.get("none"))
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{where}.{exc}") from None


#: Fields that moved to another section: (old section, field) -> new section. A file (or a flight log's
#: header) that still sets one in its old section is read, the value taking the new section's place.
MOVED_FIELDS = {
    ("scenario", "observe_time"): "mission",
    ("scenario", "hover_time"): "mission",
    ("scenario", "t_max"): "mission",
}


def _moved(data: Mapping[str, Any]) -> Mapping[str, Any]:
    """``data`` with the fields of :data:`MOVED_FIELDS` in their new sections."""
    hits = [(old, name, new) for (old, name), new in MOVED_FIELDS.items() if name in data.get(old, {})]
    if not hits:
        return data
    out = {k: dict(v) if isinstance(v, Mapping) else v for k, v in data.items()}
    for old, name, new in hits:
        log.warning("config: %s.%s is now %s.%s; read it from there", old, name, new, name)
        out.setdefault(new, {})[name] = out[old].pop(name)
    return out


def parse_config(data: Mapping[str, Any]) -> Config:
    """Build a validated :class:`Config` from a parsed TOML mapping holding every section.

    Raises
    ------
    ConfigError
        Naming the dotted field that is wrong.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"the configuration must be a TOML table, got {type(data).__name__}")
    data = _moved(data)
    unknown = set(data) - set(SECTIONS) - {"axes"}
    if unknown:
        raise ConfigError(f"unknown section(s) {sorted(unknown)}; known: {sorted([*SECTIONS, 'axes'])}")
    kwargs: dict[str, Any] = {
        name: _build(cls, data[name], name) for name, cls in SECTIONS.items() if name in data
    }
    axes_table = data.get("axes")
    if not isinstance(axes_table, Mapping):
        raise ConfigError("axes: missing; need the tables [axes.x], [axes.y] and [axes.z]")
    kwargs["axes"] = {k: _build(AxisConfig, v, f"axes.{k}") for k, v in axes_table.items()}
    return Config(**kwargs)


def default_config_text() -> str:
    """The packaged default configuration, with its comments (``rvhmpc config`` prints it)."""
    return resources.files("rvhmpc").joinpath(DEFAULT_RESOURCE).read_text()


def _merge(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, Mapping) and isinstance(out.get(k), dict) else v
    return out


def load_config(path: str | Path | None = None, method: str | None = None) -> Config:
    """Load a TOML config; ``None`` loads the packaged default.

    A user file is read over the packaged default: it holds only the fields it changes (start from
    ``rvhmpc config`` to see them all). Unknown sections and fields are refused, naming them. With
    ``method`` (:data:`rvhmpc.config.method.METHODS`), its fields are read over the default first and the
    user file over them: ``method="paper"`` is the paper's controller (:mod:`rvhmpc.config.method`).

    Raises
    ------
    ConfigError
        A missing or unreadable file, invalid TOML, an unknown method, or a bad field (named, with the
        fix).
    """
    data = tomllib.loads(default_config_text())
    if method is not None:
        try:
            data = _merge(data, method_overrides(method))
        except ValueError as exc:
            raise ConfigError(f"method: {exc}") from None
    if path is None:
        return parse_config(data)
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"config file {str(p)!r} is a directory; give the path of a TOML file")
    if not p.is_file():
        raise ConfigError(f"config file {str(p)!r} does not exist")
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"config file {str(p)!r} cannot be read: {exc}") from None
    try:
        user = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None
    try:
        return parse_config(_merge(data, user))
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from None


def config_to_dict(cfg: Config) -> dict[str, Any]:
    """Plain-data view of a config (for JSON and report files); ``inf`` kept as float, None as None."""
    out: dict[str, Any] = {name: dataclasses.asdict(getattr(cfg, name)) for name in SECTIONS}
    out["axes"] = {k: dataclasses.asdict(v) for k, v in cfg.axes.items()}
    return out


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} to TOML")  # pragma: no cover


def _dump_table(name: str, obj: Any) -> list[str]:
    lines = [f"[{name}]"]
    for f in fields(obj):
        v = getattr(obj, f.name)
        if v is None:
            v = f.metadata["none"]
        lines.append(f"{f.name} = {_toml_value(v)}")
    return lines + [""]


def dump_config(cfg: Config) -> str:
    """Every field of ``cfg`` as TOML (``load_config`` of the text gives back an equal config)."""
    lines = ["# rvhmpc configuration (every field; `rvhmpc config` shows the default with comments)", ""]
    for name in SECTIONS:
        lines += _dump_table(name, getattr(cfg, name))
    for axis, ax in cfg.axes.items():
        lines += _dump_table(f"axes.{axis}", ax)
    return "\n".join(lines)
