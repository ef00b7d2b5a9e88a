"""Whole-body vibration metrics at the subject: running r.m.s., TVV, MTVV, VDV, crest factor.

Standards and sources
---------------------
- ISO 2631-1:1997 §6.3 (basic r.m.s., eq. 1), §6.3.1 (running r.m.s., eq. 6 exponential, MTVV
  eq. 7; VDV eq. 8), §6.5 / eq. 10 (vector sum with the multiplying factors k of §8.2.3).
- Dissertation eq. 2.1 (running r.m.s. by *linear* integration over the last tau = 1 s) and
  eq. 2.2 (total vibration value TVV from the running values of x, y, z, roll, pitch with the
  combination factors gamma); perception threshold 0.015 m/s^2 (VDI 2057, digest §7.2).

One algorithm serves both paths: :class:`VibrationEvaluator` is fed blocks of any size (the
evaluator node feeds what arrives), :func:`evaluate_record` feeds the whole record as one block.
The running sums are built so that the floating-point operations do not depend on the block
boundaries, so both paths give the same numbers bit for bit (the whole-run sums agree to
rounding, far below 1e-9 relative).

Linear running r.m.s. (eq. 2.1), exactly a sliding window of the last N = round(tau fs)
samples (zero before the start): with the squared samples split into consecutive frames of N
samples (aligned to the first sample), prefix sums P_b restart in every frame, and the window
sum at offset r of frame b is (T_{b-1} - P_{b-1}[r]) + P_b[r] (T the frame total). That is exact
up to rounding accumulated over at most two frames: no drift over a 48-minute run and no
cancellation against the total of the run.

Exponential running r.m.s. (ISO 2631-1 eq. 6): y_n = a y_{n-1} + (1 - a) x_n^2 with
a = exp(-1 / (tau fs)), the exact solution of tau dy/dt = x^2 - y for x^2 held over a sample.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from scipy import signal

from wmds_sim.core.params import GRAVITY_MPS2
from wmds_sim.core.schema import ConfigError, param

from .distribution import LogHistogram
from .tyre_horizontal import TyreHorizontalConfig
from .weber import WeberConfig
from .weighting import WEIGHTINGS, WeightingFilter

__all__ = [
    'DOFS',
    'EvaluationConfig',
    'RunningBlock',
    'RunningRms',
    'VibrationError',
    'VibrationEvaluator',
    'VibrationResult',
    'VibrationStatistics',
    'disturbance_inputs',
    'empirical_cdf',
    'evaluate_record',
]

DOFS: tuple[str, ...] = ('x', 'y', 'z', 'roll', 'pitch')
_WEIGHTING_NAMES = tuple(WEIGHTINGS)


class VibrationError(ValueError):
    """An input of the vibration evaluation is invalid."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class EvaluationConfig:
    """ISO 2631-1 evaluation at the subject (YAML section ``evaluation``)."""

    sample_rate_hz: float = param(1000.0, unit='Hz', gt=0.0,
                                  doc='rate of the evaluated subject signals',
                                  source='docs/evaluation.md (IMU rate; W_e needs >= 286 Hz)')
    weighting_x: str = param('Wd', choices=_WEIGHTING_NAMES, doc='weighting of x acceleration',
                             source='ISO 2631-1 §8.2.2 (seated, comfort)')
    weighting_y: str = param('Wd', choices=_WEIGHTING_NAMES, doc='weighting of y acceleration',
                             source='ISO 2631-1 §8.2.2 (seated, comfort)')
    weighting_z: str = param('Wk', choices=_WEIGHTING_NAMES, doc='weighting of z acceleration',
                             source='ISO 2631-1 §8.2.2 (seated, comfort)')
    weighting_roll: str = param('We', choices=_WEIGHTING_NAMES,
                                doc='weighting of roll acceleration',
                                source='ISO 2631-1 §8.2.3; digest §7.1, §10 item 5 (assumed)')
    weighting_pitch: str = param('We', choices=_WEIGHTING_NAMES,
                                 doc='weighting of pitch acceleration',
                                 source='ISO 2631-1 §8.2.3; digest §7.1, §10 item 5 (assumed)')
    tau_s: float = param(1.0, unit='s', gt=0.0, doc='running r.m.s. integration time tau',
                         source='dissertation §2.4.2 eq. 2.1; ISO 2631-1 §6.3.1 (1 s)')
    running_mode: str = param('linear', choices=('linear', 'exponential'),
                              doc='running r.m.s.: sliding window (eq. 2.1) or exponential',
                              source='dissertation eq. 2.1; ISO 2631-1 eq. 6')
    factor_x: float = param(1.0, ge=0.0, doc='TVV combination factor gamma_x',
                            source='ISO 2631-1 §8.2.3 (seat surface, comfort)')
    factor_y: float = param(1.0, ge=0.0, doc='TVV combination factor gamma_y',
                            source='ISO 2631-1 §8.2.3 (seat surface, comfort)')
    factor_z: float = param(1.0, ge=0.0, doc='TVV combination factor gamma_z',
                            source='ISO 2631-1 §8.2.3 (seat surface, comfort)')
    factor_roll_m_per_rad: float = param(0.63, unit='m/rad', ge=0.0,
                                         doc='TVV combination factor gamma_roll (r_x)',
                                         source='ISO 2631-1 §8.2.3 (seat surface, comfort)')
    factor_pitch_m_per_rad: float = param(0.4, unit='m/rad', ge=0.0,
                                          doc='TVV combination factor gamma_pitch (r_y)',
                                          source='ISO 2631-1 §8.2.3 (seat surface, comfort)')
    angular_input: str = param('rate', choices=('rate', 'acceleration'),
                               doc='angular input fed to the evaluator (rates are '
                                   'differentiated by backward difference)',
                               source='docs/evaluation.md (IMUs report rates)')
    filter_initial: str = param('steady', choices=('steady', 'zero'),
                                doc='weighting filters start in the steady state of the first '
                                    'sample or at rest',
                                source='docs/evaluation.md')
    threshold_mps2: float = param(0.015, unit='m/s^2', gt=0.0,
                                  doc='perception threshold of the total vibration value',
                                  source='dissertation §2.4.3 (VDI 2057 p. 29)')
    quantiles: tuple[float, ...] = param((0.5, 0.9, 0.99, 1.0), ge=0.0, le=1.0,
                                         doc='TVV quantiles reported over the run',
                                         source='dissertation §3.1.2, §8.8.4.2')
    quantile_resolution: float = param(
        1e-3, ge=1e-5, le=0.5,
        doc='relative bin width of the whole-run quantiles (TVV, Weber): counted in fixed '
            'memory (0.39 MB per quantity at 1e-3, 39 MB at the finest 1e-5), error at most '
            'half of it (minimum and maximum exact)',
        source='docs/evaluation.md#whole-run-quantiles')
    publish_rate_hz: float = param(10.0, unit='Hz', gt=0.0,
                                   doc='rate of the evaluator node output',
                                   source='docs/evaluation.md')
    weber: WeberConfig = param(WeberConfig, doc='Weber-ratio and absolute thresholds',
                               source='dissertation §2.4.3, §3.4.2')
    tyre: TyreHorizontalConfig = param(TyreHorizontalConfig,
                                       doc='isolated horizontal tyre analysis (offline; the '
                                           "tyre itself is the plant's, plant.vertical.tyre)",
                                       source='dissertation §4.4.2')
    reference_wait_s: float = param(0.5, unit='s', gt=0.0,
                                    doc='lockstep: simulated time the subject IMU may run ahead '
                                        'of a missing cueing sample before the evaluator node '
                                        'holds the last one (the input is absent)',
                                    source='docs/evaluation.md (graph skew is below 20 ms)')
    psd_segment_s: float = param(10.0, unit='s', gt=0.0,
                                 doc='Welch segment length of the weighted PSD (offline)',
                                 source='docs/evaluation.md (0.1 Hz resolution)')

    def __post_init__(self) -> None:
        if self.sample_rate_hz * self.tau_s < 1.0:
            msg = (f'tau_s * sample_rate_hz must be >= 1 sample, got {self.tau_s!r} s * '
                   f'{self.sample_rate_hz!r} Hz')
            raise ConfigError(msg)
        if self.publish_rate_hz > self.sample_rate_hz:
            msg = (f'publish_rate_hz ({self.publish_rate_hz!r} Hz) must not exceed '
                   f'sample_rate_hz ({self.sample_rate_hz!r} Hz)')
            raise ConfigError(msg)

    @property
    def weightings(self) -> tuple[str, ...]:
        """Weighting names in :data:`DOFS` order."""
        return (self.weighting_x, self.weighting_y, self.weighting_z, self.weighting_roll,
                self.weighting_pitch)

    @property
    def factors(self) -> np.ndarray:
        """Combination factors gamma in :data:`DOFS` order (1, 1, 1 and m/rad)."""
        return np.array([self.factor_x, self.factor_y, self.factor_z,
                         self.factor_roll_m_per_rad, self.factor_pitch_m_per_rad])


class RunningRms:
    """Running mean square of a multichannel signal, independent of the block boundaries.

    Parameters
    ----------
    window_samples
        N = tau * fs (linear mode) or the time constant in samples (exponential mode).
    channels
        Number of channels.
    mode
        ``'linear'`` (sliding window over the last N samples, zeros before the start) or
        ``'exponential'``.
    """

    def __init__(self, window_samples: float, channels: int, mode: str = 'linear') -> None:
        if mode not in ('linear', 'exponential'):
            msg = f"mode must be 'linear' or 'exponential', got {mode!r}"
            raise VibrationError(msg)
        if not window_samples >= 1.0:
            msg = f'window_samples must be >= 1, got {window_samples!r}'
            raise VibrationError(msg)
        self.mode = mode
        self.channels = channels
        if mode == 'linear':
            self.window = int(round(window_samples))
        else:
            self.window = float(window_samples)
            self._decay = math.exp(-1.0 / window_samples)
        self.reset()

    def reset(self) -> None:
        """Start again from a zero history."""
        if self.mode == 'linear':
            self._previous = np.zeros((self.window, self.channels))  # P_{b-1}
            self._current = np.zeros((self.window, self.channels))  # P_b, filled to _offset
            self._offset = 0
        else:
            self._state = np.zeros((1, self.channels))

    def process(self, squares: np.ndarray) -> np.ndarray:
        """Mean squares (samples, channels) for the squared samples ``squares``."""
        if self.mode == 'exponential':
            decay = self._decay
            out, self._state = signal.lfilter([1.0 - decay], [1.0, -decay], squares, axis=0,
                                              zi=self._state)
            return out
        n_window = self.window
        if squares.shape[0] == 1 and self._offset < n_window:
            # One sample: the same two additions the block path does, without array set-up.
            offset = self._offset
            prefix = (self._current[offset - 1] + squares[0]) if offset else squares[0] + 0.0
            self._current[offset] = prefix
            window_sum = (self._previous[n_window - 1] - self._previous[offset]) + prefix
            self._offset += 1
            if self._offset == n_window:
                self._previous, self._current = self._current, self._previous
                self._offset = 0
            return (window_sum / n_window)[None, :]
        out = np.empty_like(squares)
        start = 0
        total = squares.shape[0]
        while start < total:
            take = min(n_window - self._offset, total - start)
            offset = self._offset
            segment = squares[start:start + take]
            last = self._current[offset - 1] if offset else np.zeros(self.channels)
            prefix = np.cumsum(np.concatenate([last[None, :], segment]), axis=0)[1:]
            self._current[offset:offset + take] = prefix
            frame_total = self._previous[n_window - 1]
            window_sum = (frame_total - self._previous[offset:offset + take]) + prefix
            out[start:start + take] = window_sum / n_window
            self._offset += take
            start += take
            if self._offset == n_window:
                self._previous, self._current = self._current, self._previous
                self._offset = 0
        return out


class RunningBlock(NamedTuple):
    """Per-sample output of one block: running r.m.s. per DoF and the TVV."""

    running_rms: np.ndarray  # (samples, 5): m/s^2 (x, y, z) and rad/s^2 (roll, pitch)
    total_vibration_value_mps2: np.ndarray  # (samples,)


@dataclasses.dataclass(frozen=True)
class VibrationStatistics:
    """Whole-run statistics of the weighted subject vibration.

    Per-DoF arrays are in :data:`DOFS` order, m/s^2 for x, y, z and rad/s^2 for roll, pitch
    (VDV in m/s^1.75 and rad/s^1.75).
    """

    samples: int
    duration_s: float
    overall_rms: np.ndarray
    peak: np.ndarray
    crest_factor: np.ndarray
    vdv: np.ndarray
    mtvv: np.ndarray
    overall_total_mps2: float
    max_total_vibration_value_mps2: float
    threshold_mps2: float
    exceedance_share: float
    tvv_quantiles: dict[float, float]

    def to_dict(self) -> dict[str, object]:
        """Plain JSON-serialisable mapping."""
        per_dof = {name: {dof: float(value) for dof, value in zip(DOFS, getattr(self, name),
                                                                     strict=True)}
                   for name in ('overall_rms', 'peak', 'crest_factor', 'vdv', 'mtvv')}
        return {
            'samples': self.samples,
            'duration_s': self.duration_s,
            **per_dof,
            'overall_total_mps2': self.overall_total_mps2,
            'max_total_vibration_value_mps2': self.max_total_vibration_value_mps2,
            'threshold_mps2': self.threshold_mps2,
            'exceedance_share': self.exceedance_share,
            'tvv_quantiles': {f'{q:g}': v for q, v in self.tvv_quantiles.items()},
        }


class VibrationResult(NamedTuple):
    """Record-path result: per-sample running values and the whole-run statistics."""

    running: RunningBlock
    weighted: np.ndarray  # (samples, 5) weighted accelerations
    statistics: VibrationStatistics


def _block(value: object, columns: int, what: str) -> np.ndarray:
    data = np.asarray(value, dtype=float)
    if data.ndim == 1 and columns == 1:
        data = data[:, None]
    if data.ndim != 2 or data.shape[1] != columns:
        msg = f'{what} must have shape (samples, {columns}), got {data.shape}'
        raise VibrationError(msg)
    if not np.all(np.isfinite(data)):
        msg = f'{what} must be finite; reject NaN/Inf samples before evaluating'
        raise VibrationError(msg)
    return data


class VibrationEvaluator:
    """Streaming ISO 2631-1 evaluation of the subject motion (node path).

    Feed :meth:`process` consecutive blocks of translational accelerations (samples, 3) in
    m/s^2 (x, y, z) and angular rates or accelerations (samples, 2) (roll, pitch; rad/s or
    rad/s^2 per ``config.angular_input``), all at ``config.sample_rate_hz``. Gravity in z and
    other DC offsets are removed by the weighting high pass (with ``filter_initial='steady'``
    without a start transient).
    """

    def __init__(self, config: EvaluationConfig | None = None) -> None:
        self.config = config or EvaluationConfig()
        fs = self.config.sample_rate_hz
        groups: dict[str, list[int]] = {}
        for index, name in enumerate(self.config.weightings):
            groups.setdefault(name, []).append(index)
        # One second-order-section cascade per distinct weighting, run with scipy for blocks;
        # the same coefficients stacked over the 5 DoFs (shorter cascades padded with identity
        # sections) for the one-sample fast path. The state lives in one (sections, 2, 5) array.
        self._groups = []
        for name, indices in groups.items():
            sos = WeightingFilter(name, fs, initial=self.config.filter_initial).sos
            self._groups.append((np.array(indices), sos, signal.sosfilt_zi(sos)))
        sections = max(sos.shape[0] for _, sos, _ in self._groups)
        coefficients = np.zeros((sections, 6, len(DOFS)))
        coefficients[:, 0, :] = 1.0
        coefficients[:, 3, :] = 1.0
        for indices, sos, _ in self._groups:
            coefficients[:sos.shape[0], :, indices] = sos[:, :, None]
        self._b0, self._b1, self._b2 = (coefficients[:, 0].copy(), coefficients[:, 1].copy(),
                                        coefficients[:, 2].copy())
        self._a1, self._a2 = coefficients[:, 4].copy(), coefficients[:, 5].copy()
        self._sections = sections
        self._factors_squared = self.config.factors ** 2
        window = self.config.tau_s * fs
        self._running = RunningRms(window, len(DOFS), self.config.running_mode)
        self.reset()

    def reset(self) -> None:
        """Forget everything: filters, running windows and statistics."""
        self._filter_state: np.ndarray | None = None
        self._running.reset()
        self._last_rate: np.ndarray | None = None
        self._samples = 0
        self._sum_squares = np.zeros(len(DOFS))
        self._sum_fourth = np.zeros(len(DOFS))
        self._peak = np.zeros(len(DOFS))
        self._mtvv_ms = np.zeros(len(DOFS))
        self._max_tvv = 0.0
        self._exceeding = 0
        self._tvv_distribution = LogHistogram(self.config.quantile_resolution)
        self._latest: RunningBlock | None = None

    # -- per-block path -------------------------------------------------------------------

    def _angular_acceleration(self, angular: np.ndarray) -> np.ndarray:
        if self.config.angular_input == 'acceleration':
            return angular
        if self._last_rate is None:
            self._last_rate = angular[0].copy()  # zero derivative at the first sample
        extended = np.concatenate([self._last_rate[None, :], angular])
        self._last_rate = angular[-1].copy()
        return np.diff(extended, axis=0) * self.config.sample_rate_hz

    def weight(self, translational: object, angular: object) -> np.ndarray:
        """Weighted accelerations (samples, 5) of one block (advances the filter state)."""
        trans = _block(translational, 3, 'translational')
        ang = _block(angular, 2, 'angular')
        if trans.shape[0] != ang.shape[0]:
            msg = (f'translational and angular must have the same number of samples, got '
                   f'{trans.shape[0]} and {ang.shape[0]}')
            raise VibrationError(msg)
        if trans.shape[0] == 0:
            return np.empty((0, len(DOFS)))
        raw = np.concatenate([trans, self._angular_acceleration(ang)], axis=1)
        if self._filter_state is None:
            self._filter_state = self._initial_filter_state(raw[0])
        if raw.shape[0] == 1:
            return self._weight_one(raw)
        weighted = np.empty_like(raw)
        state = self._filter_state
        for indices, sos, _ in self._groups:
            count = sos.shape[0]
            weighted[:, indices], zi = signal.sosfilt(sos, raw[:, indices], axis=0,
                                                      zi=state[:count, :, indices])
            state[:count, :, indices] = zi
        return weighted

    def _initial_filter_state(self, first: np.ndarray) -> np.ndarray:
        state = np.zeros((self._sections, 2, len(DOFS)))
        if self.config.filter_initial == 'steady':
            for indices, sos, zi_unit in self._groups:
                state[:sos.shape[0], :, indices] = zi_unit[:, :, None] * first[indices]
        return state

    def _weight_one(self, raw: np.ndarray) -> np.ndarray:
        """One sample through all cascades at once (the recursion of scipy's sosfilt)."""
        x = raw[0]
        z0, z1 = self._filter_state[:, 0], self._filter_state[:, 1]
        b0, b1, b2, a1, a2 = self._b0, self._b1, self._b2, self._a1, self._a2
        for s in range(self._sections):
            y = b0[s] * x + z0[s]
            z0[s] = b1[s] * x - a1[s] * y + z1[s]
            z1[s] = b2[s] * x - a2[s] * y
            x = y
        return x[None, :]

    def process(self, translational: object, angular: object) -> RunningBlock:
        """Evaluate one block; returns the running r.m.s. per DoF and the TVV per sample."""
        weighted = self.weight(translational, angular)
        return self._evaluate_weighted(weighted)

    def _evaluate_weighted(self, weighted: np.ndarray) -> RunningBlock:
        squares = weighted * weighted
        mean_squares = self._running.process(squares)
        g2 = self._factors_squared
        # Explicit element-wise sum in a fixed order: the same per-sample arithmetic for any
        # block size (a BLAS dot product could reorder it).
        total_ms = (g2[0] * mean_squares[:, 0] + g2[1] * mean_squares[:, 1]
                    + g2[2] * mean_squares[:, 2] + g2[3] * mean_squares[:, 3]
                    + g2[4] * mean_squares[:, 4])
        tvv = np.sqrt(total_ms)
        running = RunningBlock(np.sqrt(mean_squares), tvv)
        if weighted.shape[0]:
            self._samples += weighted.shape[0]
            self._sum_squares += squares.sum(axis=0)
            self._sum_fourth += (squares * squares).sum(axis=0)
            self._peak = np.maximum(self._peak, np.abs(weighted).max(axis=0))
            self._mtvv_ms = np.maximum(self._mtvv_ms, mean_squares.max(axis=0))
            self._max_tvv = max(self._max_tvv, float(tvv.max()))
            self._exceeding += int(np.count_nonzero(tvv > self.config.threshold_mps2))
            self._tvv_distribution.add(tvv)
            self._latest = running
        return running

    # -- running values for the node ------------------------------------------------------

    @property
    def samples(self) -> int:
        """Samples evaluated so far."""
        return self._samples

    @property
    def evaluated_time_s(self) -> float:
        """Time evaluated so far, s."""
        return self._samples / self.config.sample_rate_hz

    @property
    def max_total_vibration_value_mps2(self) -> float:
        """Largest TVV so far, m/s^2."""
        return self._max_tvv

    @property
    def exceedance_share(self) -> float:
        """Share of the evaluated samples with TVV above the threshold (0 before any)."""
        return self._exceeding / self._samples if self._samples else 0.0

    def latest(self) -> dict[str, float]:
        """Latest running values (fields of wmds_msgs/VibrationMetrics, without the header)."""
        if self._latest is None:
            rms = np.zeros(len(DOFS))
            tvv = 0.0
        else:
            rms = self._latest.running_rms[-1]
            tvv = float(self._latest.total_vibration_value_mps2[-1])
        return {
            'running_rms_x_mps2': float(rms[0]),
            'running_rms_y_mps2': float(rms[1]),
            'running_rms_z_mps2': float(rms[2]),
            'running_rms_roll_radps2': float(rms[3]),
            'running_rms_pitch_radps2': float(rms[4]),
            'total_vibration_value_mps2': tvv,
            'threshold_mps2': self.config.threshold_mps2,
            'exceedance_share': self.exceedance_share,
            'max_total_vibration_value_mps2': self._max_tvv,
            'evaluated_time_s': self.evaluated_time_s,
        }

    def statistics(self) -> VibrationStatistics:
        """Whole-run statistics of everything evaluated so far."""
        if self._samples == 0:
            msg = 'no samples evaluated yet; feed at least one block first'
            raise VibrationError(msg)
        fs = self.config.sample_rate_hz
        overall_ms = self._sum_squares / self._samples
        overall_rms = np.sqrt(overall_ms)
        with np.errstate(divide='ignore', invalid='ignore'):
            crest = np.where(overall_rms > 0.0, self._peak / overall_rms, np.nan)
        vdv = (self._sum_fourth / fs) ** 0.25
        levels = self.config.quantiles
        quantiles = dict(zip(levels, self._tvv_distribution.quantiles(levels), strict=True))
        return VibrationStatistics(
            samples=self._samples,
            duration_s=self.evaluated_time_s,
            overall_rms=overall_rms,
            peak=self._peak.copy(),
            crest_factor=crest,
            vdv=vdv,
            mtvv=np.sqrt(self._mtvv_ms),
            overall_total_mps2=float(np.sqrt(np.sum(self._factors_squared * overall_ms))),
            max_total_vibration_value_mps2=self._max_tvv,
            threshold_mps2=self.config.threshold_mps2,
            exceedance_share=self.exceedance_share,
            tvv_quantiles=quantiles,
        )


def evaluate_record(translational: object, angular: object,
                    config: EvaluationConfig | None = None) -> VibrationResult:
    """Evaluate a whole record (offline path); identical numbers to the streaming path.

    Parameters
    ----------
    translational
        (samples, 3) subject accelerations x, y, z, m/s^2.
    angular
        (samples, 2) roll, pitch rates (rad/s) or accelerations (rad/s^2), per
        ``config.angular_input``.
    """
    evaluator = VibrationEvaluator(config)
    weighted = evaluator.weight(translational, angular)
    running = evaluator._evaluate_weighted(weighted)  # noqa: SLF001 - same object, one block
    return VibrationResult(running, weighted, evaluator.statistics())


def disturbance_inputs(felt_level_mps2: object, rates_radps: object,
                       demanded_xy_mps2: object | None = None,
                       tilt_rates_radps: object | None = None, *,
                       gravity_mps2: float = GRAVITY_MPS2) -> tuple[np.ndarray, np.ndarray]:
    """Evaluator inputs from the subject IMU: the motion that motion cueing did not intend.

    The one definition shared by the evaluator node and the offline analysis (docs/evaluation.md
    §5): translational = f_IMU (leveled axes) - (a_dem,x, a_dem,y, g); angular = IMU roll/pitch
    rates - commanded tilt rates.

    Parameters
    ----------
    felt_level_mps2
        (samples, 3) specific force of ``imu/subject`` (leveled axes), m/s^2.
    rates_radps
        (samples, 2) or (samples, 3) angular rates of ``imu/subject``, rad/s (x, y used).
    demanded_xy_mps2
        (samples, 2) demanded horizontal platform acceleration on the same stamps, or None.
    tilt_rates_radps
        (samples, 2) commanded roll and pitch rates on the same stamps, or None.
    """
    felt = np.asarray(felt_level_mps2, dtype=float)
    rates = np.asarray(rates_radps, dtype=float)
    if felt.ndim != 2 or felt.shape[1] != 3 or rates.ndim != 2 or rates.shape[1] not in (2, 3) \
            or rates.shape[0] != felt.shape[0]:
        msg = (f'felt_level_mps2 must be (samples, 3) and rates_radps (samples, 2 or 3) with '
               f'the same samples, got {felt.shape} and {rates.shape}')
        raise VibrationError(msg)
    translational = felt - np.array([0.0, 0.0, gravity_mps2])
    if demanded_xy_mps2 is not None:
        translational[:, :2] -= np.asarray(demanded_xy_mps2, dtype=float)
    angular = rates[:, :2].copy()
    if tilt_rates_radps is not None:
        angular -= np.asarray(tilt_rates_radps, dtype=float)
    return translational, angular


def empirical_cdf(values: object) -> tuple[np.ndarray, np.ndarray]:
    """Sorted values and their cumulative probabilities P(X <= x) = (i + 1) / n."""
    data = np.sort(np.asarray(values, dtype=float).ravel())
    if data.size == 0:
        msg = 'values must not be empty'
        raise VibrationError(msg)
    return data, np.arange(1, data.size + 1) / data.size
