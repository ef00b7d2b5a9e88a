"""Issue 17 items 2 and 3: tyre-consistent motion control, singular wheel states (§8.8.4.2).

* The motion control takes rolling radius and cornering stiffness from the plant's platform
  section (one source for the node and the engine).
* The cueing's direction-rate limit plans the platform motion so that no wheel has to be
  steered faster than it can follow: a washout reversal off the radial line, which with the
  plain washout sweeps the wheels through their standstill at the steering-rate limit, becomes
  a reversal through zero velocity along the wheel's line; the platform stays in its area.
* :class:`SingularStates` counts the episodes (steering-rate limit, reversal under force).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from wmds_bringup.engine import _motion_geometry
from wmds_bringup.system_config import load_system_config
from wmds_control.core.motion_control import (
    MotionControlConfig,
    SingularStates,
    geometry_for_plant,
    motion_control,
    singular_states,
)
from wmds_control.core.motion_cueing import (
    MotionCueing,
    MotionCueingConfig,
    PlatformState,
    VehicleSample,
    motion_cueing,
)
from wmds_sim.core.params import load_vehicle_parameters
from wmds_sim.core.plant import PlantConfig, platform_config_for
from wmds_sim.core.vertical_config import VerticalModelConfig
from wmds_sim.core.platform import Platform, PlatformConfig, wheel_positions

VEHICLE = load_vehicle_parameters('morpheus')
DT = 0.01


def _plant(platform: PlatformConfig) -> PlantConfig:
    return PlantConfig(vertical=VerticalModelConfig(tyre=platform.tyre), platform=platform)


# ----------------------------------------------------------------------------------------------
# Item 3: the tyre of the motion control is the plant's tyre
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize('tyre', ['pneumatic', 'solid'])
def test_the_geometry_has_the_plants_rolling_radius_and_cornering_stiffness(tyre: str) -> None:
    plant = _plant(PlatformConfig(tyre=tyre))
    geometry = geometry_for_plant(plant, VEHICLE)
    platform = Platform(platform_config_for(plant, VEHICLE), 0.001, mass_kg=VEHICLE.mass_total_kg,
                        yaw_inertia_kg_m2=900.0, wheel_distance_m=VEHICLE.wheel_distance_m)
    # The plant's own linear cornering stiffness: the slope of its brush model at the static
    # load for a slip angle of 1 mrad (the brush factor departs from 1 by O(q) ≈ 1e-2 there, so
    # the slope is compared with a 2 % tolerance; the presets differ by a factor 3.7).
    tan_alpha = 1e-3
    lateral = platform._brush(VEHICLE.static_wheel_load_n, 0.0, tan_alpha)[1]
    assert geometry.cornering_stiffness_n_per_rad == pytest.approx(-lateral / tan_alpha,
                                                                   rel=0.02)
    # Exactly the preset per-load stiffness times m_tot·g/3, and the radius the plant rolls on.
    per_load = {'pneumatic': 16.0, 'solid': 4.34}[tyre]
    assert geometry.cornering_stiffness_n_per_rad == pytest.approx(
        per_load * VEHICLE.mass_total_kg * 9.81 / 3.0, rel=1e-12)
    assert geometry.rolling_radius_m == platform.radius_m
    # Pneumatic ≈ 62.7 kN/rad, solid ≈ 17.0 kN/rad (issue 17 item 3).
    expected_kn = {'pneumatic': 62.73, 'solid': 17.02}[tyre]
    assert geometry.cornering_stiffness_n_per_rad / 1000.0 == pytest.approx(expected_kn, abs=0.01)


def test_a_configured_cornering_stiffness_reaches_the_motion_control() -> None:
    plant = _plant(PlatformConfig(tyre='pneumatic', cornering_stiffness_per_load=10.0))
    assert geometry_for_plant(plant, VEHICLE).cornering_stiffness_n_per_rad == pytest.approx(
        10.0 * VEHICLE.static_wheel_load_n, rel=1e-12)


@pytest.mark.parametrize('name', ['default', 'suspension_solid_clc'])
def test_the_engine_and_the_node_build_the_same_geometry(name: str) -> None:
    config = load_system_config(name)
    # The node calls geometry_for_plant(plant section, vehicle parameters) (its only source).
    assert _motion_geometry(config) == geometry_for_plant(config['plant'], config['vehicle'])
    tyre = config['plant'].platform.tyre
    radius = {'pneumatic': VEHICLE.pneumatic_tyre.unloaded_radius_m,
              'solid': VEHICLE.solid_tyre.radius_m}[tyre]
    assert _motion_geometry(config).rolling_radius_m == radius


# ----------------------------------------------------------------------------------------------
# Item 2: the trajectory method
# ----------------------------------------------------------------------------------------------

#: Wheel contact points of the shipped vehicle (platform frame).
WHEELS = wheel_positions(VEHICLE.wheel_distance_m)
#: The tested setting of the direction-rate limit (off by default, docs/motion.md §2.6).
LIMIT_RADPS = 2.0
PLANT = _plant(PlatformConfig(tyre='pneumatic'))


def _oblique_stop(count: int = 2000) -> dict[str, np.ndarray]:
    """A vehicle that accelerates forward (3 m/s², 1 s) with a short sideways push, then cruises.

    The high-pass and the washout bring the platform back to the centre; the forward and the
    sideways parts reverse at different times, so the platform velocity reverses *off* the
    radial line: the situation of §8.8.4.2.
    """
    t = np.arange(count) * DT
    accel_x = np.where(t < 1.0, 3.0, 0.0)
    accel_y = np.where((t > 0.5) & (t < 1.0), 1.0, 0.0)
    return {'accel_x_mps2': accel_x, 'accel_y_mps2': accel_y,
            'yaw_rate_radps': np.zeros(count), 'yaw_accel_radps2': np.zeros(count)}


def _run(config: MotionCueingConfig, demand: dict[str, np.ndarray]) -> tuple:
    record = motion_cueing(config, **demand, dt_s=DT, wheel_positions_m=WHEELS)
    control_config = MotionControlConfig()
    wheels = motion_control(geometry_for_plant(PLANT, VEHICLE), control_config,
                            record.accel_x_mps2, record.accel_y_mps2, record.yaw_accel_radps2,
                            DT, velocity_x_mps=record.velocity_x_mps,
                            velocity_y_mps=record.velocity_y_mps,
                            yaw_rate_radps=record.yaw_rate_radps)
    radius = geometry_for_plant(PLANT, VEHICLE).rolling_radius_m
    counts = singular_states(control_config, wheels.steering_rate_radps, wheels.rolling_speed_mps,
                             wheels.drive_torque_nm / radius, DT)
    return record, wheels, counts


def test_the_direction_rate_limit_is_off_by_default() -> None:
    # Off until its closed-loop divergence over the 48-min course is understood (§2.6).
    assert MotionCueingConfig().direction_rate_limit_radps == 0.0


def test_the_plain_washout_reverses_the_platform_off_the_radial_line() -> None:
    """The scripted manoeuvre does produce the singular situation with the limit switched off."""
    plain = MotionCueingConfig(direction_rate_limit_radps=0.0)
    record, wheels, counts = _run(plain, _oblique_stop())
    speed = record.speed_mps
    # The platform moves off at > 0.3 m/s and comes back to (near) standstill: a reversal ...
    fastest = int(np.argmax(speed))
    assert speed[fastest] > 0.3 and speed[fastest:].min() < 0.05
    # ... with the wheels swept at the steering-rate limit.
    assert counts['rate_limit_episodes'] >= 1
    assert counts['rate_limited_steps'] >= 10


def test_the_direction_rate_limit_removes_the_reversal_episodes_and_keeps_the_area() -> None:
    config = MotionCueingConfig(direction_rate_limit_radps=LIMIT_RADPS)
    record, wheels, counts = _run(config, _oblique_stop())
    assert counts['rate_limit_episodes'] == 0
    # The wheels do reverse under the washout's force — along their lines, without steering.
    assert counts['reversals_under_force'] >= 3
    limit = MotionControlConfig().steering_rate_limit_radps
    # Every wheel is steered below the 3 rad/s limit (the plan allows 2 rad/s; the slip angle
    # and the one-step lag of the discrete steering add a little: 2.41 rad/s measured).
    assert np.abs(wheels.steering_rate_radps).max() < 0.9 * limit
    # The platform still comes back (washout) and stays far inside its area.
    radius = np.hypot(record.position_x_m, record.position_y_m)
    assert radius.max() < config.area_radius_m - config.area_margin_m
    assert radius[-1] < 0.5 * radius.max()
    # The limit acted (otherwise the test would not test it).
    assert np.any(record.direction_governed)


def test_every_wheel_turns_no_faster_than_the_direction_rate_limit() -> None:
    """From a slow oblique motion, a sideways demand: the turn rate asked of each wheel is capped.

    Wheel velocity v_i = v + ψ̇ × r_i, its turn rate (v_i × v̇_i)/|v_i|² − ψ̇ with
    v̇_i = a + ψ̈ × r_i − ψ̇² r_i (yaw 0 here, so the floor and platform frames coincide).
    """
    config = MotionCueingConfig(scaling=1.0, direction_rate_limit_radps=LIMIT_RADPS)
    cueing = MotionCueing(config, wheel_positions_m=WHEELS)
    yaw_rate = 0.2
    state = PlatformState(position_x_m=0.0, position_y_m=0.0, yaw_rad=0.0, velocity_x_mps=0.08,
                          velocity_y_mps=0.02)
    cue = cueing.step(VehicleSample(0.0, 3.0, yaw_rate, 0.0), DT, platform=state)
    assert cue.direction_governed
    vx, vy = state.velocity_x_mps, state.velocity_y_mps
    for px, py in WHEELS.tolist():
        wx, wy = vx - yaw_rate * py, vy + yaw_rate * px
        dx = cue.accel_x_mps2 - yaw_rate * yaw_rate * px
        dy = cue.accel_y_mps2 - yaw_rate * yaw_rate * py
        turn = (wx * dy - wy * dx) / (wx * wx + wy * wy) - yaw_rate
        # 1e-9 rad/s for rounding; the band is exact at its edge.
        assert abs(turn) <= config.direction_rate_limit_radps + 1e-9
    # The sideways demand was trimmed, not reversed: the cue keeps its sign.
    assert 0.0 < cue.accel_y_mps2 < 3.0


def test_a_reversal_along_the_line_is_not_touched() -> None:
    """Braking exactly along v (a radial washout reversal) needs no steering: no cut at all."""
    cueing = MotionCueing(MotionCueingConfig(direction_rate_limit_radps=LIMIT_RADPS),
                          wheel_positions_m=WHEELS)
    state = PlatformState(0.0, 0.0, 0.0, velocity_x_mps=0.05, velocity_y_mps=0.0)
    cue = cueing.step(VehicleSample(-2.0, 0.0, 0.0, 0.0), DT, platform=state)
    assert not cue.direction_governed
    assert cue.accel_y_mps2 == 0.0


def test_streaming_and_whole_record_agree_with_the_wheels() -> None:
    demand = _oblique_stop(800)
    rng = np.random.default_rng(3)
    demand['yaw_rate_radps'] = np.cumsum(rng.normal(0.0, 0.01, 800))
    demand['yaw_accel_radps2'] = np.gradient(demand['yaw_rate_radps'], DT)
    config = MotionCueingConfig(direction_rate_limit_radps=LIMIT_RADPS)
    record = motion_cueing(config, **demand, dt_s=DT, wheel_positions_m=WHEELS)
    cueing = MotionCueing(config, wheel_positions_m=WHEELS)
    for k in range(800):
        cue = cueing.step(VehicleSample(demand['accel_x_mps2'][k], demand['accel_y_mps2'][k],
                                        demand['yaw_rate_radps'][k],
                                        demand['yaw_accel_radps2'][k]), DT)
        # Bitwise: the record runs the same plain-float kernel in the same order.
        assert cue.accel_x_mps2 == record.accel_x_mps2[k]
        assert cue.accel_y_mps2 == record.accel_y_mps2[k]
        assert cue.direction_governed == record.direction_governed[k]
    assert record.direction_governed.any()


def test_the_default_course_keeps_the_area_and_few_singular_states() -> None:
    """Ten minutes of the urban course (ideal platform): the platform stays in its area and the
    rate-limit episodes drop to a fifth of the plain washout's or less (measured 6 vs 52 with
    the 1 s episode gap; 48 min: 22 vs 245, docs/motion.md §2.6)."""
    config = load_system_config('default', overrides={'scenario': {'duration_s': 600.0}})
    from wmds_control.core.scenario import urban_scenario

    scenario = urban_scenario(config['scenario'], seed=0)
    demand = {'accel_x_mps2': scenario.accel_x_mps2, 'accel_y_mps2': scenario.accel_y_mps2,
              'yaw_rate_radps': scenario.yaw_rate_radps,
              'yaw_accel_radps2': scenario.yaw_accel_radps2}
    cueing_config = dataclasses.replace(config['motion_cueing'],
                                        direction_rate_limit_radps=LIMIT_RADPS)
    record, _, counts = _run(cueing_config, demand)
    _, _, plain = _run(dataclasses.replace(cueing_config, direction_rate_limit_radps=0.0), demand)
    radius = np.hypot(record.position_x_m, record.position_y_m)
    assert radius.max() < cueing_config.area_radius_m - cueing_config.area_margin_m
    assert counts['rate_limit_episodes'] * 5 <= plain['rate_limit_episodes']


# ----------------------------------------------------------------------------------------------
# The counter
# ----------------------------------------------------------------------------------------------


def test_the_counter_merges_close_steps_into_one_episode_and_counts_reversals() -> None:
    config = MotionControlConfig()
    limit = config.steering_rate_limit_radps
    counter = SingularStates(config)
    rates = np.zeros((400, 3))
    rates[10:15, 1] = limit           # one episode ...
    rates[60:62, 2] = -limit          # ... the same one (0.45 s later < 1 s gap)
    rates[300, 0] = limit             # a second one (2.4 s later)
    speeds = np.full((400, 3), 0.2)
    speeds[200:, 0] = -0.2            # wheel 0 reverses at 2 s under 500 N ...
    speeds[250:, 1] = -0.2            # ... wheel 1 under 50 N (negligible)
    forces = np.full((400, 3), 500.0)
    forces[250, 1] = 50.0
    for k in range(400):
        counter.update(rates[k], speeds[k], forces[k], DT)
    counts = counter.counts()
    assert counts['rate_limit_episodes'] == 2
    assert counts['rate_limited_steps'] == 8
    assert counts['rate_limited_time_s'] == pytest.approx(0.08, abs=1e-12)
    assert counts['reversals_under_force'] == 1
    assert counts == singular_states(config, rates, speeds, forces, DT)
    assert math.isclose(counter.time_s, 4.0)
