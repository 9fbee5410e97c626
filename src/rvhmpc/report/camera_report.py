"""The camera part of the envelope report: the deck pose error against the truth by height, the dropouts.

For the runs of each scenario measured by the onboard camera (``deck.sensor = "camera"``), the frames
exposed from the engage to the touchdown are binned by the camera's height above the deck; each bin gives
the frames, the dropouts and the median and 95th percentile of the measured deck position's error.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["HEIGHT_BINS", "camera_section"]

#: Height bins [m] of the camera above the deck.
HEIGHT_BINS = (0.0, 0.3, 0.6, 1.2, 2.0, 4.0)


def _rows(runs: list[Any]) -> list[str]:
    h = np.concatenate([np.asarray(r.camera_heights, float) for r in runs])
    e = np.concatenate([np.asarray(r.camera_errors, float) for r in runs])
    out = []
    for lo, hi in zip(HEIGHT_BINS, HEIGHT_BINS[1:]):
        m = (h >= lo) & (h < hi)
        ok = e[m][np.isfinite(e[m])]
        med, p95 = (np.median(ok) * 1e3, np.percentile(ok, 95) * 1e3) if ok.size else (math.nan, math.nan)
        out.append(f"| {lo:g}-{hi:g} m | {int(m.sum())} | {int(m.sum() - ok.size)} | {med:.1f} | {p95:.1f} |")
    return out


def camera_section(result: Any) -> str:
    """Markdown of the camera pose errors of ``result`` (an envelope result); "" without camera runs."""
    parts = []
    names = [row.scenario for row in result.rows]
    for name in names:
        runs = [r for r in result.runs if r.scenario == name and getattr(r, "camera_heights", ())]
        if not runs:
            continue
        drop = np.array([r.camera_dropout_time for r in runs])
        parts += [
            f"\n### `{name}`: {len(runs)} runs\n",
            "| camera height above the deck | frames | dropouts | position error median mm | 95th pct mm |",
            "|---|---|---|---|---|",
            *_rows(runs),
            f"\nDropout time from the engage to the touchdown: mean {drop.mean():.2f} s, "
            f"max {drop.max():.2f} s per run (the deck EKF predicts through it).",
        ]
    if not parts:
        return ""
    head = (
        "\n## Camera deck pose against the truth\n\nFrames from the engage to the touchdown; the error is "
        "that of the measured deck-centre position (world frame), a dropout a frame with no marker found.\n"
    )
    return head + "\n".join(parts) + "\n"


def strip_frames(samples: tuple[Any, ...]) -> list[tuple[str, Any]]:
    """(label, sample) of the strip: the approach (first frame from the engage on), mid-descent (the first
    below half that height) and the last frame before the touchdown (each if its image was kept)."""
    kept = [s for s in samples if getattr(s, "image", None) is not None and s.t >= 0]
    if not kept:
        return []
    labels = ["approach", "mid-descent"][: len(kept) - 1] + ["last before touchdown"]
    return list(zip(labels, kept[:2] + kept[-1:] if len(kept) > 2 else kept))


def plot_camera(result: Any):
    """Figure: the strip of camera frames (detected markers drawn) over the camera's deck measurements
    against the truth (height and pitch over time) and the position error by height."""
    import matplotlib.pyplot as plt

    samples = [s for s in result.deck_samples if s.truth is not None]
    strip = strip_frames(tuple(result.deck_samples))
    fig = plt.figure(figsize=(13, 8), constrained_layout=True)
    grid = fig.add_gridspec(2, 3, height_ratios=[1.1, 1.0])
    for j, (label, s) in enumerate(strip):
        ax = fig.add_subplot(grid[0, j])
        ax.imshow(s.image[..., ::-1])
        ax.set_title(f"{label}: t = {s.t:.2f} s, {s.height:.2f} m, {s.n_markers} markers", fontsize=9)
        ax.axis("off")
    t = np.array([s.t for s in samples])
    truth = np.array([s.truth for s in samples])
    meas = np.array([s.measured if s.measured is not None else np.full(6, np.nan) for s in samples])
    for j, (k, name, scale) in enumerate(((2, "deck z [m]", 1.0), (4, "deck pitch [deg]", 180 / np.pi))):
        ax = fig.add_subplot(grid[1, j])
        ax.plot(t, truth[:, k] * scale, "k-", lw=1.2, label="truth")
        ax.plot(t, meas[:, k] * scale, ".", ms=2.5, color="C1", label="camera")
        drop = np.isnan(meas[:, k])
        ax.plot(t[drop], truth[drop, k] * scale, "x", ms=4, color="C3", label="dropout")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(name)
        ax.legend(fontsize=8)
    ax = fig.add_subplot(grid[1, 2])
    h = np.array([s.height for s in samples])
    e = np.array([s.position_error for s in samples])
    ax.semilogy(h, e * 1e3, ".", ms=3)
    ax.set_xlabel("camera height above the deck [m]")
    ax.set_ylabel("deck position error [mm]")
    fig.suptitle("Onboard camera: frames and the measured deck pose against the truth")
    return fig
