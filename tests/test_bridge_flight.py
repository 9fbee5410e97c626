"""Flights through MAVLink on 127.0.0.1: the bridge and the PX4 stand-in, lockstep (deterministic, fast).

* ``rvhmpc fly --arm`` and ``rvhmpc vehicle`` as separate processes land on the Table III deck with
  ``rvhmpc land``'s criteria (``[touchdown]``), close to ``rvhmpc land``'s own touchdown;
* faults mid-descent, each ending in the documented safe state within its configured time, with the
  reason in the flight log and no bad setpoint on the wire: the bridge killed (the stand-in falls back to
  Hold after COM_OF_LOSS_T), the deck stream stopping, the state stream stopping, a NaN deck pose, the
  link dropping for 2 s, a geofence breach, a glitch of the position estimate that leaves the landing
  without a feasible horizon (the supervisor's rule, or the pilot's go-around first), and a landing
  that never becomes feasible within mission.t_max.

Timeline in lockstep (default config): the bridge observes the deck for 20 s, streams 0.5 s, OFFBOARD is
entered at t = 20.5 s, arming is ACKed one tick later, the hold lasts 5 s and the landing is engaged at
t = 25.6 s (5.1 s after OFFBOARD); it commits at once and takes about 2.4 s. The fault flights observe
10 s and hold 1 s (no wind to estimate) to stay short: OFFBOARD at 10.5 s, the engage at 11.6 s, the
fault 0.9 s into the descent. Fault times count from OFFBOARD. Every flight shifts the deck so that it is
at ``rvhmpc land``'s phase at the engage (``standin.deck_time_offset``).
"""

from __future__ import annotations

import dataclasses
import gc
import json
import math
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pymavlink")
pytest.importorskip("rotorpy")

import rvhmpc
from rvhmpc.bridge.flightlog import read_flight_log
from rvhmpc.bridge.px4 import COM_OF_LOSS_T_DEFAULT
from rvhmpc.bridge.replay import landing_result_from_log
from rvhmpc.bridge.runner import run_fly, run_vehicle, warm_up
from rvhmpc.bridge.standin_setup import STATE_JUMP, parse_fault
from rvhmpc.config import load_config
from rvhmpc.mission import LandingOutcome, LandingPilot

DT = 0.05
OFFBOARD_T, LAND_T = 20.5, 25.6  # default config
F_OBSERVE, F_HOVER = 10.0, 1.0  # fault flights
F_OFFBOARD_T = F_OBSERVE + 0.5
F_LAND_T = F_OFFBOARD_T + 2 * DT + F_HOVER
MID_DESCENT = round(F_LAND_T + 0.9 - F_OFFBOARD_T, 6)  # fault time after OFFBOARD: 0.9 s into the descent
T_FAULT = F_OFFBOARD_T + MID_DESCENT
_DEFAULT = load_config()
RATE_LIMITS = np.asarray(_DEFAULT.vehicle.max_body_rates)
SUP = _DEFAULT.supervisor
STANDIN = _DEFAULT.standin


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


_COMPILED: list[bool] = []


def _compile_once(cfg, tubes) -> None:
    if not _COMPILED:
        warm_up(LandingPilot.from_config(cfg, tubes))
        _COMPILED.append(True)


def _fly_pair(fly, tubes, tmp_path: Path, faults=(), deck_out="mocap", deck_src="mavlink:2"):
    """Stand-in in a thread, bridge in this one, lockstep over UDP on 127.0.0.1.

    The two threads hand the GIL to each other at every message; Python's default 5 ms switch interval
    would make each hand-over cost 5 ms, so it is shortened for the flight (restored after). The solver
    kernels are compiled first (a cold numba cache on a loaded machine can take longer than the stand-in
    waits for its bridge, standin.connect_timeout).
    """
    _compile_once(fly, tubes)
    switch = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)
    try:
        return _fly_pair_threads(fly, tubes, tmp_path, faults, deck_out, deck_src)
    finally:
        sys.setswitchinterval(switch)
        gc.unfreeze()  # the stand-in froze this process's heap (freeze_heap): give it back to the collector


def _fly_pair_threads(fly, tubes, tmp_path, faults, deck_out, deck_src):
    port = _free_udp_port()
    out: dict = {}
    th = threading.Thread(
        target=lambda: out.update(
            v=run_vehicle(
                fly,
                f"udpin:127.0.0.1:{port}",
                deck_out,
                lockstep=True,
                faults=[parse_fault(f) for f in faults],
            )
        ),
        daemon=True,
    )
    th.start()
    log_path = tmp_path / "fly.jsonl"
    result = run_fly(
        fly, f"udpout:127.0.0.1:{port}", deck_src, arm=True, log_path=log_path, lockstep=True, tubes=tubes
    )
    th.join(timeout=120)
    assert not th.is_alive()
    return result, out["v"], read_flight_log(log_path)


def _replace(cfg, **sections):
    """``cfg`` with fields of its sections replaced: ``_replace(cfg, mission={"go_around_steps": 0})``."""
    return dataclasses.replace(
        cfg, **{k: dataclasses.replace(getattr(cfg, k), **v) for k, v in sections.items()}
    )


def _fault_config(cfg, **supervisor):
    return _replace(
        cfg,
        mission={"hover_time": F_HOVER},
        bridge={"observe_time": F_OBSERVE},
        supervisor=supervisor,
        standin={"duration": T_FAULT + 5.0, "lockstep_timeout": 0.5, "deck_time_offset": -F_LAND_T},
    )


def _assert_no_bad_setpoint(log, vehicle):
    """Every setpoint sent was finite and in bounds, the stand-in saw none invalid, none after an abort."""
    assert vehicle["setpoints"]["invalid"] == 0, vehicle["setpoints"]["invalid_examples"]
    aborts = [e["t"] for e in log.events_of("abort")]
    for s in log.steps:
        sp = s["setpoint"]
        if sp is None or not sp["sent"]:
            continue
        values = [sp["thrust"], *sp["rates_frd"]]
        assert all(math.isfinite(v) for v in values), s["k"]
        assert 0.0 <= sp["thrust"] <= 1.0 and np.all(np.abs(sp["rates_frd"]) <= RATE_LIMITS + 1e-9), s["k"]
        assert not aborts or s["t"] < aborts[0], f"setpoint sent after the abort at step {s['k']}"


def _abort(log):
    (ev,) = log.events_of("abort")
    return ev


def _hold_entered(vehicle, after: float = F_OFFBOARD_T) -> float:
    return next(m["t"] for m in vehicle["modes"] if m["mode"] == "HOLD" and m["t"] > after)


def _check_commanded_hold(result, vehicle, log, reason, lo, hi):
    ev = _abort(log)
    assert ev["data"]["reason"] == reason and ev["data"]["commanding"] == "HOLD"
    assert lo - 1e-6 <= ev["t"] - T_FAULT <= hi + 1e-6, ev
    assert result.exit_code == 1 and result.abort.reason.value == reason and result.safe_mode_confirmed
    assert _hold_entered(vehicle) <= ev["t"] + 2 * DT + 1e-9  # the ACK and the switch: the next tick
    assert vehicle["final"]["mode"] == "HOLD" and vehicle["final"]["armed"] and not vehicle["final"]["landed"]
    assert vehicle["final"]["clearance_m"] > 0.1  # holding above the deck, not on it
    assert log.summary["outcome"] == "aborted"
    _assert_no_bad_setpoint(log, vehicle)


def test_deck_stream_stops_mid_descent(cfg, tubes, tmp_path, monkeypatch):
    import rvhmpc.bridge.fly as fly_module

    frozen = []
    monkeypatch.setattr(fly_module, "freeze_heap", lambda: frozen.append(1) or 0.0)  # no GC pause in flight
    r, v, log = _fly_pair(_fault_config(cfg), tubes, tmp_path, faults=[f"deck-stop@{MID_DESCENT}"])
    assert frozen == [1]
    _check_commanded_hold(r, v, log, "deck-stale", SUP.deck_max_age, SUP.deck_max_age + 2 * DT)


def test_state_stream_stops_mid_descent(cfg, tubes, tmp_path):
    r, v, log = _fly_pair(_fault_config(cfg), tubes, tmp_path, faults=[f"state-stop@{MID_DESCENT}"])
    _check_commanded_hold(r, v, log, "state-stale", SUP.state_max_age, SUP.state_max_age + 2 * DT)


@pytest.mark.parametrize("deck", ["mocap", "udp-json"])
def test_nan_in_the_deck_stream(cfg, tubes, tmp_path, deck):
    """Through ATT_POS_MOCAP on the vehicle link, and through the udp-json stream on its own socket."""
    if deck == "udp-json":
        port = _free_udp_port()
        out, src = f"udp-json:127.0.0.1:{port}", f"udp-json:127.0.0.1:{port}"
    else:
        out, src = "mocap", "mavlink:2"
    faults = [f"deck-nan@{MID_DESCENT}"]
    r, v, log = _fly_pair(_fault_config(cfg), tubes, tmp_path, faults=faults, deck_out=out, deck_src=src)
    _check_commanded_hold(r, v, log, "non-finite", 0.0, DT + 1e-9)
    assert "deck pose" in _abort(log)["message"]


def test_vehicle_leaves_the_geofence(cfg, tubes, tmp_path):
    # The landing runs from x = 2.5 m towards the deck at x = 0: a fence at x >= 1.8 m is left mid-descent.
    fly = _fault_config(cfg, geofence_min=(1.8, -6.0, -0.5))
    r, v, log = _fly_pair(fly, tubes, tmp_path, deck_out="landing-target")  # the deck as LANDING_TARGET
    ev = _abort(log)
    assert ev["data"]["reason"] == "geofence" and r.safe_mode_confirmed and ev["t"] > F_LAND_T
    step = next(s for s in log.steps if s["t"] == ev["t"])
    x = step["pilot"]["position"][0]
    assert 1.8 - 0.2 < x < 1.8  # caught within one step of crossing (at most ~4 m/s * 0.05 s)
    prev = [s for s in log.steps if s["pilot"] and s["t"] < ev["t"]][-1]
    assert prev["pilot"]["position"][0] >= 1.8
    assert _hold_entered(v) <= ev["t"] + 2 * DT + 1e-9 and v["final"]["mode"] == "HOLD"
    _assert_no_bad_setpoint(log, v)


@pytest.mark.parametrize("com_of_loss_t", [COM_OF_LOSS_T_DEFAULT, 0.3])
def test_link_drops_for_two_seconds(cfg, tubes, tmp_path, com_of_loss_t):
    """Both sides act: the bridge aborts on the stale state, the stand-in leaves OFFBOARD after
    COM_OF_LOSS_T and the bridge confirms Hold once the link is back.

    What the vehicle does meanwhile is PX4's: it flies the last rate setpoint for COM_OF_LOSS_T. 0.9 s into
    the descent, with PX4's default 1 s its feet come within 0.25 m of the deck before Hold stops it (at
    the deck's phase of the stand-in's time 0 a foot strikes the deck's edge: the hazard docs/flying.md
    warns about); with the 0.3 s it recommends they stay 0.63 m above.
    """
    fly = _replace(
        _fault_config(cfg),
        standin={"com_of_loss_t": com_of_loss_t},
        bridge={"allow_unsafe_params": com_of_loss_t > cfg.bridge.max_offboard_loss_t},  # PX4's 1 s
    )
    r, v, log = _fly_pair(fly, tubes, tmp_path, faults=[f"link-drop@{MID_DESCENT}+2"])
    ev = _abort(log)
    assert ev["data"]["reason"] == "state-stale"
    assert SUP.state_max_age - 1e-6 <= ev["t"] - T_FAULT <= SUP.state_max_age + 2 * DT
    assert v["last_setpoint_t"] < T_FAULT
    assert v["offboard_lost_t"] - v["last_setpoint_t"] == pytest.approx(com_of_loss_t, abs=DT + 1e-9)
    assert _hold_entered(v) == v["offboard_lost_t"]
    (safe,) = log.events_of("safe-mode")
    assert safe["data"]["confirmed"] and T_FAULT + 2.0 <= safe["t"] <= T_FAULT + 2.0 + 1.5  # next HEARTBEAT
    assert r.safe_mode_confirmed and v["final"]["mode"] == "HOLD"
    closest = v["final"]["min_clearance_since_last_setpoint_m"]
    assert v["touchdown"] is None and v["final"]["armed"]
    if com_of_loss_t == COM_OF_LOSS_T_DEFAULT:
        assert 0.0 < closest < 0.35, closest
    else:
        assert closest > 0.5, closest
    _assert_no_bad_setpoint(log, v)


def _landing_steps(log, after=0.0):
    return [s for s in log.steps if s["pilot"] and s["pilot"]["phase"] != "hold" and s["t"] >= after]


def test_a_glitch_without_a_feasible_horizon_aborts_after_m_landing_steps(cfg, tubes, tmp_path):
    """The position estimate jumps 4 m up mid-descent and stays there; the pilot never goes around
    (mission.go_around_steps = 0): the (M+1)-th consecutive safe-input landing step aborts, sending
    nothing."""
    fly = _replace(_fault_config(cfg), mission={"go_around_steps": 0})
    r, v, log = _fly_pair(fly, tubes, tmp_path, faults=[f"state-jump@{MID_DESCENT}"])
    ev = _abort(log)
    assert ev["data"]["reason"] == "infeasible" and ev["data"]["commanding"] == "HOLD"
    steps = _landing_steps(log, T_FAULT)
    assert [s["pilot"]["status"] for s in steps] == ["safe-input"] * (SUP.max_infeasible_steps + 1)
    assert all(s["pilot"]["phase"] == "landing" for s in steps)
    assert steps[0]["pilot"]["position"][2] > STATE_JUMP[2]  # the pilot saw the jump
    assert ev["t"] == pytest.approx(T_FAULT + SUP.max_infeasible_steps * DT)
    assert steps[-1]["setpoint"] is None  # the step that broke the rule sent nothing
    assert r.safe_mode_confirmed and v["final"]["mode"] == "HOLD" and v["touchdown"] is None
    _assert_no_bad_setpoint(log, v)


def test_a_short_glitch_the_pilot_goes_around_before_the_supervisor_and_lands(cfg, tubes, tmp_path):
    """With mission.go_around_steps (2) below the supervisor's M (3), a 0.15 s jump is the pilot's to handle:
    it goes around, the supervisor's count restarts (approach steps do not count), and it commits again."""
    fly = _replace(_fault_config(cfg), mission={"go_around_steps": 2})
    r, v, log = _fly_pair(fly, tubes, tmp_path, faults=[f"state-jump@{MID_DESCENT}+0.15"])
    assert not log.events_of("abort") and len(log.events_of("go-around")) == 1
    commits = log.events_of("commit")
    assert len(commits) == 2 and commits[1]["t"] > log.events_of("go-around")[0]["t"]
    phases = [s["pilot"]["phase"] for s in _landing_steps(log, T_FAULT)][:4]
    assert phases == ["landing", "approach", "approach", "landing"]
    assert r.go_arounds == 1 and log.summary["go_arounds"] == 1
    assert v["outcome"] == "landed" and r.exit_code == 0 and v["touchdown"]["on_deck"]
    _assert_no_bad_setpoint(log, v)


@pytest.mark.parametrize("t_max", [20.0, 0.5])
def test_a_start_beyond_the_feasible_region_approaches_first(cfg, tubes, tmp_path, t_max):
    """4.5 m out (beyond the 2.93 m of Sec. V-B): the pilot approaches until a horizon is feasible, then
    commits and lands; the supervisor does not count the approach. Within mission.t_max = 0.5 s it cannot:
    the bridge aborts (never-feasible), as rvhmpc land ends such a run."""
    start = {"initial_offset": (4.5, -0.5, 2.5)}
    fly = _replace(_fault_config(cfg), scenario=start, mission={"t_max": t_max})
    r, v, log = _fly_pair(fly, tubes, tmp_path)
    approach = [s for s in _landing_steps(log) if s["pilot"]["phase"] == "approach"]
    assert approach and all(s["pilot"]["status"] == "safe-input" for s in approach)
    if t_max == 0.5:
        ev = _abort(log)
        assert ev["data"]["reason"] == "never-feasible" and ev["t"] == pytest.approx(F_LAND_T + t_max + DT)
        assert r.time_to_commit is None and v["final"]["mode"] == "HOLD"
        # the judge's outcome, as rvhmpc land's, with the abort that ended the flight
        assert r.outcome is LandingOutcome.NEVER_FEASIBLE and log.summary["outcome"] == "never-feasible"
        assert r.abort.reason.value == "never-feasible" and "never feasible" in r.message and r.exit_code == 1
    else:
        assert len(approach) >= 5 and r.time_to_commit == pytest.approx(len(approach) * DT)
        assert r.exit_code == 0 and v["outcome"] == "landed" and not log.events_of("abort")
    _assert_no_bad_setpoint(log, v)


# ---------------------------------------------------------------------------------------- processes
@pytest.fixture
def proc_env(tubes, tmp_path_factory):
    """Environment for ``python -m rvhmpc.cli`` subprocesses: this source tree, the session's tube cache."""
    cache = os.environ.get("RVHMPC_CACHE_DIR") or str(tmp_path_factory.getbasetemp().parent / "rvhmpc-cache")
    src = str(Path(rvhmpc.__file__).resolve().parents[1])
    return {**os.environ, "PYTHONPATH": src, "RVHMPC_CACHE_DIR": cache, "MPLBACKEND": "Agg"}


def _config_file(tmp_path: Path, extra: str) -> Path:
    """A user config (read over the packaged default) with the deck at rvhmpc land's phase at the engage."""
    p = tmp_path / "fly.toml"
    p.write_text(f"[standin]\ndeck_time_offset = {-LAND_T}\n" + extra)
    return p


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "rvhmpc.cli", *args]


def test_fly_and_vehicle_processes_land_on_the_table_iii_deck(cfg, tubes, tmp_path, proc_env):
    """Separate processes, lockstep; the deck runs from -25.6 s so the landing is engaged at its phase 0, as
    in ``rvhmpc land``: the same criteria pass, and the touchdown is close to ``rvhmpc land``'s own."""
    from rvhmpc.experiments.landing import run_landing

    conf = _config_file(tmp_path, "duration = 40\n")
    port = _free_udp_port()
    res, log_path = tmp_path / "vehicle.json", tmp_path / "fly.jsonl"
    vehicle = subprocess.Popen(
        _cli(
            "vehicle",
            "--listen",
            f"udpin:127.0.0.1:{port}",
            "--lockstep",
            "--config",
            str(conf),
            "--result",
            str(res),
        ),
        env=proc_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        fly = subprocess.run(
            _cli(
                "fly",
                "--connect",
                f"udpout:127.0.0.1:{port}",
                "--arm",
                "--lockstep",
                "--config",
                str(conf),
                "--log",
                str(log_path),
            ),
            env=proc_env,
            capture_output=True,
            text=True,
            check=False,
            timeout=240,
        )
        vout, verr = vehicle.communicate(timeout=120)
    finally:
        vehicle.kill()
    assert fly.returncode == 0, fly.stderr[-3000:]
    assert fly.stdout.startswith("landed: touchdown"), fly.stdout
    assert vehicle.returncode == 0 and vout.strip() == "landed", verr[-2000:]
    v = json.loads(res.read_text())
    td, tol = v["touchdown"], cfg.touchdown
    assert v["outcome"] == "landed" and v["failed_criteria"] == []
    assert td["position_error_m"] <= tol.position and abs(td["normal_speed_mps"]) <= tol.normal_speed
    assert td["tangential_speed_mps"] <= tol.tangential_speed and td["attitude_error_deg"] <= tol.attitude_deg
    assert [m["mode"] for m in v["modes"]][:3] == ["HOLD", "OFFBOARD", "OFFBOARD"] and v["modes"][2]["armed"]
    log = read_flight_log(log_path)
    (engage,) = log.events_of("engage")
    (commit,) = log.events_of("commit")
    assert engage["t"] == pytest.approx(LAND_T) and commit["t"] == pytest.approx(LAND_T)  # feasible at once
    ref = run_landing(cfg, tubes).touchdown
    assert td["time_s"] - LAND_T == pytest.approx(ref.time, abs=0.15)
    assert td["position_error_m"] == pytest.approx(ref.position_error, abs=0.05)
    assert td["normal_speed_mps"] == pytest.approx(ref.normal_speed, abs=0.1)
    # the bridge's own estimate (the last state before contact, against its deck EKF) agrees with the truth
    ours = log.summary["touchdown"]
    assert ours["position_error"] == pytest.approx(td["position_error_m"], abs=0.03) and ours["on_deck"]
    assert log.summary["outcome"] == "landed" and log.summary["exit_code"] == 0
    assert log.summary["t_engaged"] == pytest.approx(LAND_T) and log.summary["time_to_commit"] == 0.0
    assert all(s["supervisor"]["ok"] for s in log.steps)
    assert (
        log.summary["timing"]["steps"] == len(log.steps) and log.summary["timing"]["solve_time"]["max"] < DT
    )
    _assert_no_bad_setpoint(log, v)
    # rvhmpc report: Figs. 7-9 and the summary from the flight log
    report = subprocess.run(
        _cli("report", str(log_path), "--out", str(tmp_path / "report")),
        env=proc_env,
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert report.returncode == 0, report.stderr[-2000:]
    names = sorted(p.name for p in (tmp_path / "report").iterdir())
    assert names == ["fig7_trajectory_3d.png", "fig8_states.png", "fig9_cost_per_horizon.png", "summary.txt"]
    text = (tmp_path / "report" / "summary.txt").read_text()
    assert "outcome      : landed (SUCCESS)" in text and "  x - z_0 in E       : " in text  # the guarantee


def test_bridge_killed_mid_descent_standin_falls_back_to_hold(tmp_path, proc_env):
    """SIGKILL 0.9 s into the descent: the stand-in (PX4's rule) is in Hold COM_OF_LOSS_T after the last
    setpoint. (Until then it flies that setpoint, as PX4 does; see test_link_drops_for_two_seconds.)"""
    conf = _config_file(tmp_path, "lockstep_timeout = 1.0\nduration = 36\n")
    port = _free_udp_port()
    res, log_path = tmp_path / "vehicle.json", tmp_path / "fly.jsonl"
    vehicle = subprocess.Popen(
        _cli(
            "vehicle",
            "--listen",
            f"udpin:127.0.0.1:{port}",
            "--lockstep",
            "--config",
            str(conf),
            "--result",
            str(res),
        ),
        env=proc_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    fly = subprocess.Popen(
        _cli(
            "fly",
            "--connect",
            f"udpout:127.0.0.1:{port}",
            "--arm",
            "--lockstep",
            "--config",
            str(conf),
            "--log",
            str(log_path),
        ),
        env=proc_env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        t_end = time.monotonic() + 180
        while time.monotonic() < t_end and fly.poll() is None:
            if log_path.exists() and _descending_for(log_path, 0.9):
                break
            time.sleep(0.05)
        assert fly.poll() is None, "the bridge ended before it could be killed"
        fly.kill()  # SIGKILL: no cleanup, no last message
        fly.wait(timeout=10)
        vehicle.communicate(timeout=120)
    finally:
        fly.kill()
        vehicle.kill()
    v = json.loads(res.read_text())
    assert v["partner_lost_t"] is not None and v["last_setpoint_t"] >= LAND_T + 0.9 - 1e-6
    assert v["offboard_lost_t"] - v["last_setpoint_t"] == pytest.approx(STANDIN.com_of_loss_t, abs=DT + 1e-9)
    assert _hold_entered(v, after=OFFBOARD_T) == v["offboard_lost_t"] and v["final"]["mode"] == "HOLD"
    assert v["setpoints"]["invalid"] == 0
    log = read_flight_log(log_path)
    assert log.summary is None  # killed: no summary line, the log is readable up to the last step
    result = landing_result_from_log(log)  # what rvhmpc report draws: the flight up to the kill
    assert result.outcome is LandingOutcome.ABORTED and result.touchdown is None and not result.success
    assert result.steps and result.steps[0].t == 0.0 and result.steps[-1].t >= 0.9 - 1e-9  # from the engage


def _descending_for(path: Path, seconds: float) -> bool:
    text = path.read_text()
    lines = text.splitlines()[-3:] if text.endswith("\n") else text.splitlines()[-4:-1]
    for line in reversed(lines):
        d = json.loads(line)
        if d.get("type") == "step":
            return d["t"] >= LAND_T + seconds
    return False
