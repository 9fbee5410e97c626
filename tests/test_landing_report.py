"""Landing report (Figs. 7, 8, 9 and summary.txt) on a real linear-plant landing and on degenerate runs."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from rvhmpc.report.landing_report import compress_horizons, format_landing_summary, write_landing_report

FIGURES = ("fig7_trajectory_3d.png", "fig8_states.png", "fig9_cost_per_horizon.png")


@pytest.fixture(scope="module")
def landing(cfg, tubes):
    """One landing with the linear plant (about a second)."""
    from rvhmpc.experiments.landing import run_landing

    lin = dataclasses.replace(cfg, scenario=dataclasses.replace(cfg.scenario, plant="linear"))
    return run_landing(lin, tubes)


@pytest.fixture(scope="module")
def report(landing, tmp_path_factory):
    out = tmp_path_factory.mktemp("landing_report")
    return out, write_landing_report(landing, out)


def _check_png(path: Path) -> None:
    import matplotlib.image as mpimg

    assert path.is_file(), path
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 10_000, f"{path.name} is suspiciously small"
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    assert img.shape[0] >= 400 and img.shape[1] >= 600
    assert float(np.std(img[..., :3])) > 0.01, f"{path.name} looks blank"


def test_report_files(report):
    out, files = report
    assert [f.name for f in files] == [*FIGURES, "summary.txt"]
    assert all(f.parent == out for f in files)
    for name in FIGURES:
        _check_png(out / name)


def test_summary_text(landing, report):
    out, _ = report
    text = (out / "summary.txt").read_text()
    assert landing.outcome.value in text
    assert landing.touchdown is not None, "the default linear landing should touch down"
    assert f"{landing.touchdown.position_error:.3f} m" in text
    assert "position error" in text
    assert "horizons N*" in text and "solve time" in text and "fallbacks" in text


def _degenerate(landing, *, keep_steps: bool):
    """A timed-out run: no touchdown, no fine trajectory, every third step without a nominal plan."""
    from rvhmpc.mission import LandingOutcome, LandingResult
    from rvhmpc.mpc.result import StepStatus

    steps = []
    if keep_steps:
        for i, s in enumerate(landing.steps[:25]):
            if i % 3 == 1:
                s = dataclasses.replace(
                    s,
                    z={a: None for a in s.z},
                    solver_status=StepStatus.SAFE_INPUT,
                    cost={N: float("inf") for N in s.cost},
                )
            elif i % 3 == 2:
                s = dataclasses.replace(s, z={**s.z, "y": None}, solver_status=StepStatus.FALLBACK_WIDENED)
            steps.append(s)
    return LandingResult(
        LandingOutcome.TIMEOUT,
        False,
        None,
        ("no touchdown within t_max = 1.0 s",),
        tuple(steps),
        "no touchdown within t_max = 1.0 s",
        landing.config,
        landing.tubes,
        np.zeros((0, 10)),
    )


def test_report_without_touchdown_and_missing_plans(landing, tmp_path):
    result = _degenerate(landing, keep_steps=True)
    files = write_landing_report(result, tmp_path / "deg")
    assert len(files) == 4
    for name in FIGURES:
        _check_png(tmp_path / "deg" / name)
    text = (tmp_path / "deg" / "summary.txt").read_text()
    assert "timeout" in text
    assert "touchdown    : none" in text
    assert "safe-input: 8" in text


def test_report_without_steps(landing, tmp_path):
    files = write_landing_report(_degenerate(landing, keep_steps=False), tmp_path)
    assert [f.name for f in files] == [*FIGURES, "summary.txt"]
    assert all(f.stat().st_size > 0 for f in files)
    assert "timeout" in format_landing_summary(_degenerate(landing, keep_steps=False))


@pytest.mark.parametrize(
    ("horizons", "expected"),
    [
        ([], "-"),
        ([7], "7"),
        ([30] * 12 + [29, 28, 27, 26, 24, 23, 22, 1, 1, 1], "30 x12, 29..26, 24..22, 1 x3"),
        ([5, 4, 3, 3, 3, 8], "5..4, 3 x3, 8"),
    ],
)
def test_compress_horizons(horizons, expected):
    assert compress_horizons(horizons) == expected


def test_fig7_draws_the_scored_deck_surface(landing):
    """Fig. 7's deck is the surface the touchdown is scored on: deck.size (length x width) at the deck's
    pose, its edges along the deck's axes (the touchdown detector's frame, DeckState.rotation)."""
    import matplotlib.pyplot as plt

    from rvhmpc.report.fig7_trajectory import deck_outline, plot_trajectory_3d
    from rvhmpc.types import DeckState

    euler = np.array([0.1, -0.3, 0.7])
    c = np.array([1.0, -2.0, 0.5])
    corners = deck_outline(c, euler, (1.4, 0.9))
    local = (corners - c) @ DeckState(0.0, c, np.zeros(3), euler, np.zeros(3)).rotation
    np.testing.assert_allclose(
        local, [[-0.7, -0.45, 0], [0.7, -0.45, 0], [0.7, 0.45, 0], [-0.7, 0.45, 0]], atol=1e-12
    )
    cfg = dataclasses.replace(landing.config, deck=dataclasses.replace(landing.config.deck, size=(1.4, 0.9)))
    fig = plot_trajectory_3d(dataclasses.replace(landing, config=cfg))
    try:
        assert "deck 1.4 x 0.9 m" in " ".join(t.get_text() for t in fig.axes[0].get_legend().get_texts())
    finally:
        plt.close(fig)


def test_summary_and_figures_name_the_method(landing, report):
    """summary.txt and each figure say which controller ran (the default: rvhmpc, its departures)."""
    import matplotlib.pyplot as plt

    from rvhmpc.config.method import DEPARTURES
    from rvhmpc.report._landing_common import stamp_method
    from rvhmpc.report.fig8_states import plot_states

    out, _ = report
    text = (out / "summary.txt").read_text()
    names = ", ".join(d.name for d in DEPARTURES)
    assert f"method       : rvhmpc; departures from the paper: {names}" in text
    fig = plot_states(landing)
    try:
        stamp_method(fig, landing.config)
        stamped = [t.get_text() for t in fig.texts]
        assert f"method: rvhmpc ({len(DEPARTURES)} departures from the paper)" in stamped
    finally:
        plt.close(fig)
