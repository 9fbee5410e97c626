"""The simulated multirotor for RotorPy, built from the configuration's ``[vehicle]`` section.

The vehicle itself (a Holybro X500 after PX4's public Gazebo model, and our choices where that model is
silent) is :class:`rvhmpc.config.VehicleConfig`, the one place its constants are written; this module maps
it to the parameter dictionary RotorPy's ``Multirotor`` reads.

Frames: body frame FLU (x forward, y left, z up), world frame ENU-like (z up), as in RotorPy and
:mod:`rvhmpc.platform.state`.

Rotor layout (X configuration, seen from above, FLU body frame)::

           +x (front)
     r1 (CW)     r2 (CCW)
          \\     /
           \\   /
            CoM ----> -y (right)
           /   \\
          /     \\
     r4 (CCW)    r3 (CW)

r1 = front-left, r2 = front-right, r3 = rear-right, r4 = rear-left, each at ``arm_length`` from the
centre of mass on the body diagonals. This is the spin pattern of the PX4 quad-X airframe (front-right
and rear-left CCW, front-left and rear-right CW). A rotor spinning clockwise seen from above has angular
velocity along -z and exerts a reaction (drag) torque along +z on the body, so RotorPy's
``rotor_directions`` entry, which multiplies ``k_m * omega**2`` about body +z, is +1 for CW rotors and -1
for CCW rotors.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from rvhmpc.config import PlantConfig, VehicleConfig
from rvhmpc.errors import ConfigError

__all__ = ["plant_vehicle", "rotorpy_params"]


def plant_vehicle(vehicle: VehicleConfig, plant: PlantConfig) -> VehicleConfig:
    """The simulated vehicle: ``vehicle`` with the departures of ``plant`` applied.

    Mass times ``mass_scale`` (inertia kept); the rotor thrust and torque coefficients ``k_eta`` times
    ``thrust_scale`` (``moment_constant`` kept, so k_m scales too); parasitic and rotor drag
    (``drag_coefficients``, ``k_d``, ``k_z``) times ``drag_scale``; ``rate_gains`` times
    ``rate_gain_scale``; ``tau_m`` times ``motor_time_constant_scale``. ``thrust_scale`` is a thrust
    *at the same command*: :class:`~rvhmpc.plants.RotorPyPlant` keeps the mixer of ``vehicle.k_eta``
    (its ``thrust_scale`` argument), since a plant whose mixer knew the new k_eta would hover exactly as
    the nominal one.

    Raises
    ------
    ConfigError
        When the simulated vehicle cannot hover (its weight reaches its thrust limit).
    """
    if plant.neutral:
        return vehicle
    d = plant.drag_scale
    try:
        return dataclasses.replace(
            vehicle,
            mass=vehicle.mass * plant.mass_scale,
            k_eta=vehicle.k_eta * plant.thrust_scale,
            drag_coefficients=tuple(d * c for c in vehicle.drag_coefficients),
            k_d=vehicle.k_d * d,
            k_z=vehicle.k_z * d,
            rate_gains=tuple(plant.rate_gain_scale * g for g in vehicle.rate_gains),
            tau_m=vehicle.tau_m * plant.motor_time_constant_scale,
        )
    except ConfigError as exc:
        raise ConfigError(
            f"plant.mass_scale / plant.thrust_scale: the simulated vehicle cannot fly ({exc}); lower "
            "mass_scale or raise thrust_scale"
        ) from None


def rotorpy_params(vehicle: VehicleConfig) -> dict[str, Any]:
    """The ``quad_params`` dictionary that ``rotorpy.vehicles.multirotor.Multirotor`` reads.

    Parameters
    ----------
    vehicle : VehicleConfig

    Returns
    -------
    dict
        Every key RotorPy's ``Multirotor`` reads (checked against rotorpy 3.0): inertial (``mass``,
        ``Ixx`` .. ``Iyz``), geometric (``num_rotors``, ``rotor_pos`` as a dict ``r1``..``r4`` of (3,)
        arrays [m], ``rotor_directions``, ``rI``), aerodynamic (``c_Dx/y/z``, ``k_d``,
        ``k_z``, ``k_h``, ``k_flap``), rotor (``k_eta``, ``k_m``), motor (``tau_m``,
        ``rotor_speed_min/max``, ``motor_noise_std``) and the inner-loop gains (``k_w`` = the body-rate
        gains, a (3,) array RotorPy broadcasts; ``k_v``, ``kp_att``, ``kd_att`` are RotorPy's hummingbird
        values, unused by the ``cmd_ctbr`` abstraction). ``motor_noise_std`` is 0 here because
        :class:`~rvhmpc.plants.RotorPyPlant` adds the motor noise itself from a seeded generator.
    """
    ixx, iyy, izz = vehicle.inertia
    cdx, cdy, cdz = vehicle.drag_coefficients
    positions = vehicle.rotor_positions
    return {
        "mass": vehicle.mass,
        "Ixx": ixx,
        "Iyy": iyy,
        "Izz": izz,
        "Ixy": 0.0,
        "Iyz": 0.0,
        "Ixz": 0.0,
        "num_rotors": 4,
        "rotor_pos": {f"r{i + 1}": positions[i].copy() for i in range(4)},
        "rotor_directions": vehicle.rotor_directions,
        "rI": np.zeros(3),
        "c_Dx": cdx,
        "c_Dy": cdy,
        "c_Dz": cdz,
        "k_eta": vehicle.k_eta,
        "k_m": vehicle.k_m,
        "k_d": vehicle.k_d,
        "k_z": vehicle.k_z,
        "k_h": vehicle.k_h,
        "k_flap": vehicle.k_flap,
        "tau_m": vehicle.tau_m,
        "rotor_speed_min": vehicle.rotor_speed_min,
        "rotor_speed_max": vehicle.rotor_speed_max,
        "motor_noise_std": 0.0,
        "k_w": np.asarray(vehicle.rate_gains, dtype=float),
        "k_v": 10.0,
        "kp_att": 544.0,
        "kd_att": 46.64,
    }
