"""The deck as the controller sees it: a noisy pose sensor (simulation) and the deck predictors.

* :class:`DeckSensor` measures the true deck pose with seeded Gaussian noise (``deck.noise_position``,
  ``deck.noise_angle``), as motion capture would; ``deck.sensor = "camera"`` measures it with the
  onboard camera instead (:class:`~rvhmpc.platform.camera.CameraDeckSensor`, :func:`make_deck_sensor`),
  whose measurements carry their own covariance; :func:`read_deck` reads either;
* a predictor turns measurements into the N_max + 1 predicted deck states the landing reference needs:
  :class:`EKFPredictor` (the paper's: :class:`~rvhmpc.platform.ekf.DeckEKF`) or :class:`TruthPredictor`
  (the true future motion, ``deck.use_ekf = false``: an ideal prediction for studies).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from rvhmpc.config import Config
from rvhmpc.platform.deck import sample_states
from rvhmpc.platform.ekf import DeckEKF, EKFUpdate
from rvhmpc.platform.state import DeckMotion
from rvhmpc.types import DeckMeasurement, DeckState, VehicleState

__all__ = [
    "DECK_SENSOR_FLOOR",
    "DeckPredictor",
    "DeckSensor",
    "EKFPredictor",
    "TruthPredictor",
    "make_deck_sensor",
    "make_predictor",
    "read_deck",
]

#: Smallest per-measurement standard deviation passed to the EKF (position [m], angle [rad]): a camera
#: measurement close to the board may claim sub-millimetre precision its model error does not have.
DECK_SENSOR_FLOOR = (2e-3, 2e-3)


class DeckSensor:
    """Seeded noisy measurements of a deck's pose.

    Parameters
    ----------
    deck : DeckMotion
        The true motion.
    noise_position : float  [m]
        Standard deviation of the position noise (each coordinate).
    noise_angle : float  [rad]
        Standard deviation of the Euler-angle noise (each angle).
    rng : numpy.random.Generator
    """

    def __init__(
        self, deck: DeckMotion, noise_position: float, noise_angle: float, rng: np.random.Generator
    ) -> None:
        self.deck = deck
        self.noise_position = float(noise_position)
        self.noise_angle = float(noise_angle)
        self.rng = rng

    @classmethod
    def from_config(cls, cfg: Config, deck: DeckMotion, rng: np.random.Generator) -> DeckSensor:
        return cls(deck, cfg.deck.noise_position, cfg.deck.noise_angle, rng)

    def measure(self, t: float, vehicle: VehicleState | None = None) -> DeckMeasurement:
        """The measured pose at time ``t`` [s] (``vehicle``: the vehicle's state then; a motion-capture
        sensor does not need it)."""
        s = self.deck.state(t)
        return DeckMeasurement(
            t=float(t),
            position=np.asarray(s.position) + self.rng.normal(0, self.noise_position, 3),
            euler=np.asarray(s.euler) + self.rng.normal(0, self.noise_angle, 3),
        )


class DeckPredictor(Protocol):
    """Turns deck measurements into predicted deck states."""

    def observe(self, meas: DeckMeasurement) -> EKFUpdate | None:
        """Fuse one measurement (None when the predictor does not use measurements)."""
        ...

    def predict(self, t: float, n_steps: int) -> list[DeckState]:
        """Deck states at t, t + dt, ..., t + n_steps dt."""
        ...

    def reset(self) -> None:
        """Forget every measurement."""
        ...


class EKFPredictor:
    """The deck EKF as a predictor: the prediction starts at the filter's time, re-timed to ``t``."""

    def __init__(self, ekf: DeckEKF) -> None:
        self.ekf = ekf

    def observe(self, meas: DeckMeasurement) -> EKFUpdate:
        """Fuse ``meas`` with its own covariance's standard deviations when it has one (at least
        :data:`DECK_SENSOR_FLOOR`)."""
        std = None
        if meas.covariance is not None:
            floor = np.repeat(DECK_SENSOR_FLOOR, 3)
            std = np.maximum(np.sqrt(np.clip(np.diag(meas.covariance), 0.0, None)), floor)
        return self.ekf.update(meas.t, meas.position, meas.euler, std)

    def predict(self, t: float, n_steps: int) -> list[DeckState]:
        """States at ``t + j dt``, j = 0..n_steps, predicted from the last fused measurement (at
        :attr:`DeckEKF.time` <= t)."""
        lead = float(t) - self.ekf.time
        return self.ekf.predict_at(lead + self.ekf.dt * np.arange(int(n_steps) + 1, dtype=float), t0=float(t))

    def reset(self) -> None:
        self.ekf.reset()


class TruthPredictor:
    """The true future motion (``deck.use_ekf = false``)."""

    def __init__(self, deck: DeckMotion, dt: float) -> None:
        self.deck = deck
        self.dt = float(dt)

    def observe(self, meas: DeckMeasurement) -> None:
        return None

    def predict(self, t: float, n_steps: int) -> list[DeckState]:
        return sample_states(self.deck, t, self.dt, n_steps)

    def reset(self) -> None:
        return None


def make_predictor(cfg: Config, deck: DeckMotion | None = None) -> DeckPredictor:
    """The predictor of ``cfg.deck.use_ekf``: the EKF of ``cfg.ekf``, or the true motion of ``deck``."""
    if cfg.deck.use_ekf:
        return EKFPredictor(DeckEKF.from_config(cfg))
    if deck is None:
        raise ValueError("deck: the ideal predictor (deck.use_ekf = false) needs the true deck motion")
    return TruthPredictor(deck, cfg.mpc.dt)


def make_deck_sensor(cfg: Config, deck: DeckMotion, rng: np.random.Generator):
    """The deck sensor of ``cfg.deck.sensor``: motion capture (:class:`DeckSensor`) or the onboard camera
    (:class:`~rvhmpc.platform.camera.CameraDeckSensor`, which needs the ``camera`` extra)."""
    if cfg.deck.sensor == "camera":
        from rvhmpc.platform.camera.sensor import CameraDeckSensor

        return CameraDeckSensor.from_config(cfg, deck, rng)
    return DeckSensor.from_config(cfg, deck, rng)


def read_deck(sensor, t: float, vehicle: VehicleState | None) -> list[DeckMeasurement]:
    """The measurements a deck source (``measure(t, vehicle)``) delivers at time ``t`` [s], oldest first:
    a motion-capture sample, or the camera frames whose latency elapsed (none, one or several)."""
    got = sensor.measure(t, vehicle)
    if got is None:
        return []
    return list(got) if isinstance(got, (list, tuple)) else [got]
