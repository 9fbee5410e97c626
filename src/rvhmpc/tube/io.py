"""Tube files (JSON) and the on-disk tube cache.

A tube file holds, per axis, A, B, K, Q, R, W (as G and w_max, and in H-representation), E in
H-representation, its bounding box, the box bounds, the tightened sets, the certificate's tolerance and
minimum margin and the config used: enough for anyone to check the certificate with their own LP.

A file cannot lie: loading re-derives everything but E (and, for a W from data or a min-tube gain, the
file's w_max or K, which are the tube's own) from the *running* configuration and compares the file's
copies, then re-certifies E with the running ``tube.certificate_tol`` (never the file's); see
:mod:`rvhmpc.tube.validate`. Every problem is a :class:`~rvhmpc.errors.TubeFileError` naming the file,
the axis and the field.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import secrets
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rvhmpc.config import Config, config_to_dict, load_config
from rvhmpc.errors import OutputPathError, TubeFileError
from rvhmpc.tube.design import AxisTube, design_tubes
from rvhmpc.tube.fields import Where
from rvhmpc.tube.validate import read_axis

__all__ = [
    "AXES",
    "FORMAT",
    "cache_path",
    "cached_tubes",
    "check_output_path",
    "load_tubes",
    "save_tubes",
    "tubes_from_dict",
    "tubes_to_dict",
]

log = logging.getLogger(__name__)

#: Format tag written into every tube file. /2: offsets designed with a certificate margin (the
#: one-step LP of /1 left margins at rounding level). /3: each axis carries how its gain was chosen
#: (``gain``) and where its W came from (``W.source``: a W from data travels with its tube). An older
#: file or cache is refused and redesigned.
FORMAT = "rvhmpc-tube/3"

#: The axes a tube file must hold, in this order.
AXES = ("x", "y", "z")

_TOP_KEYS = {"format", "axes", "config"}


def _enc(x: Any) -> Any:
    """JSON-safe: arrays to lists, +-inf to the strings "inf"/"-inf"."""
    if isinstance(x, np.ndarray):
        return _enc(x.tolist())
    if isinstance(x, (list, tuple)):
        return [_enc(v) for v in x]
    if isinstance(x, dict):
        return {k: _enc(v) for k, v in x.items()}
    if isinstance(x, float) and math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if isinstance(x, (np.floating, np.integer)):
        return _enc(x.item())
    return x


def tubes_to_dict(tubes: Mapping[str, AxisTube], cfg: Config) -> dict[str, Any]:
    """Plain-data (JSON-ready) form of a tube set (see the module docstring).

    ``certificate.tol`` is the tolerance the tubes were certified with at design time (provenance: a
    loader re-certifies with its own); ``config`` is the configuration they were designed with.
    """
    axes = {}
    for name, t in tubes.items():
        Wp = t.W.polytope()
        e_lo, e_hi = t.E_bounds()
        axes[name] = {
            "dt": t.dt,
            "A": t.A,
            "B": t.B,
            "K": t.K,
            "Q": t.Q,
            "R": t.R,
            "W": {"G": t.W.G, "w_max": t.W.w_max, "H": Wp.A, "h": Wp.b, "source": t.w_source},
            "gain": {"kind": t.gain, "input_share": t.input_share},
            "E": {"H": t.E.A, "h": t.E.b},
            "E_box": {"lo": e_lo, "hi": e_hi},
            "X": {"x_max": t.x_max},
            "U": {"u_max": t.u_max},
            "X_minus_E": {"lo": t.z_lo, "hi": t.z_hi},
            "U_minus_KE": {"lo": t.v_lo, "hi": t.v_hi},
            "certificate": {
                "condition": "max_{e in E} H_i (A + B K) e + h_W(H_i) <= h_i for every facet i",
                "tol": t.certificate.tol,
                "min_margin": t.certificate.min_margin,
            },
            "lp_time_s": t.lp_time,
            "ellipsoid_P": t.ellipsoid_P,
            "mrpi_outer": None
            if t.mrpi is None
            else {"D": t.mrpi.D, "h": t.mrpi.h, "s": t.mrpi.s, "alpha": t.mrpi.alpha},
        }
    return _enc({"format": FORMAT, "axes": axes, "config": config_to_dict(cfg)})


def check_output_path(path: str | Path, what: str = "--out") -> Path:
    """Refuse, before any work, an output file path that cannot be written.

    Parameters
    ----------
    path : str or Path
        The file to be written (its parent directories may not exist yet).
    what : str
        Named in the error, e.g. the CLI option ``"--out"``.

    Returns
    -------
    Path

    Raises
    ------
    OutputPathError
        When ``path`` is an existing directory, when an existing ancestor is a file, or when the nearest
        existing ancestor directory is not writable.
    """
    p = Path(path)
    if p.is_dir():
        raise OutputPathError(
            f"{what}: {str(p)!r} is a directory; give a file path such as {str(p / 'tube.json')!r}"
        )
    parent = p.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise OutputPathError(f"{what}: {str(parent)!r} is a file, so {str(p)!r} cannot be created in it")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"{what}: no permission to write in {str(parent)!r}")
    return p


def save_tubes(tubes: Mapping[str, AxisTube], cfg: Config, path: str | Path) -> Path:
    """Write a tube file atomically (a temporary file renamed over ``path``); returns its path.

    Raises
    ------
    OutputPathError
        When ``path`` cannot be written (see :func:`check_output_path`); nothing is left behind.
    """
    p = check_output_path(path, "path")
    text = json.dumps(tubes_to_dict(tubes, cfg), indent=1, allow_nan=False)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(f".{p.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")  # unique per writer
    try:
        tmp.write_text(text)
        os.replace(tmp, p)  # atomic: parallel test workers may write the same cache file
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return p


def tubes_from_dict(data: Any, cfg: Config | None = None, source: str = "<tube data>") -> dict[str, AxisTube]:
    """Rebuild tubes from :func:`tubes_to_dict` output, checked against the running configuration.

    Parameters
    ----------
    data : object
        Parsed JSON of a tube file.
    cfg : Config, optional
        The running configuration: the one the controller will use with these tubes. Its axes, its
        ``mpc.dt`` and its ``tube`` section give the expected model, W and bounds, and
        ``tube.certificate_tol`` the certificate tolerance. Default: the packaged default configuration
        (:func:`rvhmpc.config.load_config`), the one ``rvhmpc land`` runs without ``--config``.
    source : str
        Names the data in errors (:func:`load_tubes` passes the file's path).

    Returns
    -------
    dict
        "x", "y", "z" -> :class:`AxisTube`: the file's E, everything else from ``cfg``.

    Raises
    ------
    TubeFileError
        On anything malformed or disagreeing with ``cfg`` (see :mod:`rvhmpc.tube.validate`), naming
        ``source``, the axis and the field.
    """
    cfg = load_config() if cfg is None else cfg
    w = Where(source)
    top = w.table(data, None, _TOP_KEYS)
    fmt = top["format"]
    if fmt != FORMAT:
        problem = f"expected {FORMAT!r}, got {fmt!r}"
        if isinstance(fmt, str) and fmt.startswith("rvhmpc-tube/"):
            problem += " (a tube file of another rvhmpc version)"
        raise w.error("format", problem)
    if not isinstance(top["config"], Mapping):  # provenance only: the running config is what counts
        raise w.error("config", "expected a JSON object (the configuration the tubes were designed with)")
    axes = top["axes"]
    if not isinstance(axes, Mapping):
        raise w.error("axes", "expected a JSON object with the axes x, y and z")
    for name in AXES:
        if name not in axes:
            raise TubeFileError("missing (a tube file holds the axes x, y and z)", source=source, axis=name)
    unknown = sorted(str(k) for k in axes if k not in AXES)
    if unknown:
        raise w.error("axes", f"unknown axis name(s) {unknown}; expected x, y and z")
    return {name: read_axis(axes[name], name, cfg, Where(source, name)) for name in AXES}


def _read_json(p: Path) -> Any:
    """The parsed JSON of ``p``; every way of not being a readable JSON file is a TubeFileError."""
    src = str(p)
    if not p.exists():
        raise TubeFileError("no such file", source=src, fix="write one with `rvhmpc tube --out PATH`")
    if p.is_dir():
        raise TubeFileError(
            "is a directory, not a tube file",
            source=src,
            fix="give the path of a file `rvhmpc tube --out` wrote",
        )
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise TubeFileError(f"cannot be read ({exc.strerror or exc})", source=src) from None
    if not raw.strip():
        raise TubeFileError(f"is empty ({len(raw)} bytes): cut short while being written?", source=src)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TubeFileError(f"is not UTF-8 text (byte {exc.start})", source=src) from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        cut = " (the file looks truncated)" if exc.pos >= len(text.rstrip()) else ""
        raise TubeFileError(
            f"is not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}{cut}", source=src
        ) from None
    except ValueError as exc:  # e.g. an integer literal beyond Python's 4300-digit conversion limit
        raise TubeFileError(f"is not a tube file ({exc})", source=src) from None
    except RecursionError:
        raise TubeFileError("is not a tube file (JSON nested too deeply)", source=src) from None


def load_tubes(path: str | Path, cfg: Config | None = None) -> dict[str, AxisTube]:
    """Read a tube file and check it against the running configuration (see :func:`tubes_from_dict`).

    Parameters
    ----------
    path : str or Path
    cfg : Config, optional
        The configuration the tubes will run with; default the packaged default configuration
        (:func:`rvhmpc.config.load_config`). Load a file designed with ``rvhmpc tube --config C``
        with ``load_tubes(path, load_config(C))``.

    Raises
    ------
    TubeFileError
        Naming the file, the axis and the field: missing, unreadable, empty, truncated or invalid JSON,
        not an object, wrong format tag, missing or unknown keys, wrong types or shapes, NaN or inf
        where not allowed, a model, W or bound that is not the running config's, an E that fails the
        certificate, tightened sets or other derived copies that do not match.
    """
    p = Path(path)
    return tubes_from_dict(_read_json(p), cfg, source=str(p))


def _cache_key(cfg: Config) -> str:
    relevant = {"axes": config_to_dict(cfg)["axes"], "tube": config_to_dict(cfg)["tube"], "dt": cfg.mpc.dt}
    blob = json.dumps(_enc(relevant), sort_keys=True).encode()
    return hashlib.sha256(blob + FORMAT.encode()).hexdigest()[:16]


def cache_path(cfg: Config, cache_dir: str | Path | None = None) -> Path:
    """Where :func:`cached_tubes` keeps the tubes of ``cfg``.

    The cache lives in ``cache_dir``, else ``$RVHMPC_CACHE_DIR``, else ``~/.cache/rvhmpc``; the file
    name is a hash of the parameters the tubes depend on and of :data:`FORMAT`.
    """
    root = Path(cache_dir or os.environ.get("RVHMPC_CACHE_DIR") or Path.home() / ".cache" / "rvhmpc")
    return root / f"tube-{_cache_key(cfg)}.json"


def cached_tubes(cfg: Config, cache_dir: str | Path | None = None) -> dict[str, AxisTube]:
    """Tubes for ``cfg``, designed once and cached on disk (see :func:`cache_path`).

    A cached file is loaded with ``cfg`` as the running configuration (:func:`load_tubes`). An unusable
    one (truncated, tampered, failing its certificate, of an older format, ...) is a cache miss: a
    warning is logged, the tubes are redesigned and the file is overwritten atomically. A cache that
    cannot be written (read-only home) only logs a warning.
    """
    path = cache_path(cfg, cache_dir)
    if path.exists():
        try:
            return load_tubes(path, cfg)
        except TubeFileError as exc:
            log.warning("tube cache unusable, redesigning: %s", exc)
    tubes = dict(design_tubes(cfg))
    try:
        save_tubes(tubes, cfg, path)
    except (OSError, OutputPathError) as exc:  # a read-only home is not an error
        log.warning("could not write the tube cache %s: %s", path, exc)
    return tubes
