"""Tests of wmds_control.core.motion_control: force distributions, steering, drive torques."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from wmds_control.core.motion_control import (
    DISTRIBUTION_EDMC,
    DISTRIBUTION_EFMC,
    DISTRIBUTION_EMC,
    DISTRIBUTION_FMC,
    GRAVITY_MPS2,
    MotionControl,
    MotionControlConfig,
    MotionControlError,
    MotionControlGeometry,
    WheelCommands,
    distribute_forces,
    geometry_for_plant,
    geometry_from_vehicle_params,
    motion_control,
    solve_slip_angle,
    wheel_loads,
)
from wmds_sim.core.plant import PlantConfig
from wmds_sim.core.platform import PlatformConfig
from wmds_sim.core.schema import ConfigError, from_mapping

MODES = ('fmc', 'emc', 'dmc', 'efmc', 'edmc')
G = GRAVITY_MPS2


@pytest.fixture
def geometry() -> MotionControlGeometry:
    # digest §1.1: ℓ ≈ 1.85 m, h_tot/ℓ = 0.217 (EMC front wheel at μ = 0.7 at 4.5 m/s²).
    return MotionControlGeometry(mass_kg=1199.0, yaw_inertia_kg_m2=900.0, wheel_distance_m=1.85,
                                 cg_height_m=0.217 * 1.85, rolling_radius_m=0.15,
                                 cornering_stiffness_n_per_rad=17000.0)


def _polar(magnitude: float, direction_deg: float) -> tuple[np.ndarray, np.ndarray]:
    angle = math.radians(direction_deg)
    return np.array([magnitude * math.cos(angle)]), np.array([magnitude * math.sin(angle)])


@pytest.mark.parametrize('direction_deg', [0.0, 37.0, 90.0, 180.0, 300.0])
def test_the_wheel_loads_follow_eqs_8_45_to_8_47(geometry, direction_deg: float) -> None:
    ax, ay = _polar(6.0, direction_deg)
    loads = wheel_loads(geometry, ax, ay)[0]
    m, h, ell = geometry.mass_kg, geometry.cg_height_m, geometry.wheel_distance_m
    xi = math.radians(direction_deg)
    for load, theta_deg in zip(loads, (0.0, 120.0, 240.0), strict=True):
        expected = (m * G / 3.0 - 2.0 * h / (math.sqrt(3.0) * ell) * m * 6.0
                    * math.cos(math.radians(theta_deg) - xi))
        assert load == pytest.approx(expected, rel=1e-12)
    # The load transfer only redistributes: the loads always carry m·g.
    assert loads.sum() == pytest.approx(m * G, rel=1e-12)


def test_forward_acceleration_unloads_the_front_wheel_by_the_printed_amount(geometry) -> None:
    loads = wheel_loads(geometry, np.array([4.5]), np.array([0.0]))[0]
    # (8.45) at ξ = 0: F_z1 = m(g/3 − 2·0.217/√3·4.5) = 1199·(3.2700 − 1.1276) = 2568.7 N;
    # the rear wheels gain half of that transfer each (cos 120° = −1/2).
    assert loads[0] == pytest.approx(1199.0 * (G / 3.0 - 2.0 * 0.217 / math.sqrt(3.0) * 4.5),
                                     rel=1e-12)
    assert loads[0] == pytest.approx(2568.7, abs=0.5)
    assert loads[1] == pytest.approx(loads[2], rel=1e-12)


def test_emc_reaches_the_friction_limit_at_the_front_wheel_at_4_5_mps2(geometry) -> None:
    config = MotionControlConfig(distribution='emc')
    ax, ay = _polar(4.5, 0.0)
    forces = distribute_forces(geometry, config, ax, ay, np.zeros(1))
    # §8.5.2: "The front wheel reaches this limit at an acceleration of 4.5 m/s² for an
    # acceleration direction of 0°" with μ_lim = 0.7; h/ℓ = 0.217 is rounded to 3 digits,
    # so μ is met to 2e-4.
    assert forces.friction_utilisation[0, 0] == pytest.approx(0.7, abs=2e-4)
    assert forces.friction_utilisation[0, 1] < 0.7
    # At 4.5 m/s² no other direction is worse than 0° (the front wheel is the lightest).
    for direction in range(0, 360, 10):
        ax, ay = _polar(4.5, direction)
        other = distribute_forces(geometry, config, ax, ay, np.zeros(1))
        assert other.friction_utilisation.max() <= forces.friction_utilisation[0, 0] + 1e-12


@pytest.mark.parametrize('mode', MODES)
def test_the_wheel_forces_sum_to_m_a_and_their_moment_to_jz_yaw_accel(geometry,
                                                                       mode: str) -> None:
    rng = np.random.default_rng(3)
    ax, ay = rng.uniform(-6.0, 6.0, 50), rng.uniform(-6.0, 6.0, 50)
    yaw_acc = rng.uniform(-1.0, 1.0, 50)
    forces = distribute_forces(geometry, MotionControlConfig(distribution=mode), ax, ay, yaw_acc)
    # ΣF = m·a (load-transfer terms cancel over the three wheels); rounding only.
    np.testing.assert_allclose(forces.force_x_n.sum(axis=1), geometry.mass_kg * ax,
                               rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(forces.force_y_n.sum(axis=1), geometry.mass_kg * ay,
                               rtol=1e-12, atol=1e-9)
    positions = geometry.wheel_positions_m
    moment = (positions[:, 0] * forces.force_y_n - positions[:, 1] * forces.force_x_n).sum(axis=1)
    np.testing.assert_allclose(moment, geometry.yaw_inertia_kg_m2 * yaw_acc, rtol=1e-9,
                               atol=1e-9)


def test_the_yaw_share_is_equal_and_tangential(geometry) -> None:
    forces = distribute_forces(geometry, MotionControlConfig(), np.zeros(1), np.zeros(1),
                               np.array([2.0]))
    tangential = 900.0 * 2.0 / (3.0 * 1.85 / math.sqrt(3.0))  # M_z/(3·ℓ/√3)
    for wheel, theta in enumerate((0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)):
        assert forces.force_x_n[0, wheel] == pytest.approx(-tangential * math.sin(theta))
        assert forces.force_y_n[0, wheel] == pytest.approx(tangential * math.cos(theta))


def test_fmc_uses_the_same_friction_on_every_wheel(geometry) -> None:
    ax, ay = _polar(6.0, 200.0)
    forces = distribute_forces(geometry, MotionControlConfig(distribution='fmc'), ax, ay,
                               np.zeros(1))
    np.testing.assert_allclose(forces.friction_utilisation[0], 6.0 / G, rtol=1e-12)  # (8.44)


def test_dmc_equalises_the_friction_only_at_the_design_acceleration(geometry) -> None:
    config = MotionControlConfig(distribution='dmc')
    ax, ay = _polar(8.0, 30.0)
    at_design = distribute_forces(geometry, config, ax, ay, np.zeros(1))
    np.testing.assert_allclose(at_design.friction_utilisation[0], 8.0 / G, rtol=1e-12)
    ax, ay = _polar(4.0, 30.0)
    below = distribute_forces(geometry, config, ax, ay, np.zeros(1))
    assert np.ptp(below.friction_utilisation[0]) > 0.05
    # (8.56): the shares are those of the loads at a_Fix, whatever the magnitude.
    np.testing.assert_allclose(below.force_x_n / at_design.force_x_n, 0.5, rtol=1e-12)


@pytest.mark.parametrize('mode', ['efmc', 'edmc'])
def test_the_blended_modes_keep_every_wheel_at_or_below_mu_lim(geometry, mode: str) -> None:
    config = MotionControlConfig(distribution=mode)
    emc = MotionControlConfig(distribution='emc')
    directions = np.radians(np.arange(0.0, 360.0, 10.0))
    magnitudes = np.linspace(0.0, 6.8, 69)  # up to just below μ_lim·g = 6.87 m/s²
    mag, ang = np.meshgrid(magnitudes, directions)
    ax, ay = (mag * np.cos(ang)).ravel(), (mag * np.sin(ang)).ravel()
    forces = distribute_forces(geometry, config, ax, ay, np.zeros_like(ax))
    assert forces.friction_utilisation.max() <= 0.7 + 1e-12
    # Below the limit it is pure EMC (ideal support up to 4.5 m/s², §8.5.2).
    plain = distribute_forces(geometry, emc, ax, ay, np.zeros_like(ax))
    below = plain.friction_utilisation.max(axis=1) <= 0.7
    np.testing.assert_array_equal(forces.force_x_n[below], plain.force_x_n[below])
    assert np.all(forces.blend[below] == 0.0)
    assert np.all(forces.mode[below] == DISTRIBUTION_EMC)
    switching = (forces.blend > 0.0) & (forces.blend < 1.0)
    code = DISTRIBUTION_EFMC if mode == 'efmc' else DISTRIBUTION_EDMC
    assert switching.any() and np.all(forces.mode[switching] == code)


def test_efmc_equals_fmc_at_8_mps2(geometry) -> None:
    ax, ay = _polar(8.0, 0.0)
    blended = distribute_forces(geometry, MotionControlConfig(distribution='efmc'), ax, ay,
                                np.zeros(1))
    fmc = distribute_forces(geometry, MotionControlConfig(distribution='fmc'), ax, ay,
                            np.zeros(1))
    np.testing.assert_allclose(blended.force_x_n, fmc.force_x_n, rtol=1e-12)
    assert blended.mode[0, 0] == DISTRIBUTION_FMC


def test_the_efmc_switch_is_continuous_so_it_cannot_chatter(geometry) -> None:
    magnitudes = np.linspace(4.0, 7.5, 3501)  # steps of 1 mm/s²
    forces = distribute_forces(geometry, MotionControlConfig(distribution='efmc'), magnitudes,
                               np.zeros_like(magnitudes), np.zeros_like(magnitudes))
    # A 1 mm/s² change of the demand moves no wheel force by more than a few N (m·Δa = 1.2 N
    # overall; the blend slope adds a bounded factor), whereas a hard switch at 4.5 m/s²
    # would jump the front force by m·a/3·(1 − 0.459/0.7) ≈ 620 N.
    assert np.abs(np.diff(forces.force_x_n, axis=0)).max() < 5.0


@pytest.mark.parametrize('rolling_sign', [1.0, -1.0])
def test_the_slip_angle_solves_eq_2_7(rolling_sign: float) -> None:
    rng = np.random.default_rng(4)
    for force, beta in zip(rng.uniform(0.0, 4000.0, 200), rng.uniform(-math.pi, math.pi, 200),
                           strict=True):
        alpha, iterations = solve_slip_angle(force, beta, 17000.0, rolling_sign=rolling_sign,
                                             tolerance_n=1e-6)
        residual = force * math.sin(beta - alpha) - rolling_sign * 17000.0 * alpha
        assert abs(residual) <= 1e-6          # the requested tolerance of eq. 2.7
        assert abs(alpha) <= force / 17000.0  # inside the bracket that holds the root
        assert iterations <= 8                # Newton converges quadratically here


def test_the_slip_solver_falls_back_to_bisection_for_a_soft_tyre() -> None:
    # c_α < |F|: Δ(α) is not monotonic and plain Newton may leave the bracket.
    alpha, _ = solve_slip_angle(3000.0, 2.5, 500.0, tolerance_n=1e-6, max_iterations=200)
    assert abs(3000.0 * math.sin(2.5 - alpha) - 500.0 * alpha) <= 1e-6


def test_the_slip_solver_rejects_non_physical_input() -> None:
    with pytest.raises(MotionControlError, match=r'force_n must be >= 0 N and '
                                                  r'cornering_stiffness > 0 N/rad, got -1.0 N'):
        solve_slip_angle(-1.0, 0.1, 17000.0)
    assert solve_slip_angle(0.0, 0.3, 17000.0) == (0.0, 0)


def test_the_kinematic_steering_angle_points_along_the_wheel_velocity(geometry) -> None:
    n = 200
    config = MotionControlConfig(slip_correction=False)
    commands = motion_control(geometry, config, np.zeros(n), np.zeros(n), np.zeros(n), 0.01,
                              velocity_x_mps=np.full(n, 1.0), velocity_y_mps=np.full(n, 0.5),
                              yaw_rate_radps=np.full(n, 0.3))
    positions = geometry.wheel_positions_m
    expected = np.arctan2(0.5 + 0.3 * positions[:, 0], 1.0 - 0.3 * positions[:, 1])
    # Wheel speeds ≥ 0.9 m/s ≫ u_0 = 5 mm/s: each step closes all but (u_0/s)² < 4e-5 of the
    # remaining turn, so the angle is exact after the rate-limited run-in.
    np.testing.assert_allclose(commands.steering_angle_rad[-1], expected, atol=1e-12)


def test_the_slip_angle_is_added_to_the_kinematic_angle(geometry) -> None:
    n = 300
    # Constant lateral acceleration 1 m/s² at 2 m/s forward: a lateral tyre force per wheel.
    commands = motion_control(geometry, MotionControlConfig(), np.zeros(n), np.ones(n),
                              np.zeros(n), 0.01, velocity_x_mps=np.full(n, 2.0),
                              velocity_y_mps=np.zeros(n), yaw_rate_radps=np.zeros(n))
    force = np.hypot(commands.force_x_n[-1], commands.force_y_n[-1])
    alpha = commands.slip_angle_rad[-1]
    # δ = δ_kin + α with δ_kin = 0; eq. 2.7 with ξ = 90°: |F| sin(90° − α) = c_α α. At
    # s = 2 m/s the slip fade w = s⁴/(s⁴ + v_0⁴) keeps all but 6.25e-6 of α, and the hold
    # weight lets (u_0/s)² = 6.25e-6 of the remaining turn stand per step: errors far below
    # 1e-5 rad in δ and 0.01 N in eq. 2.7.
    np.testing.assert_allclose(commands.steering_angle_rad[-1], alpha, atol=1.1e-5)
    np.testing.assert_allclose(force * np.cos(alpha), 17000.0 * alpha, atol=0.01)
    assert alpha[0] == pytest.approx(0.0235, abs=1e-4)  # ≈ |F|/c_α = 400 N / 17 kN/rad


def test_the_drive_torque_is_the_longitudinal_force_times_the_rolling_radius(geometry) -> None:
    n = 100
    commands = motion_control(geometry, MotionControlConfig(distribution='fmc'),
                              np.full(n, 2.0), np.zeros(n), np.zeros(n), 0.01,
                              velocity_x_mps=np.full(n, 1.0), velocity_y_mps=np.zeros(n),
                              yaw_rate_radps=np.zeros(n))
    np.testing.assert_allclose(commands.steering_angle_rad, 0.0, atol=1e-15)
    np.testing.assert_allclose(commands.drive_torque_nm, commands.force_x_n * 0.15, rtol=1e-12)
    # FMC at 2 m/s² forward: F_1 = F_z1·a/g (8.44).
    load = wheel_loads(geometry, np.array([2.0]), np.array([0.0]))[0, 0]
    assert commands.force_x_n[0, 0] == pytest.approx(load * 2.0 / G, rel=1e-12)


def _reversal(geometry, lateral_mps: float) -> WheelCommands:
    n, dt = 400, 0.01
    time = np.arange(n) * dt
    return motion_control(geometry, MotionControlConfig(), np.full(n, -0.5), np.zeros(n),
                          np.zeros(n), dt, velocity_x_mps=1.0 - 0.5 * time,
                          velocity_y_mps=np.full(n, lateral_mps),
                          yaw_rate_radps=np.zeros(n))


def test_a_radial_washout_reversal_reverses_the_wheel_without_steering(geometry) -> None:
    commands = _reversal(geometry, 0.0)
    # §8.8.4.2: exactly radial motion through zero: the wheel rolls back, no steering.
    np.testing.assert_allclose(commands.steering_angle_rad, 0.0, atol=1e-12)
    # The braking force stays along −x: torque continuous and of constant sign.
    assert np.all(commands.drive_torque_nm < 0.0)


@pytest.mark.parametrize('lateral_mps', [0.01, 0.05, 0.2])
def test_a_non_radial_reversal_keeps_the_steering_continuous_and_rate_limited(
        geometry, lateral_mps: float) -> None:
    commands = _reversal(geometry, lateral_mps)
    limit = MotionControlConfig().steering_rate_limit_radps
    angle = np.unwrap(commands.steering_angle_rad, axis=0)
    # Never faster than the rate limit (exact clipping; 1e-9 rad/s for rounding).
    assert np.abs(commands.steering_rate_radps).max() <= limit + 1e-9
    assert np.abs(np.diff(angle, axis=0)).max() <= limit * 0.01 + 1e-12
    # The wheel follows its velocity line (modulo π): once the platform moves back at
    # ≈ 1 m/s (far off the singular point) the steering is back on the line, rolling backwards.
    # (An earlier law steered towards the force direction near standstill instead, keeping
    # the excursion of this unplanned sweep below 25°; with the tyre plant in the loop that
    # made the wrong support forces worse, max TVV 1.41 against 0.27 m/s² over 180 s of the
    # flat-floor course, docs/motion.md §3.4. The sweep itself is now planned away upstream by
    # the cueing's direction-rate limit, tests/control/test_singular_wheel_states.py.)
    final_line = math.atan2(lateral_mps, 1.0 - 0.5 * 3.99)   # velocity of the last sample
    kinematic = commands.steering_angle_rad[-1] - commands.slip_angle_rad[-1]
    error = (kinematic - final_line + 0.5 * math.pi) % math.pi - 0.5 * math.pi
    np.testing.assert_allclose(error, 0.0, atol=1e-6)


def test_the_steering_holds_at_standstill_without_a_demand(geometry) -> None:
    controller = MotionControl(geometry, MotionControlConfig(), initial_steering_rad=(0.3, -1.0,
                                                                                     2.0))
    for _ in range(50):
        commands = controller.step(0.0, 0.0, 0.0, 0.01, velocity=(0.0, 0.0, 0.0))
    np.testing.assert_array_equal(commands.steering_angle_rad, [0.3, -1.0, 2.0])
    np.testing.assert_array_equal(commands.steering_rate_radps, 0.0)


def test_at_standstill_the_wheels_hold_their_angle_under_a_demand(geometry) -> None:
    controller = MotionControl(geometry, MotionControlConfig(distribution='emc'),
                               initial_steering_rad=(0.3, -1.0, 2.0))
    for _ in range(100):
        commands = controller.step(0.0, 1.0, 0.0, 0.01, velocity=(0.0, 0.0, 0.0))
    # A wheel at rest has no kinematic direction: it holds its angle and pushes along it (the
    # cueing plans the start along the wheels' lines; turning towards the force at standstill
    # was measured worse, see the reversal test above). The torque carries the force share
    # along the heading: F·cos(ξ − δ) · r with ξ = 90°.
    np.testing.assert_array_equal(commands.steering_angle_rad, [0.3, -1.0, 2.0])
    np.testing.assert_allclose(commands.drive_torque_nm,
                               1199.0 / 3.0 * np.cos(math.pi / 2.0 - np.array([0.3, -1.0, 2.0]))
                               * 0.15, rtol=1e-12)


def test_streaming_and_whole_record_motion_control_agree(geometry) -> None:
    rng = np.random.default_rng(9)
    n = 500
    ax = np.cumsum(rng.normal(0.0, 0.05, n))
    ay = np.cumsum(rng.normal(0.0, 0.05, n))
    yaw_acc = np.cumsum(rng.normal(0.0, 0.01, n))
    config = MotionControlConfig(distribution='efmc')
    record = motion_control(geometry, config, ax, ay, yaw_acc, 0.01)
    controller = MotionControl(geometry, config)
    steps = [controller.step(a, b, c, 0.01) for a, b, c in zip(ax, ay, yaw_acc, strict=True)]
    for field in WheelCommands._fields:
        streamed = np.array([getattr(step, field) for step in steps])
        np.testing.assert_allclose(streamed, getattr(record, field), rtol=0.0, atol=1e-9,
                                   err_msg=field)


def test_the_geometry_is_built_from_the_vehicle_parameters() -> None:
    params = SimpleNamespace(mass_total_kg=1199.0, inertia_hbp_z_kg_m2=850.0,
                             inertia_htp_z_kg_m2=50.0, wheel_distance_m=1.85,
                             cg_height_total_m=0.4013, static_wheel_load_n=3000.0)
    platform = PlatformConfig(tyre='solid', wheel_radius_m=0.2, cornering_stiffness_per_load=4.0)
    geometry = geometry_from_vehicle_params(params, platform)
    # c_α = (C_α/F_z) · static wheel load: 4/rad · 3000 N.
    assert geometry == MotionControlGeometry(mass_kg=1199.0, yaw_inertia_kg_m2=900.0,
                                             wheel_distance_m=1.85, cg_height_m=0.4013,
                                             rolling_radius_m=0.2,
                                             cornering_stiffness_n_per_rad=12000.0)
    # Wheel 1 front at ℓ/√3, wheels 2/3 rear-left/right at (−ℓ/(2√3), ±ℓ/2) (digest layout).
    np.testing.assert_allclose(geometry.wheel_positions_m,
                               [[1.85 / math.sqrt(3.0), 0.0],
                                [-1.85 / (2.0 * math.sqrt(3.0)), 0.925],
                                [-1.85 / (2.0 * math.sqrt(3.0)), -0.925]], atol=1e-12)


def test_bad_motion_control_input_is_rejected(geometry) -> None:
    config = MotionControlConfig()
    with pytest.raises(MotionControlError, match=r'dt_s must be a positive finite time step'):
        MotionControl(geometry, config).step(0.0, 0.0, 0.0, float('nan'))
    with pytest.raises(MotionControlError, match=r'accel_y_mps2 must be a 1-D array of 3'):
        motion_control(geometry, config, np.zeros(3), np.zeros(2), np.zeros(3), 0.01)
    with pytest.raises(MotionControlError, match='must be given together'):
        motion_control(geometry, config, np.zeros(3), np.zeros(3), np.zeros(3), 0.01,
                       velocity_x_mps=np.zeros(3))
    with pytest.raises(MotionControlError, match='yaw_accel_radps2 must be finite'):
        motion_control(geometry, config, np.zeros(3), np.zeros(3), np.array([0, np.inf, 0]),
                       0.01)


@pytest.mark.parametrize(('mapping', 'match'), [
    ({'distribution': 'xmc'}, r'motion_control\.distribution: must be one of fmc, emc'),
    ({'friction_limit': 0.0}, r'motion_control\.friction_limit: must be > 0.0'),
    ({'steering_rate_limit_radps': -1.0}, r'steering_rate_limit_radps: must be > 0.0 rad/s'),
    ({'mu_lim': 0.7}, r'motion_control\.mu_lim: unknown key'),
])
def test_an_invalid_motion_control_section_is_rejected(mapping: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        from_mapping(MotionControlConfig, mapping, where='motion_control')


def test_the_shipped_morpheus_parameters_put_the_emc_limit_at_4_5_mps2() -> None:
    from wmds_sim.core.params import load_vehicle_parameters

    geometry = geometry_for_plant(PlantConfig(), load_vehicle_parameters('morpheus'))
    forces = distribute_forces(geometry, MotionControlConfig(distribution='emc'),
                               np.array([4.5]), np.array([0.0]), np.zeros(1))
    # morpheus.yaml sets h_tot/ℓ = 0.21692 for exactly this criterion (eq. 8.55, §8.5.2).
    assert forces.friction_utilisation[0, 0] == pytest.approx(0.7, abs=1e-4)
