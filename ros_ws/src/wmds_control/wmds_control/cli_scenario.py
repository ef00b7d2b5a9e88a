"""``wmds scenario``: statistics of the driving scenario and the resulting simulator motion.

``wmds scenario stats`` runs the scenario through the motion cueing at the scalings 0.5, 0.7 and 1
and prints the distributions of the simulator speed and acceleration (the counterpart of the
dissertation's Fig. 3-5). ``wmds scenario export --out FILE.csv`` writes the scenario as CSV in
the format that ``scenario.kind: csv`` reads back.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from typing import Any

import numpy as np

__all__ = ['SCALINGS', 'register', 'simulator_statistics']

SCALINGS = (0.5, 0.7, 1.0)
"""Scaling factors compared by ``wmds scenario stats`` (dissertation §2.3.1, §3.3)."""

_PERCENTILES = (50.0, 90.0, 95.0, 99.0)


def register(subparsers: argparse._SubParsersAction) -> None:
    from wmds_sim.cli_args import output_file

    parser = subparsers.add_parser(
        'scenario', help='statistics and export of the driving scenario',
        description='Driving scenario of the virtual vehicle (section scenario) and the '
                    'simulator motion that the motion cueing (section motion_cueing) makes of it.')
    commands = parser.add_subparsers(dest='scenario_command', required=True)
    stats = commands.add_parser(
        'stats', help='speed/acceleration distributions of vehicle and simulator',
        description='Percentiles and maxima of the vehicle demand and, for the scalings 0.5, '
                    '0.7 and 1, of the simulator speed and acceleration (cf. Fig. 3-5).')
    _common(stats)
    stats.add_argument('--json', action='store_true', help='print the results as JSON')
    stats.set_defaults(func=run_stats)
    export = commands.add_parser(
        'export', help='write the scenario as CSV',
        description='Writes the scenario with the columns time_s, speed_mps, accel_x_mps2, '
                    'accel_y_mps2, yaw_rate_radps, yaw_accel_radps2 (see docs/motion.md).')
    _common(export)
    export.add_argument('--out', type=output_file, required=True, metavar='FILE',
                        help='output CSV file')
    export.set_defaults(func=run_export)


def _common(parser: argparse.ArgumentParser) -> None:
    from wmds_sim.cli_args import integer, number

    parser.add_argument('--config', help='system configuration YAML (sections scenario, '
                                         'motion_cueing); defaults otherwise')
    parser.add_argument('--seed', type=integer(ge=0), default=0,
                        help='run seed of the urban course')
    parser.add_argument('--duration-s', type=number('s', gt=0.0), default=None, metavar='S',
                        help='override scenario.duration_s')


def _load(args: argparse.Namespace) -> tuple[Any, Any, Any]:
    from wmds_control.core.motion_cueing import MotionCueingConfig
    from wmds_control.core.scenario import ScenarioConfig, make_scenario
    from wmds_sim.core.schema import from_mapping, load_yaml

    document = load_yaml(args.config) if args.config else {}
    scenario_config = from_mapping(ScenarioConfig, document.get('scenario'), where='scenario')
    cueing_config = from_mapping(MotionCueingConfig, document.get('motion_cueing'),
                                 where='motion_cueing')
    if args.duration_s is not None:
        scenario_config = dataclasses.replace(scenario_config, duration_s=args.duration_s)
    return scenario_config, cueing_config, make_scenario(scenario_config, seed=args.seed)


def _distribution(values: np.ndarray) -> dict[str, float]:
    result = {f'p{int(p)}': float(np.percentile(values, p)) for p in _PERCENTILES}
    result['max'] = float(np.max(values))
    return result


def simulator_statistics(scenario: Any, cueing_config: Any,
                         scalings: tuple[float, ...] = SCALINGS) -> dict[str, dict[str, Any]]:
    """Simulator speed/acceleration distributions per scaling (keys ``'0.5'``, ``'0.7'``, ...)."""
    from wmds_control.core.motion_cueing import motion_cueing

    results = {}
    for scaling in scalings:
        config = dataclasses.replace(cueing_config, scaling=scaling)
        record = motion_cueing(config, scenario.accel_x_mps2, scenario.accel_y_mps2,
                               scenario.yaw_rate_radps, scenario.yaw_accel_radps2,
                               1.0 / scenario.rate_hz)
        cue_error = np.hypot(record.cue_force_x_mps2 - record.ref_force_x_mps2,
                             record.cue_force_y_mps2 - record.ref_force_y_mps2)
        results[f'{scaling:g}'] = {
            'speed_mps': _distribution(record.speed_mps),
            'accel_mps2': _distribution(record.accel_abs_mps2),
            'distance_from_centre_m': _distribution(np.hypot(record.position_x_m,
                                                             record.position_y_m)),
            'tilt_deg': _distribution(np.degrees(np.maximum(np.abs(record.roll_rad),
                                                            np.abs(record.pitch_rad)))),
            'cue_error_mps2': _distribution(cue_error),
            'guard_share': float(np.mean(record.guard_active)),
        }
    return results


def run_stats(args: argparse.Namespace) -> int:
    from wmds_control.core.motion_cueing import MotionCueingError
    from wmds_control.core.scenario import ScenarioError, scenario_statistics
    from wmds_sim.core.schema import ConfigError

    try:
        scenario_config, cueing_config, scenario = _load(args)
        vehicle = scenario_statistics(scenario)
        simulator = simulator_statistics(scenario, cueing_config)
    except (ConfigError, ScenarioError, MotionCueingError) as err:
        print(f'ERROR: {err}')
        return 1
    if args.json:
        print(json.dumps({'scenario': {'kind': scenario_config.kind, 'seed': scenario.seed},
                          'vehicle': vehicle, 'simulator': simulator}, indent=2))
        return 0
    print(f'scenario {scenario_config.kind}, seed {scenario.seed}, '
          f'{vehicle["duration_s"] / 60.0:.1f} min at {scenario.rate_hz:g} Hz')
    print(f'vehicle: {vehicle["stops"]} stops, standstill {100 * vehicle["share_standstill"]:.1f}'
          f' %, |a| < 4.5 m/s² for {100 * vehicle["share_accel_below_4p5"]:.2f} % of the time')
    header = f'{"":28}' + ''.join(f'{name:>8}' for name in ('p50', 'p90', 'p95', 'p99', 'max'))
    print(header)
    for key, label in (('speed_mps', 'vehicle speed [m/s]'),
                       ('accel_abs_mps2', 'vehicle |a| [m/s²]'),
                       ('jerk_abs_mps3', 'vehicle |jerk| [m/s³]')):
        print(_row(label, vehicle[key]))
    for scaling, stats in simulator.items():
        print(_row(f'sim {scaling}: speed [m/s]', stats['speed_mps']))
        print(_row(f'sim {scaling}: |a| [m/s²]', stats['accel_mps2']))
        print(_row(f'sim {scaling}: radius [m]', stats['distance_from_centre_m']))
        print(_row(f'sim {scaling}: cue error [m/s²]', stats['cue_error_mps2']))
        print(f'{"":28}guard active {100 * stats["guard_share"]:.2f} % of the time')
    return 0


def _row(label: str, values: dict[str, float]) -> str:
    return f'{label:28}' + ''.join(f'{values[name]:8.2f}'
                                   for name in ('p50', 'p90', 'p95', 'p99', 'max'))


def run_export(args: argparse.Namespace) -> int:
    from wmds_control.core.scenario import ScenarioError, save_scenario_csv
    from wmds_sim.core.schema import ConfigError

    try:
        _, _, scenario = _load(args)
        save_scenario_csv(scenario, args.out)
    except (ConfigError, ScenarioError) as err:
        print(f'ERROR: {err}')
        return 1
    except OSError as err:
        print(f'ERROR: {args.out}: cannot write: {err.strerror}')
        return 1
    print(f'wrote {len(scenario.time_s)} samples to {args.out}')
    return 0
