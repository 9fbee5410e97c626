"""The deck EKF's j-step prediction error in the landing reference (issue 22's "reference is a prediction").

The landing reference r(k + j | k), j = 0..N_max, that the controller tracks is built from the deck EKF's
prediction made at step k (:func:`rvhmpc.platform.reference.landing_reference`); the touchdown is judged
against the true deck. :func:`prediction_errors` replays a run's deck exactly as a landing does - the
deck of the run's seed (:func:`rvhmpc.experiments.scenario.run_streams`: the same random phase), its
sensor (``deck_sensor``: the same noise stream), the EKF fed at every control step from
``-mission.observe_time`` on (:class:`rvhmpc.mission.LandingSession`) - and, at every control step of the
landing window, compares the reference of the prediction with that of the true deck,

    e_j(k) = r(k + j | k) - r_true(k + j),       per axis state component (x, y: p, v, tilt; z: p, v).

A motion-capture deck sensor does not depend on the vehicle, so the replay is the landing's own deck
stream without the flight (a camera sensor does depend on it and is not replayed). :func:`bound_of` takes,
per j and component, the ``coverage`` quantile of |e_j| over every step of every seed: the
:class:`~rvhmpc.mission.guarantee.PredictionBound` the touchdown bound adds to E's projection.
:func:`held_out_coverage` is the share of other seeds' errors the bound holds.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rvhmpc.config import Config
from rvhmpc.errors import ConfigError
from rvhmpc.experiments.scenario import deck_sensor, run_streams
from rvhmpc.mission.guarantee import prediction_setup
from rvhmpc.platform.factory import make_deck
from rvhmpc.platform.reference import landing_reference, reference_from_deck
from rvhmpc.platform.sensing import make_predictor, read_deck

__all__ = ["AXES", "bound_of", "held_out_coverage", "prediction_errors", "prediction_file_entry"]

AXES = ("x", "y", "z")


def _run_errors(cfg: Config, window: float) -> dict[str, NDArray[np.float64]]:
    """(K, N_max, n) signed errors per axis of one run (its ``scenario.seed``) over [0, window) s."""
    if cfg.deck.sensor != "mocap":
        raise ConfigError(
            f"deck.sensor: the prediction replay needs the motion-capture sensor (got {cfg.deck.sensor!r}); "
            "a camera's frames depend on the flight"
        )
    dt, n_max = cfg.mpc.dt, cfg.mpc.N_max
    streams = run_streams(cfg)
    deck = make_deck(cfg, streams.deck)
    sensor = deck_sensor(cfg, deck)
    predictor = make_predictor(cfg, deck)
    n_obs = int(round(cfg.mission.observe_time / dt))
    out: dict[str, list[NDArray[np.float64]]] = {a: [] for a in AXES}
    v_land, h_gear = cfg.mpc.v_z_land, cfg.vehicle.gear_height
    for k in range(-n_obs, int(round(window / dt))):
        t = k * dt
        for meas in read_deck(sensor, t, None):
            predictor.observe(meas)
        if k < 0:
            continue
        pred = landing_reference(predictor.predict(t, n_max), v_land, h_gear)
        true = reference_from_deck(deck, t, dt, n_max, v_land, h_gear)
        for a in AXES:
            out[a].append(getattr(pred, a)[1:] - getattr(true, a)[1:])
    return {a: np.asarray(v) for a, v in out.items()}


def prediction_errors(
    base: Config, seeds: Sequence[int], window: float = 8.0
) -> dict[str, NDArray[np.float64]]:
    """Signed prediction errors of the landing reference, per axis, of runs ``seeds`` of ``base``.

    Parameters
    ----------
    base : Config
        The run's configuration (deck, sensor, EKF, ``mpc.dt``, ``mpc.N_max``); ``deck.phase = "random"``
        and ``scenario.seed`` are set per run.
    seeds : sequence of int
        Run seeds (``scenario.seed``).
    window : float  [s]
        The control steps from the engage (t = 0) to ``window`` are measured (the landings' span).

    Returns
    -------
    dict of str -> (S, K, N_max, n) ndarray
        e_j(k) per seed, step k, j = 1..N_max and axis state component.
    """
    runs = []
    for seed in seeds:
        cfg = dataclasses.replace(
            base,
            deck=dataclasses.replace(base.deck, phase=None),
            scenario=dataclasses.replace(base.scenario, seed=int(seed)),
        )
        runs.append(_run_errors(cfg, window))
    return {a: np.stack([r[a] for r in runs]) for a in AXES}


def bound_of(errors: dict[str, NDArray[np.float64]], coverage: float) -> dict[str, NDArray[np.float64]]:
    """Per axis, the (N_max, n) ``coverage`` quantile of |e_j| over every seed and step."""
    if not 0.0 < coverage <= 1.0:
        raise ConfigError(f"--coverage: must be in (0, 1], got {coverage}")
    out = {}
    for a, e in errors.items():
        flat = np.abs(e).reshape(-1, *e.shape[-2:])
        out[a] = np.quantile(flat, coverage, axis=0, method="inverted_cdf")
    return out


def held_out_coverage(
    bound: dict[str, NDArray[np.float64]], errors: dict[str, NDArray[np.float64]]
) -> dict[str, NDArray[np.float64]]:
    """Per axis, the (N_max, n) share of ``errors`` (other seeds) with |e_j| <= the bound."""
    return {
        a: np.mean(np.abs(e).reshape(-1, *e.shape[-2:]) <= bound[a] * (1 + 1e-12), axis=0)
        for a, e in errors.items()
    }


def prediction_file_entry(
    cfg: Config, bound: dict[str, NDArray[np.float64]], seeds: Sequence[int], window: float
) -> dict[str, Any]:
    """One deck set-up's entry of a prediction-error file (``rvhmpc.mission.guarantee.PREDICTION_FORMAT``)."""
    return {
        "setup": prediction_setup(cfg),
        "seeds": [int(s) for s in seeds],
        "window_s": window,
        "error": {a: np.asarray(bound[a]).tolist() for a in AXES},
    }
