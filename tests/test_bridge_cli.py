"""``rvhmpc fly``, ``vehicle`` and ``report``: bad input exits 2 with one line naming the option and fix."""

from __future__ import annotations

import dataclasses
import os
import socket
import threading
import time

import pytest

from rvhmpc.cli import main

pytest.importorskip("pymavlink")


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err  # one line, no traceback
    return err[0]


@pytest.fixture
def cache_env(tubes, tmp_path_factory, monkeypatch):
    cache = os.environ.get("RVHMPC_CACHE_DIR") or str(tmp_path_factory.getbasetemp().parent / "rvhmpc-cache")
    monkeypatch.setenv("RVHMPC_CACHE_DIR", cache)


def _config(tmp_path, extra: str):
    p = tmp_path / "c.toml"
    p.write_text(extra)  # read over the packaged default
    return str(p)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (
            ["fly", "--connect", "udpin:0.0.0.0:14999"],
            "--connect: 'udpin:0.0.0.0:14999' would listen on 0.0.0.0",
        ),
        (["fly", "--connect", "com3"], "--connect: 'com3' is not a MAVLink URL"),
        (
            ["fly", "--connect", "udpout:127.0.0.1:14999", "--deck", "mocap"],
            "--deck: 'mocap' is not a deck source",
        ),
        (["vehicle", "--fault", "sparks@1"], "--fault: 'sparks@1' is not KIND@T[+D]"),
        (["vehicle", "--deck", "json"], "--deck: 'json'"),
        (["vehicle", "--duration", "-1"], "--duration: duration: must be a positive"),
        (["report", "nope.jsonl"], "LOG: 'nope.jsonl' is not a file"),
    ],
)
def test_bad_options_exit_2_with_one_line(argv, needle, capsys):
    assert main(argv) == 2
    line = _error_line(capsys)
    assert needle in line and line.startswith(f"rvhmpc {argv[0]}: error: ")


def test_bad_bridge_table_names_the_field(tmp_path, capsys):
    conf = _config(tmp_path, '[supervisor]\nabort_mode = "rtl"\n')
    assert main(["fly", "--connect", "udpout:127.0.0.1:14999", "--config", conf]) == 2
    assert "supervisor.abort_mode: must be one of ('hold', 'land')" in _error_line(capsys)


def test_a_flight_needs_the_deck_ekf(tmp_path, capsys):
    conf = _config(tmp_path, "[deck]\nuse_ekf = false\n")
    assert main(["fly", "--connect", "udpout:127.0.0.1:14999", "--config", conf]) == 2
    assert "deck.use_ekf: a flight has no true deck motion" in _error_line(capsys)


def test_output_paths_and_logs_are_checked_before_any_work(tmp_path, capsys):
    assert main(["fly", "--connect", "udpout:127.0.0.1:14999", "--log", str(tmp_path)]) == 2
    line = _error_line(capsys)
    assert "--log:" in line and "is a directory" in line
    log = tmp_path / "bad.jsonl"
    log.write_text('{"type": "step"}\n')
    assert main(["report", str(log), "--out", str(tmp_path / "r")]) == 2
    line = _error_line(capsys)
    assert "LOG:" in line and "not an rvhmpc flight log" in line
    assert not (tmp_path / "r").exists()


def test_no_vehicle_exits_2_naming_connect(tmp_path, capsys, cache_env):
    conf = _config(tmp_path, "[bridge]\nheartbeat_timeout = 0.5\n")
    assert main(["fly", "--connect", f"udpout:127.0.0.1:{_free_udp_port()}", "--config", conf]) == 2
    assert "--connect: no HEARTBEAT from a vehicle" in _error_line(capsys)


def test_an_ardupilot_vehicle_is_refused(tmp_path, capsys, cache_env):
    from rvhmpc.bridge.link import open_link

    port = _free_udp_port()
    fake = open_link(f"udpin:127.0.0.1:{port}", 1, 1, option="--listen")
    stop = threading.Event()

    def ardupilot():
        while not stop.is_set():
            if fake.wait(0.05):
                list(fake.messages())
                fake.mav.heartbeat_send(2, 3, 0, 0, 3)  # MAV_AUTOPILOT_ARDUPILOTMEGA

    th = threading.Thread(target=ardupilot, daemon=True)
    th.start()
    try:
        assert main(["fly", "--connect", f"udpout:127.0.0.1:{port}"]) == 2
    finally:
        stop.set()
        th.join(timeout=2)
        fake.close()
    assert "is not PX4 (HEARTBEAT autopilot 3, PX4 is 12)" in _error_line(capsys)


def test_a_disarmed_vehicle_needs_arm(cfg, capsys, cache_env):
    pytest.importorskip("rotorpy")
    from rvhmpc.bridge.runner import run_vehicle

    port = _free_udp_port()
    fly = dataclasses.replace(cfg, standin=dataclasses.replace(cfg.standin, duration=1.0))
    th = threading.Thread(target=run_vehicle, args=(fly, f"udpin:127.0.0.1:{port}"), daemon=True)
    th.start()
    time.sleep(0.2)
    try:
        assert main(["fly", "--connect", f"udpout:127.0.0.1:{port}"]) == 2
    finally:
        th.join(timeout=10)
    assert "--arm: the vehicle is disarmed; pass --arm" in _error_line(capsys)
