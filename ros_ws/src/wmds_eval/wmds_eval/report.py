"""Report of an analysed run: one self-contained HTML page, PNG figures, a Markdown index and
``summary.json``.

``report.html`` is the page to open: the run's answer in words, the criteria table, every figure
with a short interpretation generated from the run's numbers, and the notes. It is one file —
figures embedded as base64 PNG ``data:`` URIs, CSS inline, no external or relative reference —
so it opens from the file system and stays whole when copied or mailed. ``index.md`` beside it
holds the same text with links to the PNG files.

Figures (matplotlib, Agg backend, one message each):

- ``tvv.png``: total vibration value over time of the road-induced part (when it is separated),
  the motion-rendering disturbance and their superposition, against the perception threshold;
  the legend sits outside the axes, so it hides no data;
- ``tvv_cdf.png``: their cumulative distributions, with the threshold;
- ``psd.png``: Welch PSD of the weighted signals per DoF (the superposition);
- ``motion.png``: demanded vs rendered motion over time: intended vs felt horizontal specific
  force (subject frame), tilt command vs actual roll and pitch, and the rendering rotational
  acceleration against the Table 3-1 threshold;
- ``weber.png``: Weber-ratio quantiles (online cue, and per a_ref from the tyre analysis);
- ``hexapod.png``: peak stroke, velocity and acceleration as shares of the hexapod limits
  (those of the run's ``plant.hexapod``);
- ``hexapod_use.png``: the hexapod's use of its limits over time: per stroke, velocity and
  acceleration the largest share over heave, roll and pitch, coloured by the DoF that sets it.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import io
import json
import math
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .core.analysis import AnalysisResult
from .core.vibration import DOFS, empirical_cdf

__all__ = ['ReportError', 'ReportFigure', 'json_ready', 'report_figures', 'summary_table',
           'write_report']

# At most this many points per plotted time series: a 48-min run at 1 kHz has 2.9 M samples,
# more than any screen shows. Decimation keeps each bucket's maximum (of signed series its
# minimum and maximum) so peaks stay visible.
_MAX_PLOT_POINTS = 20_000

_HEXAPOD_DOFS = ('heave', 'roll', 'pitch')
_HEXAPOD_LEVELS = ('stroke', 'velocity', 'acceleration')
_DOF_COLOURS = {'heave': 'tab:purple', 'roll': 'tab:cyan', 'pitch': 'tab:olive'}
_OUTSIDE_RIGHT = {'loc': 'upper left', 'bbox_to_anchor': (1.01, 1.0), 'borderaxespad': 0.0,
                  'fontsize': 9}
"""Legend keywords that put it beside the axes, where it hides no data."""


class ReportError(OSError):
    """The report directory cannot be written."""


@dataclasses.dataclass
class ReportFigure:
    """One figure of the report: its file stem, caption, matplotlib figure and interpretation."""

    key: str
    caption: str
    figure: Any
    interpretation: str


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use('Agg', force=True)
    import matplotlib.pyplot as plt

    return plt


def _layout(fig: Any, left: float = 0.09, right: float = 0.97, **margins: float) -> None:
    # Fixed margins instead of tight_layout, which measures every tick label (seconds per
    # figure on a loaded machine) for the same result on these simple layouts.
    fig.subplots_adjust(left=left, right=right, **({'bottom': 0.13, 'top': 0.9, 'wspace': 0.3}
                                                   | margins))


def _decimate_max(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """At most ``_MAX_PLOT_POINTS`` samples: each bucket's first time and its maximum (per
    column of a 2-D ``y``)."""
    if t.size <= _MAX_PLOT_POINTS:
        return t, y
    bucket = int(math.ceil(t.size / _MAX_PLOT_POINTS))
    usable = (t.size // bucket) * bucket
    return (t[:usable:bucket], y[:usable].reshape(-1, bucket, *y.shape[1:]).max(axis=1))


def _decimate_envelope(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A signed series in at most ``_MAX_PLOT_POINTS`` samples: each bucket's minimum and
    maximum, so the peaks of both signs stay visible."""
    if t.size <= _MAX_PLOT_POINTS:
        return t, y
    bucket = int(math.ceil(t.size / (_MAX_PLOT_POINTS // 2)))
    usable = (t.size // bucket) * bucket
    shaped = y[:usable].reshape(-1, bucket, *y.shape[1:])
    envelope = np.stack([shaped.min(axis=1), shaped.max(axis=1)], axis=1)
    return np.repeat(t[:usable:bucket], 2), envelope.reshape(-1, *y.shape[1:])


def _seconds(value: float, duration_s: float) -> str:
    return f'{value:.0f}' if duration_s >= 100.0 else f'{value:.1f}'


def _stretches(t: np.ndarray, above: np.ndarray, gap_s: float) -> list[tuple[float, float]]:
    """Start and end times of the stretches where ``above`` holds, merged across gaps of at most
    ``gap_s``."""
    indices = np.flatnonzero(above)
    if indices.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(t[indices]) > gap_s)
    starts = indices[np.concatenate([[0], breaks + 1])]
    ends = indices[np.concatenate([breaks, [indices.size - 1]])]
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends, strict=True)]


class _Curve(NamedTuple):
    """One part of the measured disturbance in the TVV figures."""

    label: str
    phrase: str
    colour: str
    values: np.ndarray
    maximum: float
    share: float


def _tvv_curves(result: AnalysisResult) -> list[_Curve]:
    """Road-induced (when separated), rendering (when separated) and superposition; maxima and
    shares from the summary, so the text agrees with the table."""
    summary = result.summary
    curves = []
    if result.road_tvv_mps2 is not None:
        road = summary['road_induced']
        curves.append(_Curve('road-induced (floor criterion)',
                             'The road-induced part (what the floor verdict judges, Table 9-1)',
                             'tab:green', result.road_tvv_mps2, road['max_tvv_mps2'],
                             road['exceedance_share']))
        rendering = result.rendering.statistics
        curves.append(_Curve('motion rendering', 'The motion-rendering part (judged by the '
                             'transient thresholds and Weber ratios, not by this TVV)',
                             'tab:orange', result.rendering.running.total_vibration_value_mps2,
                             rendering.max_total_vibration_value_mps2,
                             rendering.exceedance_share))
        label = 'superposition (driver)'
        phrase = 'The superposition (what the driver feels; reported, not judged: §10.2)'
    else:
        label = 'measured (not separated)'
        phrase = ('The measured disturbance (road-induced and rendering together: '
                  f"{summary['road_induced'].get('unavailable', 'no road-induced part')})")
    statistics = result.vibration.statistics
    curves.append(_Curve(label, phrase, 'tab:blue', result.vibration.running
                         .total_vibration_value_mps2, statistics.max_total_vibration_value_mps2,
                         statistics.exceedance_share))
    return curves


def _bounded(curves: list[_Curve]) -> list[_Curve]:
    """The curves that can be plotted: an unstable linear loop gives an infinite TVV."""
    return [curve for curve in curves if np.all(np.isfinite(curve.values))]


def _exceedance_phrase(t: np.ndarray, curve: _Curve, threshold: float, gap_s: float) -> str:
    if not np.all(np.isfinite(curve.values)):
        return (f'{curve.phrase} is unbounded — its linear closed loop is unstable — and is '
                f'not plotted.')
    duration = float(t[-1]) if t.size else 0.0
    peak_at = _seconds(float(t[int(np.argmax(curve.values))]), duration)
    peak = f'max {_fmt(curve.maximum)} m/s² at {peak_at} s'
    stretches = _stretches(t, curve.values > threshold, gap_s)
    if not stretches:
        return f'{curve.phrase} stays below the threshold: {peak}.'
    start, end = max(stretches, key=lambda span: span[1] - span[0])
    where = (f'in one stretch, from {_seconds(start, duration)} to {_seconds(end, duration)} s'
             if len(stretches) == 1 else
             f'in {len(stretches)} stretches (gaps up to {gap_s:g} s merged), the longest from '
             f'{_seconds(start, duration)} to {_seconds(end, duration)} s')
    return (f'{curve.phrase} exceeds the threshold {100 * curve.share:.1f} % of the time '
            f'{where}; {peak}.')


def _figure_tvv(plt: Any, result: AnalysisResult) -> ReportFigure:
    threshold = result.config.threshold_mps2
    t = result.time_s
    curves = _tvv_curves(result)
    plotted = _bounded(curves)
    fig, ax = plt.subplots(figsize=(12, 4.5))
    for curve in plotted:
        # The superposition (last) is drawn wide underneath: where one part dominates, the
        # superposition and that part coincide and both stay visible.
        under = curve is curves[-1] and len(plotted) > 1
        ax.plot(*_decimate_max(t, curve.values), lw=1.6 if under else 0.8,
                alpha=0.6 if under else 1.0, zorder=1 if under else 2, color=curve.colour,
                label=curve.label)
        peak = int(np.argmax(curve.values))
        ax.plot(t[peak], curve.values[peak], 'o', ms=5, color=curve.colour)
    ax.axhline(threshold, color='tab:red', ls='--', label=f'threshold {threshold:g} m/s²')
    # Log axis: the road-induced part is often two orders below the rendering part. From a
    # third of the smallest median (or two decades below the threshold, whichever is lower;
    # at most five decades) to twice the largest maximum.
    top = max([curve.maximum for curve in plotted] + [threshold]) * 2.0
    medians = [float(np.median(curve.values)) for curve in plotted]
    bottom = min([threshold / 100.0, *[0.3 * m for m in medians if m > 0.0]])
    ax.set_yscale('log')
    ax.set_ylim(max(bottom, top * 1e-5), top)
    ax.set_xlim(float(t[0]), float(t[-1]))
    ax.set_title(f'Total vibration value over time (running r.m.s., τ = '
                 f'{result.config.tau_s:g} s)')
    ax.set_xlabel('time [s]')
    ax.set_ylabel('TVV [m/s²]')
    ax.grid(True, alpha=0.3)
    ax.legend(**_OUTSIDE_RIGHT)
    _layout(fig, left=0.07, right=0.78)
    gap = result.config.tau_s  # closer than one averaging window: the same episode
    text = ' '.join([
        f'Each curve is the running r.m.s. total vibration value (eq. 2.2) of one part of the '
        f'measured disturbance, on a log scale against the perception threshold {threshold:g} '
        f'm/s² (dashed); a dot marks each maximum.',
        *[_exceedance_phrase(t, curve, threshold, gap) for curve in curves]])
    return ReportFigure('tvv', 'Total vibration value over time: road-induced, rendering, '
                        'superposition', fig, text)


def _figure_cdf(plt: Any, result: AnalysisResult) -> ReportFigure:
    threshold = result.config.threshold_mps2
    curves = _bounded(_tvv_curves(result))
    fig, ax = plt.subplots(figsize=(10, 4.5))
    upper = threshold
    for curve in curves:
        values, probability = empirical_cdf(curve.values)
        step = max(1, values.size // _MAX_PLOT_POINTS)
        ax.plot(np.append(values[::step], values[-1]), np.append(probability[::step], 1.0),
                color=curve.colour,
                label=f'{curve.label}: {100 * (1 - curve.share):.1f} % below')
        upper = max(upper, float(values[-1]))
    ax.axvline(threshold, color='tab:red', ls='--', label=f'threshold {threshold:g} m/s²')
    # Log axis over the range that matters: two decades below the threshold to the maximum
    # (the first second's ramp-up from zero would otherwise stretch it over 15 decades).
    upper *= 1.5
    ax.set_xscale('log')
    ax.set_xlim(min(threshold / 100.0, upper / 1e3), upper)
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel('TVV [m/s²]')
    ax.set_ylabel('share of time ≤ TVV')
    ax.set_title('Distribution of the total vibration value')
    ax.grid(True, alpha=0.3)
    ax.legend(**_OUTSIDE_RIGHT)
    _layout(fig, left=0.08, right=0.6)
    below = ', '.join(f'{curve.label} {100 * (1 - curve.share):.1f} %' for curve in curves)
    road = result.summary['road_induced']
    if 'shares' in road:
        allowed = ' / '.join(f'{100 * float(share):g} %' for share in road['shares'])
        verdict = (f'The floor verdicts allow the road-induced curve {allowed} of the time '
                   f'above the threshold (Table 9-1 asks 0 %).')
    else:
        verdict = 'The floor cannot be judged from these curves: the road-induced part is not ' \
                  'separated.'
    text = (f'Share of the run\'s time at or below each total vibration value (log axis). '
            f'Where a curve crosses the dashed threshold, read the share of time below it: '
            f'{below}. {verdict}')
    return ReportFigure('tvv_cdf', 'Cumulative distribution of the total vibration value',
                        fig, text)


def _figure_psd(plt: Any, result: AnalysisResult) -> ReportFigure:
    f = result.psd_frequency_hz
    keep = f > 0
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for index, dof in enumerate(DOFS):
        ax = axes[0] if index < 3 else axes[1]
        weighting = result.config.weightings[index]
        ax.loglog(f[keep], np.maximum(result.psd[keep, index], 1e-30),
                  label=f'{dof} ({weighting})')
    for ax, columns in ((axes[0], slice(0, 3)), (axes[1], slice(3, 5))):
        top = float(np.max(result.psd[keep, columns])) if np.any(keep) else 1.0
        if top > 0.0:
            ax.set_ylim(top * 1e-8, top * 3.0)  # eight decades below the largest peak
    axes[0].set_ylabel('PSD [(m/s²)²/Hz]')
    axes[1].set_ylabel('PSD [(rad/s²)²/Hz]')
    for ax, title in zip(axes, ('translational, weighted', 'rotational, weighted'), strict=True):
        ax.set_xlabel('frequency [Hz]')
        ax.set_xlim(0.1, min(100.0, f[-1]))
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        ax.legend(loc='lower left')
    _layout(fig)
    rms = result.summary['vibration']['overall_rms']

    def strongest(dofs: tuple[str, ...], unit: str) -> str:
        dof = max(dofs, key=lambda name: rms[name])
        column = result.psd[keep, DOFS.index(dof)]
        peak_hz = float(f[keep][int(np.argmax(column))]) if column.size else math.nan
        return f'{dof} carries the most ({_fmt(rms[dof])} {unit} r.m.s.), peaking at ' \
               f'{_fmt(peak_hz)} Hz'

    text = (f'Welch power spectral density of the frequency-weighted superposition (the whole '
            f'measured disturbance) per degree of freedom; the area under a curve is the square '
            f'of its weighted r.m.s. value. Translational: {strongest(DOFS[:3], "m/s²")}; '
            f'rotational: {strongest(DOFS[3:], "rad/s²")}. A peak names the band that '
            f'dominates: a resonance of the vehicle or its control loops, or the road\'s '
            f'wavelengths at the driving speed.')
    return ReportFigure('psd', 'Weighted PSD per degree of freedom (Welch)', fig, text)


def _figure_motion(plt: Any, result: AnalysisResult) -> ReportFigure:
    motion = result.motion
    t = result.time_s
    deg = math.degrees(1.0)
    weber = result.config.weber
    limit = weber.rotational_acceleration_threshold_degps2
    fig, axes = plt.subplots(4, 1, figsize=(12, 10), sharex=True)
    for ax, axis, column in ((axes[0], 'x', 0), (axes[1], 'y', 1)):
        ax.plot(*_decimate_envelope(t, motion['intended_xy'][:, column]), color='black',
                lw=1.0, ls='--', label='intended')
        ax.plot(*_decimate_envelope(t, motion['felt_xy'][:, column]), color='tab:blue',
                lw=0.7, label='felt (rendering)')
        ax.set_ylabel(f'specific force {axis}\n[m/s²]')
    for column, (name, colour) in enumerate((('roll', 'tab:cyan'), ('pitch', 'tab:olive'))):
        axes[2].plot(*_decimate_envelope(t, deg * motion['tilt_command'][:, column]),
                     color=colour, ls='--', lw=1.0, label=f'{name} command')
        axes[2].plot(*_decimate_envelope(t, deg * motion['tilt_actual'][:, column]),
                     color=colour, lw=0.7, alpha=0.8, label=f'{name} actual')
        axes[3].plot(*_decimate_envelope(t, deg * motion['rotational_acceleration'][:, column]),
                     color=colour, lw=0.7, label=name)
    axes[2].set_ylabel('tilt [°]')
    for sign in (1.0, -1.0):
        axes[3].axhline(sign * limit, color='tab:red', ls='--',
                        label=f'±{limit:g} °/s² (Table 3-1)' if sign > 0 else None)
    axes[3].set_ylabel('rotational accel.\n[°/s²]')
    axes[3].set_xlabel('time [s]')
    axes[0].set_title('Demanded vs rendered motion (road-induced part removed)')
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(**_OUTSIDE_RIGHT)
    axes[3].set_xlim(float(t[0]), float(t[-1]))
    _layout(fig, left=0.09, right=0.8, bottom=0.06, top=0.95, hspace=0.25)
    return ReportFigure('motion', 'Demanded vs rendered motion over time', fig,
                        _motion_text(result))


def _motion_text(result: AnalysisResult) -> str:
    motion, summary = result.motion, result.summary
    rendering = summary['rendering']
    deg = math.degrees(1.0)
    if result.cue is not None:
        error = motion['felt_xy'] - motion['intended_xy']
        rms = np.sqrt(np.mean(error ** 2, axis=0))
        weber = rendering.get('weber') or {}
        kappa = (weber.get('kappa_quantiles') or {}).get('0.99')
        cue = (f'Top two panels: the horizontal specific force the driver should feel '
               f"(intended, from {weber.get('intended_cue_from', 'the demand')}) and what the "
               f'subject IMU measured without the road-induced part, in the subject frame; '
               f'felt minus intended has {_fmt(rms[0])} m/s² r.m.s. in x and {_fmt(rms[1])} '
               f'm/s² in y')
        if kappa is not None:
            cue += (f', and the Weber ratio\'s 99 % quantile is {_fmt(kappa)} '
                    f"({'unnoticed' if kappa < 1.0 else 'noticeable'}: the criterion is < 1)")
        cue += '.'
    else:
        cue = ('Top two panels: no intended cue in the input (reference specific force, demanded '
               'acceleration or tilt), so the intended curves are zero and no Weber ratio is '
               'judged.')
    tilt_error = deg * np.max(np.abs(motion['tilt_actual'] - motion['tilt_command']), axis=0)
    tilt = (f"Third panel: tilt command vs the subject's actual roll and pitch; they differ "
            f'by at most {_fmt(tilt_error[0])}° in roll and {_fmt(tilt_error[1])}° in pitch.')
    transient = rendering['transient']
    roll, pitch = transient['roll_accel_degps2'], transient['pitch_accel_degps2']
    level = f"{100 * roll['quantile_level']:g} %"
    judged = ('below the threshold' if max(roll['quantile'], pitch['quantile'])
              < roll['threshold'] else 'ABOVE the threshold')
    accel = (f"Bottom panel: the rotational acceleration of the rendering disturbance "
             f"({rendering['rotational_acceleration_filter']}) against ±"
             f"{roll['threshold']:g} °/s²; its {level} quantile is {_fmt(roll['quantile'])} "
             f"°/s² in roll and {_fmt(pitch['quantile'])} °/s² in pitch ({judged}, "
             f"§8.8.4.2), maxima {_fmt(roll['peak'])} and {_fmt(pitch['peak'])} °/s².")
    return ' '.join([cue, tilt, accel])


def _figure_weber(plt: Any, result: AnalysisResult) -> ReportFigure | None:
    panels = []
    if result.cue is not None:
        panels.append('cue')
    if result.tyre is not None:
        panels.append('tyre')
    if not panels:
        return None
    fig, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 4), squeeze=False)
    levels = result.config.quantiles
    sentences = []
    for ax, panel in zip(axes[0], panels, strict=True):
        if panel == 'cue':
            kappa = result.cue.kappa
            values = np.quantile(kappa, levels)
            ax.bar([f'{100 * q:g} %' for q in levels], values, color='tab:blue')
            ax.set_title('Online Weber ratio (felt vs intended cue)')
            ax.set_xlabel('quantile')
            weber = result.summary['rendering'].get('weber') or {}
            q99 = (weber.get('kappa_quantiles') or {}).get('0.99', math.nan)
            sentences.append(
                f"{'Left' if len(panels) > 1 else 'The bars'}: quantiles of the Weber ratio κ of "
                f'the rendered horizontal cue (felt vs intended specific force, eq. 3.5), where '
                f'κ = 1 is the just-noticeable difference (dashed); the 99 % quantile is '
                f"{_fmt(q99)}, {'below' if q99 < 1.0 else 'above'} 1, and κ is above 1 for "
                f"{100 * weber.get('kappa_share_above_1', math.nan):.1f} % of the time.")
        else:
            tyre = result.tyre
            for index, q in enumerate(tyre.quantile_levels):
                ax.plot(tyre.a_ref_mps2, tyre.platform_quantiles[:, index], marker='o',
                        label=f'{100 * q:g} %')
            saturated = tyre.saturated.any(axis=1)
            if np.any(saturated):
                ax.plot(tyre.a_ref_mps2[saturated],
                        tyre.platform_quantiles[saturated, -1], 'rx', ms=10,
                        label='beyond friction peak')
            ax.set_yscale('log')
            ax.set_xlabel('reference acceleration a_ref [m/s²]')
            ax.set_title(f'Wheel-load-induced Weber ratio ({tyre.tyre} tyre)')
            ax.legend(loc='best')
            feasible = ~saturated
            if np.any(feasible):
                worst_row = int(np.argmax(np.where(feasible,
                                                   tyre.platform_quantiles.max(axis=1), -np.inf)))
                worst = float(tyre.platform_quantiles[worst_row].max())
                judged = (f'the largest ratio within the friction peak is {_fmt(worst)} at '
                          f'a_ref = {tyre.a_ref_mps2[worst_row]:g} m/s² '
                          f"({'below' if worst < 1.0 else 'above'} 1)")
            else:
                judged = 'every a_ref lies beyond the friction peak'
            sentences.append(
                f"{'Right' if len(panels) > 1 else 'The curves'}: the Weber ratio the wheel-load "
                f'fluctuations cause through the {tyre.tyre} tyre, per reference acceleration '
                f'and quantile (§3.4.2); {judged}'
                + (f'; {int(np.count_nonzero(saturated))} a_ref beyond the friction peak '
                   f'(red crosses)' if np.any(saturated) else '') + '.')
        ax.axhline(1.0, color='tab:red', ls='--')
        ax.set_ylabel('Weber ratio κ (1 = perception threshold)')
        ax.grid(True, alpha=0.3)
    _layout(fig)
    return ReportFigure('weber', 'Weber-ratio quantiles', fig, ' '.join(sentences))


def _figure_hexapod(plt: Any, result: AnalysisResult) -> ReportFigure | None:
    if result.hexapod is None:
        return None
    names = list(result.hexapod)
    shares = [100.0 * result.hexapod[name]['share_of_limit'] for name in names]
    colours = ['tab:red' if share > 100.0 else 'tab:green' for share in shares]
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.barh([name.replace('_', ' ') for name in names], shares, color=colours)
    ax.axvline(100.0, color='tab:red', ls='--', label='limit')
    ax.set_xlim(0.0, 1.35 * max(100.0, *shares))  # room for the value labels
    for y, name in enumerate(names):
        entry = result.hexapod[name]
        ax.text(shares[y], y, f" {entry['peak']:.3g} / {entry['limit']:.3g} {entry['unit']}",
                va='center', fontsize=8)
    ax.set_xlabel('peak as share of the hexapod limit [%]')
    ax.set_title('Hexapod requirements (peak |value| over the run; limits of plant.hexapod)')
    ax.invert_yaxis()
    ax.grid(True, axis='x', alpha=0.3)
    ax.legend(loc='best')
    _layout(fig, left=0.2)
    worst = names[int(np.argmax(shares))]
    entry = result.hexapod[worst]
    above = [name.replace('_', ' ') for name, share in zip(names, shares, strict=True)
             if share > 100.0]
    text = (f'Each bar is the peak |value| of one hexapod degree of freedom and level over the '
            f'run as a share of the limit the plant enforces (plant.hexapod); red bars exceed '
            f"it. Worst: {worst.replace('_', ' ')} at {100 * entry['share_of_limit']:.0f} % "
            f"({entry['peak']:.3g} of {entry['limit']:.3g} {entry['unit']}); "
            + (f"{len(above)} of {len(names)} above the limit ({', '.join(above)})."
               if above else f'all {len(names)} within their limits.'))
    road_hexapod = (result.summary.get('road_induced') or {}).get('hexapod') or {}
    if road_hexapod:
        name = max(road_hexapod, key=lambda key: road_hexapod[key]['share_of_limit'])
        text += (f' Compensating the road-induced part alone needs at most '
                 f"{100 * road_hexapod[name]['share_of_limit']:.1f} % ({name.replace('_', ' ')}, "
                 f'the linear closed loop): the rest is motion rendering.')
    return ReportFigure('hexapod', 'Hexapod requirements against the limits', fig, text)


def _figure_hexapod_use(plt: Any, result: AnalysisResult) -> ReportFigure | None:
    use = result.hexapod_use
    if use is None:
        return None
    t = use['time_s']
    duration = float(t[-1])
    fig, axes = plt.subplots(3, 1, figsize=(12, 7.5), sharex=True)
    peaks, at_limit = [], []
    for ax, level in zip(axes, _HEXAPOD_LEVELS, strict=True):
        shares = 100.0 * np.stack([use[f'{dof}_{level}'] for dof in _HEXAPOD_DOFS], axis=1)
        t_plot, plotted = _decimate_max(t, shares)
        largest, governing = plotted.max(axis=1), plotted.argmax(axis=1)
        ax.plot(t_plot, largest, color='lightgrey', lw=0.6)
        for index, dof in enumerate(_HEXAPOD_DOFS):
            if np.any(governing == index):
                ax.plot(t_plot, np.where(governing == index, largest, np.nan), lw=0.9,
                        color=_DOF_COLOURS[dof], label=dof)
        ax.axhline(100.0, color='tab:red', ls='--', label='limit (100 %)')
        top = float(shares.max())
        ax.set_ylim(0.0, 1.1 * max(100.0, top))
        ax.set_ylabel(f'{level}\n[% of limit]')
        ax.grid(True, alpha=0.3)
        ax.legend(**_OUTSIDE_RIGHT)
        sample, column = np.unravel_index(int(np.argmax(shares)), shares.shape)
        peaks.append(f'{level} {top:.0f} % ({_HEXAPOD_DOFS[column]}, at '
                     f'{_seconds(float(t[sample]), duration)} s)')
        full = shares.max(axis=1) >= 100.0
        if np.any(full):
            dof = _HEXAPOD_DOFS[int(np.bincount(shares[full].argmax(axis=1),
                                                minlength=3).argmax())]
            at_limit.append(f'{level} {100 * np.mean(full):.1f} % of the time (mostly {dof})')
    axes[0].set_title('Hexapod use of its limits over time (largest share over heave, roll, '
                      'pitch)')
    axes[-1].set_xlabel('time [s]')
    axes[-1].set_xlim(float(t[0]), duration)
    _layout(fig, left=0.08, right=0.82, bottom=0.08, top=0.94, hspace=0.2)
    text = (f"Each panel shows, at every instant, the largest share of the hexapod's stroke, "
            f'velocity or acceleration limit over heave, roll and pitch, coloured by the degree '
            f'of freedom that sets it; the dashed line is the limit. Peaks: {"; ".join(peaks)}. '
            + (f"At or above the limit: {'; '.join(at_limit)}." if at_limit
               else 'No level reaches its limit.'))
    return ReportFigure('hexapod_use', 'Hexapod use of its limits over time', fig, text)


def report_figures(result: AnalysisResult) -> list[ReportFigure]:
    """Every figure of the report with its interpretation, in the report's order.

    The figures are open matplotlib figures (Agg): the caller saves and closes them.
    """
    plt = _pyplot()
    builders = (_figure_tvv, _figure_cdf, _figure_psd, _figure_motion, _figure_weber,
                _figure_hexapod, _figure_hexapod_use)
    figures = []
    for build in builders:
        figure = build(plt, result)
        if figure is not None:
            figures.append(figure)
    return figures


def json_ready(value: Any) -> Any:
    """``value`` with NaN/Inf as None and numpy scalars as Python numbers (strict JSON)."""
    if isinstance(value, dict):
        return {str(key): json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(item) for item in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def _fmt(value: Any, spec: str = '.3g') -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return '–' if value is None else ('∞' if value > 0 else '-∞')
    return format(value, spec)


def answer_lines(summary: dict[str, Any]) -> list[str]:
    """The run's answer in words: the floor, the rendering, the hexapod, what the driver feels."""
    lines = []
    road = summary.get('road_induced') or {}
    if 'shares' in road:
        zero = road['shares']['0']
        ratio = zero['floor_to_acceptable']
        verdict = ('within what this system accepts' if zero['passed']
                   else 'too rough for this system')
        comparison = (f'{_fmt(ratio, ".2g")}× rougher than' if ratio > 1.0
                      else f'{_fmt(1.0 / ratio if ratio > 0 else math.inf, ".2g")}× smoother '
                           f'than')
        lines.append(
            f"Floor (Table 9-1 criterion, road-induced TVV never above "
            f"{road['threshold_mps2']:g} m/s²): Φ = {_fmt(road['roughness_cm3'])} cm³ is "
            f"{comparison} the {_fmt(zero['acceptable_roughness_cm3'])} cm³ "
            f"(depth gauge {_fmt(zero['acceptable_depth_gauge_mm'])} mm) this system accepts "
            f"on this run's path — {verdict}; road-induced max TVV "
            f"{_fmt(road['max_tvv_mps2'], '.3g')} m/s², "
            f"{100 * road['exceedance_share']:.1f} % of the time above.")
    else:
        lines.append(f"Floor: not judged — {road.get('unavailable', 'no road-induced part')}.")
    rendering = summary.get('rendering') or {}
    transient = rendering.get('transient') or {}
    if transient:
        failed = [key for key, entry in transient.items()
                  if entry['quantile'] >= entry['threshold']]
        worst = max(transient, key=lambda k: transient[k]['quantile'] / transient[k]['threshold'])
        entry = transient[worst]
        weber = rendering.get('weber') or {}
        situations = (sum(item['situations'] for item in transient.values())
                      + weber.get('kappa_situations', 0) + weber.get('direction_situations', 0))
        kappa = (weber.get('kappa_quantiles') or {}).get('0.99')
        source = ('' if rendering.get('separated_from_road')
                  else ' (road part not separated: the whole measurement)')
        lines.append(
            f"Rendering (§8.8.4.2, 99 % quantiles against Table 3-1){source}: "
            + ('below every threshold' if not failed else 'ABOVE for ' + ', '.join(failed))
            + f"; closest {worst} {_fmt(entry['quantile'])} of {entry['threshold']:g}"
            + (f', Weber ratio {_fmt(kappa)} of 1' if kappa is not None else '')
            + f"; {situations} exceedance situation(s) counted per signal (transients, Weber "
              f"ratio, direction), maximum of {worst} {_fmt(entry['peak'])}.")
    hexapod = summary.get('hexapod')
    if hexapod and 'requirements' in hexapod:      # the engine's summary nests them
        hexapod = hexapod['requirements']
    if hexapod:
        name = max(hexapod, key=lambda k: hexapod[k]['share_of_limit'])
        share = hexapod[name]['share_of_limit']
        road_hexapod = road.get('hexapod') or {}
        road_worst = (max(entry['share_of_limit'] for entry in road_hexapod.values())
                      if road_hexapod else None)
        lines.append(
            f"Hexapod: worst {name} at {100 * share:.0f} % of its limit (total use)"
            + (f'; road-induced compensation needs at most {100 * road_worst:.1f} %'
               if road_worst is not None else '') + '.')
    superposition = (summary.get('superposition') or {}).get('tvv') or summary['vibration']
    lines.append(
        f"Driver feels (superposition of all sources, beyond the dissertation, §10.2): max TVV "
        f"{_fmt(superposition['max_total_vibration_value_mps2'])} m/s², "
        f"{100 * superposition['exceedance_share']:.1f} % of the time above "
        f"{superposition['threshold_mps2']:g} m/s².")
    return lines


def summary_table(summary: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """Rows (criterion, value, criterion, verdict) of every criterion, then reported numbers."""
    rows = [('duration', f"{summary['duration_s']:.1f} s", '', '')]
    for entry in summary.get('criteria', []):
        unit = f" {entry['unit']}" if entry['unit'] else ''
        rows.append((entry['name'], f"{_fmt(entry['value'], '.4g')}{unit}",
                     f"{entry['criterion']} [{entry['source']}]",
                     'pass' if entry['passed'] else 'FAIL'))
    superposition = (summary.get('superposition') or {}).get('tvv') or summary['vibration']
    rows.append(('superposition max TVV (reported, not judged)',
                 f"{superposition['max_total_vibration_value_mps2']:.4g} m/s²", '', ''))
    node = summary.get('node_metrics')
    if node:
        rows.append(('node TVV vs recomputed', f"{node['max_abs_tvv_difference_mps2']:.2g} m/s²",
                     '', ''))
    node_weber = summary.get('node_weber')
    if node_weber:
        rows.append(('node Weber ratio vs recomputed',
                     f"{node_weber['max_abs_kappa_difference']:.2g}", '', ''))
    return rows


_CSS = """
body { font-family: system-ui, sans-serif; max-width: 72em; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.45; }
h1 { font-size: 1.45em; } h2 { font-size: 1.15em; border-bottom: 1px solid #ccc;
                                padding-bottom: 0.2em; margin-top: 2em; }
ul.answer li { margin: 0.45em 0; }
table { border-collapse: collapse; width: 100%; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.5em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
td.pass { color: #1a7f37; font-weight: 600; } td.fail { color: #c62828; font-weight: 700; }
figure { margin: 1.5em 0; } figure img { max-width: 100%; height: auto; }
figcaption { font-weight: 600; margin: 0.4em 0 0.2em; }
p.interpretation { margin: 0.2em 0 0; }
p.interrupted { background: #fff3cd; border: 1px solid #e0b000; padding: 0.5em 0.8em; }
"""


def _interrupted(summary: dict[str, Any]) -> str:
    return (f"Interrupted by the user ({summary['interrupted_by']}): this report covers the "
            f"recorded {summary['duration_s']:.1f} s, not the planned run.")


def _html_page(summary: dict[str, Any], answer: list[str],
               figures: list[tuple[ReportFigure, bytes]]) -> str:
    escape = html.escape
    title = f"wmds run analysis: {summary.get('source') or 'run'}"
    rows = []
    for name, value, criterion, verdict in summary_table(summary):
        css = {'pass': ' class="pass"', 'FAIL': ' class="fail"'}.get(verdict, '')
        rows.append(f'<tr><td>{escape(name)}</td><td>{escape(value)}</td>'
                    f'<td>{escape(criterion)}</td><td{css}>{escape(verdict)}</td></tr>')
    parts = [
        '<!DOCTYPE html>', '<html lang="en">', '<head>', '<meta charset="utf-8">',
        f'<title>{escape(title)}</title>', f'<style>{_CSS}</style>', '</head>', '<body>',
        f'<h1>{escape(title)}</h1>',
        *([f'<p class="interrupted">{escape(_interrupted(summary))}</p>']
          if summary.get('interrupted_by') else []),
        '<section id="answer"><h2>Answer</h2><ul class="answer">',
        *[f'<li>{escape(line)}</li>' for line in answer], '</ul></section>',
        '<section id="criteria"><h2>Criteria</h2><table>',
        '<thead><tr><th>criterion</th><th>value</th><th>requirement [source]</th>'
        '<th>verdict</th></tr></thead><tbody>', *rows, '</tbody></table></section>',
        '<section id="figures"><h2>Figures</h2>']
    for figure, png in figures:
        data = base64.b64encode(png).decode('ascii')
        parts.append(f'<figure id="{escape(figure.key)}">'
                     f'<img src="data:image/png;base64,{data}" alt="{escape(figure.caption)}">'
                     f'<figcaption>{escape(figure.caption)}</figcaption>'
                     f'<p class="interpretation">{escape(figure.interpretation)}</p></figure>')
    parts.append('</section><section id="notes"><h2>Notes</h2><ul>')
    parts += [f'<li>{escape(note)}</li>' for note in summary['notes']]
    configuration = (summary.get('configuration') or {}).get('source')
    parts += [f"<li>Inputs: {escape(summary['inputs'])}.</li>",
              *([f'<li>Configuration: {escape(configuration)}.</li>'] if configuration else []),
              '<li>Every number: summary.json beside this page; the figures as PNG files and '
              'this text in Markdown: index.md.</li>', '</ul></section>', '</body>', '</html>', '']
    return '\n'.join(parts)


def write_report(result: AnalysisResult, out_dir: str | Path, *,
                 dpi: int = 110) -> dict[str, Path]:
    """Write ``report.html`` (self-contained), the PNG figures, ``index.md`` and
    ``summary.json`` into ``out_dir``; return the paths (``'html'`` is the page to open)."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        msg = f'{out}: cannot create the report directory: {err.strerror}'
        raise ReportError(msg) from None
    plt = _pyplot()
    files: dict[str, Path] = {}
    rendered: list[tuple[ReportFigure, bytes]] = []
    for figure in report_figures(result):
        buffer = io.BytesIO()
        figure.figure.savefig(buffer, format='png', dpi=dpi)
        plt.close(figure.figure)
        path = out / f'{figure.key}.png'
        path.write_bytes(buffer.getvalue())
        files[figure.key] = path
        rendered.append((figure, buffer.getvalue()))
    summary = json_ready(result.summary)
    summary_path = out / 'summary.json'
    summary_path.write_text(json.dumps(summary, indent=2) + '\n', encoding='utf-8')
    files['summary'] = summary_path
    answer = answer_lines(summary)
    page = out / 'report.html'
    page.write_text(_html_page(summary, answer, rendered), encoding='utf-8')
    files['html'] = page
    lines = [f"# wmds run analysis: {summary.get('source') or 'run'}", '',
             *([f'**{_interrupted(summary)}**', ''] if summary.get('interrupted_by') else []),
             *[f'- {line}' for line in answer], '',
             f"Inputs: {summary['inputs']}.", '',
             '| metric | value | criterion | verdict |', '|---|---|---|---|']
    lines += [f'| {a} | {b} | {c} | {d} |' for a, b, c, d in summary_table(summary)]
    lines += ['', '## Figures', '']
    for figure, _ in rendered:
        lines += [f'### {figure.caption}', '', f'![{figure.caption}]({figure.key}.png)', '',
                  figure.interpretation, '']
    if summary['notes']:
        lines += ['## Notes', ''] + [f'- {note}' for note in summary['notes']] + ['']
    lines += ['Numbers: [summary.json](summary.json); one self-contained page: '
              '[report.html](report.html).', '']
    (out / 'index.md').write_text('\n'.join(lines), encoding='utf-8')
    files['index'] = out / 'index.md'
    return files
