"""The offline engine: determinism, data-flow timing, per-step = vectorised, physics checks, CLI.

Runs are short (1–4 s of scenario) and shared between tests through module fixtures; the
whole file takes about 30 s on the shared machine.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest
import yaml
from wmds_bringup import cli_engine
from wmds_bringup.bench_engine import LINEAR_OVERRIDES
from wmds_bringup.engine import (
    EngineError,
    component_seed,
    run_offline,
    vectorised_path_blocker,
)
from wmds_bringup.system_config import load_system_config, system_config_path
from wmds_control.core.hexapod_controller import limits_for_plant
from wmds_eval.core.vibration import evaluate_record
from wmds_eval.core.weber import intended_specific_force

_QUIET_IMU = {'accel_noise_density': 0.0, 'gyro_noise_density': 0.0, 'accel_bias_sigma': 0.0,
              'gyro_bias_sigma': 0.0}
QUIET = {'imu_subject': _QUIET_IMU, 'imu_base': _QUIET_IMU}
"""IMUs without noise and bias: the subject signals are then the plant's motion alone."""


def _merge(base: dict, extra: dict) -> dict:
    merged = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def _config(name: str, **overrides: dict):
    return load_system_config(name, overrides=overrides or None)


def _linear(**extra: dict):
    """Tyre-sprung solid tyre linearised, passive hexapod, ideal tracking: vectorisable."""
    return load_system_config('tyre_sprung_solid_passive',
                              overrides=_merge(LINEAR_OVERRIDES, extra))


# -- shared runs ------------------------------------------------------------------------------


@pytest.fixture(scope='module')
def nonlinear_runs():
    """tyre_sprung_solid_clc (nonlinear tyre, CLC, brush-tyre platform): seed 1 twice, seed 2."""
    first = _config('tyre_sprung_solid_clc')
    other = load_system_config('tyre_sprung_solid_clc', overrides={'seed': 2})
    return (run_offline(first, duration_s=1.5), run_offline(first, duration_s=1.5),
            run_offline(other, duration_s=1.5))


@pytest.fixture(scope='module')
def linear_pair():
    """The linear configuration on both paths (3 s of the urban scenario)."""
    config = _linear()
    return (run_offline(config, duration_s=3.0, path='per_step'),
            run_offline(config, duration_s=3.0, path='vectorised'))


@pytest.fixture(scope='module')
def passive_and_heave_clc():
    """Per-step runs of tyre_sprung_solid with the hexapod passive and with heave CLC (4 s)."""
    passive = run_offline(_config('tyre_sprung_solid_passive'), duration_s=4.0)
    heave = run_offline(_config('tyre_sprung_solid_clc', hexapod_controller={
        'mode_heave': 'clc', 'mode_roll': 'off', 'mode_pitch': 'off'}), duration_s=4.0)
    return passive, heave


# -- determinism and seeds --------------------------------------------------------------------


@pytest.mark.slow
def test_the_same_configuration_and_seed_give_bit_identical_records(nonlinear_runs):
    first, again, _ = nonlinear_runs
    for field in ('subject_specific_force_mps2', 'subject_angular_rate_radps', 'hexapod_pose',
                  'setpoint', 'wheel_load_n', 'platform_pose', 'tilt',
                  'wheel_drive_torque_nm'):
        np.testing.assert_array_equal(getattr(first.record, field), getattr(again.record, field))
    np.testing.assert_array_equal(first.total_vibration_value_mps2,
                                  again.total_vibration_value_mps2)
    assert first.summary()['tvv'] == again.summary()['tvv']


def test_another_seed_gives_another_road_and_other_imu_noise(nonlinear_runs):
    first, _, other = nonlinear_runs
    assert other.seed == 2
    difference = np.abs(first.record.subject_specific_force_mps2
                        - other.record.subject_specific_force_mps2)
    # IMU noise alone is 6.3e-3 m/s^2 per sample (docs/hexapod-and-platform.md §3): different
    # streams differ by that order in almost every sample.
    assert np.median(difference[1:, 2]) > 1e-3


def test_every_seeded_component_gets_the_master_seed():
    assert component_seed(7, 'plant') == 7
    assert component_seed(7, 'scenario') == 7
    with pytest.raises(EngineError, match='component: expected one of plant, scenario'):
        component_seed(7, 'road')
    with pytest.raises(EngineError, match='master_seed: expected an integer >= 0'):
        component_seed(-1, 'plant')


# -- data flow --------------------------------------------------------------------------------


def test_the_stamps_follow_the_plant_imu_and_odometry_grids(nonlinear_runs):
    record = nonlinear_runs[0].record
    np.testing.assert_array_equal(record.plant_stamp_ns, np.arange(1501) * 1_000_000)
    np.testing.assert_array_equal(record.setpoint_stamp_ns, np.arange(1501) * 1_000_000)
    np.testing.assert_array_equal(record.odom_stamp_ns, np.arange(151) * 10_000_000)


@pytest.mark.slow
def test_the_plant_applies_the_setpoint_of_the_command_latency_before(linear_pair):
    per_step, _ = linear_pair
    record = per_step.record
    # The hexapod moves only once the first non-neutral set-point has passed the 5 ms transport
    # latency and the 15 ms actuator dead time: the set-point stamped t drives motion from
    # t + 20 ms on (sample-and-hold at 500 Hz may add up to 2 ms).
    first_command = int(np.flatnonzero(np.any(record.setpoint[:, 2:5] != 0.0, axis=1))[0])
    first_motion = int(np.flatnonzero(np.any(record.hexapod_pose[:, 2:5] != 0.0, axis=1))[0])
    assert 20 < first_motion - first_command <= 23


def test_the_cueing_tilt_reaches_the_controller_one_odometry_period_late(linear_pair):
    per_step, _ = linear_pair
    record = per_step.record
    # Passive: the set-point is the rate-limited tilt command of 10 ms before, so it cannot
    # move before the second odometry stamp carries a non-zero tilt.
    first_tilt = int(np.flatnonzero(np.any(record.tilt[:, :2] != 0.0, axis=1))[0])
    first_setpoint = int(np.flatnonzero(np.any(record.setpoint[:, 3:5] != 0.0, axis=1))[0])
    assert first_setpoint == (first_tilt + 1) * 10


# -- per-step = vectorised --------------------------------------------------------------------


def test_the_vectorised_path_is_taken_for_the_linear_passive_configuration(linear_pair):
    per_step, vectorised = linear_pair
    assert (per_step.path, vectorised.path, vectorised.fallback_reason) == (
        'per_step', 'vectorised', '')


def test_the_vectorised_path_agrees_with_the_per_step_path(linear_pair):
    per_step, vectorised = linear_pair
    a, b = per_step.record, vectorised.record
    # Identical on the 10 ms grid and in the controller: the same cores on the same inputs.
    np.testing.assert_array_equal(a.tilt, b.tilt)
    np.testing.assert_array_equal(a.setpoint, b.setpoint)
    # The ideal platform is the same arithmetic; the odometry yaw differs by round-off only
    # (the vectorised path builds the odometry quaternion with zero body roll/pitch).
    np.testing.assert_allclose(b.platform_pose, a.platform_pose, rtol=0.0, atol=1e-12)
    # Vertical model: modal whole-record recursion vs repeated steps agree to 1e-9 relative
    # (tests/sim/test_vertical.py), i.e. 1e-8 m/s^2 on a 10 m/s^2 specific force and 5e-6 N on
    # 4000 N; the hexapod's transfer-function realisation adds round-off of 1e-12 relative.
    np.testing.assert_allclose(b.subject_true_specific_force_mps2,
                               a.subject_true_specific_force_mps2, rtol=0.0, atol=1e-8)
    np.testing.assert_allclose(b.subject_specific_force_mps2, a.subject_specific_force_mps2,
                               rtol=0.0, atol=1e-8)   # same IMU streams: noise drawn equally
    np.testing.assert_allclose(b.subject_angular_rate_radps, a.subject_angular_rate_radps,
                               rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(b.hexapod_pose, a.hexapod_pose, rtol=0.0, atol=1e-10)
    np.testing.assert_allclose(b.wheel_load_n, a.wheel_load_n, rtol=0.0, atol=5e-6)
    # subject attitude (body + hexapod angles): the modal recursion's 1e-9 relative on body
    # angles of a few mrad is a few 1e-12 rad
    np.testing.assert_allclose(b.subject_attitude_rad, a.subject_attitude_rad, rtol=0.0,
                               atol=1e-10)
    # the cueing sees the odometry yaw of either path: round-off (1e-12 as the pose)
    np.testing.assert_allclose(b.reference_specific_force_mps2,
                               a.reference_specific_force_mps2, rtol=0.0, atol=1e-12)
    # TVV: the 1e-8 m/s^2 input differences, weighted (gain <= 1) and averaged over 1 s.
    np.testing.assert_allclose(vectorised.total_vibration_value_mps2,
                               per_step.total_vibration_value_mps2, rtol=0.0, atol=1e-8)
    # The road does excite it: the platform starts in the static equilibrium on the road
    # (no start transient) and rolls at <= 0.24 m/s in these 3 s, giving a z standard
    # deviation of 3.3e-3 m/s^2 (a flat floor: 2e-15).
    assert a.subject_true_specific_force_mps2[:, 2].std() > 1e-3


def test_the_weber_reference_is_the_specific_force_of_the_commanded_motion(linear_pair):
    # One definition: motion/reference_specific_force (the cueing's commanded specific force)
    # equals what the analysis rebuilds from motion/demanded_acceleration and motion/tilt,
    # R^T(tilt) (a_dem, g) (wmds_eval.core.weber.intended_specific_force).
    record = linear_pair[0].record
    rebuilt = intended_specific_force(record.demanded_acceleration[:, :2], record.tilt[:, 0],
                                      record.tilt[:, 1])
    # math vs numpy trigonometry: an ulp of 10 m/s^2
    np.testing.assert_allclose(record.reference_specific_force_mps2, rebuilt, rtol=0.0,
                               atol=1e-14)
    # ... and the tilt share of gravity is in it (3 s of the course: up to 0.55° of pitch,
    # g·sin(0.55°) = 0.09 m/s^2 beyond the demanded acceleration)
    share = record.reference_specific_force_mps2 - record.demanded_acceleration[:, :2]
    assert np.abs(share[:, 0]).max() > 0.05


def test_the_felt_cue_of_an_ideally_tracking_plant_on_a_flat_floor_is_imperceptible():
    # The default configuration (suspension, pneumatic tyres, CLC) with ideal horizontal tracking
    # on a flat floor: the subject feels the commanded cue apart from the command latencies
    # (10 ms acceleration, 20 ms hexapod dead time on the tilt) and the controller's tracking
    # errors. Over 9 s of the course the tilt coordination pitches the subject by ~10°; kappa
    # measured: p50 0.14, max 0.54 (against the scaled vehicle acceleration as the reference
    # the washout's deliberate cue error alone gave kappa of several).
    config = load_system_config('default', overrides={
        'road': {'kind': 'flat'}, 'plant': {'platform': {'ideal_tracking': True}}})
    result = run_offline(config, duration_s=9.0)
    online = result.summary()['weber_online']
    assert online['intended_cue_from'] == 'motion/reference_specific_force'
    assert online['kappa_quantiles']['0.5'] < 0.25
    assert online['kappa_quantiles']['1'] < 1.0
    # the tilt really reaches the subject (9.7° measured), so the tilt share is being compared
    assert np.abs(result.record.subject_attitude_rad[:, 1]).max() > math.radians(5.0)


def test_closed_loop_control_falls_back_to_the_per_step_path_and_says_why():
    result = run_offline(_linear(hexapod_controller={'mode_heave': 'clc'}), duration_s=0.1,
                         path='vectorised')
    assert result.path == 'per_step'
    assert 'heave clc' in result.fallback_reason


def test_a_nonlinear_vertical_model_is_not_vectorised():
    reason = vectorised_path_blocker(_config('tyre_sprung_solid_passive'))
    assert reason.startswith('plant.vertical.linear is false')


def test_a_hexapod_limit_sends_the_run_back_to_the_per_step_path():
    # A pitch rate limit of 1e-4 rad/s: the tilt coordination's pitch (nose up under a forward
    # acceleration step at 0.1 s) runs into it at once.
    slow_pitch = {'plant': {'hexapod': {
        'velocity_limit': [0.3, 0.3, 0.15, 0.4363, 1e-4, 0.4363]}},
        'scenario': {'kind': 'step', 'step_start_s': 0.1}}
    result = run_offline(_linear(**slow_pitch), duration_s=1.0, path='vectorised')
    assert result.path == 'per_step'
    assert 'velocity' in result.fallback_reason and 'limit would act' in result.fallback_reason
    assert any('velocity' in key for key in result.hexapod_saturation_steps)


# -- physics ----------------------------------------------------------------------------------


def test_tvv_grows_with_the_square_root_of_the_road_roughness():
    duration = 3.0
    runs = {}
    for label, road in (('flat', {'kind': 'flat'}),
                        ('16', {'iso8608_class': None, 'roughness_cm3': 16.0}),
                        ('64', {'iso8608_class': None, 'roughness_cm3': 64.0})):
        runs[label] = run_offline(_linear(plant=QUIET, road=road), duration_s=duration)
        assert runs[label].path == 'vectorised'

    def disturbance(label: str) -> tuple[np.ndarray, np.ndarray]:
        record = runs[label].record
        return record.subject_specific_force_mps2, record.subject_angular_rate_radps[:, :2]

    # The road part of the subject motion (run minus the flat-road run, which carries the
    # motion-cueing part) is linear in the road heights, and the heights scale with sqrt(Phi)
    # exactly (same seed, amplitudes sqrt(Phi dOmega)): x4 in Phi is x2 in every sample.
    flat_force, flat_rate = disturbance('flat')
    road = {label: (disturbance(label)[0] - flat_force, disturbance(label)[1] - flat_rate)
            for label in ('16', '64')}
    np.testing.assert_allclose(road['64'][0], 2.0 * road['16'][0], rtol=0.0, atol=1e-9)
    config = runs['16'].analysis.config
    tvv = {label: evaluate_record(*road[label], config).statistics.overall_total_mps2
           for label in road}
    assert tvv['64'] == pytest.approx(2.0 * tvv['16'], rel=1e-6)   # round-off of the filters
    # The whole TVV includes the cueing part b; for the weighted norm ||.|| of the overall
    # value, | ||2a + b|| - 2 ||a + b|| | <= ||b|| (triangle inequality), and b is small here.
    # The platform starts in the static equilibrium on the road, so the road part comes from
    # driving over it alone (<= 0.24 m/s in 3 s); with class A (16 cm^3) it is still the larger
    # part: flat 0.0063 m/s^2 against 0.017 m/s^2 overall.
    overall = {label: runs[label].summary()['tvv']['overall_mps2'] for label in runs}
    assert overall['flat'] < 0.5 * overall['16']
    assert abs(overall['64'] - 2.0 * overall['16']) <= overall['flat'] * (1.0 + 1e-9)


def test_a_vehicle_standing_on_a_flat_floor_feels_no_vibration():
    still = {'road': {'kind': 'flat'}, 'scenario': {'kind': 'constant', 'duration_s': 1.0},
             'plant': QUIET}
    passive = run_offline(_config('tyre_sprung_solid_passive', **still))
    assert passive.path == 'per_step'   # nonlinear tyre: the per-step path
    # Exact static equilibrium on a flat floor: only round-off is left.
    assert passive.summary()['tvv']['max_mps2'] < 1e-9
    clc = run_offline(_config('tyre_sprung_solid_clc', **still))
    # The controller's gravity is the plant's (one constant, wmds_sim.core.params): at rest its
    # heave loop sees no error and leaves the hexapod where it is. (With 9.80665 against the
    # plant's 9.81 it integrated the 0.00335 m/s^2 difference: ~1e-3 m/s^2 TVV.)
    assert clc.summary()['tvv']['max_mps2'] < 1e-9


@pytest.mark.slow
def test_heave_compensation_lowers_the_subject_vibration(passive_and_heave_clc):
    passive, heave = passive_and_heave_clc
    rms_passive = passive.summary()['tvv']['overall_rms']
    rms_heave = heave.summary()['tvv']['overall_rms']
    # Dissertation §7.6 / §8.8: CLC lowers the vertical subject acceleration markedly (the
    # design reaches about half on this short, low-speed start of the urban course).
    assert rms_heave['z'] < 0.7 * rms_passive['z']
    assert heave.summary()['tvv']['overall_mps2'] < passive.summary()['tvv']['overall_mps2']


@pytest.mark.slow
def test_full_clc_lowers_the_total_vibration_value_below_passive(passive_and_heave_clc):
    passive, _ = passive_and_heave_clc
    full = run_offline(_config('tyre_sprung_solid_clc'), duration_s=4.0)
    assert full.summary()['tvv']['overall_mps2'] < passive.summary()['tvv']['overall_mps2']


# -- results and errors -----------------------------------------------------------------------


def test_the_summary_reports_tvv_wheel_loads_hexapod_and_simulator_motion(linear_pair):
    summary = linear_pair[1].summary()
    json.dumps(summary)   # JSON-ready
    assert set(summary['tvv']['quantiles_mps2']) == {'0.5', '0.9', '0.99', '1'}
    assert 0.0 <= summary['tvv']['exceedance_share'] <= 1.0
    static = load_system_config('tyre_sprung_solid_passive')['vehicle'].static_wheel_load_n
    # Class A floor at walking speed: the loads vary around the static load by a few per cent.
    assert all(abs(mean - static) < 0.05 * static for mean in summary['wheel_loads_n']['mean'])
    requirements = summary['hexapod']['requirements']
    assert requirements['heave_velocity']['limit'] == pytest.approx(0.15)
    # The requirement check uses the limits the plant enforces (plant.hexapod), the same ones
    # as the controller: e.g. roll acceleration 100 deg/s^2, pitch 170 deg/s^2 (§8.8.3).
    plant = load_system_config('tyre_sprung_solid_passive')['plant']
    limits = limits_for_plant(plant)
    for index, dof in enumerate(('heave', 'roll', 'pitch')):
        scale = 1.0 if dof == 'heave' else np.degrees(1.0)   # angles are reported in degrees
        for level in ('stroke', 'velocity', 'acceleration'):
            assert requirements[f'{dof}_{level}']['limit'] == pytest.approx(
                getattr(limits, level)[index] * scale, rel=1e-12), (dof, level)
    assert requirements['roll_acceleration']['limit'] == pytest.approx(100.0)
    assert requirements['pitch_acceleration']['limit'] == pytest.approx(170.0)
    assert 0.0 < summary['simulator']['speed_mps']['max'] < 5.0
    assert summary['real_time_factor'] > 0.0


def test_the_controller_limits_are_the_plant_actuator_limits():
    limits = limits_for_plant(_config('default')['plant'])
    assert limits.velocity[0] == pytest.approx(0.15)   # heave 150 mm/s, §8.8.3
    assert limits.stroke == pytest.approx((0.15, np.radians(15.0), np.radians(17.7)))
    # A changed plant limit reaches the controller (one source of truth).
    plant = _config('default', plant={'hexapod': {
        'acceleration_limit': [7.0, 7.0, 5.0, 1.0, 2.0, 3.0]}})['plant']
    assert limits_for_plant(plant).acceleration == (5.0, 1.0, 2.0)


def test_the_tyre_analysis_uses_the_tyre_of_the_plant():
    config = _config('tyre_sprung_pneumatic_passive', plant=LINEAR_OVERRIDES.get('plant', {}))
    result = run_offline(config, duration_s=0.5, tyre_analysis=True)
    tyre = result.summary()['tyre']
    assert config['plant'].vertical.tyre == 'pneumatic'
    assert tyre['tyre'] == 'pneumatic'
    # The pneumatic tyre's friction (mu 1.04 at the static load) carries 8 m/s^2; the solid
    # tyre's 0.8 would not (docs/evaluation.md §4).
    assert not any(any(row) for row in tyre['saturated'])


def test_invalid_engine_arguments_are_rejected():
    config = _linear()
    with pytest.raises(EngineError, match='path: expected one of auto, per_step, vectorised'):
        run_offline(config, path='fast')
    with pytest.raises(EngineError, match='duration_s: expected a finite time > 0 s'):
        run_offline(config, duration_s=float('nan'))
    with pytest.raises(EngineError, match='config: expected a SystemConfig'):
        run_offline({'name': 'x'})
    slow_imu = {'imu_subject': {'rate_hz': 500.0}}
    with pytest.raises(EngineError, match='hexapod_controller.rate_hz: the controller steps once '
                                          'per subject-IMU sample'):
        run_offline(_linear(plant=slow_imu), duration_s=0.1)
    with pytest.raises(EngineError, match='plant.imu_subject.rate_hz: the controller publishes '
                                          'one hexapod/setpoint per subject-IMU sample'):
        run_offline(_linear(plant=slow_imu, hexapod_controller={'rate_hz': 500.0}),
                    duration_s=0.1)
    with pytest.raises(EngineError, match='preview mode needs road-preview heights'):
        run_offline(_linear(hexapod_controller={'mode_pitch': 'preview'}), duration_s=0.1)


# -- CLI --------------------------------------------------------------------------------------


def _cli(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    cli_engine.register(parser.add_subparsers())
    return parser.parse_args(argv)


def test_wmds_simulate_prints_the_summary_as_json(tmp_path, capsys):
    shipped = system_config_path('tyre_sprung_solid_passive')
    document = _merge(yaml.safe_load(shipped.read_text(encoding='utf-8')), LINEAR_OVERRIDES)
    path = tmp_path / 'linear.yaml'
    path.write_text(yaml.safe_dump(document), encoding='utf-8')
    args = _cli(['simulate', '--config', str(path), '--duration', '0.5', '--json'])
    assert args.func(args) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary['path'] == 'vectorised'
    assert summary['duration_s'] == pytest.approx(0.5)
    args = _cli(['simulate', '--config', str(path), '--duration', '0.2'])
    assert args.func(args) == 0
    text = capsys.readouterr().out
    assert 'TVV: max' in text and 'vectorised path' in text


def test_wmds_simulate_reports_errors(capsys):
    args = _cli(['simulate', '--config', 'no_such_configuration'])
    assert args.func(args) == 1
    assert capsys.readouterr().out.startswith("ERROR: no system configuration 'no_such_")
