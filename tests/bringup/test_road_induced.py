"""The road-induced part of a run: the sweep's linear loop on the run's own contact points."""

from __future__ import annotations

import math

import numpy as np
import pytest
from wmds_bringup.engine import EngineError, run_offline
from wmds_bringup.road_induced import road_induced, road_under_wheels
from wmds_bringup.road_response import road_response
from wmds_bringup.system_config import load_system_config
from wmds_eval.core.analysis import Series
from wmds_sim.core.platform import wheel_positions

FLAT = {'road': {'roughness_cm3': 1e-6, 'iso8608_class': None}}
"""The stochastic surface at 10⁻⁶ cm³: its road-induced TVV is 10⁻³ of class A's (√Φ)."""


def _straight_contacts(config, speed_mps: float, duration_s: float):
    """Contact points of the platform driving along x at constant speed, on a 100 Hz grid."""
    stamps = np.arange(round(duration_s * 100) + 1, dtype=np.int64) * 10_000_000
    positions = wheel_positions(config['vehicle'].wheel_distance_m)
    x = speed_mps * stamps * 1e-9
    contact = np.empty((stamps.size, 3, 2))
    contact[:, :, 0] = x[:, None] + positions[None, :, 0]
    contact[:, :, 1] = positions[None, :, 1]
    return stamps, contact


def test_the_road_under_the_wheels_is_the_surface_at_the_interpolated_contact_points():
    # A sine floor along x: heights A sin(2πx/λ), rates A (2π/λ) v cos(2πx/λ). For a path
    # linear in time the cubic spline is exact, so only round-off separates the two.
    amplitude, wavelength, speed = 0.002, 0.7, 1.3
    config = load_system_config('default', overrides={'road': {
        'kind': 'sine', 'sine_amplitude_m': amplitude, 'sine_wavelength_m': wavelength,
        'iso8608_class': None}})
    stamps, contact = _straight_contacts(config, speed, 1.0)
    road = road_under_wheels(config, stamps, contact)
    t = np.arange(road.shape[0]) / config['plant'].rate_hz
    x = speed * t[:, None] + wheel_positions(config['vehicle'].wheel_distance_m)[None, :, 0]
    phase = 2.0 * math.pi * x / wavelength
    np.testing.assert_allclose(road[:, :3], amplitude * np.sin(phase), atol=1e-12)
    rate = amplitude * 2.0 * math.pi / wavelength * speed * np.cos(phase)
    np.testing.assert_allclose(road[1:, 3:], rate[1:], atol=1e-10)
    assert np.all(road[0, 3:] == 0.0)          # the run starts at rest
    assert road.shape[0] == round(1.0 * config['plant'].rate_hz) + 1


def test_contact_points_that_are_not_a_run_record_are_refused():
    config = load_system_config('default')
    stamps, contact = _straight_contacts(config, 1.0, 0.1)
    with pytest.raises(EngineError, match='stamps must start at 0 ns'):
        road_under_wheels(config, stamps + 1, contact)
    contact[3, 1, 0] = math.nan
    with pytest.raises(EngineError, match='must be finite'):
        road_under_wheels(config, stamps, contact)


def test_the_road_induced_part_is_the_sweep_models_response_on_the_same_road():
    config = load_system_config('default')
    stamps, contact = _straight_contacts(config, 1.0, 2.0)
    wheels = Series('wheels/states', 'wmds_msgs/msg/WheelStates', stamps,
                    {'contact_point_m': np.concatenate([contact, np.zeros((stamps.size, 3, 1))],
                                                       axis=2)})
    part = road_induced(config, wheels)
    sweep_model = road_response(config, road=road_under_wheels(config, stamps, contact))
    # One function on the same input: identical to the bit.
    np.testing.assert_array_equal(part.response.total_vibration_value_mps2,
                                  sweep_model.total_vibration_value_mps2)
    zero = part.summary['shares']['0']
    # The loop is linear in the road: at the acceptable Φ the 0 % order statistic is the
    # threshold exactly (Φ_acc = Φ (thr/q)², q ∝ √Φ).
    scaled = math.sqrt(zero['acceptable_roughness_cm3'] / part.summary['roughness_cm3'])
    assert scaled * zero['order_statistic_mps2'] == pytest.approx(0.015, rel=1e-12)
    assert zero['floor_to_acceptable'] == pytest.approx(
        part.summary['roughness_cm3'] / zero['acceptable_roughness_cm3'], rel=1e-12)


@pytest.fixture(scope='module')
def flat_floor_run():
    return run_offline(load_system_config('default', overrides=FLAT), duration_s=3.0)


def test_on_a_flat_floor_the_whole_disturbance_is_rendering(flat_floor_run):
    summary = flat_floor_run.summary()
    road = summary['road_induced']
    assert road['max_tvv_mps2'] < 1e-4
    # What is left once the road part is removed is the measured disturbance: the TVVs agree
    # to the road part's share (≤ 1e-4 m/s² on ≥ 1e-3 m/s² of motion and noise).
    total = summary['superposition']['tvv']['max_total_vibration_value_mps2']
    rendering = summary['rendering']['tvv']['max_total_vibration_value_mps2']
    assert summary['rendering']['separated_from_road'] is True
    assert rendering == pytest.approx(total, abs=1e-4)
    names = {entry['quantity'] for entry in summary['criteria']}
    assert names >= {'road_induced', 'rendering', 'hexapod'}
    for entry in summary['criteria']:
        assert entry['source'] and entry['criterion']


def test_the_engine_record_reports_the_contact_points_the_plant_publishes(flat_floor_run):
    record = flat_floor_run.record
    config = load_system_config('default', overrides=FLAT)
    wheels = record.wheel_contact_series(config['vehicle'].wheel_distance_m)
    # wheels/states is published on the odometry grid (100 Hz) from t_0.
    np.testing.assert_array_equal(wheels.stamp_ns, record.odom_stamp_ns)
    positions = wheel_positions(config['vehicle'].wheel_distance_m)
    np.testing.assert_allclose(wheels.fields['contact_point_m'][0, :, :2], positions,
                               atol=1e-15)


_QUIET_IMU = {'accel_noise_density': 0.0, 'gyro_noise_density': 0.0, 'accel_bias_sigma': 0.0,
              'gyro_bias_sigma': 0.0}


@pytest.mark.slow
def test_sensor_noise_causes_no_transient_exceedance_on_a_flat_floor():
    # Hexapod off, flat floor, a 3 m/s² step at 30°: body roll and pitch from the support
    # forces are the only motion. The same run with noise-free IMUs is the truth.
    off = {'mode_heave': 'off', 'mode_roll': 'off', 'mode_pitch': 'off'}
    step = {'kind': 'step', 'step_magnitude_mps2': 3.0, 'step_direction_deg': 30.0,
            'step_start_s': 0.5, 'step_rise_s': 0.3, 'step_hold_s': 2.0, 'duration_s': 6.0}
    runs = {}
    for label, plant in (('shipped', {}), ('quiet', {'imu_subject': _QUIET_IMU,
                                                     'imu_base': _QUIET_IMU})):
        config = load_system_config('default', overrides={
            **FLAT, 'hexapod_controller': off, 'scenario': step, 'plant': plant})
        runs[label] = run_offline(config).summary()['rendering']
    floor = runs['shipped']['sources']['sensor_noise']['quantile_99']
    for key, truth in runs['quiet']['transient'].items():
        measured = runs['shipped']['transient'][key]
        # Where the motion carries the signal the noise moves its 99 % quantile by < 10 %;
        # where it does not (z here), by no more than the sensor's own floor, which the summary
        # reports beside it.
        assert abs(measured['quantile'] - truth['quantile']) <= max(0.1 * truth['quantile'],
                                                                    floor[key]), key
        # No situation comes from the noise.
        assert measured['situations'] == truth['situations'], key
    # The rotational accelerations carry motion here: within 10 % without the floor's help.
    for key in ('roll_accel_degps2', 'pitch_accel_degps2'):
        truth = runs['quiet']['transient'][key]['quantile']
        assert runs['shipped']['transient'][key]['quantile'] == pytest.approx(truth, rel=0.1)
