"""Tests of wmds_eval.core.vibration: running r.m.s., TVV and whole-run statistics."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from wmds_eval.core import vibration as v
from wmds_eval.core.weighting import analog_response
from wmds_sim.core.params import GRAVITY_MPS2
from wmds_sim.core.schema import ConfigError, from_mapping

FS = 1000.0
MSG_DIR = Path(__file__).resolve().parents[2] / 'ros_ws' / 'src' / 'wmds_msgs' / 'msg'


def _random_run(n: int = 6000, seed: int = 11) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    translational = rng.normal(scale=0.05, size=(n, 3)) + np.array([0.0, 0.0, 9.81])
    angular = np.cumsum(rng.normal(scale=1e-4, size=(n, 2)), axis=0)
    return translational, angular


def test_defaults_follow_the_dissertation_and_iso_2631_1() -> None:
    config = v.EvaluationConfig()
    assert config.weightings == ('Wd', 'Wd', 'Wk', 'We', 'We')
    assert config.tau_s == 1.0  # eq. 2.1, ISO 2631-1 §6.3.1
    assert config.threshold_mps2 == 0.015  # VDI 2057 p. 29 (§2.4.3)
    # ISO 2631-1 §8.2.3, seat surface: x, y, z 1; r_x 0.63 m/rad; r_y 0.40 m/rad.
    np.testing.assert_array_equal(config.factors, [1.0, 1.0, 1.0, 0.63, 0.4])
    assert config.publish_rate_hz == 10.0
    assert (config.weber.a_pt_mps2, config.weber.k_weber) == (0.2, 0.1)


def test_config_is_built_and_validated_from_yaml_mappings() -> None:
    config = from_mapping(v.EvaluationConfig, {'running_mode': 'exponential',
                                               'weber': {'k_weber': 0.2}}, where='evaluation')
    assert config.running_mode == 'exponential' and config.weber.k_weber == 0.2
    with pytest.raises(ConfigError, match=r'evaluation.weighting_z: must be one of Wk, Wd'):
        from_mapping(v.EvaluationConfig, {'weighting_z': 'Wx'}, where='evaluation')
    with pytest.raises(ConfigError, match=r'evaluation.tau_seconds: unknown key'):
        from_mapping(v.EvaluationConfig, {'tau_seconds': 1.0}, where='evaluation')
    with pytest.raises(ConfigError, match=r'evaluation.factor_roll_m_per_rad: must be >= 0.0'):
        from_mapping(v.EvaluationConfig, {'factor_roll_m_per_rad': -1.0}, where='evaluation')
    with pytest.raises(ConfigError, match=r'evaluation: tau_s \* sample_rate_hz must be >= 1 '
                                          r'sample, got 0.0001 s \* 1000.0 Hz'):
        from_mapping(v.EvaluationConfig, {'tau_s': 1e-4}, where='evaluation')
    with pytest.raises(ConfigError, match=r'publish_rate_hz \(2000.0 Hz\) must not exceed'):
        from_mapping(v.EvaluationConfig, {'publish_rate_hz': 2000.0}, where='evaluation')
    with pytest.raises(ConfigError, match=r'evaluation.tyre.speed_mps: must be > 0.0 m/s'):
        from_mapping(v.EvaluationConfig, {'tyre': {'speed_mps': 0.0}}, where='evaluation')


def test_linear_running_rms_is_exactly_the_sliding_window_of_eq_2_1() -> None:
    rng = np.random.default_rng(5)
    squares = rng.random((3500, 2)) ** 2
    window = 1000
    running = v.RunningRms(window, 2, 'linear')
    mean_squares = running.process(squares)
    padded = np.concatenate([np.zeros((window - 1, 2)), squares])
    brute = np.array([padded[i:i + window].sum(axis=0) for i in range(squares.shape[0])])
    # Rounding of sums over at most two frames of 1000 samples: 1e-12 relative.
    np.testing.assert_allclose(mean_squares, brute / window, rtol=1e-12)


@pytest.mark.parametrize('mode', ['linear', 'exponential'])
@pytest.mark.parametrize('frequency_hz', [1.0, 4.0, 16.0])
def test_running_rms_of_a_stationary_sine_equals_the_overall_rms(mode: str,
                                                                frequency_hz: float) -> None:
    config = v.EvaluationConfig(running_mode=mode)
    t = np.arange(int(20 * FS)) / FS
    z = 9.81 + np.sin(2 * np.pi * frequency_hz * t)
    translational = np.stack([np.zeros_like(t), np.zeros_like(t), z], axis=1)
    result = v.evaluate_record(translational, np.zeros((t.size, 2)), config)
    settled = result.running.running_rms[int(10 * FS):, 2]  # 10 tau after the start
    expected = abs(analog_response('Wk', [frequency_hz])[0]) / np.sqrt(2.0)
    # ISO 8041-1: running and linear r.m.s. of a stationary signal agree within 2 %; the
    # exponential ripple at 2 f is 1 / (4 pi f tau) = 8 % of the mean square at 1 Hz, 4 % on
    # the r.m.s., so that one case is checked on the ripple-free mean over whole periods.
    if mode == 'exponential' and frequency_hz < 2.0:
        assert np.mean(settled) == pytest.approx(expected, rel=0.02)
    else:
        np.testing.assert_allclose(settled, expected, rtol=0.02)


@pytest.mark.parametrize('mode', ['linear', 'exponential'])
@pytest.mark.parametrize('angular_input', ['rate', 'acceleration'])
def test_streaming_evaluator_gives_the_numbers_of_the_record_path(mode: str,
                                                                  angular_input: str) -> None:
    config = v.EvaluationConfig(running_mode=mode, angular_input=angular_input)
    translational, angular = _random_run()
    record = v.evaluate_record(translational, angular, config)
    evaluator = v.VibrationEvaluator(config)
    rng = np.random.default_rng(2)
    tvv, rms, start = [], [], 0
    while start < translational.shape[0]:
        size = int(rng.choice([1, 1, 3, 64, 1000, 1700]))
        block = evaluator.process(translational[start:start + size], angular[start:start + size])
        tvv.append(block.total_vibration_value_mps2)
        rms.append(block.running_rms)
        start += size
    # 1e-9 relative is the project's parity requirement (node vs offline analysis); the
    # implementation is in fact bit-identical.
    np.testing.assert_allclose(np.concatenate(tvv), record.running.total_vibration_value_mps2,
                               rtol=1e-9, atol=0)
    np.testing.assert_allclose(np.concatenate(rms), record.running.running_rms, rtol=1e-9,
                               atol=0)
    stream_stats, record_stats = evaluator.statistics(), record.statistics
    for name in ('overall_rms', 'peak', 'vdv', 'mtvv', 'crest_factor'):
        np.testing.assert_allclose(getattr(stream_stats, name), getattr(record_stats, name),
                                   rtol=1e-9)
    assert stream_stats.tvv_quantiles == pytest.approx(record_stats.tvv_quantiles, rel=1e-9)
    assert stream_stats.exceedance_share == record_stats.exceedance_share
    assert stream_stats.max_total_vibration_value_mps2 == pytest.approx(
        record_stats.max_total_vibration_value_mps2, rel=1e-9)


def test_reset_starts_the_evaluation_again() -> None:
    translational, angular = _random_run(2000)
    evaluator = v.VibrationEvaluator()
    first = evaluator.process(translational, angular).total_vibration_value_mps2
    evaluator.reset()
    assert evaluator.samples == 0 and evaluator.latest()['total_vibration_value_mps2'] == 0.0
    again = evaluator.process(translational, angular).total_vibration_value_mps2
    assert np.array_equal(first, again)


def test_total_vibration_value_combines_the_running_values_with_the_factors() -> None:
    config = v.EvaluationConfig(angular_input='acceleration')
    translational, angular = _random_run(4000)
    result = v.evaluate_record(translational, angular, config)
    rms = result.running.running_rms
    expected = np.sqrt(rms[:, 0] ** 2 + rms[:, 1] ** 2 + rms[:, 2] ** 2
                       + (0.63 * rms[:, 3]) ** 2 + (0.4 * rms[:, 4]) ** 2)
    # Same terms, different summation order: rounding only.
    np.testing.assert_allclose(result.running.total_vibration_value_mps2, expected, rtol=1e-12)


def test_pure_roll_vibration_enters_the_tvv_with_0_63_m_per_rad() -> None:
    config = v.EvaluationConfig(angular_input='acceleration')
    t = np.arange(int(5 * FS)) / FS
    roll = np.sin(2 * np.pi * 2.0 * t)  # rad/s^2
    result = v.evaluate_record(np.zeros((t.size, 3)), np.stack([roll, 0 * t], axis=1), config)
    running = result.running
    np.testing.assert_allclose(running.total_vibration_value_mps2,
                               0.63 * running.running_rms[:, 3], rtol=1e-12)


def test_whole_run_statistics_of_a_sine_match_their_closed_forms() -> None:
    config = v.EvaluationConfig(angular_input='acceleration')
    duration_s, ramp_s, f = 30.0, 2.0, 8.0
    t = np.arange(int(duration_s * FS)) / FS
    # A linear 2-s fade-in keeps the filters' start transient out of the peak.
    z = np.sin(2 * np.pi * f * t) * np.minimum(t / ramp_s, 1.0)
    result = v.evaluate_record(np.stack([0 * t, 0 * t, z], axis=1), np.zeros((t.size, 2)),
                               config)
    stats = result.statistics
    amplitude = abs(analog_response('Wk', [f])[0])
    steady_s = duration_s - ramp_s
    # Closed forms with the ramp: mean of sin^2 is 1/2, of sin^4 3/8; the ramp contributes
    # ramp_s/3 and ramp_s/5 seconds of full amplitude.
    rms = amplitude * np.sqrt((steady_s + ramp_s / 3) / (2 * duration_s))
    vdv = amplitude * (3 / 8 * (steady_s + ramp_s / 5)) ** 0.25
    # 1 %: digital weighting error at 8 Hz (0.6 %) plus the sampled peak (cos(pi f / fs)).
    assert stats.overall_rms[2] == pytest.approx(rms, rel=0.01)
    assert stats.peak[2] == pytest.approx(amplitude, rel=0.01)
    assert stats.crest_factor[2] == pytest.approx(amplitude / rms, rel=0.01)
    assert stats.vdv[2] == pytest.approx(vdv, rel=0.01)
    assert stats.mtvv[2] == pytest.approx(amplitude / np.sqrt(2), rel=0.01)
    assert stats.overall_total_mps2 == pytest.approx(stats.overall_rms[2], rel=1e-12)
    assert stats.samples == t.size and stats.duration_s == duration_s


def test_exceedance_share_counts_the_time_above_the_threshold() -> None:
    t = np.arange(int(20 * FS)) / FS
    z = np.where(t < 10.0, 0.1 * np.sin(2 * np.pi * 6.0 * t), 0.0)
    result = v.evaluate_record(np.stack([0 * t, 0 * t, z], axis=1), np.zeros((t.size, 2)))
    stats = result.statistics
    # 10 s of 0.074 m/s^2 r.m.s.: above 0.015 from ~0.05 s on until ~1 s after the stop (the
    # window empties); so 10 to 11 s of 20 s.
    assert 0.5 <= stats.exceedance_share <= 0.55
    assert stats.tvv_quantiles[1.0] == stats.max_total_vibration_value_mps2
    assert stats.tvv_quantiles[0.9] > stats.threshold_mps2
    quiet = result.running.total_vibration_value_mps2[int(12 * FS):]
    assert np.all(quiet < stats.threshold_mps2)


def test_angular_rates_are_differentiated_consistently_with_accelerations() -> None:
    t = np.arange(int(10 * FS)) / FS
    f = 2.0
    rate = np.sin(2 * np.pi * f * t) / (2 * np.pi * f)
    accel = np.cos(2 * np.pi * f * t)
    zeros = np.zeros((t.size, 3))
    from_rate = v.evaluate_record(zeros, np.stack([rate, rate], axis=1),
                                  v.EvaluationConfig(angular_input='rate'))
    from_accel = v.evaluate_record(zeros, np.stack([accel, accel], axis=1),
                                   v.EvaluationConfig(angular_input='acceleration'))
    # Backward difference at 1 kHz: magnitude error sin(x)/x - 1 = -7e-6 at 2 Hz and a
    # half-sample delay that does not change an r.m.s.; compared after the start transients
    # (which differ: the rate starts at 0, the acceleration at 1) have decayed: 1e-3.
    settled = slice(int(5 * FS), None)
    np.testing.assert_allclose(from_rate.running.running_rms[settled, 3:],
                               from_accel.running.running_rms[settled, 3:], rtol=1e-3)


def test_latest_values_carry_the_fields_of_the_vibration_metrics_message() -> None:
    evaluator = v.VibrationEvaluator()
    translational, angular = _random_run(1500)
    block = evaluator.process(translational, angular)
    latest = evaluator.latest()
    text = (MSG_DIR / 'VibrationMetrics.msg').read_text()
    float_fields = set(re.findall(r'^float64 (\w+)', text, flags=re.MULTILINE))
    assert set(latest) == float_fields
    assert latest['total_vibration_value_mps2'] == block.total_vibration_value_mps2[-1]
    assert latest['evaluated_time_s'] == pytest.approx(1.5)
    assert latest['max_total_vibration_value_mps2'] == block.total_vibration_value_mps2.max()


def test_evaluator_rejects_bad_blocks_with_clear_messages() -> None:
    evaluator = v.VibrationEvaluator()
    with pytest.raises(v.VibrationError, match=r'translational must have shape \(samples, 3\), '
                                               r'got \(4, 2\)'):
        evaluator.process(np.zeros((4, 2)), np.zeros((4, 2)))
    with pytest.raises(v.VibrationError, match=r'same number of samples, got 4 and 3'):
        evaluator.process(np.zeros((4, 3)), np.zeros((3, 2)))
    with pytest.raises(v.VibrationError, match=r'angular must be finite; reject NaN'):
        evaluator.process(np.zeros((1, 3)), np.array([[np.nan, 0.0]]))
    with pytest.raises(v.VibrationError, match=r'no samples evaluated yet'):
        evaluator.statistics()
    with pytest.raises(v.VibrationError, match=r"mode must be 'linear' or 'exponential'"):
        v.RunningRms(10, 1, 'median')
    with pytest.raises(v.VibrationError, match=r'window_samples must be >= 1, got 0.5'):
        v.RunningRms(0.5, 1)
    with pytest.raises(v.VibrationError, match=r'values must not be empty'):
        v.empirical_cdf([])


def test_empirical_cdf_is_sorted_and_ends_at_one() -> None:
    values, probability = v.empirical_cdf([3.0, 1.0, 2.0, 2.0])
    np.testing.assert_array_equal(values, [1.0, 2.0, 2.0, 3.0])
    np.testing.assert_array_equal(probability, [0.25, 0.5, 0.75, 1.0])


def test_config_is_frozen() -> None:
    config = v.EvaluationConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.tau_s = 2.0  # type: ignore[misc]


def test_disturbance_inputs_remove_the_intended_motion_and_gravity() -> None:
    felt = np.array([[1.5, 0.1, GRAVITY_MPS2 + 0.02]])
    translational, angular = v.disturbance_inputs(felt, np.array([[0.01, -0.02, 0.3]]),
                                                  np.array([[1.5, 0.0]]),
                                                  np.array([[0.01, 0.0]]))
    np.testing.assert_allclose(translational, [[0.0, 0.1, 0.02]], atol=1e-12)
    np.testing.assert_allclose(angular, [[0.0, -0.02]], atol=1e-15)
    with pytest.raises(v.VibrationError, match=r'felt_level_mps2 must be \(samples, 3\) and '
                                               r'rates_radps \(samples, 2 or 3\)'):
        v.disturbance_inputs(np.zeros((2, 3)), np.zeros((3, 2)))
