"""``wmds simulate``: run a system configuration with the offline engine and print its summary.

    wmds simulate --config NAME|PATH [--duration S] [--seed N]
                  [--path auto|per_step|vectorised] [--tyre-analysis] [--json]
                  [--fail-on-criteria]

NAME is a shipped system configuration (``wmds_bringup/config/systems``) or a YAML path. The
engine steps the graph's cores in the graph's data flow (docs/engine.md); the summary holds the
TVV statistics, wheel loads, hexapod requirements and simulator motion.
"""

from __future__ import annotations

import json
from typing import Any

__all__ = ['register']


def register(subparsers: Any) -> None:
    """Add ``simulate`` to an argparse sub-parser collection."""
    from wmds_sim.cli_args import integer, number

    parser = subparsers.add_parser(
        'simulate', help='run a system configuration offline (no ROS) and print its summary',
        epilog='exit status: 0 the run worked (whatever the verdicts), 1 an error, 2 a bad '
               'command line, 3 with --fail-on-criteria a criterion failed')
    parser.add_argument('--config', required=True, metavar='NAME|PATH',
                        help='shipped system configuration name or YAML file')
    parser.add_argument('--duration', type=number('s', gt=0.0), metavar='S',
                        help='simulated time in s (default: the scenario length)')
    parser.add_argument('--seed', type=integer(ge=0), metavar='N',
                        help='override the master seed')
    parser.add_argument('--path', choices=('auto', 'per_step', 'vectorised'), default='auto',
                        help='engine path (default auto: vectorised where the configuration '
                             'allows it)')
    parser.add_argument('--tyre-analysis', dest='tyre_analysis', action='store_true',
                        help='also run the isolated horizontal tyre analysis of the wheel loads')
    parser.add_argument('--json', action='store_true', help='print the summary as JSON')
    parser.add_argument('--fail-on-criteria', dest='fail_on_criteria', action='store_true',
                        help='exit 3 when a criterion failed')
    parser.set_defaults(func=_simulate)


def _simulate(args: Any) -> int:
    from wmds_eval.verdicts import exit_code_for_criteria
    from wmds_sim.core.schema import ConfigError

    from .engine import EngineError, run_offline
    from .system_config import load_system_config

    overrides = {'seed': args.seed} if args.seed is not None else None
    try:
        config = load_system_config(args.config, overrides=overrides)
        result = run_offline(config, duration_s=args.duration, path=args.path,
                             tyre_analysis=args.tyre_analysis)
    except (ConfigError, EngineError) as err:
        print(f'ERROR: {err}')
        return 1
    summary = result.summary()
    if args.json:
        print(json.dumps(summary, indent=2, default=_plain))
    else:
        print(_text(summary))
    return exit_code_for_criteria(summary, fail_on_criteria=args.fail_on_criteria)


def _plain(value: Any) -> Any:
    if hasattr(value, 'tolist'):
        return value.tolist()
    return str(value)


def _text(summary: dict[str, Any]) -> str:
    tvv = summary['tvv']
    loads = summary['wheel_loads_n']
    sim = summary['simulator']
    from wmds_eval.report import answer_lines, json_ready

    lines = [*answer_lines(json_ready(summary)), '']
    lines += [
        f"{summary['name']} (seed {summary['seed']}): {summary['duration_s']:.3f} s simulated in "
        f"{summary['wall_time_s']:.2f} s ({summary['real_time_factor']:.1f}x real time, "
        f"{summary['path']} path)",
    ]
    if summary['fallback_reason']:
        lines.append(f"  not vectorised: {summary['fallback_reason']}")
    quantiles = ', '.join(f'q{level} {value:.4f}'
                          for level, value in tvv['quantiles_mps2'].items())
    lines += [
        f"  superposition TVV: max {tvv['max_mps2']:.4f} m/s^2, overall "
        f"{tvv['overall_mps2']:.4f} m/s^2, "
        f"{100 * tvv['exceedance_share']:.1f} % above {tvv['threshold_mps2']} m/s^2",
        f'  TVV quantiles: {quantiles}',
        '  overall r.m.s.: ' + ', '.join(f'{dof} {value:.4f}'
                                        for dof, value in tvv['overall_rms'].items()),
        '  wheel loads N: min ' + ' '.join(f'{v:.0f}' for v in loads['min'])
        + ', max ' + ' '.join(f'{v:.0f}' for v in loads['max'])
        + f", lift-off share {loads['lift_off_share']:.4f}",
        f"  simulator: speed max {sim['speed_mps']['max']:.2f} m/s, acceleration max "
        f"{sim['acceleration_mps2']['max']:.2f} m/s^2, "
        f"{sim['max_distance_from_start_m']:.1f} m from the start at most",
    ]
    requirements = summary['hexapod']['requirements'] or {}
    for key, entry in requirements.items():
        lines.append(f"  hexapod {key}: {entry['peak']:.4g} {entry['unit']} "
                     f"({100 * entry['share_of_limit']:.1f} % of {entry['limit']:g})")
    saturation = summary['hexapod']['saturation_steps']
    if saturation:
        lines.append('  hexapod limits acted (steps): '
                     + ', '.join(f'{key} {count}' for key, count in saturation.items()))
    for note in summary['notes']:
        lines.append(f'  note: {note}')
    return '\n'.join(lines)
