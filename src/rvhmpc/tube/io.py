"""Tube files (JSON) and the on-disk tube cache.

A tube file holds, per axis, A, B, K, Q, R, W (as G and w_max, and in H-representation), E in
H-representation, the box bounds, the tightened sets and the config used: enough for anyone to check
the certificate with their own LP. Loading re-checks the certificate and refuses a file that fails.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from rvhmpc.config import Config, config_to_dict
from rvhmpc.errors import TubeCertificateError
from rvhmpc.sets import Polytope
from rvhmpc.tube.certificate import certify_rpi
from rvhmpc.tube.design import AxisTube, design_tubes
from rvhmpc.tube.disturbance import BoxImage
from rvhmpc.tube.mrpi import MRPIOuter

__all__ = ["FORMAT", "cached_tubes", "load_tubes", "save_tubes", "tubes_to_dict"]

log = logging.getLogger(__name__)

#: Format tag written into every tube file.
FORMAT = "rvhmpc-tube/1"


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


def _dec(x: Any) -> Any:
    if isinstance(x, list):
        return [_dec(v) for v in x]
    if x == "inf":
        return math.inf
    if x == "-inf":
        return -math.inf
    return x


def _arr(d: Mapping[str, Any], key: str, where: str) -> np.ndarray:
    if key not in d:
        raise ValueError(f"{where}.{key}: missing from the tube file")
    arr = np.array(_dec(d[key]), dtype=float)
    if np.any(np.isnan(arr)):
        raise ValueError(f"{where}.{key}: contains NaN")
    return arr


def tubes_to_dict(tubes: Mapping[str, AxisTube], cfg: Config) -> dict[str, Any]:
    """Plain-data form of a tube set (see module docstring)."""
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
            "W": {"G": t.W.G, "w_max": t.W.w_max, "H": Wp.A, "h": Wp.b},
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


def save_tubes(tubes: Mapping[str, AxisTube], cfg: Config, path: str | Path) -> Path:
    """Write a tube file; returns its path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(tubes_to_dict(tubes, cfg), indent=1))
    os.replace(tmp, p)  # atomic: parallel test workers may write the same cache file
    return p


def tubes_from_dict(data: Mapping[str, Any], tol: float | None = None) -> dict[str, AxisTube]:
    """Rebuild tubes from :func:`tubes_to_dict` output, re-checking every certificate.

    Raises
    ------
    TubeCertificateError
        When any axis fails A_cl E + W subset of E (within the file's tolerance or ``tol``).
    ValueError
        When the file is malformed (names the missing or bad field).
    """
    if data.get("format") != FORMAT:
        raise ValueError(f"format: expected {FORMAT!r}, got {data.get('format')!r}")
    out = {}
    for name, d in data["axes"].items():
        where = f"axes.{name}"
        A, B, K = _arr(d, "A", where), _arr(d, "B", where), _arr(d, "K", where)
        W = BoxImage(_arr(d["W"], "G", where + ".W"), _arr(d["W"], "w_max", where + ".W"))
        E = Polytope(_arr(d["E"], "H", where + ".E"), _arr(d["E"], "h", where + ".E"))
        t = float(d["certificate"]["tol"]) if tol is None else tol
        cert = certify_rpi(E, A + B @ K, W.support, t)
        if not cert.ok:
            raise TubeCertificateError(
                f"{where}: the tube in this file is not RPI (min margin {cert.min_margin:.3e} < -{t:.1e}); "
                "re-run 'rvhmpc tube' to design a certified one"
            )
        m = d.get("mrpi_outer")
        P = d.get("ellipsoid_P")
        out[name] = AxisTube(
            axis=name,
            A=A,
            B=B,
            K=K,
            Q=_arr(d, "Q", where),
            R=_arr(d, "R", where),
            W=W,
            E=E,
            x_max=_arr(d["X"], "x_max", where + ".X"),
            u_max=_arr(d["U"], "u_max", where + ".U"),
            z_lo=_arr(d["X_minus_E"], "lo", where + ".X_minus_E"),
            z_hi=_arr(d["X_minus_E"], "hi", where + ".X_minus_E"),
            v_lo=_arr(d["U_minus_KE"], "lo", where + ".U_minus_KE"),
            v_hi=_arr(d["U_minus_KE"], "hi", where + ".U_minus_KE"),
            certificate=cert,
            lp_time=float(d.get("lp_time_s", 0.0)),
            mrpi=None
            if m is None
            else MRPIOuter(D=np.array(m["D"]), h=np.array(m["h"]), s=int(m["s"]), alpha=float(m["alpha"])),
            ellipsoid_P=None if P is None else np.array(P, float),
            dt=float(d["dt"]),
        )
    return out


def load_tubes(path: str | Path) -> dict[str, AxisTube]:
    """Read a tube file and re-check its certificates (see :func:`tubes_from_dict`)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"tube file {str(p)!r} does not exist")
    return tubes_from_dict(json.loads(p.read_text()))


def _cache_key(cfg: Config) -> str:
    relevant = {"axes": config_to_dict(cfg)["axes"], "tube": config_to_dict(cfg)["tube"], "dt": cfg.mpc.dt}
    blob = json.dumps(_enc(relevant), sort_keys=True).encode()
    return hashlib.sha256(blob + FORMAT.encode()).hexdigest()[:16]


def cached_tubes(cfg: Config, cache_dir: str | Path | None = None) -> dict[str, AxisTube]:
    """Tubes for ``cfg``, designed once and cached on disk by a hash of the parameters they depend on.

    The cache lives in ``cache_dir``, else ``$RVHMPC_CACHE_DIR``, else ``~/.cache/rvhmpc``. A cached
    file is re-certified on load; one that fails is redesigned.
    """
    root = Path(cache_dir or os.environ.get("RVHMPC_CACHE_DIR") or Path.home() / ".cache" / "rvhmpc")
    path = root / f"tube-{_cache_key(cfg)}.json"
    if path.is_file():
        try:
            return load_tubes(path)
        except (TubeCertificateError, ValueError, KeyError, json.JSONDecodeError) as exc:
            log.warning("tube cache %s unusable (%s); redesigning", path, exc)
    tubes = dict(design_tubes(cfg))
    try:
        save_tubes(tubes, cfg, path)
    except OSError as exc:  # a read-only home is not an error
        log.warning("could not write the tube cache %s: %s", path, exc)
    return tubes
