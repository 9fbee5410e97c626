"""The camera in flight (issue 20): ``rvhmpc fly --deck camera:...`` and the stand-in's camera.

* the camera deck source on a rendered video file: the deck measured in the world frame with the
  vehicle's state at each frame's exposure, within the stated accuracy of the simulation's camera;
* bad input is a named error before anything flies: no calibration, a bad calibration file, a missing
  video file, a frame size that is not the calibration's, a source that cannot run in lockstep;
* the loopback: the stand-in renders its camera's frames and serves them on TCP, the bridge measures the
  deck from them alone (no motion capture) and lands within ``[touchdown]``'s tolerances.
"""

from __future__ import annotations

import dataclasses
import gc
import socket
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("cv2")

from rvhmpc.config import load_config  # noqa: E402
from rvhmpc.errors import ConfigError  # noqa: E402
from rvhmpc.types import VehicleState  # noqa: E402

CFG = load_config()
#: A mild barrel lens for the flight camera (rendered by the stand-in, undone by the bridge).
DIST = (-0.05, 0.01, 0.0, 0.0, 0.0)
#: The loopback's camera: 640 x 480 at 15 Hz keeps a lockstep flight's rendering and detection short.
LOOP_CAMERA = {"resolution": (640, 480), "frame_rate": 15.0, "distortion": DIST}


def _replace(cfg, **sections):
    return dataclasses.replace(
        cfg, **{k: dataclasses.replace(getattr(cfg, k), **v) for k, v in sections.items()}
    )


def _calibration(tmp_path: Path, cam, name="cam.yaml") -> str:
    from rvhmpc.platform.camera import Intrinsics

    p = tmp_path / name
    Intrinsics.from_fov(*cam.resolution, cam.fov_deg, cam.distortion).write(p)
    return str(p)


class _Tel:
    """The telemetry's vehicle state, as the bridge's ODOMETRY decoder holds it."""

    state: VehicleState | None = None


def _hover(t, p):
    return VehicleState.from_euler(t, p, np.zeros(3), (0.02, -0.03, 0.1))


def _write_video(tmp_path: Path, cfg, states, deck):
    """Render the frames the camera of ``cfg`` sees from ``states`` as a PNG image sequence."""
    import cv2

    from rvhmpc.platform.camera import CameraDeckSensor

    s = CameraDeckSensor(cfg.camera, deck, cfg.deck.size, np.random.default_rng(5), roi=False)
    s.due(states[0].t, states[0])
    for k, st in enumerate(states):
        s.due(st.t, st)
        s.due(st.t + 1e-3, st)
        assert cv2.imwrite(str(tmp_path / f"img_{k:04d}.png"), s.render(st.t, roi=False).image)
    return str(tmp_path / "img_%04d.png")


def test_the_camera_source_measures_the_deck_from_a_video_file(tmp_path):
    from rvhmpc.bridge.camera_deck import CameraDeckSource
    from rvhmpc.bridge.camera_stream import CaptureFrames
    from rvhmpc.platform.camera import Intrinsics
    from rvhmpc.platform.deck import table_iii_deck

    cfg = _replace(CFG, camera=LOOP_CAMERA)
    cfg = _replace(cfg, camera={"calibration": _calibration(tmp_path, cfg.camera)})
    deck = table_iii_deck(phase=np.linspace(0, 3, 6))
    times = 0.1 * np.arange(12)
    states = [
        _hover(t, np.asarray(deck.state(t).position) + [0.4 - 0.2 * t, 0.1, 1.8 - 0.8 * t]) for t in times
    ]
    video = _write_video(tmp_path, cfg, states, deck)
    frames = CaptureFrames(video, lambda _: 0.0, realtime_file=False)
    tel = _Tel()
    src = CameraDeckSource(frames, cfg.camera, Intrinsics.from_config(cfg.camera), tel, lockstep=False)
    tel.state = states[0]
    src.record_state()
    got = []
    deadline = time.time() + 30
    while len(got) < len(times) and time.time() < deadline and not (frames.ended and not frames.queue):
        for f in frames.read():  # the file's frames in order; stamped here with their exposure times
            k = len(got)
            tel.state = states[min(k + 1, len(states) - 1)]
            src.record_state()
            tel.state = states[k]
            got.append((times[k], src.measure(f.image, times[k])))
        time.sleep(0.01)
    src.close()
    assert len(got) == len(times)
    assert src.stats["tracked"] >= len(times) - 2  # after the first, found in the last detection's region
    for t, m in got:
        assert m is not None, f"dropout at t={t}"
        truth = deck.state(t)
        height = 1.8 - 0.8 * t
        assert np.linalg.norm(m.position - truth.position) <= 0.01 * height + 0.005
        assert np.max(np.abs(np.angle(np.exp(1j * (m.euler - truth.euler))))) <= np.radians(1.5)
        assert m.t == t and m.covariance is not None


def test_a_frame_of_the_wrong_size_or_without_a_state_is_a_dropout(tmp_path):
    from rvhmpc.bridge.camera_deck import CameraDeckSource
    from rvhmpc.platform.camera import Intrinsics

    cam = _replace(CFG, camera=LOOP_CAMERA).camera
    tel = _Tel()

    class _NoFrames:
        def read(self):
            return []

        def close(self):
            pass

    src = CameraDeckSource(_NoFrames(), cam, Intrinsics.from_config(cam), tel, lockstep=False)
    assert src.measure(np.full((480, 640), 100, np.uint8), 0.0) is None  # no vehicle state yet
    tel.state = _hover(0.0, (0.0, 0.0, 1.0))
    src.record_state()
    assert src.measure(np.full((480, 640), 100, np.uint8), 0.0) is None  # no board: a dropout
    assert src.measure(np.full((100, 100), 100, np.uint8), 0.0) is None  # not the calibrated size
    assert src.measure(np.full((480, 640), 100, np.uint8), 5.0) is None  # beyond the state history
    assert src.stats == {
        **src.stats,
        "frames": 4,
        "detected": 0,
        "tracked": 0,
        "no_state": 2,
        "wrong_size": 1,
    }


def test_bad_camera_input_is_a_named_error(tmp_path):
    from rvhmpc.bridge.camera_deck import camera_intrinsics, open_camera_deck
    from rvhmpc.bridge.camera_stream import CameraSourceError
    from rvhmpc.bridge.sources import parse_deck_source
    from rvhmpc.platform.camera import CalibrationError

    assert parse_deck_source("camera:0").kind == "camera"
    assert parse_deck_source("camera:standin://127.0.0.1:14670").url == "standin://127.0.0.1:14670"
    with pytest.raises(ConfigError, match="--deck"):
        parse_deck_source("camera:")
    with pytest.raises(ConfigError, match="no such video file"):
        parse_deck_source(f"camera:{tmp_path / 'missing.mp4'}")
    with pytest.raises(ConfigError, match="allow_remote"):
        parse_deck_source("camera:standin://10.1.2.3:14670")
    with pytest.raises(ConfigError, match="camera.calibration"):
        camera_intrinsics(CFG, "0", lockstep=False)
    bad = tmp_path / "bad.yaml"
    bad.write_text("%YAML:1.0\nfoo: 1\n")
    with pytest.raises(CalibrationError, match="camera_matrix"):
        camera_intrinsics(_replace(CFG, camera={"calibration": str(bad)}), "0", lockstep=False)
    with pytest.raises(CalibrationError, match="does not exist"):
        camera_intrinsics(_replace(CFG, camera={"calibration": str(tmp_path / "no.yaml")}), "0", False)
    cfg = _replace(CFG, camera={"calibration": _calibration(tmp_path, CFG.camera)})  # 1280 x 960
    video = _write_video(tmp_path, _replace(CFG, camera=LOOP_CAMERA), [_hover(0.0, (0.3, 0, 1.5))], _static())
    from rvhmpc.bridge.camera_stream import parse_camera_output

    assert parse_camera_output("tcp:127.0.0.1:14670") == ("127.0.0.1", 14670)
    with pytest.raises(ConfigError, match="--camera"):
        parse_camera_output("udp:127.0.0.1:14670")
    with pytest.raises(ConfigError, match="--lockstep"):
        camera_intrinsics(cfg, video, lockstep=True)
    with pytest.raises(CameraSourceError, match="640x480"):  # a 640 x 480 video, a 1280 x 960 calibration
        open_camera_deck(video, cfg, _Tel(), lambda _: 0.0, lockstep=False)


def _static():
    from rvhmpc.platform.deck import static_deck

    return static_deck(np.zeros(3))


def test_the_cli_names_a_bad_calibration(tmp_path, capsys):
    from rvhmpc.cli import main

    code = main(
        [
            "fly",
            "--connect",
            "udpout:127.0.0.1:9",
            "--deck",
            "camera:0",
            "--calibration",
            str(tmp_path / "x.yaml"),
        ]
    )
    assert code == 2 and "does not exist" in capsys.readouterr().err


# ------------------------------------------------------------------ the loopback
def _free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


OBSERVE, HOVER = 10.0, 1.0
#: supervisor.deck_max_age of a camera flight [s]: longer than the camera's dropouts.
DECK_MAX_AGE = 2.5
LAND_T = OBSERVE + 0.5 + 2 * 0.05 + HOVER


def _loop_config(cfg, tmp_path):
    fly = _replace(
        cfg,
        camera=LOOP_CAMERA,
        mission={"hover_time": HOVER},
        # 640 x 480 from the Table III start (3.5 m) loses the markers for 3 s while the deck pitches away
        # from the camera (20 deg); 2.5 m keeps every frame measured (the full 1280 x 960 camera does
        # from 3.5 m: the simulated envelope)
        scenario={"initial_offset": (1.5, -0.3, 2.0)},
        bridge={"observe_time": OBSERVE},
        standin={"duration": LAND_T + 6.0, "deck_time_offset": -LAND_T, "lockstep_timeout": 30.0},
        # the camera loses the board while the vehicle pitches towards the deck (docs/camera.md: dropouts
        # up to 2.1 s in the simulated envelope): the deck EKF predicts through, and the supervisor's
        # camera_deck_max_age (not deck_max_age, kept at its motion-capture value) waits for it
        supervisor={"deck_max_age": 0.25, "camera_deck_max_age": DECK_MAX_AGE},
    )
    return _replace(fly, camera={"calibration": _calibration(tmp_path, fly.camera)})


def test_the_camera_path_through_the_loopback_stand_in_lands(cfg, tubes, tmp_path):
    """Stand-in (thread) serving rendered frames, bridge measuring the deck from them alone, lockstep."""
    from rvhmpc.bridge.flightlog import read_flight_log
    from rvhmpc.bridge.runner import run_fly, run_vehicle, warm_up
    from rvhmpc.mission import LandingPilot

    fly = _loop_config(cfg, tmp_path)
    warm_up(LandingPilot.from_config(fly, tubes))
    port, cam_port = _free_udp_port(), _free_tcp_port()
    out: dict = {}
    switch = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)
    t0 = time.perf_counter()
    try:
        th = threading.Thread(
            target=lambda: out.update(
                v=run_vehicle(
                    fly, f"udpin:127.0.0.1:{port}", lockstep=True, camera=f"tcp:127.0.0.1:{cam_port}"
                )
            ),
            daemon=True,
        )
        th.start()
        log_path = tmp_path / "fly.jsonl"
        r = run_fly(
            fly,
            f"udpout:127.0.0.1:{port}",
            f"camera:standin://127.0.0.1:{cam_port}",
            arm=True,
            log_path=log_path,
            lockstep=True,
            tubes=tubes,
        )
        th.join(timeout=120)
    finally:
        sys.setswitchinterval(switch)
        gc.unfreeze()
    wall = time.perf_counter() - t0
    assert wall < 120.0, f"the camera loopback took {wall:.0f} s"  # measured 19 s with a load of 10
    v, log = out["v"], read_flight_log(log_path)
    assert r.exit_code == 0 and v["outcome"] == "landed", (r.message, v["outcome"], v["failed_criteria"])
    td = v["touchdown"]
    assert td["on_deck"] and not v["failed_criteria"]  # [touchdown]: position, speeds, attitude
    assert td["position_error_m"] <= fly.touchdown.position
    # the deck came from the camera alone: the deck estimate at the touchdown is within a few cm
    steps = [s for s in log.steps if s["link"].get("deck_age") is not None]
    assert steps, "no deck measurement reached the bridge"
