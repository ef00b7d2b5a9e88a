"""Offline analysis of a recorded run: every metric recomputed from the raw signals.

Input is a mapping of signal keys (those of ``wmds_eval.bagio.TOPICS``) to :class:`Series`
(stamps in ns and named arrays), so the analysis runs on anything that provides the raw
signals: a bag read by :mod:`wmds_eval.bagio`, or arrays from a simulation.

What is evaluated (dissertation Table 3-1, digest §7.5):

- direct disturbance: TVV (eq. 2.2) of the subject's *disturbance* motion in leveled axes (the
  contract's ``imu/subject``): the IMU specific force minus the demanded platform acceleration
  and gravity, the IMU rates minus the commanded tilt rates. Without the demanded acceleration
  and tilt topics the raw IMU signals (minus gravity) are evaluated (noted);
- horizontal cue: online Weber ratio and direction deviation of the felt horizontal specific
  force (IMU turned into the subject frame by the IMU orientation) against the intended one
  (``motion/reference_specific_force``, else demanded acceleration + tilt share of gravity);
- transient: peaks of the unfiltered disturbance against 0.2 m/s^2, 6 deg/s, 6 deg/s^2;
- indirect disturbance: wheel loads through the isolated tyre model (:mod:`.tyre_horizontal`) of
  the run's tyre (``plant.vertical.tyre``);
- hexapod requirements: stroke, velocity and acceleration of heave, roll and pitch against the
  limits the plant enforces (``wmds_sim.core.hexapod.hexapod_limits`` of the run's
  ``plant.hexapod``), and how often the plant reports each limit acting;
- consistency: the evaluator node's published TVV and Weber ratio against the recomputed ones.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy import signal

from wmds_sim.core.hexapod import (LIMIT_ACCELERATION, LIMIT_STROKE, LIMIT_VELOCITY,
                                   HeaveRollPitchLimits)
from .distribution import LogHistogram
from .tyre_horizontal import TyreWeberResult, evaluate_wheel_loads, tyre_parameters
from .vibration import EvaluationConfig, VibrationResult, disturbance_inputs, evaluate_record
from .weber import (CueDeviation, TransientResult, horizontal_cue_deviation, level_to_subject,
                    specific_force_in_subject_frame, transient_exceedances)

__all__ = [
    'REFERENCE_PERIOD_NS',
    'AnalysisError',
    'AnalysisResult',
    'Series',
    'WeberOnlineStatistics',
    'analyze',
    'lockstep_indices',
    'sample_rate_of',
    'weber_online_summary',
]

#: Period of the motion-cueing topics (demanded acceleration, tilt, reference specific force):
#: the interface contract's 100 Hz. The evaluator node takes its period from the contract; a
#: test checks that both agree.
REFERENCE_PERIOD_NS = 10_000_000

# Stamps whose intervals deviate from the median by more than this share are resampled onto a
# uniform grid (linear interpolation) before the weighting filters, which assume uniform
# sampling.
_UNIFORM_TOLERANCE = 0.01


class AnalysisError(ValueError):
    """The recorded signals cannot be analysed (too short, non-monotonic, ...)."""


@dataclasses.dataclass(frozen=True)
class Series:
    """Samples of one topic: stamps (int ns) and named arrays (first axis = samples)."""

    topic: str
    msgtype: str
    stamp_ns: np.ndarray
    fields: dict[str, np.ndarray]

    def __len__(self) -> int:
        return int(self.stamp_ns.size)


@dataclasses.dataclass
class AnalysisResult:
    """Numbers (``summary``, JSON-ready) and the series the report plots."""

    summary: dict[str, Any]
    time_s: np.ndarray
    vibration: VibrationResult
    psd_frequency_hz: np.ndarray
    psd: np.ndarray  # (frequencies, 5) weighted PSD, (m/s^2)^2/Hz and (rad/s^2)^2/Hz
    cue: CueDeviation | None
    transient: TransientResult
    tyre: TyreWeberResult | None
    hexapod: dict[str, dict[str, float]] | None
    config: EvaluationConfig
    limits: HeaveRollPitchLimits


def sample_rate_of(stamp_ns: np.ndarray, what: str) -> float:
    """Sample rate (Hz) from the median stamp interval; errors name ``what``."""
    if stamp_ns.size < 2:
        msg = f'{what}: needs at least 2 samples to know its rate, got {stamp_ns.size}'
        raise AnalysisError(msg)
    steps = np.diff(stamp_ns.astype(np.int64))
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0))
        msg = f'{what}: stamps are not strictly increasing (sample {bad + 1})'
        raise AnalysisError(msg)
    return 1e9 / float(np.median(steps))


def _uniform(series: Series, key: str) -> tuple[np.ndarray, float, dict[str, np.ndarray], bool]:
    """Relative time (s), rate (Hz) and fields on a uniform grid (resampled if needed)."""
    rate = sample_rate_of(series.stamp_ns, key)
    t = (series.stamp_ns - series.stamp_ns[0]) * 1e-9
    steps = np.diff(t)
    if np.max(np.abs(steps * rate - 1.0)) <= _UNIFORM_TOLERANCE:
        return t, rate, series.fields, False
    grid = np.arange(0.0, t[-1] + 0.5 / rate, 1.0 / rate)
    fields = {name: _interp(grid, t, values) for name, values in series.fields.items()}
    return grid, rate, fields, True


def _interp(t_new: np.ndarray, t: np.ndarray, values: np.ndarray) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    if values.ndim == 1:
        return np.interp(t_new, t, values)
    return np.stack([np.interp(t_new, t, values[:, i]) for i in range(values.shape[1])],
                    axis=1)


def lockstep_indices(step_ns: object, sample_ns: object, *, period_ns: int,
                     latency_ns: int = 0) -> np.ndarray:
    """Index of the input sample each step uses under the lockstep rule; -1: neutral default.

    The rule of ``wmds_sim.core.lockstep`` as the evaluator node applies it with its
    ``Inbox``es: the step at ``t`` uses the sample stamped ``floor((t - latency) / period) *
    period``; where that sample does not exist (rejected, lost, the stream ended), the node
    holds the sample it used last, before any the neutral default. Samples off the period grid
    are never used, and of several samples with one stamp the first counts (the node drops the
    later ones). ``step_ns`` must be non-decreasing and ``sample_ns`` sorted.
    """
    steps = np.asarray(step_ns, dtype=np.int64)
    samples = np.asarray(sample_ns, dtype=np.int64)
    if period_ns <= 0 or latency_ns < 0:
        msg = f'period_ns must be > 0 and latency_ns >= 0, got {period_ns!r}, {latency_ns!r}'
        raise AnalysisError(msg)
    candidates = np.flatnonzero(samples % period_ns == 0)
    if candidates.size:
        stamps = samples[candidates]
        first = np.concatenate([[True], stamps[1:] != stamps[:-1]])
        candidates, stamps = candidates[first], stamps[first]
    else:
        stamps = np.empty(0, dtype=np.int64)
    available = steps - latency_ns
    required = available - available % period_ns
    position = np.searchsorted(stamps, required, side='left')
    inside = position < stamps.size
    exact = np.zeros(steps.size, dtype=bool)
    exact[inside] = stamps[position[inside]] == required[inside]
    exact &= available >= 0
    # Hold the sample used last: forward-fill the exact matches over the steps.
    last_exact = np.maximum.accumulate(np.where(exact, np.arange(steps.size), -1))
    chosen = np.full(steps.size, -1, dtype=np.int64)
    used = last_exact >= 0
    chosen[used] = candidates[position[last_exact[used]]]
    return chosen


def _selected(series: Series, name: str, step_ns: np.ndarray, period_ns: int) -> np.ndarray:
    """Field ``name`` of ``series`` as the lockstep rule feeds it to the steps (0 default)."""
    index = lockstep_indices(step_ns, series.stamp_ns, period_ns=period_ns)
    values = np.asarray(series.fields[name], dtype=float)
    out = np.zeros((step_ns.size,) + values.shape[1:])
    out[index >= 0] = values[index[index >= 0]]
    return out


_HEXAPOD_LEVELS = (('stroke', LIMIT_STROKE), ('velocity', LIMIT_VELOCITY),
                   ('acceleration', LIMIT_ACCELERATION))


def _hexapod(series: Series, limits: HeaveRollPitchLimits) -> dict[str, dict[str, float]]:
    """Peaks of heave, roll and pitch against ``limits``; angles reported in degrees.

    The acceleration is the central difference of the measured velocity. ``limit_active_share``
    is the share of samples whose ``saturation`` bits (HexapodState) report the limit acting,
    where the series has them.
    """
    t = (series.stamp_ns - series.stamp_ns[0]) * 1e-9
    position = series.fields['position_m']
    rpy = series.fields['orientation_rpy']
    velocity = series.fields['linear_velocity_mps']
    rates = series.fields['angular_velocity_radps']
    saturation = series.fields.get('saturation')
    deg = math.degrees(1.0)
    values = {
        'heave': (position[:, 2], velocity[:, 2], 1.0, ('m', 'm/s', 'm/s^2')),
        'roll': (rpy[:, 0], rates[:, 0], deg, ('deg', 'deg/s', 'deg/s^2')),
        'pitch': (rpy[:, 1], rates[:, 1], deg, ('deg', 'deg/s', 'deg/s^2')),
    }
    result = {}
    for index, (dof, (pos, vel, scale, units)) in enumerate(values.items()):
        accel = np.gradient(vel, t) if t.size > 2 else np.zeros_like(vel)
        peaks = (float(np.max(np.abs(pos))), float(np.max(np.abs(vel))),
                 float(np.max(np.abs(accel))))
        dof_limits = (limits.stroke[index], limits.velocity[index], limits.acceleration[index])
        for (level, bit), peak, limit, unit in zip(_HEXAPOD_LEVELS, peaks, dof_limits, units,
                                                   strict=True):
            entry = {'peak': peak * scale, 'limit': limit * scale, 'unit': unit,
                     'share_of_limit': peak / limit}
            if saturation is not None:
                bits = np.asarray(saturation)[:, 2 + index].astype(np.uint8)
                entry['limit_active_share'] = float(np.mean((bits & bit) != 0))
            result[f'{dof}_{level}'] = entry
    return result


class WeberOnlineStatistics:
    """Whole-run statistics of the online Weber ratio, accumulated block by block in fixed
    memory (the evaluator node feeds every block, the offline analysis the whole record)."""

    def __init__(self, config: EvaluationConfig) -> None:
        self._levels = config.quantiles
        self._direction_threshold_deg = config.weber.direction_threshold_deg
        self._kappa = LogHistogram(config.quantile_resolution)
        self._direction_deg = LogHistogram(config.quantile_resolution)
        self.samples = 0
        self._kappa_above_1 = 0
        self._direction_above = 0

    def add(self, cue: CueDeviation) -> None:
        kappa = np.asarray(cue.kappa, dtype=float)
        direction = np.degrees(np.asarray(cue.direction_rad, dtype=float))
        finite_direction = direction[np.isfinite(direction)]
        self.samples += kappa.size
        self._kappa_above_1 += int(np.count_nonzero(kappa > 1.0))
        self._direction_above += int(np.count_nonzero(
            finite_direction > self._direction_threshold_deg))
        self._kappa.add(kappa[np.isfinite(kappa)])
        self._direction_deg.add(finite_direction)

    @staticmethod
    def _quantiles(histogram: LogHistogram, levels: tuple[float, ...]) -> dict[str, float]:
        return {f'{q:g}': v for q, v in zip(levels, histogram.quantiles(levels), strict=True)}

    def summary(self, intended_from: str) -> dict[str, Any]:
        samples = self.samples
        evaluated = self._direction_deg.count
        return {
            'intended_cue_from': intended_from,
            'kappa_quantiles': self._quantiles(self._kappa, self._levels),
            'kappa_share_above_1': self._kappa_above_1 / samples if samples else math.nan,
            'direction_deviation_deg_quantiles': self._quantiles(self._direction_deg,
                                                                 self._levels),
            'direction_share_above_threshold': (self._direction_above / evaluated
                                                if evaluated else 0.0),
            'direction_evaluated_share': evaluated / samples if samples else 0.0,
        }


def weber_online_summary(cue: CueDeviation, config: EvaluationConfig,
                         intended_from: str) -> dict[str, Any]:
    """Whole-run statistics of the online Weber ratio of a whole record."""
    statistics = WeberOnlineStatistics(config)
    statistics.add(cue)
    return statistics.summary(intended_from)


def analyze(series: Mapping[str, Series], config: EvaluationConfig | None = None, *,
            limits: HeaveRollPitchLimits, tyre: str, source: str = '',
            reference_period_ns: int = REFERENCE_PERIOD_NS) -> AnalysisResult:
    """Recompute every metric of a run from its raw signals.

    Parameters
    ----------
    series
        Signal key -> :class:`Series`; ``'subject_imu'`` is required, the others
        (``'demanded_acceleration'``, ``'tilt'``, ``'wheels'``, ``'hexapod'``,
        ``'vibration'``) are used when present.
    config
        Evaluation settings; ``sample_rate_hz`` is replaced by the subject IMU rate.
    limits
        The hexapod limits of the run: ``wmds_sim.core.hexapod.hexapod_limits`` of its
        ``plant.hexapod`` (what the plant enforces and the controller works with).
    tyre
        The run's tyre, ``plant.vertical.tyre``: the tyre of the isolated horizontal analysis.
    source
        Name of the input (bag path) for the summary.
    reference_period_ns
        Period of the motion-cueing topics (demanded acceleration, tilt, reference specific
        force). Each subject-IMU sample uses the reference sample the evaluator node's
        lockstep rule selects (:func:`lockstep_indices`, latency 0), so the whole-run metrics
        equal the node's summary.
    """
    base_config = config or EvaluationConfig()
    tyre_parameters(tyre)  # an unknown tyre is an error even without wheel loads
    if 'subject_imu' not in series or len(series['subject_imu']) == 0:
        msg = 'subject_imu: the subject IMU signal is required for the analysis'
        raise AnalysisError(msg)
    imu = series['subject_imu']
    t, rate, imu_fields, resampled = _uniform(imu, 'subject_imu')
    notes: list[str] = []
    if resampled:
        notes.append(f'subject IMU stamps are irregular; resampled to {rate:.6g} Hz')
    config = dataclasses.replace(base_config, sample_rate_hz=rate, angular_input='rate')
    t0 = int(imu.stamp_ns[0])
    n = t.size
    step_ns = (imu.stamp_ns.astype(np.int64) if not resampled
               else t0 + np.round(t * 1e9).astype(np.int64))
    g = config.weber.gravity_mps2
    # Contract: imu/subject reports specific force and rates in leveled axes; its orientation
    # is the subject's attitude (roll, pitch), which turns it into what the subject feels.
    felt_level = np.asarray(imu_fields['linear_acceleration'], dtype=float)
    rates = np.asarray(imu_fields['angular_velocity'], dtype=float)[:, :2]
    attitude = np.asarray(imu_fields.get('orientation_rpy', np.zeros((n, 3))), dtype=float)

    def present(key: str) -> bool:
        return key in series and len(series[key]) > 0

    has_demand, has_tilt = present('demanded_acceleration'), present('tilt')
    has_reference = present('reference_specific_force')
    demanded = (_selected(series['demanded_acceleration'], 'linear', step_ns,
                          reference_period_ns) if has_demand else np.zeros((n, 3)))
    demanded[:, 2] = 0.0  # vertical cueing is not part of the intended horizontal cue
    if has_tilt:
        tilt = series['tilt']
        roll_cmd = _selected(tilt, 'roll_rad', step_ns, reference_period_ns)
        pitch_cmd = _selected(tilt, 'pitch_rad', step_ns, reference_period_ns)
        tilt_rates = np.stack([_selected(tilt, 'roll_rate_radps', step_ns, reference_period_ns),
                               _selected(tilt, 'pitch_rate_radps', step_ns,
                                         reference_period_ns)], axis=1)
    else:
        roll_cmd = pitch_cmd = np.zeros(n)
        tilt_rates = np.zeros((n, 2))

    # Direct disturbance, leveled axes: what is left after the intended platform motion.
    translational, angular = disturbance_inputs(felt_level, rates, demanded[:, :2], tilt_rates,
                                                gravity_mps2=g)
    if has_demand or has_tilt:
        inputs = ('disturbance (leveled subject IMU minus demanded acceleration and gravity; '
                  'rates minus commanded tilt rates)')
    else:
        inputs = 'raw subject IMU minus gravity (no demanded acceleration or tilt in the input)'
        notes.append('no demanded acceleration or tilt: TVV of the raw IMU signals')

    # Horizontal cue, subject frame.
    felt_subject = level_to_subject(felt_level, attitude[:, 0], attitude[:, 1])[:, :2]
    if has_reference:
        intended = _selected(series['reference_specific_force'], 'vector', step_ns,
                             reference_period_ns)[:, :2]
        cue_source = 'motion/reference_specific_force'
    elif has_demand or has_tilt:
        intended = specific_force_in_subject_frame(demanded, roll_cmd, pitch_cmd,
                                                   gravity_mps2=g)[:, :2]
        cue_source = 'demanded acceleration and tilt command'
    else:
        intended = None
        cue_source = ''
    if intended is not None:
        cue = horizontal_cue_deviation(felt_subject, intended, config.weber)
    else:
        cue = None
        notes.append('no intended cue (reference specific force, demanded acceleration or '
                     'tilt): no online Weber ratio')

    vibration = evaluate_record(translational, angular, config)
    stats = vibration.statistics
    nperseg = int(min(n, max(16, round(config.psd_segment_s * rate))))
    psd_f, psd = signal.welch(vibration.weighted, fs=rate, nperseg=nperseg, axis=0)

    angular_accel = np.gradient(angular, axis=0) * rate if n > 2 else np.zeros_like(angular)
    transient = transient_exceedances({
        'z_accel_mps2': translational[:, 2],
        'roll_rate_radps': angular[:, 0], 'pitch_rate_radps': angular[:, 1],
        'roll_accel_radps2': angular_accel[:, 0], 'pitch_accel_radps2': angular_accel[:, 1],
    }, config.weber)

    summary: dict[str, Any] = {
        'source': source,
        'duration_s': float(t[-1]) if n else 0.0,
        'sample_rate_hz': rate,
        'samples': int(n),
        'inputs': inputs,
        'vibration': stats.to_dict(),
        'missing_topics': sorted(set(('demanded_acceleration', 'tilt', 'reference_specific_force',
                                      'wheels', 'hexapod', 'vibration', 'weber'))
                                 - {k for k, v in series.items() if len(v)}),
        'notes': notes,
    }
    summary['criteria'] = {
        'tvv_below_threshold_whole_run': stats.max_total_vibration_value_mps2
        < config.threshold_mps2,
        'tvv_exceedance_share': stats.exceedance_share,
        'transient_below_thresholds': not any(transient.exceeded.values()),
    }
    if cue is not None:
        summary['weber_online'] = weber_online_summary(cue, config, cue_source)
        summary['criteria']['weber_kappa_below_1'] = bool(np.max(cue.kappa) < 1.0)
    else:
        summary['weber_online'] = None
    summary['transient'] = {key: {'peak': transient.peak[key],
                                  'threshold': transient.threshold[key],
                                  'exceedance_share': transient.exceedance_share[key]}
                            for key in transient.peak}

    tyre_result = None
    if 'wheels' in series and len(series['wheels']) > 2:
        wheels = series['wheels']
        w_rate = sample_rate_of(wheels.stamp_ns, 'wheels')
        loads = wheels.fields['vertical_load_n']
        tyre_result = evaluate_wheel_loads(loads, w_rate, config.tyre, config.weber, tyre=tyre)
        summary['tyre'] = {'speed_mps': config.tyre.speed_mps, 'sample_rate_hz': w_rate,
                           **tyre_result.to_dict()}
    else:
        summary['tyre'] = None

    hexapod = None
    if 'hexapod' in series and len(series['hexapod']) > 2:
        hexapod = _hexapod(series['hexapod'], limits)
        summary['hexapod'] = hexapod
        summary['criteria']['hexapod_within_limits'] = all(
            entry['share_of_limit'] <= 1.0 for entry in hexapod.values())
        at_stop = [dof for dof in ('heave', 'roll', 'pitch')
                   if hexapod[f'{dof}_stroke'].get('limit_active_share', 0.0) > 0.0
                   or hexapod[f'{dof}_stroke']['share_of_limit'] >= 1.0 - 1e-9]
        if at_stop:
            notes.append(f'hexapod {", ".join(at_stop)} reached the stroke limit (end stop): '
                         f'the acceleration peak there includes the end-stop impact')
    else:
        summary['hexapod'] = None

    if 'vibration' in series and len(series['vibration']):
        node = series['vibration']
        t_node = (node.stamp_ns - t0) * 1e-9
        inside = (t_node >= 0.0) & (t_node <= t[-1])
        if np.any(inside):
            recomputed = np.interp(t_node[inside], t, vibration.running.total_vibration_value_mps2)
            published = node.fields['total_vibration_value_mps2'][inside]
            summary['node_metrics'] = {
                'messages': int(np.count_nonzero(inside)),
                'max_abs_tvv_difference_mps2': float(np.max(np.abs(published - recomputed))),
                'published_max_tvv_mps2': float(np.max(published)),
            }
        else:
            summary['node_metrics'] = None
            notes.append('evaluation/vibration stamps lie outside the subject IMU time span')
    else:
        summary['node_metrics'] = None

    summary['node_weber'] = None
    if present('weber') and cue is not None:
        node = series['weber']
        t_node = (node.stamp_ns - t0) * 1e-9
        inside = (t_node >= 0.0) & (t_node <= t[-1])
        if np.any(inside):
            recomputed = np.interp(t_node[inside], t, cue.kappa)
            published = node.fields['kappa'][inside]
            summary['node_weber'] = {
                'messages': int(np.count_nonzero(inside)),
                'max_abs_kappa_difference': float(np.max(np.abs(published - recomputed))),
                'published_max_kappa': float(np.max(published)),
            }

    return AnalysisResult(summary=summary, time_s=t, vibration=vibration,
                          psd_frequency_hz=psd_f, psd=psd, cue=cue, transient=transient,
                          tyre=tyre_result, hexapod=hexapod, config=config, limits=limits)

