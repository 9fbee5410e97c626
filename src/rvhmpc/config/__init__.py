"""Frozen configuration of rvhmpc, loaded from TOML and validated field by field.

Every parameter of the paper's Table I has a field here, plus the bounds the paper leaves open, the
vehicle, the controller's extensions, the deck and its estimator, the scenario and the success criteria:
every component is built *from* a :class:`Config`. The packaged default ``rvhmpc/data/default.toml``
explains each chosen value; a user file holds only what it changes. Every error names the dotted field
(``axes.x.u_max``) and what would fix it.

Examples
--------
>>> from rvhmpc.config import load_config
>>> cfg = load_config()                    # the packaged default
>>> cfg.mpc.N_max, cfg.mpc.gamma, cfg.mpc.dN
(30, 0.5, 1)
"""

from rvhmpc.config.bridge import ABORT_MODES, BridgeConfig, StandInConfig, SupervisorConfig
from rvhmpc.config.camera import CAMERA_DICTIONARIES, DECK_SENSORS, CameraConfig
from rvhmpc.config.design import DISTURBANCE_MODES, MAX_N_MAX, SOLVERS, AxisConfig, MPCConfig, TubeConfig
from rvhmpc.config.loader import config_to_dict, default_config_text, dump_config, load_config, parse_config
from rvhmpc.config.plant import PlantConfig, StateEstimateConfig
from rvhmpc.config.root import AXIS_DIMENSIONS, SECTIONS, Config
from rvhmpc.config.scenario import (
    DECK_KINDS,
    PLANTS,
    TOUCHDOWN_EVENTS,
    DeckConfig,
    EKFConfig,
    ScenarioConfig,
    TouchdownConfig,
    WindConfig,
)
from rvhmpc.config.vehicle import TILT_MODELS, TILT_REFERENCES, ControlConfig, MissionConfig, VehicleConfig

__all__ = [
    "ABORT_MODES",
    "AXIS_DIMENSIONS",
    "CAMERA_DICTIONARIES",
    "DECK_KINDS",
    "DECK_SENSORS",
    "DISTURBANCE_MODES",
    "MAX_N_MAX",
    "PLANTS",
    "SECTIONS",
    "SOLVERS",
    "TILT_MODELS",
    "TILT_REFERENCES",
    "TOUCHDOWN_EVENTS",
    "AxisConfig",
    "BridgeConfig",
    "CameraConfig",
    "Config",
    "ControlConfig",
    "DeckConfig",
    "EKFConfig",
    "MPCConfig",
    "MissionConfig",
    "PlantConfig",
    "ScenarioConfig",
    "StateEstimateConfig",
    "StandInConfig",
    "SupervisorConfig",
    "TouchdownConfig",
    "TubeConfig",
    "VehicleConfig",
    "WindConfig",
    "config_to_dict",
    "default_config_text",
    "dump_config",
    "load_config",
    "parse_config",
]
