"""Tests of wmds_eval.core.weber: Weber ratio, direction deviation and absolute thresholds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmds_eval.core import weber as wb

G = wb.GRAVITY_MPS2


@pytest.mark.parametrize(('delta_a', 'a_ref', 'kappa'), [
    (0.1, 0.0, 0.5),  # a_ref = 0: the perception threshold 0.2 m/s^2 applies (§3.4.2)
    (0.1, 1.0, 0.5),  # below 2 m/s^2 the denominator stays a_PT
    (0.2, 2.0, 1.0),  # at 2 m/s^2 both terms are 0.2 m/s^2
    (0.2, 5.0, 0.4),  # above: k_Weber a_ref = 0.5 m/s^2
    (0.8, 8.0, 1.0),  # JND at 8 m/s^2 is 0.8 m/s^2
    (0.3, -3.0, 1.0),  # a reference of either sign: its magnitude counts
])
def test_weber_ratio_follows_eq_3_5(delta_a: float, a_ref: float, kappa: float) -> None:
    # Pure arithmetic: exact up to rounding.
    assert float(wb.weber_ratio(delta_a, a_ref)) == pytest.approx(kappa, rel=1e-12)


def test_weber_ratio_takes_configured_threshold_and_coefficient() -> None:
    assert float(wb.weber_ratio(0.3, 1.0, a_pt_mps2=0.3, k_weber=0.2)) == pytest.approx(1.0)
    np.testing.assert_allclose(wb.weber_ratio([0.1, 0.1], [0.0, 4.0]), [0.5, 0.25])


def test_weber_ratio_rejects_invalid_inputs() -> None:
    with pytest.raises(wb.WeberError, match=r'delta_a_mps2 must be >= 0 m/s\^2 \(a magnitude\)'):
        wb.weber_ratio(-0.1, 1.0)
    with pytest.raises(wb.WeberError, match=r'a_ref_mps2 must be finite'):
        wb.weber_ratio(0.1, np.nan)
    with pytest.raises(wb.WeberError, match=r'a_pt_mps2 and k_weber must be > 0'):
        wb.weber_ratio(0.1, 1.0, a_pt_mps2=0.0)


def test_direction_deviation_is_the_angle_between_the_vectors() -> None:
    six = math.radians(6.0)
    felt = np.array([[0.0, 1.0], [math.cos(six), math.sin(six)], [-1.0, 0.0], [1.0, -1.0]])
    intended = np.array([[1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    angles = wb.direction_deviation(felt, intended)
    # atan2 of cross and dot products: exact to rounding.
    np.testing.assert_allclose(np.degrees(angles), [90.0, 6.0, 180.0, 45.0], rtol=1e-12)


def test_direction_deviation_is_undefined_for_imperceptible_vectors() -> None:
    angles = wb.direction_deviation([[0.1, 0.0], [1.0, 0.0], [0.0, 0.0]],
                                    [[1.0, 0.0], [0.0, 0.15], [1.0, 0.0]],
                                    min_magnitude_mps2=0.2)
    assert np.all(np.isnan(angles))
    with pytest.raises(wb.WeberError, match=r'felt_xy and intended_xy need 2 components'):
        wb.direction_deviation([[1.0, 0.0, 0.0]], [[1.0, 0.0, 0.0]])


def test_a_level_subject_at_rest_feels_gravity_only() -> None:
    force = wb.specific_force_in_subject_frame([0.0, 0.0, 0.0], 0.0, 0.0)
    np.testing.assert_allclose(force, [0.0, 0.0, G], atol=1e-15)


def test_nose_up_pitch_and_right_down_roll_cue_forward_and_left_acceleration() -> None:
    # Tilt coordination (ISO 8855 signs of TiltCommand): pitch nose down is positive, so a
    # forward cue of 1 m/s^2 needs pitch = -asin(1/g); roll right side down (positive) cues a
    # left acceleration.
    pitch = -math.asin(1.0 / G)
    roll = math.asin(0.5 / G)
    forward = wb.intended_specific_force([0.0, 0.0], 0.0, pitch)
    left = wb.intended_specific_force([0.0, 0.0], roll, 0.0)
    np.testing.assert_allclose(forward, [1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(left, [0.0, 0.5], atol=1e-12)
    # Demanded acceleration and tilt share add (level platform acceleration, small tilt).
    both = wb.intended_specific_force([2.0, 0.0], 0.0, pitch)
    assert both[0] == pytest.approx(2.0 * math.cos(pitch) + 1.0, rel=1e-12)


@pytest.mark.parametrize(('tilt_deg', 'printed_mps2'), [(0.15, 0.02), (0.63, 0.11)])
def test_tilt_disturbance_reproduces_the_dissertation_numbers(tilt_deg: float,
                                                              printed_mps2: float) -> None:
    # §4.4 / §6.2: a tilt of 0.15 deg "corresponds to 0.02 m/s^2", 0.63 deg to 0.11 m/s^2:
    # g sin(tilt) = 0.0257 and 0.1078 m/s^2, i.e. the printed values to their one significant
    # digit (0.15 deg: the text truncates 0.026).
    result = wb.tilt_disturbance([0.0, 0.0], 0.0, math.radians(tilt_deg))
    assert float(result.delta_a_mps2) == pytest.approx(G * math.sin(math.radians(tilt_deg)),
                                                       rel=1e-12)
    assert float(result.delta_a_mps2) == pytest.approx(printed_mps2, abs=0.006)
    # Below a_PT: imperceptible (kappa = delta_a / 0.2 m/s^2 < 1).
    assert float(result.kappa) < 1.0


def test_tilt_across_the_reference_deviates_magnitude_and_direction() -> None:
    roll = math.radians(2.0)
    result = wb.tilt_disturbance([4.0, 0.0], roll, 0.0)
    lateral = G * math.sin(roll)
    assert float(result.delta_a_mps2) == pytest.approx(lateral, rel=1e-9)
    assert float(result.a_ref_mps2) == pytest.approx(4.0)
    assert float(result.kappa) == pytest.approx(lateral / 0.4, rel=1e-9)
    assert float(result.direction_rad) == pytest.approx(math.atan2(lateral, 4.0), rel=1e-12)


def test_cue_deviation_of_felt_against_intended_force() -> None:
    felt = np.array([[1.0, 0.0], [3.1, 0.0], [0.0, 0.0]])
    intended = np.array([[1.0, 0.0], [3.0, 0.0], [0.0, 0.0]])
    result = wb.horizontal_cue_deviation(felt, intended)
    np.testing.assert_allclose(result.delta_a_mps2, [0.0, 0.1, 0.0], atol=1e-12)
    np.testing.assert_allclose(result.kappa, [0.0, 0.1 / 0.3, 0.0], atol=1e-12)
    assert np.isnan(result.direction_rad[2])  # no cue, no direction


def test_transient_verdict_is_the_99_percent_quantile_with_peak_and_situations_beside() -> None:
    # §8.8.4.2 judges the urban scenario's transients by their 99 % quantiles and reports the
    # maxima and the situations apart: two short spikes (0.4 % of the time) fail no verdict.
    rate = 1000.0
    t = np.arange(0.0, 10.0, 1.0 / rate)
    spikes = ((t > 2.0) & (t < 2.02)) | ((t > 2.5) & (t < 2.51)) | ((t > 7.0) & (t < 7.01))
    signal = np.where(spikes, math.radians(20.0), math.radians(1.0))
    result = wb.transient_exceedances({'roll_accel_radps2': signal}, sample_rate_hz=rate)
    assert result.peak['roll_accel_degps2'] == pytest.approx(20.0)
    assert result.quantile['roll_accel_degps2'] == pytest.approx(1.0)
    assert result.exceeded['roll_accel_degps2'] is False
    # The spikes at 2.0 s and 2.5 s are closer than the 1 s gap: one situation; 7.0 s another.
    # Duration: 2.001–2.509 s (509 samples) plus 9 samples of the third spike.
    assert result.situations['roll_accel_degps2'] == 2
    assert result.situation_duration_s['roll_accel_degps2'] == pytest.approx((509 + 9) / rate)


def test_transient_thresholds_use_the_unfiltered_signals() -> None:
    t = np.linspace(0.0, 1.0, 1001)
    result = wb.transient_exceedances({
        'z_accel_mps2': 0.1 * np.sin(2 * np.pi * t),
        'roll_rate_radps': np.full_like(t, math.radians(7.0)),
        'pitch_accel_radps2': np.where(t > 0.9, math.radians(6.5), 0.0),
    })
    assert result.threshold == {'z_accel_mps2': 0.2, 'roll_rate_degps': 6.0,
                                'pitch_accel_degps2': 6.0}
    assert result.peak['roll_rate_degps'] == pytest.approx(7.0)
    assert result.exceeded == {'z_accel_mps2': False, 'roll_rate_degps': True,
                               'pitch_accel_degps2': True}
    # t > 0.9 holds for 100 of 1001 samples.
    assert result.exceedance_share['pitch_accel_degps2'] == pytest.approx(100 / 1001)
    with pytest.raises(wb.WeberError, match=r"unknown transient signal 'yaw_rate_radps'"):
        wb.transient_exceedances({'yaw_rate_radps': t})
    with pytest.raises(wb.WeberError, match=r'z_accel_mps2 is empty'):
        wb.transient_exceedances({'z_accel_mps2': []})


def test_subject_frame_inputs_are_checked() -> None:
    with pytest.raises(wb.WeberError, match=r'accel_level_mps2 must have 3 components'):
        wb.specific_force_in_subject_frame([1.0, 0.0], 0.0, 0.0)
    with pytest.raises(wb.WeberError, match=r'demanded_accel_xy_mps2 must have 2 components'):
        wb.intended_specific_force([1.0, 0.0, 0.0], 0.0, 0.0)
    with pytest.raises(wb.WeberError, match=r'a_ref_xy_mps2 must have 2 components'):
        wb.tilt_disturbance([1.0], 0.0, 0.0)
