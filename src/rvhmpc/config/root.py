"""The whole configuration, :class:`Config`: one frozen object, the only source of every parameter."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from rvhmpc.config.bridge import BridgeConfig, StandInConfig, SupervisorConfig
from rvhmpc.config.camera import CameraConfig
from rvhmpc.config.design import AxisConfig, MPCConfig, TubeConfig
from rvhmpc.config.plant import PlantConfig, StateEstimateConfig
from rvhmpc.config.scenario import DeckConfig, EKFConfig, ScenarioConfig, TouchdownConfig, WindConfig
from rvhmpc.config.vehicle import ControlConfig, MissionConfig, VehicleConfig
from rvhmpc.errors import ConfigError

__all__ = ["AXIS_DIMENSIONS", "SECTIONS", "Config"]

#: (state, input) dimensions of the axes of eq. (11).
AXIS_DIMENSIONS = {"x": (3, 1), "y": (3, 1), "z": (2, 1)}


@dataclass(frozen=True)
class Config:
    """The whole configuration; ``axes`` maps "x", "y", "z" to the axis of eq. (11).

    Change a field with :func:`dataclasses.replace` (``replace(cfg, mpc=replace(cfg.mpc, dN=2))``).
    """

    mpc: MPCConfig
    tube: TubeConfig
    axes: Mapping[str, AxisConfig]
    vehicle: VehicleConfig
    control: ControlConfig
    mission: MissionConfig
    deck: DeckConfig
    ekf: EKFConfig
    wind: WindConfig
    scenario: ScenarioConfig
    touchdown: TouchdownConfig
    bridge: BridgeConfig
    supervisor: SupervisorConfig
    standin: StandInConfig
    camera: CameraConfig
    plant: PlantConfig
    state_estimate: StateEstimateConfig

    def __post_init__(self) -> None:
        if set(self.axes) != set(AXIS_DIMENSIONS):
            raise ConfigError("axes: need exactly the tables [axes.x], [axes.y] and [axes.z]")
        for name, ax in self.axes.items():
            n, m = AXIS_DIMENSIONS[name]
            if len(ax.Q) != n or len(ax.R) != m:
                raise ConfigError(f"axes.{name}: Q needs {n} entries and R {m} (eq. 11)")
        p, v = self.plant, self.vehicle
        if p.mass_scale * v.hover_thrust >= p.thrust_scale * v.max_thrust:
            raise ConfigError(
                f"plant.mass_scale: the simulated vehicle's weight {p.mass_scale * v.hover_thrust:.2f} N "
                f"reaches its thrust limit {p.thrust_scale * v.max_thrust:.2f} N; lower plant.mass_scale or "
                "raise plant.thrust_scale"
            )


#: TOML section name -> dataclass (the axes are handled separately).
SECTIONS = {
    "mpc": MPCConfig,
    "tube": TubeConfig,
    "vehicle": VehicleConfig,
    "control": ControlConfig,
    "mission": MissionConfig,
    "deck": DeckConfig,
    "ekf": EKFConfig,
    "wind": WindConfig,
    "scenario": ScenarioConfig,
    "touchdown": TouchdownConfig,
    "bridge": BridgeConfig,
    "supervisor": SupervisorConfig,
    "standin": StandInConfig,
    "camera": CameraConfig,
    "plant": PlantConfig,
    "state_estimate": StateEstimateConfig,
}
