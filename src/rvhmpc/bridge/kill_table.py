"""The kill table: what a bridge that dies mid-descent leaves the vehicle doing, per setpoint mode.

``python -m rvhmpc.bridge.kill_table --out docs/results/bridge-kill`` flies the loopback stand-in in
lockstep (deterministic): for each ``bridge.setpoint`` ("rates", "attitude") one reference landing, and
then the same flight with the bridge silenced (nothing it sends reaches the vehicle from then on: for
PX4 the same as a dead bridge) when the vehicle's centre of mass first comes within 2.0, 1.5, 1.0 and
0.6 m of the deck centre's height, with COM_OF_LOSS_T = 1.0 s (PX4's default), 0.5 s and 0.3 s. For
each flight it records what the vehicle did: held in the air (Hold), touched the deck (within the
``[touchdown]`` tolerances or not), or missed it.

The flights observe 10 s and hold 1 s (no wind to estimate), from ``scenario.initial_offset`` over the
Table III deck at ``rvhmpc land``'s phase at the engage. Writes ``kill_table.md`` and ``kill_table.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import logging
import math
import socket
import sys
import threading
import time
from pathlib import Path
from typing import Any

from rvhmpc.bridge.runner import run_fly, run_vehicle, warm_up
from rvhmpc.bridge.standin_setup import FaultKind, VehicleFault
from rvhmpc.config import Config, load_config
from rvhmpc.mission import LandingPilot

__all__ = ["HEIGHTS", "LOSS_TIMES", "TRACKING_CASES", "fly_pair", "kill_row", "main", "tracking_table"]

logger = logging.getLogger(__name__)

HEIGHTS = (2.0, 1.5, 1.0, 0.6)
"""Heights of the centre of mass above the deck centre at which the bridge is killed [m]."""
LOSS_TIMES = (1.0, 0.5, 0.3)
"""COM_OF_LOSS_T of the kill flights [s]: PX4's default, bridge.max_offboard_loss_t and the value
docs/flying.md asks for."""
OBSERVE, HOVER, DT = 10.0, 1.0, 0.05
TRACKING_CASES: dict[str, dict[str, dict[str, Any]]] = {
    "Table III deck": {},
    "Stewart deck 15 deg / 7 s": {"deck": {"kind": "stewart_pitch"}},
    "static deck": {"deck": {"kind": "static"}},
    "wind 2 m/s": {"wind": {"mean": (2.0, 0.0, 0.0)}},
}
"""``--tracking``: the flight cases both setpoint modes land (section -> field overrides)."""
ENGAGE = OBSERVE + 0.5 + 2 * DT + HOVER


def flight_config(cfg: Config, setpoint: str, com_of_loss_t: float, duration: float) -> Config:
    """``cfg`` for one flight of the table."""

    def rep(section: str, **kw: Any) -> Any:
        return dataclasses.replace(getattr(cfg, section), **kw)

    return dataclasses.replace(
        cfg,
        mission=rep("mission", hover_time=HOVER),
        bridge=rep("bridge", observe_time=OBSERVE, setpoint=setpoint, allow_unsafe_params=True),
        standin=rep(
            "standin",
            duration=duration,
            lockstep_timeout=0.5,
            deck_time_offset=-ENGAGE,
            com_of_loss_t=com_of_loss_t,
        ),
    )


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def fly_pair(cfg: Config, tubes: Any, faults: tuple[VehicleFault, ...] = ()) -> tuple[Any, dict]:
    """One lockstep flight, the stand-in in a thread: (the bridge's LandingResult, the stand-in's result)."""
    port = _free_udp_port()
    out: dict = {}
    th = threading.Thread(
        target=lambda: out.update(
            v=run_vehicle(cfg, f"udpin:127.0.0.1:{port}", lockstep=True, faults=faults)
        ),
        daemon=True,
    )
    switch = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)  # the two threads hand the GIL over at every message
    try:
        th.start()
        result = run_fly(cfg, f"udpout:127.0.0.1:{port}", arm=True, lockstep=True, tubes=tubes)
        th.join(timeout=300)
    finally:
        sys.setswitchinterval(switch)
        gc.unfreeze()
    return result, out["v"]


def _kill_time(track: list[list[float]], height: float, t_engage: float) -> float | None:
    for t, h, _, _ in track:
        if t >= t_engage and h <= height:
            return t
    return None


def kill_row(cfg: Config, vehicle: dict, t_kill: float) -> dict[str, Any]:
    """What the vehicle did after the kill at ``t_kill`` [s], from the stand-in's result."""
    after = [p for p in vehicle["track"] if p[0] >= t_kill]
    lost = vehicle["offboard_lost_t"]
    td = vehicle["touchdown"]
    row = {
        "t_kill": t_kill,
        "hold_after_s": None if lost is None else lost - t_kill,
        "min_clearance_m": min(p[2] for p in after) if after else None,
        "max_speed_mps": max(p[3] for p in after) if after else None,
        "final_mode": vehicle["final"]["mode"],
        "touchdown_after_s": None if td is None else td["time_s"] - t_kill,
        "touchdown": td,
        "failed_criteria": vehicle["failed_criteria"],
    }
    if td is None:
        row["outcome"] = "hold in the air" if vehicle["final"]["mode"] == "HOLD" else vehicle["outcome"]
    elif not td["on_deck"]:
        row["outcome"] = "CRASH: missed the deck"
    elif vehicle["failed_criteria"]:
        row["outcome"] = "CRASH: touchdown out of tolerance (" + ", ".join(vehicle["failed_criteria"]) + ")"
    else:
        row["outcome"] = "touchdown within [touchdown]"
    return row


def run_table(cfg: Config, tubes: Any, modes: tuple[str, ...] = ("rates", "attitude")) -> dict[str, Any]:
    """Every flight of the table (module docstring); returns the JSON-ready results."""
    out: dict[str, Any] = {"heights_m": list(HEIGHTS), "loss_times_s": list(LOSS_TIMES), "modes": {}}
    for mode in modes:
        t0 = time.perf_counter()
        ref, v_ref = fly_pair(flight_config(cfg, mode, 0.3, ENGAGE + 10.0), tubes)
        td = v_ref["touchdown"]
        entry: dict[str, Any] = {
            "reference": {
                "outcome": v_ref["outcome"],
                "bridge": ref.outcome.value,
                "touchdown": td,
                "failed_criteria": v_ref["failed_criteria"],
                "offboard_entered_t": v_ref["offboard_entered_t"],
            },
            "kills": [],
        }
        logger.warning("%s reference: %s %s (%.0f s)", mode, v_ref["outcome"], td, time.perf_counter() - t0)
        for h in HEIGHTS:
            t_kill = _kill_time(v_ref["track"], h, ENGAGE)
            if t_kill is None:
                entry["kills"].append({"height_m": h, "outcome": "never that low"})
                continue
            for loss in LOSS_TIMES:
                fault = VehicleFault(
                    FaultKind.LINK_DROP, round(t_kill - v_ref["offboard_entered_t"], 6), math.inf
                )
                _, v = fly_pair(flight_config(cfg, mode, loss, t_kill + 6.0), tubes, (fault,))
                row = {"height_m": h, "com_of_loss_t": loss, **kill_row(cfg, v, t_kill)}
                entry["kills"].append(row)
                logger.warning("%s h=%.1f loss=%.1f: %s", mode, h, loss, row["outcome"])
        out["modes"][mode] = entry
    return out


def tracking_table(cfg: Config, tubes_of: Any, modes: tuple[str, ...]) -> str:
    """Touchdown figures of one landing per case of :data:`TRACKING_CASES` and mode (a markdown table)."""
    lines = [
        "# Tracking: rates vs attitude setpoints (loopback stand-in, lockstep)",
        "",
        "Regenerate: `python -m rvhmpc.bridge.kill_table --tracking --out docs/results/bridge-kill`.",
        "",
        "| case | setpoint | outcome | error [m] | normal speed [m/s] | tangential [m/s] | attitude [deg] |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, over in TRACKING_CASES.items():
        c = dataclasses.replace(
            cfg, **{k: dataclasses.replace(getattr(cfg, k), **v) for k, v in over.items()}
        )
        for mode in modes:
            _, v = fly_pair(flight_config(c, mode, 0.3, ENGAGE + 10.0), tubes_of(c))
            td = v["touchdown"] or {}
            lines.append(
                f"| {name} | {mode} | {v['outcome']} | {_fmt(td.get('position_error_m'), '.3f')} | "
                f"{_fmt(td.get('normal_speed_mps'))} | {_fmt(td.get('tangential_speed_mps'))} | "
                f"{_fmt(td.get('attitude_error_deg'), '.1f')} |"
            )
            logger.warning("%s", lines[-1])
    return "\n".join(lines) + "\n"


def _fmt(v: Any, spec: str = ".2f") -> str:
    return "-" if v is None else format(v, spec)


def markdown(res: dict[str, Any]) -> str:
    """The table of :func:`run_table`'s results."""
    lines = [
        "# Killing the bridge mid-descent (loopback stand-in, lockstep)",
        "",
        "Regenerate: `python -m rvhmpc.bridge.kill_table --out docs/results/bridge-kill` (module docstring).",
        "Height: centre of mass above the deck centre when the bridge dies. Hold after: the stand-in",
        "(PX4's rule) enters Hold COM_OF_LOSS_T after the last setpoint. Touchdown: position error,",
        "normal speed, attitude error against `[touchdown]` (0.25 m, 1.0 m/s, 10 deg).",
        "",
    ]
    for mode, e in res["modes"].items():
        ref = e["reference"]
        td = ref["touchdown"]
        lines += [
            f'## `bridge.setpoint = "{mode}"`',
            "",
            f"Reference landing (no kill): {ref['outcome']}"
            + (
                f", position error {td['position_error_m']:.3f} m, normal speed "
                f"{td['normal_speed_mps']:.2f} m/s, attitude error {td['attitude_error_deg']:.1f} deg"
                if td
                else ""
            ),
            "",
            "| height [m] | COM_OF_LOSS_T [s] | outcome | Hold after [s] | touchdown after [s] | "
            "error [m] | normal speed [m/s] | attitude [deg] | least clearance [m] |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for k in e["kills"]:
            td = k.get("touchdown")
            lines.append(
                f"| {k['height_m']:.1f} | {_fmt(k.get('com_of_loss_t'), '.1f')} | {k['outcome']} | "
                f"{_fmt(k.get('hold_after_s'))} | {_fmt(k.get('touchdown_after_s'))} | "
                f"{_fmt(td and td['position_error_m'], '.3f')} | {_fmt(td and td['normal_speed_mps'])} | "
                f"{_fmt(td and td['attitude_error_deg'], '.1f')} | {_fmt(k.get('min_clearance_m'))} |"
            )
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    from rvhmpc.tube import cached_tubes

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/results/bridge-kill")
    ap.add_argument("--modes", nargs="+", default=["rates", "attitude"])
    ap.add_argument("--tracking", action="store_true", help="the tracking table instead of the kill table")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    logging.getLogger("rvhmpc").setLevel(logging.ERROR)
    logger.setLevel(logging.WARNING)
    cfg = load_config()
    tubes = cached_tubes(cfg)
    warm_up(LandingPilot.from_config(cfg, tubes))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.tracking:
        text = tracking_table(cfg, cached_tubes, tuple(args.modes))
        (out / "tracking.md").write_text(text)
        print(text)
        return
    res = run_table(cfg, tubes, tuple(args.modes))
    (out / "kill_table.json").write_text(json.dumps(res, indent=1, default=float))
    (out / "kill_table.md").write_text(markdown(res))
    print(markdown(res))


if __name__ == "__main__":
    main()
