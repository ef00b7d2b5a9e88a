"""``wmds soak``: the sim graph over the whole course; memory growth, lockstep timeouts, losses.

    wmds soak [--duration S] [--config C] [--json FILE]

Exit status 0 when every criterion holds (:mod:`wmds_bringup.soak`), 2 when one fails, 1 on an
error; a bad command line also exits 2, before the graph starts.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ['register']


def register(subparsers: argparse._SubParsersAction) -> None:
    from wmds_sim.cli_args import number, output_file

    parser = subparsers.add_parser(
        'soak', help='run the sim graph over the whole course and check memory growth, lockstep '
                     'timeouts and losses',
        epilog='exit status: 0 every criterion holds, 1 an error, 2 a criterion failed (or a bad '
               'command line, before the graph starts)')
    parser.add_argument('--duration', type=number('s', gt=0.0), default=2880.0, metavar='S',
                        help='simulated seconds (default 2880: the 48 min course)')
    parser.add_argument('--config', default='default', help='system configuration')
    parser.add_argument('--json', type=output_file, metavar='FILE',
                        help='also write all numbers to FILE')
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from .bench_graph import BenchError
    from .soak import soak

    try:
        report = soak(args.duration, config=args.config)
    except BenchError as err:
        print(f'ERROR: {err}')
        return 1
    print(f'{report["simulated_s"]:.0f} s simulated in {report["stepping_wall_s"]:.0f} s '
          f'({report["real_time_factor"]:.2f}x real time), {report["lockstep_timeouts"]} '
          f'lockstep timeouts, {report["dropped_messages"]} messages lost')
    for event in report['lockstep_timeout_events']:
        print(f'  lockstep timeout at {event["at_s"]:.3f} s simulated: held '
              f'{", ".join(event["holding"]) or "nothing (no input missing)"}')
    for direction in ('recorder_lost', 'evaluator_lost'):
        for topic, count in sorted(report[direction].items()):
            print(f'  {direction.replace("_", " ")}: {count} of {topic}')
    for name, entry in sorted(report['memory'].items()):
        print(f'  {name:<20} {entry["settled_mb"]:8.1f} MB -> {entry["final_mb"]:8.1f} MB '
              f'({100 * entry["growth"]:+.1f} %)')
    failed = [key for key, ok in report['criteria'].items() if not ok]
    print('soak: ' + ('all criteria met' if not failed else 'FAILED ' + ', '.join(failed)))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + '\n', encoding='utf-8')
        print(f'all numbers: {args.json}', file=sys.stderr)
    return 0 if not failed else 2
