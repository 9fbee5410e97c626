"""Tests of the RotorPy plant (rvhmpc.plants.rotorpy_plant); skipped when RotorPy is not installed."""

from __future__ import annotations

import dataclasses
import logging
import math
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

pytest.importorskip("rotorpy")

from rotorpy.vehicles.multirotor import Multirotor  # noqa: E402

from rvhmpc.config import load_config  # noqa: E402
from rvhmpc.plants import (  # noqa: E402
    Integrator,
    Plant,
    RotorPyPlant,
    make_wind,
)
from rvhmpc.rotations import euler_to_matrix  # noqa: E402
from rvhmpc.types import Command, VehicleState  # noqa: E402

logger = logging.getLogger(__name__)

DT = 0.05  # control period [s]
PARAMS = load_config().vehicle
HOVER_DRIFT_TOL = 1e-6  # [m]; hover from the exact equilibrium (rotors at hover speed)
START = VehicleState.hover([0.0, 0.0, 2.0])


def _cmd(thrust: float = PARAMS.hover_thrust, rates=(0.0, 0.0, 0.0)) -> Command:
    return Command(thrust, rates, (0.0, 0.0, thrust / PARAMS.mass - 9.81))


def _run(plant: RotorPyPlant, cmd: Command, seconds: float, duration: float = DT) -> VehicleState:
    state = plant.state
    for _ in range(round(seconds / duration)):
        state = plant.step(cmd, duration)
    return state


def _rise_time(t: np.ndarray, y: np.ndarray, level: float) -> float:
    i = int(np.argmax(y >= level))
    assert y[i] >= level, "the response never reached the level"
    return float(np.interp(level, y[i - 1 : i + 1], t[i - 1 : i + 1]))


# ---------------------------------------------------------------------------------------------- conventions
class TestConventions:
    def test_conforms_to_protocol(self) -> None:
        assert isinstance(RotorPyPlant(PARAMS), Plant)

    def test_quaternion_euler_round_trip_through_rotorpy(self) -> None:
        """RotorPy's 'q' is scalar-last like scipy: its body z axis (rotate_k) is our R[:, 2]."""
        euler = np.array([0.2, -0.35, 1.3])
        plant = RotorPyPlant(
            PARAMS, initial_state=VehicleState.from_euler(0.0, [1, 2, 3], np.zeros(3), euler)
        )
        q = plant.rotorpy_state()["q"]
        np.testing.assert_allclose(Multirotor.rotate_k(q), euler_to_matrix(euler)[:, 2], atol=1e-12)
        np.testing.assert_allclose(Rotation.from_quat(q).as_euler("xyz"), euler, atol=1e-12)
        np.testing.assert_allclose(plant.state.euler, euler, atol=1e-12)
        # After a (tiny) step the state is rebuilt from RotorPy's quaternion.
        s = plant.step(_cmd(rates=(0.0, 0.0, 0.0)), 1e-3)
        np.testing.assert_allclose(s.euler, euler, atol=1e-4)
        np.testing.assert_allclose(s.rotation, Rotation.from_quat(s.quaternion).as_matrix(), atol=1e-12)

    def test_positive_pitch_rate_tilts_thrust_to_plus_x(self) -> None:
        """q > 0 (body y, FLU) pitches the nose down: theta grows, b3 leans to +x, the vehicle goes +x."""
        plant = RotorPyPlant(PARAMS, initial_state=START)
        s = _run(plant, _cmd(rates=(0.0, 0.5, 0.0)), 0.3)
        assert s.pitch > 0.1 and s.thrust_axis[0] > 0.1
        assert s.velocity[0] > 0.0 and s.position[0] > 0.0
        assert abs(s.roll) < 1e-3 and abs(s.velocity[1]) < 1e-3

    def test_positive_roll_rate_tilts_thrust_to_minus_y(self) -> None:
        plant = RotorPyPlant(PARAMS, initial_state=START)
        s = _run(plant, _cmd(rates=(0.5, 0.0, 0.0)), 0.3)
        assert s.roll > 0.1 and s.thrust_axis[1] < -0.1
        assert s.velocity[1] < 0.0 and s.position[1] < 0.0

    def test_positive_yaw_rate_turns_counter_clockwise(self) -> None:
        plant = RotorPyPlant(PARAMS, initial_state=START)
        s = _run(plant, _cmd(rates=(0.0, 0.0, 0.5)), 0.5)
        assert s.yaw > 0.1
        assert np.linalg.norm(s.position - START.position) < 0.05


# ---------------------------------------------------------------------------------------------- dynamics
class TestDynamics:
    def test_hover_stays(self) -> None:
        plant = RotorPyPlant(PARAMS, initial_state=START)
        s = _run(plant, _cmd(), 2.0)
        drift = float(np.linalg.norm(s.position - START.position))
        logger.info("hover drift after 2 s: %.3g m", drift)
        assert drift < HOVER_DRIFT_TOL
        assert np.abs(s.euler).max() < 1e-9
        assert s.t == pytest.approx(2.0)

    def test_hover_from_default_state_uses_hover_rotor_speeds(self) -> None:
        plant = RotorPyPlant(PARAMS)
        np.testing.assert_allclose(plant.rotor_speeds, PARAMS.hover_rotor_speed)

    def test_pitch_rate_command_gives_expected_pitch(self) -> None:
        """theta(T) ~ q (T - lag): the rate loop lags the step by ~2 zeta / omega_n ~ 25 ms."""
        rate, duration = 0.5, 0.5
        s = _run(RotorPyPlant(PARAMS, initial_state=START), _cmd(rates=(0.0, rate, 0.0)), duration)
        assert s.pitch == pytest.approx(rate * (duration - 0.025), abs=rate * 0.015)
        assert s.pitch < rate * duration

    def test_rate_tracking_time_constant(self) -> None:
        """63 % rise of a 1 rad/s pitch-rate step within 35 ms, >= 90 % within one control period."""
        dt = 0.004
        plant = RotorPyPlant(PARAMS, physics_dt=dt, initial_state=START)
        t, q = [0.0], [0.0]
        for _ in range(50):
            s = plant.step(_cmd(rates=(0.0, 1.0, 0.0)), dt)
            t.append(s.t)
            q.append(s.body_rates[1])
        t_arr, q_arr = np.array(t), np.array(q)
        t63 = _rise_time(t_arr, q_arr, 1.0 - math.exp(-1.0))
        logger.info("pitch-rate 63 %% rise time %.1f ms", 1e3 * t63)
        assert 0.02 < t63 < 0.035
        assert np.interp(DT, t_arr, q_arr) > 0.9
        assert q_arr.max() < 1.1  # overshoot below 10 %

    def test_constant_wind_pushes_downwind(self) -> None:
        wind = np.array([3.0, -2.0, 0.0])
        plant = RotorPyPlant(PARAMS, wind=make_wind("constant", velocity=wind), initial_state=START)
        s = _run(plant, _cmd(), 2.0)
        shift = s.position - START.position
        direction = wind / np.linalg.norm(wind)
        assert float(shift[:2] @ direction[:2]) > 0.1
        assert float(shift @ direction) / np.linalg.norm(shift) > 0.99
        assert float(s.velocity @ direction) > 0.0
        np.testing.assert_allclose(plant.wind_velocity, wind)

    def test_no_wind_and_aero_off_ignore_wind(self) -> None:
        params = dataclasses.replace(PARAMS, aero=False)
        wind = make_wind("constant", velocity=(5.0, 0.0, 0.0))
        plant = RotorPyPlant(params, wind=wind, initial_state=START)
        s = _run(plant, _cmd(), 0.5)
        assert np.linalg.norm(s.position - START.position) < HOVER_DRIFT_TOL

    def test_rk4_agrees_with_rotorpy_solve_ivp(self) -> None:
        final = []
        for integrator in (Integrator.RK4, Integrator.SOLVE_IVP):
            plant = RotorPyPlant(
                PARAMS,
                integrator=integrator,
                initial_state=START,
                wind=make_wind("sinusoid", amplitudes=(2.0, 1.0, 0.5)),
            )
            for k in range(20):
                plant.step(_cmd(1.05 * PARAMS.hover_thrust, (0.5 * math.sin(0.3 * k), 0.8, 0.1)), DT)
            final.append(plant.state)
        a, b = final
        np.testing.assert_allclose(a.position, b.position, atol=1e-4)
        np.testing.assert_allclose(a.euler, b.euler, atol=1e-4)

    def test_motor_noise_is_seeded(self) -> None:
        params = dataclasses.replace(PARAMS, motor_noise_std=5.0)
        runs = [
            _run(RotorPyPlant(params, seed=s, initial_state=START), _cmd(), 0.3).position for s in (1, 1, 2)
        ]
        np.testing.assert_array_equal(runs[0], runs[1])
        assert np.any(runs[0] != runs[2])


# ---------------------------------------------------------------------------------------------- commands
class TestCommands:
    @pytest.mark.parametrize(
        ("cmd", "field"),
        [
            (Command(float("nan"), np.zeros(3), np.zeros(3)), "thrust"),
            (Command(20.0, (0.0, np.nan, 0.0), np.zeros(3)), "body_rates"),
            (Command(20.0, (0.0, 0.0, np.inf), np.zeros(3)), "body_rates"),
        ],
    )
    def test_non_finite_command_raises_and_leaves_state(self, cmd: Command, field: str) -> None:
        plant = RotorPyPlant(PARAMS, initial_state=START)
        with pytest.raises(ValueError, match=field):
            plant.step(cmd, DT)
        assert plant.state is START
        assert np.all(np.isfinite(plant.rotorpy_state()["q"]))

    def test_bad_duration_raises(self) -> None:
        with pytest.raises(ValueError, match="duration"):
            RotorPyPlant(PARAMS).step(_cmd(), float("nan"))

    def test_commands_are_clipped(self) -> None:
        plant = RotorPyPlant(PARAMS, initial_state=START)
        plant.step(_cmd(1e3, (10.0, -10.0, 10.0)), DT)
        thrust, rates = plant.last_applied
        assert thrust == pytest.approx(PARAMS.max_thrust)
        np.testing.assert_allclose(rates, np.array(PARAMS.max_body_rates) * [1, -1, 1])
        plant.step(_cmd(-5.0), DT)
        assert plant.last_applied[0] == 0.0

    def test_time_advances_by_duration(self) -> None:
        plant = RotorPyPlant(PARAMS, initial_state=VehicleState.hover([0, 0, 1], t=3.0))
        assert plant.step(_cmd(), DT).t == pytest.approx(3.0 + DT)
        assert plant.step(_cmd(), 0.013).t == pytest.approx(3.0 + DT + 0.013)


# ---------------------------------------------------------------------------------------------- wind factory
class TestMakeWind:
    def test_kinds(self) -> None:
        np.testing.assert_array_equal(make_wind("none").update(0.0, np.zeros(3)), np.zeros(3))
        constant = make_wind("constant", velocity=(1, 2, 3))
        np.testing.assert_array_equal(constant.update(5.0, np.zeros(3)), [1, 2, 3])
        sine = make_wind("sinusoid", amplitudes=(1, 2, 0), frequencies=(0.5, 0.25, 1.0), phase=(0, 0, 0))
        expected = [1.0, 2 * math.sin(math.pi / 4), 0.0]
        np.testing.assert_allclose(sine.update(0.5, np.zeros(3)), expected, atol=1e-12)

    def test_errors(self) -> None:
        with pytest.raises(ValueError, match="unknown kind"):
            make_wind("hurricane")
        with pytest.raises(ValueError, match="speed"):
            make_wind("constant", speed=3.0)
        with pytest.raises(ValueError, match="velocity"):
            make_wind("constant", velocity=(1.0, np.nan, 0.0))


@pytest.mark.slow
def test_simulation_speed() -> None:
    """Wall time of 10 s simulated (200 control periods at 4 ms physics steps)."""
    plant = RotorPyPlant(PARAMS, initial_state=START, wind=make_wind("sinusoid"))
    start = time.perf_counter()
    _run(plant, _cmd(rates=(0.1, -0.1, 0.0)), 10.0)
    wall = time.perf_counter() - start
    logger.info("10 s simulated in %.2f s wall", wall)
    assert wall < 10.0
