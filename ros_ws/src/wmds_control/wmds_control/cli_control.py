"""``wmds design-controller`` and ``wmds identify``: the controller synthesis and the step-bar
identification on the command line (thin shell over ``wmds_control.core``)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from wmds_sim.core.schema import ConfigError, config_hash, from_mapping, load_yaml, to_mapping

from .core.identification import IdentificationError, identify_step_response
from .core.lti import LtiError
from .core.synthesis import (
    DOFS,
    DesignResult,
    SynthesisConfig,
    SynthesisError,
    benefit_limit,
    dead_time_sweep,
    design_dof,
    dissertation_tables,
    frequency_shift_sweep,
    parameter_document,
)

__all__ = ['register']

_OUR_ERRORS = (ConfigError, SynthesisError, LtiError, IdentificationError)


def register(subparsers: Any) -> None:
    """Add ``design-controller`` and ``identify`` to an argparse sub-parser collection."""
    from wmds_sim.cli_args import number, output_directory, output_file_with_parents

    design = subparsers.add_parser(
        'design-controller', help='design the hexapod compensators (diss. §7.4, §8.2.3)')
    design.add_argument('--config', required=True, type=Path,
                        help="YAML file with a 'synthesis' section")
    design.add_argument('--json', action='store_true', help='machine-readable output')
    design.add_argument('--report', type=output_directory, metavar='DIR',
                        help='directory for Bode plots and index.md')
    design.add_argument('--output', type=output_file_with_parents, metavar='FILE',
                        help='controller parameter file to write')
    design.add_argument('--no-tables', action='store_true',
                        help='skip the Table 7-1/8-1 reproduction (12 extra designs)')
    design.set_defaults(func=run_design)
    identify = subparsers.add_parser(
        'identify', help='natural frequency and damping from a step-bar run (diss. §4.1.2)')
    identify.add_argument('bag', type=Path, help='rosbag2 directory or file')
    identify.add_argument('--topic', default='imu/subject',
                          help='sensor_msgs/Imu topic (default imu/subject)')
    identify.add_argument('--mass-per-wheel-kg', type=number('kg', gt=0.0), default=None,
                          help='m/3 of eq. 4.5, for the tyre damping d_T')
    identify.add_argument('--band', type=number('Hz', gt=0.0), nargs=2, default=(4.0, 12.0),
                          metavar=('LOW_HZ', 'HIGH_HZ'), help='Hilbert band (default 4 12)')
    identify.add_argument('--json', action='store_true', help='machine-readable output')
    identify.set_defaults(func=run_identify)


# --- design-controller ------------------------------------------------------------------------

def _load_synthesis_config(path: Path) -> tuple[SynthesisConfig, dict[str, Any]]:
    document = load_yaml(path)
    section = document.get('synthesis')
    if section is None:
        msg = f"{path}: no 'synthesis' section"
        raise ConfigError(msg)
    config = from_mapping(SynthesisConfig, section, where='synthesis')
    return config, to_mapping(config)


def _sweeps(config: SynthesisConfig, result: DesignResult) -> dict[str, Any]:
    if result.system == 'tyre_sprung':
        shifts = np.round(np.arange(-2.0, 2.0001, 0.25), 4)
    else:
        shifts = np.round(np.arange(-0.5, 0.5001, 0.1), 4)
    frequency_rows = frequency_shift_sweep(config, result, shifts)
    dead_rows = dead_time_sweep(config, result, np.round(np.arange(0.0, 0.0601, 0.002), 4))
    positive = [row for row in frequency_rows if row['shift_hz'] >= 0.0]
    negative = [row for row in reversed(frequency_rows) if row['shift_hz'] <= 0.0]
    return {
        'frequency_shift': frequency_rows,
        'dead_time': dead_rows,
        'benefit_up_to_dead_time_s': benefit_limit(dead_rows, 'dead_time_s'),
        'benefit_up_to_shift_hz': benefit_limit(positive, 'shift_hz'),
        'benefit_down_to_shift_hz': benefit_limit(negative, 'shift_hz'),
    }


def _summary(result: DesignResult, sweeps: dict[str, Any]) -> dict[str, Any]:
    return {
        'compensator': result.compensator.to_mapping(),
        'clc': result.clc.to_mapping(),
        'olc': result.olc.to_mapping(),
        'prefilter_flat_to_hz': result.prefilter_flat_hz,
        'dissertation_prefilter_flat_to_hz': result.dissertation_prefilter_flat_hz,
        'preview_lookahead_s': result.preview_lookahead_s,
        'robustness': {k: v for k, v in sweeps.items() if k.startswith('benefit')},
        'sweeps': {k: v for k, v in sweeps.items() if not k.startswith('benefit')},
    }


def _fmt(value: float | None, pattern: str = '{:.0%}') -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return 'unstable' if value is None else 'n/a'
    return pattern.format(value)


def _table_markdown(rows: list[dict[str, Any]]) -> list[str]:
    columns = [(d, t) for d in ('heave', 'pitch', 'roll') for t in ('solid', 'pneumatic')]
    names = {'heave': 'z', 'pitch': 'ϑ', 'roll': 'φ', 'solid': 'ST', 'pneumatic': 'PT'}
    header = '| | ' + ' | '.join(f'{names[d]} {names[t]}' for d, t in columns) + ' |'
    lines = [header, '|---' * (len(columns) + 1) + '|']
    for row_name in dict.fromkeys(r['row'] for r in rows):
        cells = []
        for dof, tyre in columns:
            entry = next(r for r in rows if r['row'] == row_name and r['dof'] == dof
                         and r['tyre'] == tyre)
            cells.append(f"{_fmt(entry['ours'])} ({_fmt(entry['dissertation'])})")
        lines.append(f'| {row_name} | ' + ' | '.join(cells) + ' |')
    lines.append('')
    lines.append('Ours (dissertation); ϱ of eq. 7.27, lower is better.')
    return lines


def _plots(config: SynthesisConfig, results: dict[str, DesignResult], directory: Path
           ) -> list[str]:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from .core.synthesis import (
        _actuator_delay,
        command_response,
        olc_open_loop,
        plant_model,
        weighting_magnitude,
    )

    directory.mkdir(parents=True, exist_ok=True)
    files = []
    f = np.geomspace(0.1, 200.0, 2000)
    for dof, result in results.items():
        plant = plant_model(config, system=result.system, tyre=result.tyre, dof=dof)
        path = _actuator_delay(config) * plant.mrb
        loops = {
            'K = 1': (path * _unit_over_s2()).freq_response(f),
            'CLC': (result.compensator.position_tf() * path).freq_response(f),
            'OLC': olc_open_loop(config, plant).freq_response(f),
        }
        figure, axes = plt.subplots(3, 1, figsize=(7, 9), sharex=True)
        for name, response in loops.items():
            axes[0].semilogx(f, 20 * np.log10(np.abs(response)), label=name)
            axes[1].semilogx(f, np.degrees(np.unwrap(np.angle(response))), label=name)
        axes[0].axhline(0.0, color='k', lw=0.5)
        axes[0].set_ylabel('|L| [dB]')
        axes[1].set_ylabel('∠L [deg]')
        axes[0].legend()
        weight = weighting_magnitude(dof, f)
        db = plant.db.freq_response(f)
        olc_name = 'OLC' if result.olc.stable else 'OLC (unstable: not realised)'
        for name, response in (('uncontrolled', np.zeros_like(db)), ('CLC', loops['CLC']),
                               (olc_name, loops['OLC'])):
            axes[2].loglog(f, np.abs(weight * db / f / (1.0 + response)), label=name)
        axes[2].set_ylabel('|W·G_Dis/f| (eq. 7.25)')
        axes[2].set_xlabel('frequency [Hz]')
        axes[2].legend()
        figure.suptitle(f'{result.system} {result.tyre} {dof}: open loop and disturbance')
        name = f'bode_{dof}.png'
        figure.savefig(directory / name, dpi=100)
        plt.close(figure)
        files.append(name)
        cr = command_response(config, plant, result.compensator, result.prefilter, f)
        figure, axis = plt.subplots(figsize=(7, 4))
        axis.semilogx(f, 20 * np.log10(np.abs(cr)))
        axis.axvline(5.0, color='k', lw=0.5)
        axis.set_ylim(-20, 10)
        axis.set_xlabel('frequency [Hz]')
        axis.set_ylabel('|G_CR| [dB]')
        axis.set_title(f'{dof}: command response (eq. 7.30) with pre-filter')
        name = f'command_{dof}.png'
        figure.savefig(directory / name, dpi=100)
        plt.close(figure)
        files.append(name)
    return files


def _unit_over_s2():
    from .core.lti import TransferFunction
    return TransferFunction([1.0], [1.0, 0.0, 0.0])


def run_design(args: argparse.Namespace) -> int:
    try:
        config, mapping = _load_synthesis_config(args.config)
        results = {dof: design_dof(config, dof) for dof in DOFS}
        summary = {dof: _summary(result, _sweeps(config, result))
                   for dof, result in results.items()}
        tables = None if args.no_tables else dissertation_tables(config)
        digest = config_hash(mapping)
        output: dict[str, Any] = {'system': config.system, 'tyre': config.tyre,
                                  'variant': config.variant, 'config_sha256': digest,
                                  'vehicle': config.vehicle, 'dofs': summary}
        if tables is not None:
            output['tables'] = tables
        if args.output is not None:
            document = parameter_document(config, results, digest)
            args.output.parent.mkdir(parents=True, exist_ok=True)
            args.output.write_text(yaml.safe_dump(document, sort_keys=False), encoding='utf-8')
            output['parameter_file'] = str(args.output)
        if args.report is not None:
            files = _plots(config, results, args.report)
            _write_index(args.report, output, files)
            output['report'] = str(args.report / 'index.md')
    except _OUR_ERRORS as err:
        print(f'ERROR: {err}')
        return 1
    except OSError as err:
        print(f'ERROR: {err}')
        return 1
    if args.json:
        print(json.dumps(output, indent=2, allow_nan=False, default=_json_default))
    else:
        print('\n'.join(_text_lines(output)))
    return 0


def _json_default(value: Any) -> Any:
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    msg = f'not serialisable: {value!r}'
    raise TypeError(msg)


def _text_lines(output: dict[str, Any]) -> list[str]:
    lines = [f"design-controller: {output['system']} {output['tyre']} {output['variant']}"]
    for dof, entry in output['dofs'].items():
        clc, olc, robust = entry['clc'], entry['olc'], entry['robustness']
        lines.append(
            f"  {dof:5s} ϱ_CLC {_fmt(clc['rho'])}  PM {_fmt(clc['phase_margin_deg'], '{:.1f}')}°"
            f"  GM {_fmt(clc['gain_margin_db'], '{:.1f}')} dB  OLC {_fmt(olc['rho'])}"
            f"  benefit to {_fmt(robust['benefit_up_to_dead_time_s'], '{:.3f}')} s dead time,"
            f" {_fmt(robust['benefit_up_to_shift_hz'], '{:+.2f}')} Hz;"
            f" command flat to {entry['prefilter_flat_to_hz']:.1f} Hz")
    for name in ('table_7_1', 'table_8_1'):
        if 'tables' in output:
            lines.append(f"{name.replace('_', ' ', 1).replace('_', '-')}:")
            lines.extend('  ' + line for line in _table_markdown(output['tables'][name]))
    for key in ('parameter_file', 'report'):
        if key in output:
            lines.append(f'{key}: {output[key]}')
    return lines


def _write_index(directory: Path, output: dict[str, Any], files: list[str]) -> None:
    lines = [f"# Hexapod controller design: {output['system']}, {output['tyre']}, "
             f"{output['variant']}", '', f"config sha256 `{output['config_sha256']}`", '',
             '| DoF | ϱ CLC | PM [°] | GM [dB] | crossovers [Hz] | ϱ OLC | dead-time limit [s] |'
             ' flat command to [Hz] |', '|---|---|---|---|---|---|---|---|']
    for dof, entry in output['dofs'].items():
        clc = entry['clc']
        crossings = ', '.join(f'{f:.2f}' for f in clc['gain_crossover_hz'])
        lines.append(
            f"| {dof} | {_fmt(clc['rho'])} | {_fmt(clc['phase_margin_deg'], '{:.1f}')} | "
            f"{_fmt(clc['gain_margin_db'], '{:.1f}')} | {crossings} | "
            f"{_fmt(entry['olc']['rho'])} | "
            f"{_fmt(entry['robustness']['benefit_up_to_dead_time_s'], '{:.3f}')} | "
            f"{entry['prefilter_flat_to_hz']:.1f} |")
    if 'tables' in output:
        for name, title in (('table_7_1', 'Table 7-1 (tyre-sprung)'),
                            ('table_8_1', 'Table 8-1 (suspension)')):
            lines += ['', f'## {title}', ''] + _table_markdown(output['tables'][name])
    lines += ['', '## Plots', ''] + [f'![{name}]({name})' for name in files]
    (directory / 'index.md').write_text('\n'.join(lines) + '\n', encoding='utf-8')


# --- identify -------------------------------------------------------------------------------

def _bag_topics(bag: Path) -> set[str]:
    """Topics of a bag (rosbags ``AnyReader`` with ``wmds_eval.bagio.make_typestore()``).

    ``read_bag`` given only topics the bag lacks reads every connection and fails with a
    ``KeyError`` inside (reported to the bagio owner); this check names the missing topic.
    """
    from rosbags.highlevel import AnyReader

    from wmds_eval.bagio import make_typestore

    with AnyReader([bag], default_typestore=make_typestore()) as reader:
        return {connection.topic for connection in reader.connections}


def read_imu_vertical(bag: Path, topic: str) -> tuple[np.ndarray, np.ndarray]:
    """Times (s, header stamps) and ``linear_acceleration.z`` (m/s²) of an Imu topic.

    Reads with ``wmds_eval.bagio.read_bag`` (MCAP rosbag2 bags, Jazzy typestore with the wmds
    messages); its errors become :class:`IdentificationError` with the bag's message.
    """
    from wmds_eval.bagio import BagError, read_bag, scan_mcap

    try:
        if not bag.exists():
            msg = f'{bag}: no such bag'
            raise IdentificationError(msg)
        for file in ([bag] if bag.is_file() else sorted(bag.glob('*.mcap'))):
            scan_mcap(file)   # structural errors first, with bagio's messages
        names = _bag_topics(bag)
        wanted = topic.strip('/')
        if not any(name.strip('/') == wanted or name.endswith('/' + wanted) for name in names):
            listed = ', '.join(sorted(name.lstrip('/') for name in names))
            msg = f'{bag}: no topic {topic!r}; topics are {listed}'
            raise IdentificationError(msg)
        signals = read_bag(bag, topics={'imu': (topic, 'sensor_msgs/msg/Imu')},
                           required=('imu',))
    except BagError as err:
        raise IdentificationError(str(err)) from None
    except IdentificationError:
        raise
    except Exception as err:  # noqa: BLE001 - rosbags raises many types; name the bag
        msg = f'{bag}: cannot read the bag: {type(err).__name__}: {err}'
        raise IdentificationError(msg) from None
    series = signals['imu']
    return series.stamp_ns * 1e-9, series.fields['linear_acceleration'][:, 2]


def run_identify(args: argparse.Namespace) -> int:
    try:
        time_s, accel = read_imu_vertical(args.bag, args.topic)
        if time_s.size < 64:
            msg = f'{args.bag}: topic {args.topic!r} holds only {time_s.size} samples'
            raise IdentificationError(msg)
        # Resample onto a uniform grid (bag stamps jitter) and remove gravity/offset.
        dt = float(np.median(np.diff(time_s)))
        uniform = np.arange(time_s[0], time_s[-1], dt)
        accel_uniform = np.interp(uniform, time_s, accel)
        accel_uniform -= np.median(accel_uniform)
        result = identify_step_response(uniform - uniform[0], accel_uniform,
                                        band_hz=tuple(args.band),
                                        mass_per_wheel_kg=args.mass_per_wheel_kg)
    except _OUR_ERRORS as err:
        print(f'ERROR: {err}')
        return 1
    output = {key: (None if isinstance(value, float) and not math.isfinite(value) else value)
              for key, value in result._asdict().items()}
    output.update({'bag': str(args.bag), 'topic': args.topic})
    if args.json:
        print(json.dumps(output, indent=2))
    else:
        print(f"identify {args.bag} [{args.topic}]: f0 {result.natural_frequency_hz:.2f} Hz, "
              f"D {result.damping_ratio:.4f} (Dω0 {result.decay_rate_per_s:.3f} 1/s, "
              f"R² {result.r_squared:.2f})"
              + (f", d_T {result.tyre_damping_n_s_per_m:.0f} N s/m"
                 if math.isfinite(result.tyre_damping_n_s_per_m) else ''))
    return 0
