"""Tests of the plant types (rvhmpc.plants.base), the vehicle parameters and the linear plant."""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rvhmpc.config import load_config
from rvhmpc.constants import GRAVITY
from rvhmpc.errors import ConfigError
from rvhmpc.plants import (
    LinearPlant,
    Plant,
    UniformBoxDisturbance,
    rotorpy_params,
)
from rvhmpc.rotations import body_rates_to_euler_rates, euler_rates_to_body_rates, euler_to_matrix
from rvhmpc.types import Command, VehicleState

CFG = load_config()
VEHICLE = CFG.vehicle
DT = 0.05
MASS = VEHICLE.mass
EXACT = 1e-12  # tolerance for closed forms evaluated in floating point
G = GRAVITY


def _hold(u: tuple[float, float, float], r: float = 0.0, mass: float = 2.064) -> Command:
    return Command(thrust=mass * (G + u[2]), body_rates=(u[1], u[0], r), axis_inputs=u)


# ---------------------------------------------------------------------------------------------- base types
class TestVehicleState:
    def test_from_euler_matches_platform_convention(self) -> None:
        euler = np.array([0.3, -0.2, 1.1])
        s = VehicleState.from_euler(0.0, [1, 2, 3], [0, 0, 0], euler)
        np.testing.assert_allclose(s.rotation, euler_to_matrix(euler), atol=EXACT)
        np.testing.assert_allclose(s.quaternion, Rotation.from_euler("xyz", euler).as_quat(), atol=EXACT)

    def test_quaternion_euler_round_trip(self) -> None:
        rng = np.random.default_rng(0)
        for _ in range(50):
            euler = rng.uniform([-math.pi, -1.5, -math.pi], [math.pi, 1.5, math.pi])
            s = VehicleState.from_euler(0.0, np.zeros(3), np.zeros(3), euler)
            back = VehicleState.from_quaternion(0.0, np.zeros(3), np.zeros(3), s.quaternion)
            np.testing.assert_allclose(back.euler, euler, atol=1e-9)

    def test_positive_pitch_tilts_thrust_to_plus_x_and_roll_to_minus_y(self) -> None:
        pitched = VehicleState.from_euler(0.0, np.zeros(3), np.zeros(3), (0.0, 0.1, 0.0))
        rolled = VehicleState.from_euler(0.0, np.zeros(3), np.zeros(3), (0.1, 0.0, 0.0))
        assert pitched.thrust_axis[0] == pytest.approx(math.sin(0.1))
        assert rolled.thrust_axis[1] == pytest.approx(-math.sin(0.1))

    def test_rejects_inconsistent_attitude_and_nan(self) -> None:
        quat = Rotation.from_euler("xyz", [0.0, 0.2, 0.0]).as_quat()
        with pytest.raises(ValueError, match="different attitudes"):
            VehicleState(0.0, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), quat)
        with pytest.raises(ValueError, match="position"):
            VehicleState.from_euler(0.0, [np.nan, 0, 0], np.zeros(3), np.zeros(3))
        with pytest.raises(ValueError, match="unit norm"):
            VehicleState(0.0, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), [0, 0, 0, 2.0])

    def test_arrays_are_read_only_copies(self) -> None:
        pos = np.array([1.0, 2.0, 3.0])
        s = VehicleState.from_euler(0.0, pos, np.zeros(3), np.zeros(3))
        pos[0] = 99.0
        assert s.position[0] == 1.0
        with pytest.raises(ValueError):
            s.position[0] = 5.0
        with pytest.raises(dataclasses.FrozenInstanceError):
            s.t = 1.0  # type: ignore[misc]


class TestRateMaps:
    def test_body_rates_match_rotation_derivative(self) -> None:
        """omega_body = vee(R^T dR/dt), by central differences along a constant Euler-rate path."""
        euler = np.array([0.4, -0.3, 0.8])
        rates = np.array([0.7, -0.2, 1.3])
        h = 1e-6
        r_plus, r_minus = euler_to_matrix(euler + h * rates), euler_to_matrix(euler - h * rates)
        omega_hat = euler_to_matrix(euler).T @ (r_plus - r_minus) / (2 * h)
        expected = np.array([omega_hat[2, 1], omega_hat[0, 2], omega_hat[1, 0]])
        np.testing.assert_allclose(euler_rates_to_body_rates(euler, rates), expected, atol=1e-8)

    def test_inverse_round_trip_and_hover(self) -> None:
        euler, rates = np.array([0.2, 0.5, -1.0]), np.array([0.3, -0.4, 0.9])
        body = euler_rates_to_body_rates(euler, rates)
        np.testing.assert_allclose(body_rates_to_euler_rates(euler, body), rates, atol=EXACT)
        np.testing.assert_allclose(euler_rates_to_body_rates(np.zeros(3), rates), rates, atol=EXACT)
        with pytest.raises(ValueError, match="gimbal"):
            body_rates_to_euler_rates([0.0, math.pi / 2, 0.0], body)


class TestCommand:
    def test_from_axis_inputs_hover_approximation(self) -> None:
        cmd = Command.from_axis_inputs((0.3, -0.1, 1.5), mass=2.0, yaw_rate=0.2)
        assert cmd.thrust == pytest.approx(2.0 * (G + 1.5))
        np.testing.assert_allclose(cmd.body_rates, [-0.1, 0.3, 0.2])  # (p, q, r) = (phi', theta', psi')
        np.testing.assert_allclose(cmd.axis_inputs, [0.3, -0.1, 1.5])

    def test_from_axis_inputs_exact_map(self) -> None:
        euler = np.array([0.1, 0.2, 0.3])
        cmd = Command.from_axis_inputs((0.3, -0.1, 0.0), mass=2.0, yaw_rate=0.2, euler=euler)
        np.testing.assert_allclose(cmd.body_rates, euler_rates_to_body_rates(euler, [-0.1, 0.3, 0.2]))

    def test_shape_checked(self) -> None:
        with pytest.raises(ValueError, match="body_rates"):
            Command(1.0, (0.0, 0.0), (0.0, 0.0, 0.0))


# ---------------------------------------------------------------------------------------------- vehicle
class TestVehicleConfig:
    def test_x500_figures(self) -> None:
        p = VEHICLE
        assert p.max_thrust == pytest.approx(4 * 8.54858e-6 * 1000.0**2)
        assert p.max_thrust == pytest.approx(34.19, abs=0.01)
        assert p.hover_rotor_speed == pytest.approx(math.sqrt(2.064 * G / (4 * 8.54858e-6)))
        assert -p.foot_points[:, 2].min() == pytest.approx(p.gear_height) == pytest.approx(0.20)
        np.testing.assert_allclose(np.linalg.norm(p.rotor_positions, axis=1), 0.174)
        assert p.rotor_directions.sum() == 0.0
        assert hash(p) == hash(load_config().vehicle)

    def test_rotorpy_dict_has_every_key(self) -> None:
        d = rotorpy_params(VEHICLE)
        required = {
            "mass",
            "Ixx",
            "Iyy",
            "Izz",
            "Ixy",
            "Ixz",
            "Iyz",
            "num_rotors",
            "rotor_pos",
            "rotor_directions",
            "rotor_speed_min",
            "rotor_speed_max",
            "k_eta",
            "k_m",
            "tau_m",
            "c_Dx",
            "c_Dy",
            "c_Dz",
            "k_d",
            "k_z",
            "k_h",
            "k_flap",
            "motor_noise_std",
            "k_w",
            "k_v",
            "kp_att",
            "kd_att",
        }
        assert required <= set(d)
        assert list(d["rotor_pos"]) == ["r1", "r2", "r3", "r4"]
        assert d["k_m"] == pytest.approx(0.016 * d["k_eta"])

    def test_validation_names_the_field(self) -> None:
        with pytest.raises(ConfigError, match="mass"):
            dataclasses.replace(VEHICLE, mass=-1.0)
        with pytest.raises(ConfigError, match="rate_gains"):
            dataclasses.replace(VEHICLE, rate_gains=(1.0, 0.0, 2.0))
        with pytest.raises(ConfigError, match="hover thrust"):
            dataclasses.replace(VEHICLE, mass=5.0)

    def test_missing_rotorpy_gives_install_hint(self, monkeypatch: pytest.MonkeyPatch) -> None:
        from rvhmpc.plants import RotorPyPlant, make_wind

        for name in ("rotorpy", "rotorpy.vehicles", "rotorpy.vehicles.multirotor", "rotorpy.wind"):
            monkeypatch.setitem(sys.modules, name, None)
        with pytest.raises(ImportError, match=r"rvhmpc\[sim\]"):
            RotorPyPlant(VEHICLE)
        with pytest.raises(ImportError, match="pip install"):
            make_wind("none")

    def test_importing_plants_does_not_import_rotorpy(self) -> None:
        import subprocess

        code = "import sys, rvhmpc.plants; sys.exit('rotorpy' in sys.modules)"
        assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


# ---------------------------------------------------------------------------------------------- linear plant
def _plant(**kw) -> LinearPlant:
    return LinearPlant(DT, mass=MASS, **kw)


class TestLinearPlantMatrices:
    def test_double_integrator_closed_form(self) -> None:
        z = _plant().models[2].discretize(DT)
        np.testing.assert_allclose(z.A, [[1.0, DT], [0.0, 1.0]], atol=EXACT)
        np.testing.assert_allclose(z.B, [[DT**2 / 2], [DT]], atol=EXACT)

    @pytest.mark.parametrize(("axis", "sign"), [(0, 1.0), (1, -1.0)])
    def test_tilt_chain_closed_form(self, axis: int, sign: float) -> None:
        """A^3 = 0, so Ad = I + A dt + A^2 dt^2 / 2 and Bd = (I dt + A dt^2/2 + A^2 dt^3/6) B."""
        m = _plant().models[axis].discretize(DT)
        sg = sign * G
        ad = [[1.0, DT, sg * DT**2 / 2], [0.0, 1.0, sg * DT], [0.0, 0.0, 1.0]]
        bd = [[sg * DT**3 / 6], [sg * DT**2 / 2], [DT]]
        np.testing.assert_allclose(m.A, ad, atol=EXACT)
        np.testing.assert_allclose(m.B, bd, atol=EXACT)


class TestLinearPlantStep:
    def test_conforms_to_protocol(self) -> None:
        assert isinstance(_plant(), Plant)

    def test_hover_stays(self) -> None:
        plant = _plant(initial_state=VehicleState.hover([1.0, -2.0, 3.0], yaw=0.4))
        for _ in range(100):
            s = plant.step(_hold((0.0, 0.0, 0.0)), DT)
        np.testing.assert_array_equal(s.position, [1.0, -2.0, 3.0])
        np.testing.assert_array_equal(s.velocity, np.zeros(3))
        np.testing.assert_allclose(s.euler, [0.0, 0.0, 0.4], atol=EXACT)
        assert s.t == pytest.approx(100 * DT)

    def test_one_step_matches_closed_form(self) -> None:
        plant = _plant()
        u1, u2, u3, r = 0.4, -0.3, 1.2, 0.5
        s = plant.step(_hold((u1, u2, u3), r=r), DT)
        assert s.position[0] == pytest.approx(G * DT**3 / 6 * u1, abs=EXACT)
        assert s.velocity[0] == pytest.approx(G * DT**2 / 2 * u1, abs=EXACT)
        x = plant.exact_axis_states()
        assert x["x"][2] == pytest.approx(DT * u1, abs=EXACT)
        assert s.position[1] == pytest.approx(-G * DT**3 / 6 * u2, abs=EXACT)
        assert x["y"][2] == pytest.approx(DT * u2, abs=EXACT)
        # The reported attitude is the one the flat tilt states stand for: b3 ~ [theta, -phi, 1].
        b3 = s.rotation[:, 2]
        assert b3[0] / b3[2] == pytest.approx(DT * u1, abs=EXACT)
        assert -b3[1] / b3[2] == pytest.approx(DT * u2, abs=EXACT)
        assert s.position[2] == pytest.approx(DT**2 / 2 * u3, abs=EXACT)
        assert s.velocity[2] == pytest.approx(DT * u3, abs=EXACT)
        assert s.yaw == pytest.approx(DT * r, abs=EXACT)
        np.testing.assert_allclose(s.body_rates, [u2, u1, r])

    def test_disturbance_rate_enters_through_the_zoh_map(self) -> None:
        """A rate d held over the period adds Gd d, Gd = int_0^dt e^{As} ds (closed form for A^3 = 0)."""
        d = (np.array([0.01, -0.02, 0.03]), np.array([-0.04, 0.05, -0.06]), np.array([0.07, -0.08]))
        start = VehicleState.from_euler(0.0, [0.5, -0.5, 1.0], [0.1, 0.2, -0.3], [0.02, -0.01, 0.0])
        plain, disturbed = _plant(initial_state=start), _plant(disturbance=lambda t: d, initial_state=start)
        cmd = _hold((0.2, 0.1, -0.5))
        plain.step(cmd, DT)
        disturbed.step(cmd, DT)
        for axis, di, model in zip("xyz", d, plain.models):
            A = model.A
            n = A.shape[0]
            Gd = DT * np.eye(n) + A * DT**2 / 2 + A @ A * DT**3 / 6
            diff = disturbed.exact_axis_states()[axis] - plain.exact_axis_states()[axis]
            np.testing.assert_allclose(diff, Gd @ di, atol=EXACT)
        for got, di in zip(disturbed.disturbance_rates, d):
            np.testing.assert_array_equal(got, di)

    def test_split_steps_equal_one_step(self) -> None:
        """Any duration is integrated exactly: 0.02 s + 0.03 s = 0.05 s, the disturbance drawn once."""
        calls = []

        def dist(t):
            calls.append(t)
            return (np.array([0.0, 0.1, 0.2]), np.array([0.0, -0.1, 0.1]), np.array([0.0, 0.3]))

        start = VehicleState.from_euler(0.0, [0.5, -0.5, 1.0], [0.1, 0.2, -0.3], [0.02, -0.01, 0.0])
        one, two = (
            _plant(initial_state=start, disturbance=dist),
            _plant(initial_state=start, disturbance=dist),
        )
        cmd = _hold((0.2, 0.1, -0.5))
        one.step(cmd, DT)
        two.step(cmd, 0.02)
        two.step(cmd, 0.03)
        for a in "xyz":
            np.testing.assert_allclose(two.exact_axis_states()[a], one.exact_axis_states()[a], atol=1e-14)
        assert len(calls) == 2  # one draw per period per plant
        two.step(cmd, 0.06)  # crosses a period boundary: a new draw at t = 0.05 + k dt
        assert len(calls) == 4 and calls[-1] == pytest.approx(0.10)

    def test_axis_states_layout(self) -> None:
        start = VehicleState.from_euler(0.0, [1, 2, 3], [4, 5, 6], [0.1, 0.2, 0.3])
        x = _plant(initial_state=start).exact_axis_states()
        b3 = start.rotation[:, 2]
        np.testing.assert_allclose(x["x"], [1, 4, b3[0] / b3[2]])
        np.testing.assert_allclose(x["y"], [2, 5, -b3[1] / b3[2]])
        np.testing.assert_allclose(x["z"], [3, 6])

    def test_duration_must_be_positive(self) -> None:
        with pytest.raises(ValueError, match="duration"):
            _plant().step(_hold((0.0, 0.0, 0.0)), 0.0)

    def test_nan_input_raises(self) -> None:
        with pytest.raises(ValueError, match="axis_inputs"):
            _plant().step(Command(20.0, np.zeros(3), (np.nan, 0.0, 0.0)), DT)

    def test_bad_disturbance_shape_raises(self) -> None:
        plant = _plant(disturbance=lambda t: (np.zeros(3), np.zeros(3), np.zeros(3)))
        with pytest.raises(ValueError, match="d3"):
            plant.step(_hold((0.0, 0.0, 0.0)), DT)


class TestUniformBoxDisturbance:
    def test_seeded_and_bounded(self) -> None:
        bounds = ((0.01, 0.02, 0.1), (0.0, 0.0, 0.1), (0.03, 0.15))
        a, b = UniformBoxDisturbance(bounds, seed=7), UniformBoxDisturbance(bounds, seed=7)
        for k in range(200):
            wa, wb = a(k * DT), b(k * DT)
            for wi, wj, bi in zip(wa, wb, bounds):
                np.testing.assert_array_equal(wi, wj)
                assert np.all(np.abs(wi) <= np.asarray(bi))
        assert np.all(wa[1][:2] == 0.0)

    def test_drives_the_linear_plant_reproducibly(self) -> None:
        runs = []
        for _ in range(2):
            plant = _plant(disturbance=UniformBoxDisturbance(((0, 0, 0.1), (0, 0, 0.1), (0, 0.15)), seed=3))
            for _ in range(20):
                plant.step(_hold((0.0, 0.0, 0.0)), DT)
            runs.append(plant.exact_axis_states())
        for a in "xyz":
            np.testing.assert_array_equal(runs[0][a], runs[1][a])
        assert np.any(runs[0]["x"] != 0.0)

    def test_rejects_negative_bounds(self) -> None:
        with pytest.raises(ValueError, match="bounds"):
            UniformBoxDisturbance(((0, 0, -1), (0, 0, 0), (0, 0)), seed=0)
