"""Cost of one camera frame (rendering + detection + pose) on this machine, against issue 20's 10 ms.

Usage::

    python benchmarks/bench_camera.py [--frames 30] [--full-frame]

Poses along a landing with the default ``[camera]`` (1280 x 960, 90 deg, tilted 20 deg): the Table III
start (2.75 m behind and 0.5 m beside the deck, 2.5 m up), the approach point (1.2 m above), the descent
down to 0.3 m above the deck, with the vehicle pitched 10 deg. For each it prints the CPU time per frame of
rendering and of detection + PnP (``time.process_time``: what the frame costs one core, whatever else the
shared machine runs) and the wall time. The default renders and searches only the deck's region of
interest, decimated 2x / 4x when it is larger than 480 px (:mod:`rvhmpc.platform.camera.render`);
``--full-frame`` also times the whole 1280 x 960 frame at full resolution, for comparison.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from rvhmpc.config import load_config
from rvhmpc.platform.camera import CameraDeckSensor
from rvhmpc.platform.deck import static_deck
from rvhmpc.types import VehicleState

TARGET_MS = 10.0

#: (label, vehicle position relative to the deck centre [m], pitch [deg]).
POSES = (
    ("start 3.6 m", (2.75, -0.5, 2.5), 0.0),
    ("approach 1.2 m", (0.6, -0.2, 1.2), -10.0),
    ("descent 0.8 m", (0.2, 0.0, 0.8), 5.0),
    ("descent 0.5 m", (0.05, 0.0, 0.55), 0.0),
    ("last 0.3 m", (0.0, 0.0, 0.35), 0.0),
)


def _time(sensor: CameraDeckSensor, position, pitch_deg: float, n: int) -> tuple[float, float, float, int]:
    from rvhmpc.platform.camera import render_frame

    v = VehicleState.from_euler(0.0, position, np.zeros(3), (0.0, np.radians(pitch_deg), 0.0))
    sensor.reset()
    sensor.measure(0.0, v)
    R_wc, p_wc = sensor.camera_pose(0.0)
    R_cd, t_cd = R_wc.T, -R_wc.T @ p_wc  # the static deck at the origin
    cam = sensor.cam
    c_render = c_detect = wall = 0.0
    n_markers = 0
    for _ in range(n):
        w0, c0 = time.perf_counter(), time.process_time()
        f = render_frame(
            sensor.board,
            sensor.intrinsics.K,
            cam.resolution,
            R_cd,
            t_cd,
            sensor.deck_size,
            rng=sensor.rng,
            pixel_noise=cam.pixel_noise,
            min_marker_pixels=cam.min_marker_pixels,
            roi=sensor.roi,
            noise_bank=sensor._bank,
        )
        c1 = time.process_time()
        pose = sensor.detector.detect(f.image, f.offset, f.scale)
        c2, w1 = time.process_time(), time.perf_counter()
        c_render += c1 - c0
        c_detect += c2 - c1
        wall += w1 - w0
        n_markers = 0 if pose is None else pose.n_markers
    return 1e3 * c_render / n, 1e3 * c_detect / n, 1e3 * wall / n, n_markers


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--full-frame", action="store_true")
    args = ap.parse_args()
    cfg = load_config()
    print(
        f"camera {cfg.camera.resolution[0]} x {cfg.camera.resolution[1]}, {cfg.camera.fov_deg} deg, "
        f"{len(cfg.camera.marker_sizes)} markers, pixel noise {cfg.camera.pixel_noise}; "
        f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; {args.frames} frames per pose"
    )
    modes = [True, False] if args.full_frame else [True]
    for roi in modes:
        sensor = CameraDeckSensor(
            cfg.camera, static_deck(np.zeros(3)), cfg.deck.size, np.random.default_rng(0), roi=roi
        )
        print(f"\n{'ROI, decimated' if roi else 'full frame'}:")
        print(f"{'pose':<16} {'markers':>7} {'render':>8} {'detect':>8} {'total':>8} {'wall':>8}  [ms/frame]")
        totals = []
        for label, pos, pitch in POSES:
            r, d, w, n = _time(sensor, pos, pitch, args.frames)
            totals.append(r + d)
            print(f"{label:<16} {n:>7d} {r:>8.2f} {d:>8.2f} {r + d:>8.2f} {w:>8.2f}")
        verdict = "meets" if max(totals) <= TARGET_MS else "misses"
        print(
            f"worst {max(totals):.2f} ms, mean {np.mean(totals):.2f} ms CPU per frame: {verdict} the "
            f"{TARGET_MS:.0f} ms target"
        )


if __name__ == "__main__":
    main()
