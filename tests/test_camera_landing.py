"""A landing measured by the onboard camera lands, and the envelope reports its pose errors (issue 20)."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from rvhmpc.config import load_config

pytest.importorskip("cv2")
pytest.importorskip("rotorpy")


@pytest.fixture(scope="module")
def landing():
    from rvhmpc.experiments.landing import run_landing

    cfg = load_config()
    cfg = dataclasses.replace(
        cfg,
        deck=dataclasses.replace(cfg.deck, sensor="camera"),
        mission=dataclasses.replace(cfg.mission, observe_time=8.0),
    )
    return run_landing(cfg)


def test_the_camera_landing_lands_on_camera_measurements(landing):
    assert landing.success, landing.message
    assert landing.touchdown.position_error <= 0.10
    samples = landing.deck_samples
    assert samples and all(s.n_markers >= 0 for s in samples)
    seen = [s for s in samples if s.n_markers > 0]
    assert len(seen) >= 0.8 * len(samples)  # the approach keeps the board in view
    assert max(s.position_error for s in seen) <= 0.05
    # the frames reach the last 0.3 m above the deck
    assert min(s.height for s in seen) <= 0.35


def test_the_envelope_run_carries_the_camera_columns(landing):
    from rvhmpc.experiments.envelope import EnvelopeRun

    run = EnvelopeRun.from_result("camera", 0, np.zeros(3), landing)
    frames = [s for s in landing.deck_samples if s.t >= 0]
    assert len(run.camera_heights) == len(run.camera_errors) == len(frames)
    n_drop = sum(s.n_markers == 0 for s in frames)
    assert run.camera_dropout_time == pytest.approx(n_drop / landing.config.camera.frame_rate)


def test_camera_section_bins_by_height():
    from rvhmpc.report.camera_report import camera_section

    run = SimpleNamespace(
        scenario="camera",
        camera_heights=(0.1, 0.2, 0.4, 0.5, 0.5, 2.5),
        camera_errors=(0.001, 0.003, 0.002, math.nan, 0.004, 0.01),
        camera_dropout_time=1 / 30,
    )
    text = camera_section(SimpleNamespace(rows=[SimpleNamespace(scenario="camera")], runs=[run]))
    assert "| 0-0.3 m | 2 | 0 | 2.0 | 2.9 |" in text  # median of 1 and 3 mm; 95th pct 2.9 mm
    assert "| 0.3-0.6 m | 3 | 1 | 3.0 |" in text
    assert "| 2-4 m | 1 | 0 | 10.0 | 10.0 |" in text
    assert "mean 0.03 s" in text
    assert camera_section(SimpleNamespace(rows=[SimpleNamespace(scenario="x")], runs=[])) == ""


def test_the_landing_report_shows_the_camera(landing, tmp_path):
    from rvhmpc.report.camera_report import strip_frames
    from rvhmpc.report.landing_report import write_landing_report

    strip = strip_frames(landing.deck_samples)
    assert [label for label, _ in strip] == ["approach", "mid-descent", "last before touchdown"]
    assert strip[0][1].t < strip[1][1].t < strip[2][1].t and strip[1][1].height < strip[0][1].height
    files = write_landing_report(landing, tmp_path)
    assert tmp_path / "camera.png" in files and (tmp_path / "camera.png").stat().st_size > 10_000
