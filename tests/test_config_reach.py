"""Every config field reaches the component it describes.

For every field of every section, the field is changed (in a context where it matters: a sea-state
parameter on a sea-state deck, a gust time with a gust blowing) and the component built *from the config*
must behave differently: the simulated landing (its fine trajectory and its commands), the tube design, the
deck EKF's prediction, or the run's scoring. A field that no component reads fails here. A new field
without an entry in PERTURB fails ``test_every_field_has_a_probe``.
"""

from __future__ import annotations

import ast
import dataclasses
import math
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from rvhmpc.config import SECTIONS, load_config
from rvhmpc.experiments.landing import run_landing
from rvhmpc.platform import make_deck
from rvhmpc.platform.ekf import DeckEKF
from rvhmpc.platform.sensing import DeckSensor
from rvhmpc.tube.design import design_axis_tube

pytest.importorskip("rotorpy")

#: A short run: 0.2 s hold, then 0.4 s of landing from 1 m beside and 1.2 m above the deck.
SHORT = {
    "mission": {"hover_time": 0.2, "observe_time": 1.0, "t_max": 0.4},
    "scenario": {"initial_offset": (1.0, -0.5, 1.2)},
}

#: A simulated vehicle 15 % short of thrust, the controller estimating its thrust gain.
_THRUST_ERROR = {"control": {"thrust_estimate": True}, "plant": {"thrust_scale": 0.85}}

# field -> (probe, perturbed value, context overrides). Probes: "run" (closed loop), "tube" (design of the
# axis), "ekf" (the deck EKF on measured deck poses), "score" (the touchdown scoring of a landing).
PERTURB: dict[str, tuple[str, object, dict]] = {
    # [mpc]
    "mpc.dt": ("run", 0.04, {}),
    "mpc.N_max": ("run", 25, {}),
    "mpc.dN": ("run", 0, {}),
    "mpc.gamma": ("run", 20.0, {}),  # 5.0 leaves this short run's horizons (all N_max) unchanged at w = 1000
    "mpc.v_z_land": ("run", -0.6, {}),
    "mpc.solver": ("solver", "reference", {}),
    "mpc.deadline_ms": ("solver", 0.01, {}),
    "mpc.tube_offset_weight": ("run", 0.0, {}),
    "mpc.terminal_tilt_weight": ("run", 0.0, {}),
    "mpc.terminal_tilt_steps": ("run", 0, {}),
    # [tube]
    "tube.n_rotations": ("tube", 8, {}),
    "tube.disturbance_model": ("tube", "euler", {}),
    "tube.disturbance_scale": ("tube", 0.5, {}),
    "tube.rpi_inflation": ("tube", 1e-3, {}),
    "tube.certificate_tol": ("tube", 1e-6, {}),
    "tube.mrpi_epsilon": ("tube", 1e-2, {}),
    "tube.gain": ("tube", "min-tube", {}),
    "tube.input_share": ("tube", 0.1, {"tube": {"gain": "min-tube"}}),  # active: K E at 0.5 uses 0.12
    # [vehicle] (the simulated X500 and the controller's model of it)
    "vehicle.mass": ("run", 2.5, {}),
    "vehicle.inertia": ("run", (0.03, 0.03, 0.05), {}),
    "vehicle.arm_length": ("run", 0.25, {}),
    "vehicle.k_eta": ("run", 1.0e-5, {}),
    "vehicle.moment_constant": ("run", 0.03, {}),
    "vehicle.rotor_speed_min": ("run", 200.0, {}),
    "vehicle.rotor_speed_max": ("run", 850.0, {}),
    "vehicle.tau_m": ("run", 0.04, {}),
    "vehicle.drag_coefficients": ("run", (0.5, 0.5, 0.5), {}),
    "vehicle.k_d": ("run", 1e-3, {}),
    "vehicle.k_z": ("run", 1e-3, {}),
    "vehicle.k_h": ("run", 0.05, {"wind": {"mean": (3.0, 0.0, 0.0)}}),
    "vehicle.k_flap": ("run", 1e-3, {"wind": {"mean": (3.0, 0.0, 0.0)}}),
    "vehicle.motor_noise_std": ("run", 20.0, {}),
    "vehicle.rate_gains": ("run", (10.0, 10.0, 5.0), {}),
    "vehicle.max_body_rates_deg": ("run", (30.0, 30.0, 30.0), {}),
    "vehicle.gear_height": ("run", 0.5, {}),
    "vehicle.gear_half_width": ("score", 0.05, {}),
    "vehicle.aero": ("run", False, {"wind": {"mean": (3.0, 0.0, 0.0)}}),
    # [control]
    "control.yaw_kp": ("run", 6.0, {}),
    "control.yaw_kd": ("run", 1.0, {}),
    "control.max_yaw_rate": ("run", 1e-4, {"deck": {"phase": 1.0}}),
    "control.rate_time_constant": ("run", 0.0, {}),
    "control.drag_rate": ("run", 0.0, {}),
    "control.drag_rate_z": ("run", 0.0, {}),
    "control.tilt_model": ("run", "flat", {}),
    "control.tilt_reference": ("run", "acceleration", {"wind": {"mean": (2.0, 0.0, 0.0)}}),
    "control.disturbance_observer_tau": ("run", 0.2, {"wind": {"mean": (2.0, 0.0, 0.0)}}),
    "control.disturbance_max": ("run", 0.05, {"wind": {"mean": (3.0, 0.0, 0.0)}}),
    "control.estimate_while_landing": ("run", False, {"wind": {"sinusoid_amplitude": (2.0, 0.0, 0.0)}}),
    "control.disturbance_rate_max": ("run", 0.01, {"wind": {"mean": (3.0, 0.0, 0.0)}}),
    "control.delay_compensation": ("run", 0.06, {"scenario": {"delay": "0.06"}}),
    "control.hold_kp": ("run", 6.0, {"mission": {"hover_time": 0.5}, "wind": {"mean": (2.0, 0.0, 0.0)}}),
    "control.hold_kd": ("run", 6.0, {"mission": {"hover_time": 0.5}, "wind": {"mean": (2.0, 0.0, 0.0)}}),
    "control.hold_tilt_tau": (
        "run",
        0.5,
        {"mission": {"hover_time": 0.5}, "wind": {"mean": (2.0, 0.0, 0.0)}},
    ),
    "control.thrust_estimate": ("run", True, {"plant": {"thrust_scale": 0.85}}),
    "control.thrust_estimate_tau": ("run", 0.3, _THRUST_ERROR),
    "control.thrust_gain_bounds": ("run", (0.95, 1.05), _THRUST_ERROR),
    "control.thrust_gain_rate_max": ("run", 0.05, _THRUST_ERROR),
    # [mission]
    "mission.approach_height": ("run", 0.5, {"scenario": {"initial_offset": (4.0, 0.0, 2.0)}}),
    "mission.approach_speed": ("run", 0.5, {"scenario": {"initial_offset": (4.0, 0.0, 2.0)}}),
    "mission.go_around_steps": ("behaviour", 1, {}),
    "mission.max_state_age": ("behaviour", 0.01, {}),
    "mission.max_dropout_steps": ("behaviour", 0, {}),
    "mission.deck_lost_time": ("behaviour", 0.5, {}),
    "mission.descent": ("run", "none", {}),
    "mission.observe_time": ("run", 0.5, {}),
    "mission.hover_time": ("run", 0.6, {}),
    "mission.t_max": ("run", 0.3, {}),
    # [deck]
    "deck.kind": ("run", "stewart_pitch", {}),
    "deck.amplitude_scale": ("run", 0.5, {}),
    "deck.phase": ("run", 1.0, {}),
    "deck.stewart_pitch_deg": ("run", 5.0, {"deck": {"kind": "stewart_pitch"}}),
    "deck.stewart_period": ("run", 4.0, {"deck": {"kind": "stewart_pitch"}}),
    "deck.significant_height": ("run", 0.5, {"deck": {"kind": "sea_state"}}),
    "deck.peak_period": ("run", 5.0, {"deck": {"kind": "sea_state"}}),
    "deck.roll_deg": ("run", 10.0, {"deck": {"kind": "static"}}),
    "deck.pitch_deg": ("run", 10.0, {"deck": {"kind": "static"}}),
    "deck.seed": ("run", 7, {"deck": {"kind": "sea_state"}}),
    "deck.size": ("score", (0.1, 0.1), {}),
    "deck.use_ekf": ("run", False, {}),
    "deck.noise_position": ("run", 0.05, {}),
    "deck.noise_angle": ("run", 0.05, {}),
    "deck.sensor": ("run", "camera", {}),
    # [ekf]
    "ekf.position_std": ("ekf", 0.2, {}),
    "ekf.angle_std": ("ekf", 0.2, {}),
    "ekf.position_accel_psd": ("ekf", 1e-1, {}),
    "ekf.angle_accel_psd": ("ekf", 1e-1, {}),
    "ekf.position_mean_psd": ("ekf", 1e-1, {}),
    "ekf.angle_mean_psd": ("ekf", 1e-1, {}),
    "ekf.frequency_psd": ("ekf", 1e-1, {}),
    "ekf.initial_frequencies": ("ekf", (0.3, 0.6), {}),
    "ekf.initial_frequency_rel_std": ("ekf", 0.05, {}),
    "ekf.initial_position_amplitude": ("ekf", 0.05, {}),
    "ekf.initial_angle_amplitude": ("ekf", 0.05, {}),
    "ekf.min_frequency": ("ekf", 0.5, {"ekf": {"initial_frequencies": (0.6, 1.0)}}),
    "ekf.max_frequency": ("ekf", 0.4, {"ekf": {"initial_frequencies": (0.1, 0.2)}}),
    "ekf.likelihood_time_constant": ("ekf", 0.2, {}),
    "ekf.gate_chi2": ("ekf", 1.0, {}),
    "ekf.gate_warmup": ("ekf", 200, {"ekf": {"gate_chi2": 3.0}}),
    "ekf.max_consecutive_outliers": ("ekf", 1, {"ekf": {"gate_chi2": 3.0}}),
    # [wind]
    "wind.mean": ("run", (2.0, 1.0, 0.0), {}),
    "wind.sinusoid_amplitude": ("run", (2.0, 0.0, 0.0), {}),
    "wind.sinusoid_frequency": ("run", 2.0, {"wind": {"sinusoid_amplitude": (2.0, 0.0, 0.0)}}),
    "wind.gust_amplitude": ("run", (4.0, 0.0, 0.0), {"wind": {"gust_start": 0.0}}),
    "wind.gust_start": ("run", 0.2, {"wind": {"gust_amplitude": (4.0, 0.0, 0.0), "gust_start": 0.0}}),
    "wind.gust_duration": ("run", 0.4, {"wind": {"gust_amplitude": (4.0, 0.0, 0.0), "gust_start": 0.0}}),
    "wind.turbulence": ("run", 1.0, {}),
    "wind.turbulence_length": ("run", 2.0, {"wind": {"turbulence": 1.0}}),
    # [scenario]
    "scenario.plant": ("run", "linear", {}),
    "scenario.initial_offset": ("run", (1.5, 0.5, 1.5), {}),
    "scenario.delay": ("run", "0.03", {}),
    "scenario.seed": ("run", 5, {}),
    # [touchdown]
    "touchdown.position": ("score", 0.01, {}),
    "touchdown.normal_speed": ("score", 0.01, {}),
    "touchdown.tangential_speed": ("score", 0.001, {}),
    "touchdown.attitude_deg": ("score", 0.1, {}),
    "touchdown.event": ("score", "arrival", {"scenario": {"plant": "linear"}}),
    # [bridge] (the flight: a short run has no bridge; tests/test_bridge_reach.py)
    "bridge.hover_thrust": ("behaviour", 0.4, {}),
    "bridge.observe_time": ("behaviour", 3.0, {}),
    "bridge.stream_lead_time": ("behaviour", 0.3, {}),
    "bridge.heartbeat_timeout": ("behaviour", 0.7, {}),
    "bridge.command_timeout": ("behaviour", 0.2, {}),
    "bridge.command_retries": ("behaviour", 1, {}),
    "bridge.abort_timeout": ("behaviour", 1.0, {}),
    "bridge.touchdown_idle_time": ("behaviour", 0.25, {}),
    "bridge.disarm_after_touchdown": ("behaviour", False, {}),
    "bridge.rate_limits": ("behaviour", (1.0, 1.0, 0.2), {}),
    "bridge.deadline": ("behaviour", 0.2, {}),
    "bridge.lockstep_timeout": ("behaviour", 0.2, {}),
    "bridge.source_system": ("behaviour", 5, {}),
    "bridge.source_component": ("behaviour", 190, {}),
    "bridge.allow_remote": ("behaviour", True, {}),
    "bridge.offboard_retry_s": ("behaviour", 1.0, {}),
    "bridge.deck_max_tilt_deg": ("behaviour", 45.0, {}),
    "bridge.deck_height_range": ("behaviour", (-3.0, 3.0), {}),
    "bridge.param_timeout": ("behaviour", 0.3, {}),
    "bridge.max_offboard_loss_t": ("behaviour", 1.0, {}),
    "bridge.allow_unsafe_params": ("behaviour", True, {}),
    "bridge.setpoint": ("behaviour", "attitude", {}),
    "bridge.attitude_lead": ("behaviour", (0.1, 0.1, 0.2), {}),
    "bridge.signing_key": ("behaviour", "key", {}),
    # [supervisor] (the flight: a short run has no bridge; tests/test_bridge_reach.py)
    "supervisor.state_max_age": ("behaviour", 0.5, {}),
    "supervisor.deck_max_age": ("behaviour", 0.6, {}),
    "supervisor.camera_deck_max_age": ("behaviour", 1.0, {}),
    "supervisor.link_timeout": ("behaviour", 5.0, {}),
    "supervisor.geofence_min": ("behaviour", (-1.0, -6.0, -0.5), {}),
    "supervisor.geofence_max": ("behaviour", (6.0, 6.0, 3.0), {}),
    "supervisor.max_tilt_deg": ("behaviour", 20.0, {}),
    "supervisor.max_body_rate": ("behaviour", 2.0, {}),
    "supervisor.max_infeasible_steps": ("behaviour", 6, {}),
    "supervisor.abort_mode": ("behaviour", "land", {}),
    # [standin] (the flight: a short run has no bridge; tests/test_bridge_reach.py)
    "standin.com_of_loss_t": ("behaviour", 0.3, {}),
    "standin.land_speed": ("behaviour", 0.4, {}),
    "standin.auto_disarm_time": ("behaviour", 0.5, {}),
    "standin.state_rate": ("behaviour", 20.0, {}),
    "standin.deck_rate": ("behaviour", 10.0, {}),
    "standin.physics_dt": ("behaviour", 0.025, {}),
    "standin.start_armed": ("behaviour", True, {}),
    "standin.lockstep_timeout": ("behaviour", 0.3, {}),
    "standin.connect_timeout": ("behaviour", 0.3, {}),
    "standin.duration": ("behaviour", 0.5, {}),
    "standin.linger_after_disarm": ("behaviour", 0.3, {}),
    "standin.deck_system": ("behaviour", 7, {}),
    "standin.deck_time_offset": ("behaviour", 7.3, {}),
    "standin.offboard_min_stream": ("behaviour", 0.3, {}),
    "standin.offboard_rejects": ("behaviour", 2, {}),
    "standin.odometry_velocity": ("behaviour", "body", {}),
    "standin.signing_key": ("behaviour", "key", {}),
    # [camera] (the camera deck sensor: tests/test_camera_reach.py)
    "camera.resolution": ("behaviour", None, {}),
    "camera.fov_deg": ("behaviour", None, {}),
    "camera.calibration": ("behaviour", None, {}),
    "camera.distortion": ("behaviour", None, {}),
    "camera.mount_offset": ("behaviour", None, {}),
    "camera.mount_euler_deg": ("behaviour", None, {}),
    "camera.frame_rate": ("behaviour", None, {}),
    "camera.latency": ("behaviour", None, {}),
    "camera.exposure": ("behaviour", None, {}),
    "camera.pixel_noise": ("behaviour", None, {}),
    "camera.dictionary": ("behaviour", None, {}),
    "camera.marker_sizes": ("behaviour", None, {}),
    "camera.marker_centers": ("behaviour", None, {}),
    "camera.corner_std": ("behaviour", None, {}),
    "camera.min_marker_pixels": ("behaviour", None, {}),
    # [plant] (the simulated vehicle only; the controller reads [vehicle])
    "plant.mass_scale": ("run", 1.2, {}),
    "plant.thrust_scale": ("run", 0.85, {}),
    "plant.drag_scale": ("run", 3.0, {}),
    "plant.rate_gain_scale": ("run", 0.5, {}),
    "plant.motor_time_constant_scale": ("run", 2.0, {}),
    # [state_estimate] (what the controller sees)
    "state_estimate.position_std": ("run", 0.02, {}),
    "state_estimate.velocity_std": ("run", 0.05, {}),
    "state_estimate.attitude_std_deg": ("run", 1.0, {}),
    "state_estimate.latency": ("run", 0.03, {}),
    "state_estimate.position_bias": ("run", (0.05, 0.0, 0.0), {}),
    "state_estimate.velocity_bias": ("run", (0.0, 0.05, 0.0), {}),
}

_REACH, _FLIGHT = "tests/test_bridge_reach.py::", "tests/test_bridge_flight.py::"
_SAFETY = "tests/test_bridge_safety.py::"
_CAMERA = "tests/test_camera_reach.py::test_camera_field_reaches_the_sensor"

#: Fields whose effect a behaviour test shows (a short run cannot): field -> the test.
BEHAVIOUR = {
    "mission.go_around_steps": "tests/test_mission.py::test_go_around_after_infeasible_steps",
    "mission.max_state_age": "tests/test_mission.py::test_dropouts_and_stale_states",
    "mission.max_dropout_steps": "tests/test_mission.py::test_dropouts_and_stale_states",
    "mission.deck_lost_time": "tests/test_mission.py::test_a_lost_deck_is_a_go_around_until_measured_again",
    "bridge.hover_thrust": _REACH + "test_hover_thrust_maps_the_hover_command",
    "bridge.observe_time": _REACH + "test_the_flight_sequence_timings",
    "bridge.stream_lead_time": _REACH + "test_the_flight_sequence_timings",
    "bridge.heartbeat_timeout": _REACH + "test_the_bridge_identifies_itself_and_listens_where_allowed",
    "bridge.command_timeout": _REACH + "test_command_timeout_and_retries",
    "bridge.command_retries": _REACH + "test_command_timeout_and_retries",
    "bridge.abort_timeout": _REACH + "test_abort_timeout_bounds_the_safe_mode_request",
    "bridge.touchdown_idle_time": _REACH + "test_the_flight_sequence_timings",
    "bridge.disarm_after_touchdown": _REACH + "test_the_flight_sequence_timings",
    "bridge.rate_limits": _REACH + "test_rate_limits_saturate_the_setpoint_and_bound_the_pre_send_check",
    "bridge.deadline": _REACH + "test_deadline_counts_misses",
    "bridge.lockstep_timeout": _REACH + "test_lockstep_timeout_of_the_bridge",
    "bridge.source_system": _REACH + "test_the_bridge_identifies_itself_and_listens_where_allowed",
    "bridge.source_component": _REACH + "test_the_bridge_identifies_itself_and_listens_where_allowed",
    "bridge.allow_remote": _REACH + "test_the_bridge_identifies_itself_and_listens_where_allowed",
    "supervisor.state_max_age": _REACH + "test_supervisor_limits[state_max_age]",
    "supervisor.deck_max_age": _REACH + "test_supervisor_limits[deck_max_age]",
    "supervisor.camera_deck_max_age": _REACH + "test_a_camera_flight_uses_the_camera_deck_age",
    "supervisor.link_timeout": _REACH + "test_supervisor_limits[link_timeout]",
    "supervisor.geofence_min": _REACH + "test_supervisor_limits[geofence_min]",
    "supervisor.geofence_max": _REACH + "test_supervisor_limits[geofence_max]",
    "supervisor.max_tilt_deg": _REACH + "test_supervisor_limits[max_tilt_deg]",
    "supervisor.max_body_rate": _REACH + "test_supervisor_limits[max_body_rate]",
    "supervisor.max_infeasible_steps": _REACH + "test_supervisor_limits[max_infeasible_steps]",
    "supervisor.abort_mode": _REACH + "test_supervisor_abort_mode_land_and_the_stand_ins_land_speed",
    "standin.com_of_loss_t": _FLIGHT + "test_link_drops_for_two_seconds",
    "standin.land_speed": _REACH + "test_supervisor_abort_mode_land_and_the_stand_ins_land_speed",
    "standin.auto_disarm_time": _REACH + "test_the_flight_sequence_timings",
    "standin.state_rate": _REACH + "test_real_time_rates_and_physics_step",
    "standin.deck_rate": _REACH + "test_real_time_rates_and_physics_step",
    "standin.physics_dt": _REACH + "test_real_time_rates_and_physics_step",
    "standin.start_armed": _REACH + "test_start_armed_lockstep_timeout_connect_timeout_and_duration",
    "standin.lockstep_timeout": _REACH + "test_start_armed_lockstep_timeout_connect_timeout_and_duration",
    "standin.connect_timeout": _REACH + "test_start_armed_lockstep_timeout_connect_timeout_and_duration",
    "standin.duration": _REACH + "test_start_armed_lockstep_timeout_connect_timeout_and_duration",
    "standin.linger_after_disarm": _REACH + "test_the_flight_sequence_timings",
    "standin.deck_system": _REACH + "test_the_flight_sequence_timings",
    "standin.deck_time_offset": _REACH + "test_deck_time_offset_shifts_the_stand_ins_deck",
    "bridge.offboard_retry_s": _SAFETY + "test_offboard_retries_end_after_the_window",
    "bridge.deck_max_tilt_deg": _SAFETY + "test_deck_pose_sanity_check",
    "bridge.deck_height_range": _SAFETY + "test_deck_pose_sanity_check",
    "bridge.param_timeout": _SAFETY + "test_a_vehicle_that_does_not_answer_parameters_is_refused",
    "bridge.max_offboard_loss_t": _SAFETY + "test_px4_parameters_are_checked",
    "bridge.allow_unsafe_params": _SAFETY
    + "test_the_override_flies_with_a_warning_and_mpc_thr_hover_is_used",
    "bridge.setpoint": _SAFETY + "test_attitude_setpoints_land",
    "bridge.attitude_lead": _REACH + "test_setpoint_and_attitude_lead_shape_the_bridges_setpoint",
    "standin.offboard_min_stream": _REACH + "test_the_flight_sequence_timings",
    "standin.offboard_rejects": _SAFETY + "test_offboard_is_retried_when_temporarily_rejected",
    "standin.odometry_velocity": _SAFETY + "test_a_disarm_with_the_touchdown_is_a_landing",
    "bridge.signing_key": _SAFETY + "test_a_wrong_key_never_moves_the_vehicle",
    "standin.signing_key": _SAFETY + "test_a_wrong_key_never_moves_the_vehicle",
    "camera.resolution": _CAMERA + "[resolution]",
    "camera.fov_deg": _CAMERA + "[fov_deg]",
    "camera.calibration": _CAMERA + "[calibration]",
    "camera.distortion": _CAMERA + "[distortion]",
    "camera.mount_offset": _CAMERA + "[mount_offset]",
    "camera.mount_euler_deg": _CAMERA + "[mount_euler_deg]",
    "camera.frame_rate": _CAMERA + "[frame_rate]",
    "camera.latency": _CAMERA + "[latency]",
    "camera.exposure": _CAMERA + "[exposure]",
    "camera.pixel_noise": _CAMERA + "[pixel_noise]",
    "camera.dictionary": _CAMERA + "[dictionary]",
    "camera.marker_sizes": _CAMERA + "[marker_sizes]",
    "camera.marker_centers": _CAMERA + "[marker_centers]",
    "camera.corner_std": _CAMERA + "[corner_std]",
    "camera.min_marker_pixels": _CAMERA + "[min_marker_pixels]",
}


def _apply(cfg, overrides: dict):
    for section, values in overrides.items():
        cfg = dataclasses.replace(cfg, **{section: dataclasses.replace(getattr(cfg, section), **values)})
    return cfg


def _with(cfg, field_name: str, value):
    section, name = field_name.split(".")
    return _apply(cfg, {section: {name: value}})


def _all_fields() -> list[str]:
    out = [f"{s}.{f.name}" for s, cls in SECTIONS.items() for f in fields(cls)]
    return out


def _run_fingerprint(cfg) -> np.ndarray:
    res = run_landing(cfg)
    parts = [
        res.trajectory.ravel(),
        np.ravel([r.u for r in res.records]),
        np.ravel([r.thrust for r in res.records]),
        np.ravel([r.body_rates for r in res.records]),
    ]
    return np.concatenate([np.asarray(p, float).ravel() for p in parts] + [[float(len(res.records))]])


def _ekf_fingerprint(cfg) -> np.ndarray:
    cfg = _apply(cfg, {"deck": {"noise_position": 0.03, "noise_angle": 0.03}})
    deck = make_deck(cfg)
    sensor = DeckSensor.from_config(cfg, deck, np.random.default_rng(3))
    ekf = DeckEKF.from_config(cfg)
    for k in range(300):
        m = sensor.measure(0.05 * k)
        if k in (150, 151, 152):  # a short jump: gated, then re-initialised or accepted
            m = dataclasses.replace(m, position=m.position + 0.5)
        ekf.update(m.t, m.position, m.euler)
    return np.concatenate([np.r_[s.position, s.euler, s.velocity] for s in ekf.predict(20)])


#: The axes whose tube designs a "tube" probe compares; the gain fields need only one (each min-tube
#: design solves an LMI per lambda of its grid: the x axis alone took 20 s).
TUBE_PROBE_AXES = {"tube.gain": ("z",), "tube.input_share": ("z",)}


def _tube_fingerprint(cfg, axes: tuple[str, ...] = ("x", "z")) -> np.ndarray:
    parts = []
    for a in axes:
        t = design_axis_tube(a, cfg.axes[a], cfg.mpc, cfg.tube)
        parts += [t.E.b, t.E.A.ravel(), t.W.G.ravel(), t.W.w_max, [t.certificate.tol], t.mrpi.h]
    return np.concatenate([np.ravel(p) for p in parts])


def _score(cfg) -> tuple:
    res = run_landing(_apply(cfg, {"mission": {"t_max": 4.0}}))
    td = res.touchdown
    return (
        res.outcome.value,
        tuple(res.reasons),
        None if td is None else round(td.time, 9),
        len(res.records),
    )


@pytest.fixture(scope="module")
def base():
    return _apply(load_config(), SHORT)


def test_every_field_has_a_probe():
    missing = sorted(set(_all_fields()) - set(PERTURB))
    assert not missing, f"add a probe for each new config field to PERTURB: {missing}"
    shown = {n for n, p in PERTURB.items() if p[0] == "behaviour"}
    assert shown == set(BEHAVIOUR), (
        f"a 'behaviour' probe names its test in BEHAVIOUR: {shown ^ set(BEHAVIOUR)}"
    )
    assert not sorted(set(PERTURB) - set(_all_fields())), "PERTURB names fields the config does not have"


@pytest.mark.parametrize("axis_field", ["Q", "R", "x_max", "u_max", "w_max"])
def test_axis_fields_reach_the_tube(base, axis_field):
    ax = base.axes["x"]
    changed = {
        "Q": (4.0, 2.0, 0.8),
        "R": (3.0,),
        "x_max": (math.inf, 3.0, 0.6),
        "u_max": (3.0,),
        "w_max": (0.0, 0.0, 0.05),
    }[axis_field]
    cfg2 = dataclasses.replace(
        base, axes={**base.axes, "x": dataclasses.replace(ax, **{axis_field: changed})}
    )
    t1 = design_axis_tube("x", base.axes["x"], base.mpc, base.tube)
    t2 = design_axis_tube("x", cfg2.axes["x"], cfg2.mpc, cfg2.tube)
    same = (
        np.allclose(t1.K, t2.K)
        and np.allclose(t1.E.b, t2.E.b)
        and np.allclose(t1.z_hi, t2.z_hi)
        and np.allclose(t1.v_hi, t2.v_hi)
    )
    assert not same, f"axes.x.{axis_field} changed nothing in the tube"


def _test_source(nodeid: str) -> tuple[str, str]:
    """(source of the test function ``nodeid`` names, with its decorators; the source of its module)."""
    path, _, test = nodeid.partition("::")
    module = (Path(__file__).parents[1] / path).read_text()
    name = test.split("[")[0]
    for node in ast.walk(ast.parse(module)):
        if isinstance(node, ast.FunctionDef) and node.name == name:
            first = min([node.lineno] + [d.lineno for d in node.decorator_list])
            return "\n".join(module.splitlines()[first - 1 : node.end_lineno]), module
    raise AssertionError(f"{nodeid}: no such test")


@pytest.mark.parametrize("name", sorted(BEHAVIOUR))
def test_a_field_shown_elsewhere_names_a_test_that_sets_it(name):
    """A field whose effect a short run cannot show is probed by the behaviour test BEHAVIOUR names (it
    runs in the suite on its own); here: that test exists and sets the field (its name appears in the test,
    its parameters, or the module table the test is parametrized with)."""
    assert PERTURB[name][0] == "behaviour"
    fn, module = _test_source(BEHAVIOUR[name])
    field_name = name.split(".")[1]
    param = BEHAVIOUR[name].partition("[")[2].rstrip("]")
    assert field_name in fn or (param and param == field_name and field_name in module), (
        f"{BEHAVIOUR[name]} does not set {name}"
    )


@pytest.mark.parametrize("name", sorted(n for n, p in PERTURB.items() if p[0] != "behaviour"))
def test_field_reaches_its_component(base, name):
    probe, value, context = PERTURB[name]
    cfg = _apply(base, context)
    cfg2 = _with(cfg, name, value)
    if probe == "run":
        a, b = _run_fingerprint(cfg), _run_fingerprint(cfg2)
        assert a.shape != b.shape or not np.allclose(a, b, rtol=0, atol=1e-12), (
            f"{name} changed nothing in the run"
        )
    elif probe == "ekf":
        assert not np.allclose(_ekf_fingerprint(cfg), _ekf_fingerprint(cfg2), atol=1e-12), (
            f"{name}: EKF unchanged"
        )
    elif probe == "tube":
        axes = TUBE_PROBE_AXES.get(name, ("x", "z"))
        a, b = _tube_fingerprint(cfg, axes), _tube_fingerprint(cfg2, axes)
        assert a.shape != b.shape or not np.allclose(a, b, rtol=0, atol=1e-15), (
            f"{name} changed nothing in the tube"
        )
    elif probe == "score":
        assert _score(cfg) != _score(cfg2), f"{name} changed nothing in the scoring"
    elif probe == "solver":
        from rvhmpc.mission import LandingPilot

        p1, p2 = LandingPilot.from_config(cfg), LandingPilot.from_config(cfg2)
        assert _solver_signature(p1) != _solver_signature(p2), f"{name} did not reach the MPC"
    else:  # pragma: no cover
        raise AssertionError(probe)


def _solver_signature(pilot) -> tuple:
    mpc = pilot.controller.mpc
    return (
        tuple(type(s).__name__ for s in getattr(mpc, "solvers", {}).values()),
        getattr(mpc, "deadline_ms", None),
        getattr(mpc, "solver_kind", None),
    )
