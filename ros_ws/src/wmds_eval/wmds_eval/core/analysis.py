"""Offline analysis of a recorded run: every metric recomputed from the raw signals.

Input is a mapping of signal keys (those of ``wmds_eval.bagio.TOPICS``) to :class:`Series`
(stamps in ns and named arrays), so the analysis runs on anything that provides the raw
signals: a bag read by :mod:`wmds_eval.bagio`, or arrays from a simulation.

The measured disturbance — the subject IMU (leveled axes, the contract's ``imu/subject``) minus
the demanded platform acceleration and gravity, its rates minus the commanded tilt rates, the
demand taken at the step the plant applies it (one motion period after its stamp,
docs/node-graph.md) — holds two sources the dissertation judges apart (Table 3-1, §8.8):

- **road-induced vibration** (the floor criterion, Table 9-1, §8.8.1/§8.8.3: "pure vertical
  excitations without horizontal forces"): given by the caller as :class:`RoadInducedSignals`
  (``wmds_bringup.road_induced``: the sweep's linear closed loop driven by the road under the
  run's wheels); its TVV against 0.015 m/s² with 0 / 10 / 50 % exceedance;
- **motion-rendering disturbance** (§8.8.4.2): the measured disturbance minus the road-induced
  part — what the platform and hexapod get wrong while rendering the cue. Judged as §8.8.4.2 does:
  the 99 % quantiles of the transient z acceleration, roll/pitch rates and accelerations (the
  accelerations from the gyro rates through a differentiator with a 5 Hz low-pass, so that the
  gyro noise does not dominate them) and of the Weber ratio and the direction deviation of the
  felt horizontal specific force (IMU turned into the subject frame by the IMU orientation)
  against the intended one (``motion/reference_specific_force``, else demanded acceleration +
  tilt share of gravity), with the maxima and the exceedance situations beside them; split into
  what the platform's horizontal tracking contributes (``imu/base``) and what comes from above it;
- **superposition** (what the driver feels): the TVV of the whole measured disturbance —
  reported, and named beyond the dissertation (§10.2 leaves the superposition of the sources open).

Without a road-induced part (a hardware bag: no surface model of the real floor) the rendering
quantities are those of the whole measurement, and the summary says so. Also evaluated:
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
from .weber import (CueDeviation, TransientResult, exceedance_situations,
                    horizontal_cue_deviation, level_to_subject,
                    specific_force_in_subject_frame, transient_exceedances)

__all__ = [
    'REFERENCE_PERIOD_NS',
    'AnalysisError',
    'AnalysisResult',
    'RoadInducedSignals',
    'Series',
    'WeberOnlineStatistics',
    'analyze',
    'lockstep_indices',
    'rotational_acceleration',
    'sample_rate_of',
    'sensor_noise_floor',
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
    rendering: VibrationResult
    """the vibration of the rendering disturbance (``vibration`` when the road part is not
    separated)"""
    road_tvv_mps2: np.ndarray | None
    """(samples,) running TVV of the road-induced part on the IMU samples, or None"""
    motion: dict[str, np.ndarray]
    """time series of the rendering on the IMU samples: ``demanded_xy`` (the applied demand,
    m/s²), ``felt_xy`` and ``intended_xy`` (horizontal specific force in the subject frame,
    m/s²), ``tilt_command`` and ``tilt_actual`` (roll, pitch, rad), ``rotational_acceleration``
    (roll, pitch of the rendering disturbance, rad/s²)"""
    hexapod_use: dict[str, np.ndarray] | None
    """``time_s`` and per DoF the |stroke|, |velocity| and |acceleration| as shares of the
    limits (``heave_stroke`` …), on the ``hexapod/state`` samples, or None"""


@dataclasses.dataclass(frozen=True)
class RoadInducedSignals:
    """The road-induced part of a run's subject motion (deviations from rest, leveled axes)."""

    step_ns: np.ndarray
    """(N,) stamps of the samples, ns"""
    specific_force_mps2: np.ndarray
    """(N, 3) road-induced specific force x, y, z at the subject"""
    angular_rate_radps: np.ndarray
    """(N, 2) road-induced roll and pitch rate at the subject"""
    total_vibration_value_mps2: np.ndarray
    """(N,) running TVV of the road-induced part (what the floor verdict judges)"""
    summary: dict[str, Any]
    """the floor verdict (``wmds_bringup.road_induced``), JSON-ready"""


def rotational_acceleration(rates_radps: np.ndarray, sample_rate_hz: float,
                            cutoff_hz: float) -> np.ndarray:
    """Angular accelerations from gyro rates: central difference, then a causal 2nd-order
    Butterworth low-pass at ``cutoff_hz``, started in the steady state of the mean slope over
    its first corner period (a single difference there is mostly noise).

    A plain difference at 1 kHz turns the gyro's white noise (2·10⁻⁵ rad/s/√Hz, σ = 6.3·10⁻⁴
    rad/s per sample) into ≈ 26 °/s² r.m.s., four times the 6 °/s² threshold; behind the
    low-pass at 5 Hz it is ≈ 0.12 °/s² (docs/evaluation.md §3).
    """
    rates = np.asarray(rates_radps, dtype=float)
    if rates.shape[0] < 3:
        return np.zeros_like(rates)
    if not cutoff_hz < sample_rate_hz / 2.0:
        msg = (f'rotational_acceleration_cutoff_hz ({cutoff_hz!r} Hz) must be below the '
               f'Nyquist frequency {sample_rate_hz / 2.0!r} Hz')
        raise AnalysisError(msg)
    derivative = np.gradient(rates, axis=0) * sample_rate_hz
    sos = signal.butter(2, cutoff_hz, fs=sample_rate_hz, output='sos')
    span = min(rates.shape[0] - 1, max(1, round(sample_rate_hz / cutoff_hz)))
    start_slope = (rates[span] - rates[0]) * (sample_rate_hz / span)
    initial = signal.sosfilt_zi(sos)[:, :, None] * start_slope[None, None, :]
    return signal.sosfilt(sos, derivative, axis=0, zi=initial)[0]


_Z99 = 2.5758293035489004
"""The 99.5 % point of the standard normal: |N(0, σ)| stays below 2.576 σ 99 % of the time."""


def sensor_noise_floor(imu: Any, sample_rate_hz: float,
                       cutoff_hz: float) -> dict[str, float]:
    """The 99 % quantile each transient signal has from the IMU's white noise and turn-on bias
    alone (one σ of bias), in the units of :func:`~wmds_eval.core.weber.transient_exceedances`'
    output: what a motionless subject would show.

    The IMU model's convention (``wmds_sim.core.imu``, IEEE Std 952): one sample's standard
    deviation is density · √fs, a flat one-sided PSD of 2·density² up to fs/2. The accelerometer
    noise enters z unfiltered; the gyro noise enters the rates unfiltered and the rotational
    accelerations through the differentiator of :func:`rotational_acceleration`, whose noise
    gain is integrated from its frequency response.
    """
    accel = math.hypot(imu.accel_noise_density * math.sqrt(sample_rate_hz), imu.accel_bias_sigma)
    rate = math.hypot(imu.gyro_noise_density * math.sqrt(sample_rate_hz), imu.gyro_bias_sigma)
    sos = signal.butter(2, cutoff_hz, fs=sample_rate_hz, output='sos')
    frequency, response = signal.sosfreqz(sos, worN=8192, fs=sample_rate_hz)
    # central difference: |(e^{jωT} − e^{−jωT}) / 2T| = sin(ωT)/T
    difference = np.sin(2.0 * np.pi * frequency / sample_rate_hz) * sample_rate_hz
    power = 2.0 * np.trapezoid((np.abs(response) * difference) ** 2, frequency)
    angular = imu.gyro_noise_density * math.sqrt(power)
    deg = math.degrees(1.0)
    return {'z_accel_mps2': _Z99 * accel, 'roll_rate_degps': _Z99 * rate * deg,
            'pitch_rate_degps': _Z99 * rate * deg, 'roll_accel_degps2': _Z99 * angular * deg,
            'pitch_accel_degps2': _Z99 * angular * deg}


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


def _selected(series: Series, name: str, step_ns: np.ndarray, period_ns: int,
              latency_ns: int = 0) -> np.ndarray:
    """Field ``name`` of ``series`` as the lockstep rule feeds it to the steps (0 default)."""
    index = lockstep_indices(step_ns, series.stamp_ns, period_ns=period_ns,
                             latency_ns=latency_ns)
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
    use = _hexapod_use(series, limits)
    saturation = series.fields.get('saturation')
    deg = math.degrees(1.0)
    units = {'heave': (1.0, ('m', 'm/s', 'm/s^2')),
             'roll': (deg, ('deg', 'deg/s', 'deg/s^2')),
             'pitch': (deg, ('deg', 'deg/s', 'deg/s^2'))}
    result = {}
    for index, (dof, (scale, dof_units)) in enumerate(units.items()):
        dof_limits = (limits.stroke[index], limits.velocity[index], limits.acceleration[index])
        for (level, bit), limit, unit in zip(_HEXAPOD_LEVELS, dof_limits, dof_units,
                                             strict=True):
            share = float(np.max(use[f'{dof}_{level}']))
            entry = {'peak': share * limit * scale, 'limit': limit * scale, 'unit': unit,
                     'share_of_limit': share}
            if saturation is not None:
                bits = np.asarray(saturation)[:, 2 + index].astype(np.uint8)
                entry['limit_active_share'] = float(np.mean((bits & bit) != 0))
            result[f'{dof}_{level}'] = entry
    return result


def _hexapod_use(series: Series, limits: HeaveRollPitchLimits) -> dict[str, np.ndarray]:
    """|stroke|, |velocity|, |acceleration| (the central difference of the measured velocity)
    of heave, roll, pitch as shares of the limits, per sample."""
    t = (series.stamp_ns - series.stamp_ns[0]) * 1e-9
    position, rpy = series.fields['position_m'], series.fields['orientation_rpy']
    velocity, rates = series.fields['linear_velocity_mps'], series.fields['angular_velocity_radps']
    use: dict[str, np.ndarray] = {'time_s': t}
    signals = {'heave': (position[:, 2], velocity[:, 2]), 'roll': (rpy[:, 0], rates[:, 0]),
               'pitch': (rpy[:, 1], rates[:, 1])}
    for index, (dof, (pos, vel)) in enumerate(signals.items()):
        accel = np.gradient(vel, t) if t.size > 2 else np.zeros_like(vel)
        use[f'{dof}_stroke'] = np.abs(pos) / limits.stroke[index]
        use[f'{dof}_velocity'] = np.abs(vel) / limits.velocity[index]
        use[f'{dof}_acceleration'] = np.abs(accel) / limits.acceleration[index]
    return use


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


def _rendering_sources(series: Mapping[str, Series], step_ns: np.ndarray,
                       rendering_translational: np.ndarray, demanded: np.ndarray,
                       config: EvaluationConfig, has_base: bool) -> dict[str, Any]:
    """The rendering disturbance split by where it arises: the platform's horizontal tracking
    (``imu/base``, leveled, minus the applied demand) and everything above the platform (body
    tilt and heave from the support forces, hexapod, the tilt-coordination lever at the head)."""
    n = step_ns.size
    zeros2 = np.zeros((n, 2))
    if not has_base:
        return {'platform_tracking': None, 'above_platform': None,
                'note': 'no imu/base in the input: the rendering disturbance is not split'}
    base = series['base_imu']
    force = _interp(step_ns.astype(float), base.stamp_ns.astype(float),
                    np.asarray(base.fields['linear_acceleration'], dtype=float))
    tracking = np.zeros((n, 3))
    tracking[:, :2] = force[:, :2] - demanded[:, :2]
    above = rendering_translational - tracking

    def part(translational: np.ndarray, angular: np.ndarray) -> dict[str, float]:
        stats = evaluate_record(translational, angular, config).statistics
        return {'max_tvv_mps2': stats.max_total_vibration_value_mps2,
                'tvv_quantiles': {f'{q:g}': v for q, v in stats.tvv_quantiles.items()},
                'exceedance_share': stats.exceedance_share}

    return {
        'platform_tracking': {
            **part(tracking, zeros2),
            'horizontal_error_quantile_mps2': float(np.quantile(
                np.hypot(tracking[:, 0], tracking[:, 1]), config.weber.transient_quantile)),
            'meaning': 'platform acceleration (imu/base) minus the demanded one, x and y'},
        'above_platform': {
            'x_y_quantile_mps2': float(np.quantile(np.hypot(above[:, 0], above[:, 1]),
                                                   config.weber.transient_quantile)),
            'meaning': ('subject minus platform: body tilt and heave from the support forces, '
                        'the hexapod, the lever of the tilt at the head; z and the rotations '
                        'are all of this source')},
    }


_SOURCES = {
    'road_tvv': 'dissertation Table 3-1 (direct) and Table 9-1; VDI 2057 threshold (§2.4.3)',
    'transient': 'dissertation Table 3-1 (transient horizontal dynamics), §8.8.4.2 (99 % '
                 'quantiles); thresholds of Betz (§2.4.3)',
    'weber': 'dissertation Table 3-1 (static horizontal dynamics), eq. 3.5, §8.8.4.2',
    'direction': 'dissertation §2.4.4, §3.4.3 (MacNeilage), §8.8.4.2',
    'tyre': 'dissertation Table 3-1 (indirect: wheel loads through the tyre), §3.4.2',
    'hexapod': 'plant.hexapod limits (docs/hexapod-and-platform.md; §8.8.3)',
}


def _criteria(summary: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Every verdict of the run: name, quantity judged, value, criterion, source, passed."""
    criteria: list[dict[str, Any]] = []

    def add(name: str, quantity: str, value: float, unit: str, criterion: str, source: str,
            passed: bool) -> None:
        criteria.append({'name': name, 'quantity': quantity, 'value': value, 'unit': unit,
                         'criterion': criterion, 'source': source, 'passed': bool(passed)})

    road = summary.get('road_induced') or {}
    if 'shares' in road:
        threshold = road['threshold_mps2']
        for share, entry in road['shares'].items():
            percent = f'{100 * float(share):g} %'
            add(f'road-induced TVV, {percent} exceedance', 'road_induced',
                entry['order_statistic_mps2'], 'm/s^2',
                f'TVV above {threshold:g} m/s^2 at most {percent} of the time',
                _SOURCES['road_tvv'], entry['passed'])
    rendering = summary['rendering']
    for key, entry in rendering['transient'].items():
        unit = 'm/s^2' if key.endswith('mps2') else ('deg/s^2' if 'accel' in key else 'deg/s')
        level = f"{100 * entry['quantile_level']:g} %"
        add(f'rendering transient {key} ({level} quantile)', 'rendering', entry['quantile'],
            unit, f"< {entry['threshold']:g} {unit}", _SOURCES['transient'],
            entry['quantile'] < entry['threshold'])
    weber = rendering.get('weber')
    if weber:
        add('rendering Weber ratio (99 % quantile)', 'rendering',
            weber['kappa_quantiles'].get('0.99', math.nan), '', '< 1', _SOURCES['weber'],
            weber['kappa_quantiles'].get('0.99', math.inf) < 1.0)
        direction = weber['direction_deviation_deg_quantiles'].get('0.99', math.nan)
        add('rendering direction deviation (99 % quantile)', 'rendering', direction, 'deg',
            '< 6 deg', _SOURCES['direction'], not direction >= 6.0)
    tyre = summary.get('tyre')
    if tyre:
        feasible = [max(row) for row, sat in zip(tyre['platform_quantiles'], tyre['saturated'],
                                                 strict=True) if not any(sat)]
        if feasible:
            worst = max(feasible)
            add(f"wheel-load Weber ratio (max, {tyre['tyre']})", 'indirect', worst, '', '< 1',
                _SOURCES['tyre'], worst < 1.0)
    hexapod = summary.get('hexapod')
    if hexapod:
        name = max(hexapod, key=lambda k: hexapod[k]['share_of_limit'])
        share = hexapod[name]['share_of_limit']
        add(f'hexapod {name} (total use)', 'hexapod', 100.0 * share, '% of limit', '<= 100 %',
            _SOURCES['hexapod'], share <= 1.0)
    return criteria


def analyze(series: Mapping[str, Series], config: EvaluationConfig | None = None, *,
            limits: HeaveRollPitchLimits, tyre: str, source: str = '',
            reference_period_ns: int = REFERENCE_PERIOD_NS,
            road_induced: RoadInducedSignals | None = None,
            road_induced_unavailable: str = '', imu_config: Any = None) -> AnalysisResult:
    """Recompute every metric of a run from its raw signals (module docstring).

    Parameters
    ----------
    series
        Signal key -> :class:`Series`; ``'subject_imu'`` is required, the others
        (``'demanded_acceleration'``, ``'tilt'``, ``'wheels'``, ``'hexapod'``, ``'base_imu'``,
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
        force). The plant applies a demand one such period after its stamp (the lockstep latency
        of ``wheels/command`` and ``motion/tilt``), so each subject-IMU sample is compared with
        the sample of that latency (:func:`lockstep_indices`), as the evaluator node does.
    road_induced
        The road-induced part of the run (``wmds_bringup.road_induced``), or None.
    road_induced_unavailable
        Why there is no road-induced part (for the summary), when ``road_induced`` is None.
    imu_config
        The subject IMU's configuration (``plant.imu_subject``, ``wmds_sim.core.imu.ImuConfig``)
        for the sensor-noise floor of the transients, or None.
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

    def applied(key: str, name: str) -> np.ndarray:
        return _selected(series[key], name, step_ns, reference_period_ns, reference_period_ns)

    has_demand, has_tilt = present('demanded_acceleration'), present('tilt')
    has_reference = present('reference_specific_force')
    demanded = (applied('demanded_acceleration', 'linear') if has_demand else np.zeros((n, 3)))
    demanded[:, 2] = 0.0  # vertical cueing is not part of the intended horizontal cue
    if has_tilt:
        roll_cmd = applied('tilt', 'roll_rad')
        pitch_cmd = applied('tilt', 'pitch_rad')
        tilt_rates = np.stack([applied('tilt', 'roll_rate_radps'),
                               applied('tilt', 'pitch_rate_radps')], axis=1)
    else:
        roll_cmd = pitch_cmd = np.zeros(n)
        tilt_rates = np.zeros((n, 2))

    # Measured disturbance, leveled axes: what is left after the intended platform motion.
    translational, angular = disturbance_inputs(felt_level, rates, demanded[:, :2], tilt_rates,
                                                gravity_mps2=g)
    if has_demand or has_tilt:
        inputs = ('disturbance (leveled subject IMU minus demanded acceleration and gravity; '
                  'rates minus commanded tilt rates; the demand at the step the plant applies it)')
    else:
        inputs = 'raw subject IMU minus gravity (no demanded acceleration or tilt in the input)'
        notes.append('no demanded acceleration or tilt: TVV of the raw IMU signals')

    # Road-induced part on the IMU stamps, and the rendering disturbance without it.
    if road_induced is not None:
        road_stamps = np.asarray(road_induced.step_ns, dtype=np.int64)
        if road_stamps[0] > step_ns[0] or road_stamps[-1] < step_ns[-1] - reference_period_ns:
            msg = (f'road-induced signals span {road_stamps[0]}–{road_stamps[-1]} ns, the '
                   f'subject IMU {step_ns[0]}–{step_ns[-1]} ns')
            raise AnalysisError(msg)
        road_force = _interp(step_ns.astype(float), road_stamps.astype(float),
                             road_induced.specific_force_mps2)
        road_rates = _interp(step_ns.astype(float), road_stamps.astype(float),
                             road_induced.angular_rate_radps)
    else:
        road_force, road_rates = np.zeros((n, 3)), np.zeros((n, 2))
    rendering_translational = translational - road_force
    rendering_angular = angular - road_rates

    # Horizontal cue, subject frame (the rendering part: the road-induced force removed).
    felt_subject = level_to_subject(felt_level - road_force, attitude[:, 0],
                                    attitude[:, 1])[:, :2]
    if has_reference:
        intended = applied('reference_specific_force', 'vector')[:, :2]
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
        cue_total = (horizontal_cue_deviation(
            level_to_subject(felt_level, attitude[:, 0], attitude[:, 1])[:, :2], intended,
            config.weber) if road_induced is not None else cue)
    else:
        cue = None
        notes.append('no intended cue (reference specific force, demanded acceleration or '
                     'tilt): no online Weber ratio')

    vibration = evaluate_record(translational, angular, config)
    stats = vibration.statistics
    nperseg = int(min(n, max(16, round(config.psd_segment_s * rate))))
    psd_f, psd = signal.welch(vibration.weighted, fs=rate, nperseg=nperseg, axis=0)
    rendering_vibration = (evaluate_record(rendering_translational, rendering_angular, config)
                           if road_induced is not None else vibration)

    angular_accel = rotational_acceleration(rendering_angular, rate,
                                            config.weber.rotational_acceleration_cutoff_hz)
    transient = transient_exceedances({
        'z_accel_mps2': rendering_translational[:, 2],
        'roll_rate_radps': rendering_angular[:, 0], 'pitch_rate_radps': rendering_angular[:, 1],
        'roll_accel_radps2': angular_accel[:, 0], 'pitch_accel_radps2': angular_accel[:, 1],
    }, config.weber, sample_rate_hz=rate)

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
    summary['road_induced'] = (road_induced.summary if road_induced is not None
                               else {'unavailable': road_induced_unavailable
                                     or 'no road-induced part was computed'})
    rendering: dict[str, Any] = {
        'separated_from_road': road_induced is not None,
        'tvv': rendering_vibration.statistics.to_dict(),
        'transient': {key: {'quantile': transient.quantile[key],
                            'quantile_level': config.weber.transient_quantile,
                            'peak': transient.peak[key],
                            'threshold': transient.threshold[key],
                            'exceedance_share': transient.exceedance_share[key],
                            'situations': transient.situations[key],
                            'situation_duration_s': transient.situation_duration_s[key]}
                      for key in transient.peak},
        'rotational_acceleration_filter': (
            f'central difference of the gyro rates, then a 2nd-order Butterworth low-pass at '
            f'{config.weber.rotational_acceleration_cutoff_hz:g} Hz'),
        'sources': _rendering_sources(series, step_ns, rendering_translational, demanded, config,
                                      present('base_imu')),
    }
    if imu_config is not None:
        floor = sensor_noise_floor(imu_config, rate,
                                   config.weber.rotational_acceleration_cutoff_hz)
        rendering['sources']['sensor_noise'] = {
            'quantile_99': floor,
            'meaning': ('the 99 % quantile of each transient signal from the subject IMU\'s '
                        'white noise and one σ of turn-on bias alone (plant.imu_subject)')}
    summary['rendering'] = rendering
    summary['superposition'] = {
        'tvv': stats.to_dict(),
        'meaning': ('TVV of the whole measured disturbance (road-induced + rendering + sensor '
                    'noise): what the driver feels; the dissertation judges the sources apart '
                    'and names their superposition open research (§10.2)'),
    }
    if cue is not None:
        # weber_online: of the whole measurement, as the evaluator node computes it online
        summary['weber_online'] = weber_online_summary(cue_total, config, cue_source)
        rendering['weber'] = weber_online_summary(cue, config, cue_source)
        direction = np.degrees(np.nan_to_num(np.asarray(cue.direction_rad, dtype=float)))
        for key, above in (('kappa', np.asarray(cue.kappa) > 1.0),
                           ('direction', direction > config.weber.direction_threshold_deg)):
            count, duration = exceedance_situations(above, rate, config.weber.situation_gap_s)
            rendering['weber'][f'{key}_situations'] = count
            rendering['weber'][f'{key}_situation_duration_s'] = duration
    else:
        summary['weber_online'] = None
        rendering['weber'] = None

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
            recomputed = np.interp(t_node[inside], t, cue_total.kappa)
            published = node.fields['kappa'][inside]
            summary['node_weber'] = {
                'messages': int(np.count_nonzero(inside)),
                'max_abs_kappa_difference': float(np.max(np.abs(published - recomputed))),
                'published_max_kappa': float(np.max(published)),
            }

    summary['criteria'] = _criteria(summary)
    road_tvv = None
    if road_induced is not None:
        road_tvv = _interp(step_ns.astype(float), road_stamps.astype(float),
                           road_induced.total_vibration_value_mps2)
    motion = {'demanded_xy': demanded[:, :2], 'felt_xy': felt_subject,
              'intended_xy': intended if intended is not None else np.zeros((n, 2)),
              'tilt_command': np.column_stack([roll_cmd, pitch_cmd]),
              'tilt_actual': attitude[:, :2], 'rotational_acceleration': angular_accel}
    hexapod_use = (_hexapod_use(series['hexapod'], limits)
                   if 'hexapod' in series and len(series['hexapod']) > 2 else None)
    return AnalysisResult(summary=summary, time_s=t, vibration=vibration,
                          psd_frequency_hz=psd_f, psd=psd, cue=cue, transient=transient,
                          tyre=tyre_result, hexapod=hexapod, config=config, limits=limits,
                          rendering=rendering_vibration, road_tvv_mps2=road_tvv, motion=motion,
                          hexapod_use=hexapod_use)

