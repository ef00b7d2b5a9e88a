"""``wmds launch``, ``wmds bag`` and ``wmds check-driver``: run node sets, handle bags."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

__all__ = ['register', 'run_directory']


def register(subparsers: argparse._SubParsersAction) -> None:
    from wmds_sim.cli_args import new_run_directory, number, output_directory

    launch = subparsers.add_parser(
        'launch', help='start a node set (sim, hw, replay, plant-only, or a YAML file)',
        description='Starts every node of a node set in its own process (or all in one with '
                    '--single-process), logs each node to RUN_DIR/logs, and shuts everything '
                    'down cleanly on Ctrl-C/SIGTERM or when the run ends. Exit status 0 if all '
                    'nodes ended cleanly (also when stopped by Ctrl-C/SIGTERM), else 10 + the '
                    'index of the first failed node; 2 for a bad command line.')
    launch.add_argument('nodeset', help='node set name or path to a node set YAML')
    launch.add_argument('--config', default='default',
                        help='system configuration name or path (default: %(default)s)')
    launch.add_argument('--single-process', action='store_true',
                        help='compose all nodes in one process on one executor')
    launch.add_argument('--out', type=new_run_directory, metavar='DIR',
                        help='run directory, missing or empty (default: bags/<time>_<name>)')
    launch.add_argument('--time-mode', choices=('lockstep', 'realtime'), default=None,
                        help='lockstep simulated time (default for sim) or wall-clock pacing')
    launch.add_argument('--duration', type=number('s', gt=0.0), default=None, metavar='S',
                        help='simulated duration in s (default: the scenario length)')
    launch.set_defaults(func=run_launch)

    params = subparsers.add_parser(
        'params', help='write the ROS parameter files of a node set (for docker or ros2 run)',
        description='Resolves the system configuration and writes OUT/params/<node>.yaml for '
                    'every node of the node set, as wmds launch would pass them.')
    params.add_argument('nodeset')
    params.add_argument('--config', default='default')
    params.add_argument('--out', type=output_directory, required=True, metavar='DIR')
    params.add_argument('--time-mode', choices=('lockstep', 'realtime'), default=None)
    params.set_defaults(func=run_params)

    bag = subparsers.add_parser('bag', help='inspect or recover MCAP bags')
    verbs = bag.add_subparsers(dest='bag_command', metavar='VERB', required=True)
    info = verbs.add_parser('info', help='summarise a bag')
    info.add_argument('bag', type=Path)
    info.add_argument('--json', action='store_true')
    info.set_defaults(func=run_bag_info)
    recover = verbs.add_parser('recover', help='rebuild a bag left incomplete by a crash')
    recover.add_argument('bag', type=Path)
    recover.add_argument('--out', type=output_directory, metavar='DIR',
                         help='destination (default: BAG-recovered)')
    recover.set_defaults(func=run_bag_recover)
    register_check_driver(subparsers)


def repository_root() -> Path:
    return Path(os.environ.get('WMDS_ROOT', Path.cwd()))


def run_directory(name: str, out: Path | None) -> Path:
    """``out`` if given, else ``bags/<UTC timestamp>_<name>`` below the repository root."""
    if out is not None:
        return out
    stamp = time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())
    return repository_root() / 'bags' / f'{stamp}_{name}'


def prepare_run(nodeset_name: str, config_name: str, out: Path | None, *,
                time_mode: str | None = None, duration_s: float | None = None,
                allow_existing: bool = False):  # noqa: ANN201 - (NodeSet, Path, dict)
    """Resolve node set and configuration, create the run directory, write parameter files."""
    from wmds_sim.core.schema import ConfigError

    from wmds_bringup.launcher import load_nodeset, write_parameter_files

    nodeset = load_nodeset(nodeset_name)
    resolved: dict = {}
    common: dict = {}
    name = nodeset.name
    config = None
    if any(node.sections for node in nodeset.nodes):
        from wmds_bringup.system_config import load_system_config

        config = load_system_config(config_name)
        resolved = dict(config.resolved)
        name = config.name
        common = {'run.name': config.name, 'run.seed': config.seed,
                  'run.config_hash': config.hash,
                  'run.duration_s': float(config['scenario'].duration_s)}
    if time_mode is not None:
        common['run.time_mode'] = time_mode
    if duration_s is not None:
        common['run.duration_s'] = float(duration_s)
    run_dir = run_directory(name, out)
    if run_dir.exists() and any(run_dir.iterdir()) and not allow_existing:
        msg = f'run directory {run_dir} exists and is not empty'
        raise ConfigError(msg)
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        if config is not None:
            (run_dir / 'config.yaml').write_text(config.to_yaml(), encoding='utf-8')
        common['run.directory'] = str(run_dir)
        return nodeset, run_dir, write_parameter_files(nodeset, resolved, common, run_dir)
    except OSError as err:
        msg = f'{err.filename or run_dir}: cannot write the run directory: {err.strerror}'
        raise ConfigError(msg) from None


def run_launch(args: argparse.Namespace) -> int:
    from wmds_sim.core.schema import ConfigError

    from wmds_bringup.launcher import launch

    try:
        nodeset, run_dir, params = prepare_run(args.nodeset, args.config, args.out,
                                               time_mode=args.time_mode,
                                               duration_s=args.duration)
    except ConfigError as err:
        print(f'ERROR: {err}', file=sys.stderr)
        return 1
    print(f'run directory: {run_dir}', file=sys.stderr)
    result = launch(nodeset, params, run_dir, single_process=args.single_process)
    print(result.summary, file=sys.stderr)
    return result.exit_code


def run_params(args: argparse.Namespace) -> int:
    from wmds_sim.core.schema import ConfigError

    try:
        _, run_dir, params = prepare_run(args.nodeset, args.config, args.out,
                                         time_mode=args.time_mode, allow_existing=True)
    except ConfigError as err:
        print(f'ERROR: {err}', file=sys.stderr)
        return 1
    for node, path in params.items():
        print(f'{node}: {path}')
    return 0


def run_bag_info(args: argparse.Namespace) -> int:
    from wmds_bringup.recording import BagRecoveryError, bag_info

    try:
        info = bag_info(args.bag)
    except BagRecoveryError as err:
        print(f'ERROR: {err}', file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f'bag:        {info["path"]}')
    print(f'complete:   {"yes" if info["complete"] else "NO (wmds bag recover rebuilds it)"}')
    for problem in info['problems']:
        print(f'problem:    {problem}')
    print(f'duration:   {info["duration_s"]:.3f} s   messages: {info["message_count"]}')
    width = max((len(topic['name']) for topic in info['topics']), default=5)
    for topic in info['topics']:
        print(f'  {topic["name"]:<{width}}  {topic["count"]:>8}  {topic["rate_hz"]:>8.1f} Hz  '
              f'{topic["type"]}')
    for key, value in sorted(info['manifest'].items()):
        if key != 'config_yaml':
            print(f'{key}: {value}')
    return 0


def run_bag_recover(args: argparse.Namespace) -> int:
    from wmds_bringup.recording import BagRecoveryError, recover_bag

    destination = args.out or args.bag.with_name(args.bag.name + '-recovered')
    try:
        recovered = recover_bag(args.bag, destination)
    except (BagRecoveryError, FileExistsError) as err:
        print(f'ERROR: {err}', file=sys.stderr)
        return 1
    state = 'was complete' if recovered.complete else 'was incomplete'
    print(f'{recovered.source} {state}: recovered {recovered.message_count} messages on '
          f'{len(recovered.topics)} topics into {recovered.destination}')
    for reason in recovered.damage:
        print(f'  {reason}')
    if recovered.lost_data:
        print('ERROR: data was lost: the messages of the damaged parts above are not in the '
              'recovered bag', file=sys.stderr)
        return 1
    return 0


def register_check_driver(subparsers: argparse._SubParsersAction) -> None:
    from wmds_sim.cli_args import number

    parser = subparsers.add_parser(
        'check-driver', help='check a running graph or a bag against the interface contract',
        description='Checks the topics real drivers must provide (imu/subject, imu/base, '
                    'hexapod/state, wheels/states, odom): present, type, rate, monotonic stamps, '
                    'plausible values, frames. Exit status 0 only if all pass.')
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument('bag', nargs='?', type=Path, help='a recorded bag')
    source.add_argument('--live', action='store_true', help='listen to the running graph')
    parser.add_argument('--duration', type=number('s', gt=0.0), default=5.0, metavar='S',
                        help='listening time in s with --live (default: %(default)s)')
    parser.add_argument('--namespace', default='', help='namespace of the graph (live)')
    parser.add_argument('--rate-tolerance', type=number(gt=0.0), default=0.1,
                        help='allowed relative rate deviation (default: %(default)s)')
    parser.add_argument('--json', action='store_true')
    parser.set_defaults(func=run_check_driver)


def run_check_driver(args: argparse.Namespace) -> int:
    from wmds_bringup.driver_check import (
        check_streams,
        format_reports,
        samples_from_bag,
        samples_live,
    )

    if args.live:
        streams = samples_live(args.duration, namespace=args.namespace)
    else:
        from wmds_bringup.recording import BagRecoveryError
        from wmds_eval.bagio import BagError

        try:
            streams = samples_from_bag(args.bag)
        except (BagError, BagRecoveryError) as err:
            print(f'ERROR: {err}', file=sys.stderr)
            return 1
    reports = check_streams(streams, rate_tolerance=args.rate_tolerance)
    if args.json:
        print(json.dumps([{'topic': report.topic, 'ok': report.ok,
                           'checks': [check._asdict() for check in report.checks]}
                          for report in reports], indent=2))
    else:
        print(format_reports(reports))
    return 0 if all(report.ok for report in reports) else 1
