"""Perceptibility of horizontal-cue disturbances: Weber ratio, direction deviation, thresholds.

Definitions (dissertation §2.4.3, §2.4.4, §3.4.2, §3.4.3; digest §7.3-7.5; docs/evaluation.md)
-------------------------------------------------------------------------------------------
- Weber ratio (eq. 3.5): kappa = delta_a / max(a_PT, k_Weber * a_ref), a_PT = 0.2 m/s^2,
  k_Weber = 0.1, so the denominator is a_PT up to a_ref = 2 m/s^2. kappa < 1: imperceptible.
- Online: a_ref is the magnitude of the *commanded* horizontal specific force in the subject
  frame, f_int = R(tilt_cmd)^T (a_dem,x, a_dem,y, g) (horizontal part): demanded platform
  acceleration plus the tilt-coordination share of gravity, what a perfect plant delivers (motion
  cueing publishes it on ``motion/reference_specific_force``). Not the scaled vehicle
  acceleration: kappa judges the plant's disturbances of the cue, not the washout's deliberate
  cue error (docs/motion.md §2.5). delta_a = |f_meas,xy - f_int,xy| with f_meas the specific
  force measured by the subject IMU (subject frame).
- Static tilt case (§3.4.3): an unintended tilt (roll, pitch) of the subject while a_ref acts
  gives f_meas = R(tilt)^T (a_ref, g); for a pure tilt the deviation is about g sin(tilt)
  (0.15 deg -> 0.026 m/s^2, 0.63 deg -> 0.108 m/s^2, the dissertation's 0.02 / 0.11 m/s^2).
- Direction deviation: the angle between f_meas,xy and f_int,xy, compared with 6 deg
  (MacNeilage). It is undefined (nan) while either magnitude is below
  ``direction_min_reference_mps2`` (default a_PT): a direction nobody can perceive cannot be
  wrong.
- Transient thresholds (Betz, §2.4.3) on *unfiltered* disturbance signals: 0.2 m/s^2
  translational acceleration, 6 deg/s rotational rate, 6 deg/s^2 rotational acceleration.

Rotations follow ISO 8855 / the TiltCommand message: roll positive right side down (right-hand
about x), pitch positive nose down (right-hand about y); the subject attitude is
R = R_y(pitch) R_x(roll) (ZYX order, yaw irrelevant for the horizontal magnitude).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from wmds_sim.core.params import GRAVITY_MPS2
from wmds_sim.core.schema import param

__all__ = [
    'CueDeviation',
    'TransientResult',
    'WeberConfig',
    'WeberError',
    'direction_deviation',
    'horizontal_cue_deviation',
    'intended_specific_force',
    'level_to_subject',
    'specific_force_in_subject_frame',
    'tilt_disturbance',
    'exceedance_situations',
    'transient_exceedances',
    'weber_ratio',
]



class WeberError(ValueError):
    """An input of the Weber-ratio evaluation is invalid."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class WeberConfig:
    """Perception thresholds of the horizontal-cue evaluation (YAML ``evaluation.weber``)."""

    a_pt_mps2: float = param(0.2, unit='m/s^2', gt=0.0,
                             doc='absolute translational perception threshold a_PT of eq. 3.5',
                             source='dissertation §2.4.3, §3.4.2 (Betz 2014)')
    k_weber: float = param(0.1, gt=0.0, le=1.0, doc='Weber coefficient k_Weber of eq. 2.3/3.5',
                           source='dissertation §2.4.4 (chosen from Table 2-1)')
    direction_threshold_deg: float = param(6.0, unit='deg', gt=0.0, lt=180.0,
                                           doc='just-noticeable direction difference',
                                           source='dissertation §2.4.4, §3.4.3 (MacNeilage)')
    direction_min_reference_mps2: float = param(
        0.2, unit='m/s^2', ge=0.0,
        doc='direction deviation is undefined while intended or felt force is below this',
        source='docs/evaluation.md (= a_PT)')
    translational_threshold_mps2: float = param(0.2, unit='m/s^2', gt=0.0,
                                                doc='unfiltered translational acceleration',
                                                source='dissertation §2.4.3')
    rotational_rate_threshold_degps: float = param(6.0, unit='deg/s', gt=0.0,
                                                   doc='unfiltered rotational rate',
                                                   source='dissertation §2.4.3')
    rotational_acceleration_threshold_degps2: float = param(
        6.0, unit='deg/s^2', gt=0.0, doc='unfiltered rotational acceleration',
        source='dissertation §2.4.3')
    gravity_mps2: float = param(GRAVITY_MPS2, unit='m/s^2', gt=0.0,
                                doc='gravitational acceleration (on hardware: the local value)',
                                source='wmds_sim.core.params.GRAVITY_MPS2 (dissertation)')
    transient_quantile: float = param(
        0.99, gt=0.0, le=1.0,
        doc='quantile of the transient disturbances judged against the thresholds (the maximum '
            'and the exceedance situations are reported beside it)',
        source='dissertation §8.8.4.2 (99 % quantiles of z, pitch/roll acceleration)')
    rotational_acceleration_cutoff_hz: float = param(
        5.0, unit='Hz', gt=0.0,
        doc='corner of the 2nd-order Butterworth low-pass after differentiating the gyro rates '
            'into rotational accelerations',
        source='docs/evaluation.md §4 (the 5 Hz cue bandwidth of §7.4.2.5; gyro noise)')
    situation_gap_s: float = param(
        1.0, unit='s', ge=0.0,
        doc='exceedances closer than this in time count as one situation',
        source='docs/evaluation.md §4 (§8.8.4.1: the transients last about 1 s)')


class CueDeviation(NamedTuple):
    """Deviation of the felt from the intended horizontal specific force (arrays, per sample)."""

    delta_a_mps2: np.ndarray
    a_ref_mps2: np.ndarray
    kappa: np.ndarray
    direction_rad: np.ndarray


class TransientResult(NamedTuple):
    """Transient disturbances against the absolute thresholds: the judged quantile, the peak,
    the share of time above and the exceedance situations (count, total duration)."""

    peak: dict[str, float]
    threshold: dict[str, float]
    exceedance_share: dict[str, float]
    exceeded: dict[str, bool]
    """the judged quantile is above the threshold"""
    quantile: dict[str, float]
    situations: dict[str, int]
    situation_duration_s: dict[str, float]


def exceedance_situations(above: np.ndarray, sample_rate_hz: float,
                          gap_s: float) -> tuple[int, float]:
    """Episodes of ``above`` (bool per sample) merged across gaps shorter than ``gap_s``:
    their number and their total duration in s (from the first to the last sample above)."""
    indices = np.flatnonzero(above)
    if indices.size == 0:
        return 0, 0.0
    gap = max(1, math.ceil(gap_s * sample_rate_hz))
    breaks = np.flatnonzero(np.diff(indices) > gap)
    starts = indices[np.concatenate([[0], breaks + 1])]
    ends = indices[np.concatenate([breaks, [indices.size - 1]])]
    return int(starts.size), float(np.sum(ends - starts + 1) / sample_rate_hz)


def _array(value: object, what: str) -> np.ndarray:
    data = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(data)):
        msg = f'{what} must be finite, got {value!r}'
        raise WeberError(msg)
    return data


def weber_ratio(delta_a_mps2: object, a_ref_mps2: object, *, a_pt_mps2: float = 0.2,
                k_weber: float = 0.1) -> np.ndarray:
    """Weber ratio kappa = delta_a / max(a_PT, k_Weber |a_ref|) (eq. 3.5), element-wise.

    Parameters
    ----------
    delta_a_mps2
        Magnitude of the deviation from the reference stimulus, m/s^2 (>= 0).
    a_ref_mps2
        Reference stimulus, m/s^2 (its magnitude is used).
    a_pt_mps2, k_weber
        Perception threshold (m/s^2, > 0) and Weber coefficient (> 0).
    """
    delta = _array(delta_a_mps2, 'delta_a_mps2')
    reference = _array(a_ref_mps2, 'a_ref_mps2')
    if np.any(delta < 0.0):
        msg = f'delta_a_mps2 must be >= 0 m/s^2 (a magnitude), got {delta_a_mps2!r}'
        raise WeberError(msg)
    if not a_pt_mps2 > 0.0 or not k_weber > 0.0:
        msg = f'a_pt_mps2 and k_weber must be > 0, got {a_pt_mps2!r} m/s^2 and {k_weber!r}'
        raise WeberError(msg)
    return delta / np.maximum(a_pt_mps2, k_weber * np.abs(reference))


def _rotate_to_subject(vectors: np.ndarray, roll_rad: np.ndarray,
                       pitch_rad: np.ndarray) -> np.ndarray:
    """R^T v with R = R_y(pitch) R_x(roll): a level-frame vector in the tilted subject frame."""
    cr, sr = np.cos(roll_rad), np.sin(roll_rad)
    cp, sp = np.cos(pitch_rad), np.sin(pitch_rad)
    vx, vy, vz = vectors[..., 0], vectors[..., 1], vectors[..., 2]
    # R_y(p)^T v
    ux = cp * vx - sp * vz
    uz = sp * vx + cp * vz
    # R_x(r)^T u
    return np.stack([ux, cr * vy + sr * uz, -sr * vy + cr * uz], axis=-1)


def level_to_subject(vectors_level: object, roll_rad: object, pitch_rad: object) -> np.ndarray:
    """Express level-frame vectors (..., 3) in the subject frame tilted by (roll, pitch).

    Use it for what an IMU with leveled output axes measures (the contract's ``imu/subject``):
    the subject feels ``level_to_subject(f_level, roll, pitch)``.
    """
    vectors = _array(vectors_level, 'vectors_level')
    if vectors.shape[-1:] != (3,):
        msg = f'vectors_level must have 3 components in its last axis, got {vectors.shape}'
        raise WeberError(msg)
    return _rotate_to_subject(vectors, _array(roll_rad, 'roll_rad'),
                              _array(pitch_rad, 'pitch_rad'))


def specific_force_in_subject_frame(accel_level_mps2: object, roll_rad: object,
                                    pitch_rad: object, *,
                                    gravity_mps2: float = GRAVITY_MPS2) -> np.ndarray:
    """Specific force f = R^T (a + g e_z) felt by a subject tilted by (roll, pitch).

    Parameters
    ----------
    accel_level_mps2
        Acceleration in the level frame, (..., 3) m/s^2 (z up).
    roll_rad, pitch_rad
        Subject attitude, rad (broadcast against the samples).

    Returns
    -------
    ndarray
        (..., 3) specific force in the subject frame, m/s^2; at rest and level (0, 0, g).
    """
    accel = _array(accel_level_mps2, 'accel_level_mps2')
    if accel.shape[-1:] != (3,):
        msg = f'accel_level_mps2 must have 3 components in its last axis, got {accel.shape}'
        raise WeberError(msg)
    roll = _array(roll_rad, 'roll_rad')
    pitch = _array(pitch_rad, 'pitch_rad')
    total = accel + np.array([0.0, 0.0, gravity_mps2])
    return _rotate_to_subject(total, roll, pitch)


def intended_specific_force(demanded_accel_xy_mps2: object, tilt_roll_rad: object,
                            tilt_pitch_rad: object, *,
                            gravity_mps2: float = GRAVITY_MPS2) -> np.ndarray:
    """Horizontal specific force (..., 2) motion cueing intends the subject to feel, m/s^2.

    The demanded horizontal platform acceleration plus the tilt-coordination share of gravity,
    both expressed in the subject frame tilted by the commanded angles.
    """
    demanded = _array(demanded_accel_xy_mps2, 'demanded_accel_xy_mps2')
    if demanded.shape[-1:] != (2,):
        msg = f'demanded_accel_xy_mps2 must have 2 components (x, y), got {demanded.shape}'
        raise WeberError(msg)
    level = np.concatenate([demanded, np.zeros(demanded.shape[:-1] + (1,))], axis=-1)
    force = specific_force_in_subject_frame(level, tilt_roll_rad, tilt_pitch_rad,
                                            gravity_mps2=gravity_mps2)
    return force[..., :2]


def direction_deviation(felt_xy: object, intended_xy: object, *,
                        min_magnitude_mps2: float = 0.0) -> np.ndarray:
    """Angle between felt and intended horizontal vectors, rad in [0, pi].

    nan where either vector is shorter than ``min_magnitude_mps2`` (or zero).
    """
    felt = _array(felt_xy, 'felt_xy')
    intended = _array(intended_xy, 'intended_xy')
    if felt.shape[-1:] != (2,) or intended.shape[-1:] != (2,):
        msg = f'felt_xy and intended_xy need 2 components, got {felt.shape}, {intended.shape}'
        raise WeberError(msg)
    cross = felt[..., 0] * intended[..., 1] - felt[..., 1] * intended[..., 0]
    dot = felt[..., 0] * intended[..., 0] + felt[..., 1] * intended[..., 1]
    angle = np.arctan2(np.abs(cross), dot)
    small = ((np.hypot(felt[..., 0], felt[..., 1]) <= min_magnitude_mps2)
             | (np.hypot(intended[..., 0], intended[..., 1]) <= min_magnitude_mps2)
             | (np.hypot(felt[..., 0], felt[..., 1]) == 0.0)
             | (np.hypot(intended[..., 0], intended[..., 1]) == 0.0))
    return np.where(small, np.nan, angle)


def horizontal_cue_deviation(felt_xy_mps2: object, intended_xy_mps2: object,
                             config: WeberConfig | None = None) -> CueDeviation:
    """Weber ratio and direction deviation of felt versus intended horizontal specific force.

    Parameters
    ----------
    felt_xy_mps2
        (..., 2) horizontal specific force measured at the subject (subject frame), m/s^2.
    intended_xy_mps2
        (..., 2) intended horizontal specific force (subject frame), m/s^2, e.g. from
        :func:`intended_specific_force`.
    """
    config = config or WeberConfig()
    felt = _array(felt_xy_mps2, 'felt_xy_mps2')
    intended = _array(intended_xy_mps2, 'intended_xy_mps2')
    difference = felt - intended
    delta = np.hypot(difference[..., 0], difference[..., 1])
    reference = np.hypot(intended[..., 0], intended[..., 1])
    kappa = weber_ratio(delta, reference, a_pt_mps2=config.a_pt_mps2, k_weber=config.k_weber)
    direction = direction_deviation(felt, intended,
                                    min_magnitude_mps2=config.direction_min_reference_mps2)
    return CueDeviation(delta, reference, kappa, direction)


def tilt_disturbance(a_ref_xy_mps2: object, roll_rad: object, pitch_rad: object,
                     config: WeberConfig | None = None) -> CueDeviation:
    """Static horizontal-dynamic disturbance (§3.4.3): unintended subject tilt under a_ref.

    The intended horizontal specific force is ``a_ref_xy`` (level subject); the felt one is the
    horizontal part of R^T (a_ref, g) for the subject tilted by (roll, pitch).
    """
    config = config or WeberConfig()
    reference = _array(a_ref_xy_mps2, 'a_ref_xy_mps2')
    if reference.shape[-1:] != (2,):
        msg = f'a_ref_xy_mps2 must have 2 components (x, y), got {reference.shape}'
        raise WeberError(msg)
    level = np.concatenate([reference, np.zeros(reference.shape[:-1] + (1,))], axis=-1)
    felt = specific_force_in_subject_frame(level, roll_rad, pitch_rad,
                                           gravity_mps2=config.gravity_mps2)[..., :2]
    return horizontal_cue_deviation(felt, np.broadcast_to(reference, felt.shape), config)


def transient_exceedances(signals: dict[str, object], config: WeberConfig | None = None, *,
                          sample_rate_hz: float = 1000.0) -> TransientResult:
    """Transient disturbance signals against the absolute thresholds (§2.4.3, Table 3-1).

    Judged as §8.8.4.2 does: the ``config.transient_quantile`` quantile (99 %) of |signal|
    against the threshold; the peak and the exceedance situations (episodes above the threshold
    merged across gaps shorter than ``config.situation_gap_s``) are reported beside it.

    Parameters
    ----------
    signals
        Any of ``'z_accel_mps2'``, ``'roll_rate_radps'``, ``'pitch_rate_radps'``,
        ``'roll_accel_radps2'``, ``'pitch_accel_radps2'`` (1-D arrays, disturbance only: the
        intended motion already subtracted), in m/s^2, rad/s and rad/s^2. The result is keyed
        ``z_accel_mps2``, ``roll_rate_degps``, ``pitch_rate_degps``, ``roll_accel_degps2``,
        ``pitch_accel_degps2`` (m/s^2, deg/s, deg/s^2, the units of the thresholds).
    """
    config = config or WeberConfig()
    # input key -> (threshold, factor to the reported unit, reported key)
    limits = {
        'z_accel_mps2': (config.translational_threshold_mps2, 1.0, 'z_accel_mps2'),
        'roll_rate_radps': (config.rotational_rate_threshold_degps, math.degrees(1.0),
                            'roll_rate_degps'),
        'pitch_rate_radps': (config.rotational_rate_threshold_degps, math.degrees(1.0),
                             'pitch_rate_degps'),
        'roll_accel_radps2': (config.rotational_acceleration_threshold_degps2,
                              math.degrees(1.0), 'roll_accel_degps2'),
        'pitch_accel_radps2': (config.rotational_acceleration_threshold_degps2,
                               math.degrees(1.0), 'pitch_accel_degps2'),
    }
    unknown = sorted(set(signals) - set(limits))
    if unknown:
        msg = f'unknown transient signal {unknown[0]!r}; expected one of {", ".join(limits)}'
        raise WeberError(msg)
    if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0.0):
        msg = f'sample_rate_hz must be finite and > 0 Hz, got {sample_rate_hz!r} Hz'
        raise WeberError(msg)
    peak, threshold, share, exceeded = {}, {}, {}, {}
    quantile, situations, duration = {}, {}, {}
    for key, value in signals.items():
        data = np.abs(_array(value, key)) * limits[key][1]
        if data.size == 0:
            msg = f'{key} is empty'
            raise WeberError(msg)
        limit, _, name = limits[key]
        above = data > limit
        peak[name] = float(np.max(data))
        threshold[name] = limit
        share[name] = float(np.mean(above))
        quantile[name] = float(np.quantile(data, config.transient_quantile))
        exceeded[name] = bool(quantile[name] > limit)
        situations[name], duration[name] = exceedance_situations(above, sample_rate_hz,
                                                                 config.situation_gap_s)
    return TransientResult(peak, threshold, share, exceeded, quantile, situations, duration)
