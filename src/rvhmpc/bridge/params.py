"""PX4 parameters read before the bridge takes control, and the rule that refuses an unsafe failsafe.

The bridge reads :data:`CHECKED` with PARAM_REQUEST_READ (by name) after the HEARTBEAT exchange, logs
them, and refuses to take control (:class:`~rvhmpc.bridge.outcome.BridgeInputError`, exit 2) when

* COM_OF_LOSS_T exceeds ``bridge.max_offboard_loss_t``: PX4 flies the last setpoint that long after the
  bridge dies (docs/flying.md, the kill table of docs/results/bridge-kill);
* COM_OF_LOSS_T cannot be read within ``bridge.param_timeout`` (the failsafe is then unknown);

unless ``bridge.allow_unsafe_params`` (``rvhmpc fly --allow-unsafe-params``) is set: the flight then goes
ahead with a logged warning. MPC_THR_HOVER replaces ``bridge.hover_thrust = "auto"`` when the vehicle
reports a value in (0, 1). COM_OBL_RC_ACT other than 5 (Hold) and COM_DISARM_LAND are reported in the
log only.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from rvhmpc.bridge.outcome import BridgeInputError
from rvhmpc.config import BridgeConfig

__all__ = ["CHECKED", "ParamCheck", "check_params", "enforce", "read_params", "vehicle_params"]

logger = logging.getLogger(__name__)

CHECKED = (
    "COM_OF_LOSS_T",
    "COM_OBL_RC_ACT",
    "MPC_THR_HOVER",
    "MC_ROLLRATE_MAX",
    "MC_PITCHRATE_MAX",
    "COM_DISARM_LAND",
)
"""Parameters read before taking control (PX4 v1.14 - v1.16 names; COM_OBL_RC_ACT is COM_OBL_ACT's
successor, 5 = Hold)."""

COM_OBL_RC_ACT_HOLD = 5


@dataclass(frozen=True)
class ParamCheck:
    """The parameters read and what the bridge concluded.

    Attributes
    ----------
    values : dict
        Name -> value of every parameter the vehicle answered.
    missing : tuple of str
        Names not answered within ``bridge.param_timeout``.
    problems : tuple of str
        Why the failsafe is unsafe (empty: safe).
    warnings : tuple of str
        Worth knowing, not refused (COM_OBL_RC_ACT not Hold, ...).
    hover_thrust : float or None
        MPC_THR_HOVER when reported in (0, 1).
    """

    values: dict[str, float] = field(default_factory=dict)
    missing: tuple[str, ...] = ()
    problems: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    hover_thrust: float | None = None


def read_params(
    link: Any,
    target: tuple[int, int],
    pump: Callable[[float], None],
    received: dict[str, float],
    timeout: float,
    names: tuple[str, ...] = CHECKED,
) -> tuple[dict[str, float], tuple[str, ...]]:
    """Request ``names`` (PARAM_REQUEST_READ by id, resent every 0.5 s) until answered or ``timeout``.

    Parameters
    ----------
    link : MavlinkLink
    target : (int, int)
        The vehicle's system and component.
    pump : callable
        ``pump(timeout)`` receives for up to ``timeout`` [s]; the telemetry fills ``received``.
    received : dict
        The telemetry's ``name -> value`` of the PARAM_VALUE messages seen.
    timeout : float  [s, wall]

    Returns
    -------
    (dict, tuple)
        The values answered, and the names that were not.
    """
    t_end = time.perf_counter() + timeout
    resend = -math.inf
    while True:
        missing = [n for n in names if n not in received]
        now = time.perf_counter()
        if not missing or now > t_end:
            break
        if now - resend >= 0.5:
            for n in missing:
                link.mav.param_request_read_send(target[0], target[1], n.encode(), -1)
            resend = now
        pump(0.02)
    return {n: received[n] for n in names if n in received}, tuple(missing)


def check_params(values: dict[str, float], missing: tuple[str, ...], bs: BridgeConfig) -> ParamCheck:
    """Judge the parameters read (module docstring); refuses nothing itself (see :func:`enforce`)."""
    problems, warnings = [], []
    loss = values.get("COM_OF_LOSS_T")
    limit = bs.max_offboard_loss_t
    if loss is None:
        problems.append(
            f"COM_OF_LOSS_T could not be read within bridge.param_timeout = {bs.param_timeout:g} s: the "
            "offboard-loss failsafe is unknown; check the link, or set COM_OF_LOSS_T <= "
            f"{limit:g} s and pass --allow-unsafe-params"
        )
    elif loss > limit + 1e-6:
        problems.append(
            f"COM_OF_LOSS_T = {loss:g} s: PX4 flies the last setpoint that long when the bridge dies (the "
            f"kill table of docs/flying.md); set COM_OF_LOSS_T to {min(0.3, limit):g} s (at most "
            f"bridge.max_offboard_loss_t = {limit:g} s)"
        )
    act = values.get("COM_OBL_RC_ACT")
    if act is not None and round(act) != COM_OBL_RC_ACT_HOLD:
        warnings.append(f"COM_OBL_RC_ACT = {act:g}: offboard loss does not end in Hold (5)")
    hover = values.get("MPC_THR_HOVER")
    hover_thrust = float(hover) if hover is not None and 0.0 < hover < 1.0 else None
    return ParamCheck(dict(values), tuple(missing), tuple(problems), tuple(warnings), hover_thrust)


def enforce(check: ParamCheck, allow_unsafe: bool) -> None:
    """Refuse the flight on a problem unless ``allow_unsafe`` (then log a warning per problem).

    Raises
    ------
    BridgeInputError
        The first problem and the override.
    """
    if not check.problems:
        return
    if not allow_unsafe:
        raise BridgeInputError(
            f"PX4 parameters: {check.problems[0]}; or override with bridge.allow_unsafe_params = true / "
            "rvhmpc fly --allow-unsafe-params"
        )
    for p in check.problems:
        logger.warning("flying with an unsafe PX4 parameter (allow_unsafe_params): %s", p)


def vehicle_params(
    link: Any, telemetry: Any, pump: Callable[[float], None], bs: BridgeConfig, event: Callable[..., None]
) -> ParamCheck:
    """Read, log (``event("params", message, **data)``), check and enforce the vehicle's parameters.

    Raises
    ------
    BridgeInputError
        An unsafe or unreadable failsafe parameter without ``bs.allow_unsafe_params``.
    """
    values, missing = read_params(link, telemetry.target, pump, telemetry.params, bs.param_timeout)
    check = check_params(values, missing, bs)
    text = "PX4 parameters: " + ", ".join(f"{k} = {v:g}" for k, v in values.items())
    if missing:
        text += f"; not answered: {', '.join(missing)}"
    if check.problems and bs.allow_unsafe_params:
        text += "; UNSAFE, flying anyway (allow_unsafe_params): " + "; ".join(check.problems)
    event(
        "params",
        text,
        values=values,
        missing=list(missing),
        problems=list(check.problems),
        warnings=list(check.warnings),
    )
    logger.info("%s", text)
    for w in check.warnings:
        logger.warning("PX4 parameter: %s", w)
    enforce(check, bs.allow_unsafe_params)
    if check.hover_thrust is not None and bs.hover_thrust is None:
        logger.info("hover thrust %.3f from MPC_THR_HOVER (bridge.hover_thrust = auto)", check.hover_thrust)
    return check
