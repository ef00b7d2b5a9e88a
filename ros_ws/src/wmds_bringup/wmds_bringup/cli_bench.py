"""``wmds bench``: speed targets measured in one run, printed as ratios to the targets.

Every benchmark is a function of the package it measures (``bench_<topic>() -> dict``); this
module runs them in one process, one after the other, and compares each headline number with its
target. A ratio ≥ 1 meets the target. Ratios taken in one run stay comparable on a busy machine,
where absolute times do not.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import platform
import sys
import time
from typing import Any, NamedTuple

__all__ = ['TARGETS', 'Target', 'register', 'run_benchmarks']


class Target(NamedTuple):
    suite: str           # 'module:function'
    key: str             # dotted key of the number in the suite's result
    label: str
    target: float
    higher_is_better: bool
    unit: str


TARGETS: tuple[Target, ...] = (
    Target('wmds_sim.bench_road:bench_road', 'sample_3_points_us',
           'road height+slope under 3 wheels', 20.0, False, 'µs'),
    Target('wmds_sim.bench_vertical:bench_vertical', 'suspension_solid_lin_rtf',
           'linear vibration model, per step (suspension, solid)', 100.0, True, '× real time'),
    Target('wmds_sim.bench_vertical:bench_vertical', 'tyre_sprung_solid_lin_rtf',
           'linear vibration model, per step (tyre-sprung, solid)', 100.0, True, '× real time'),
    Target('wmds_sim.bench_vertical:bench_vertical', 'suspension_solid_nl_rtf',
           'nonlinear solid tyre + hexapod + suspension, per step', 20.0, True, '× real time'),
    Target('wmds_eval.bench_eval:bench_eval', 'record_real_time_factor',
           'weighting + running r.m.s. + TVV, 48 min, 5 channels', 500.0, True, '× real time'),
    Target('wmds_eval.bench_eval:bench_eval', 'stream_core_share_at_1khz_publish_blocks',
           'evaluator core share of one CPU at 1 kHz', 0.10, False, 'of a core'),
    Target('wmds_bringup.bench_engine:bench_engine', 'per_configuration.min_real_time_factor',
           'linear road response, slowest of the 12 configurations (sweep model)', 1000.0, True,
           '× real time'),
    Target('wmds_bringup.bench_engine:bench_engine', 'linear_vectorised.real_time_factor',
           'offline engine, full record, linear configuration', 1000.0, True, '× real time'),
    Target('wmds_bringup.bench_engine:bench_engine', 'nonlinear_per_step.real_time_factor',
           'offline engine, full record, nonlinear configuration', 100.0, True, '× real time'),
    Target('wmds_bringup.bench_engine:bench_engine', 'solve_ivp.speed_ratio',
           'road response: solve_ivp wall time over ours (same linear model)', 1.0, True,
           '×'),
    # Single-process speed, CPU shares and peak memory per node are extra results of this suite.
    Target('wmds_bringup.bench_graph:bench_graph', 'separate.real_time_factor',
           'sim graph, separate processes, 1 kHz lockstep', 1.0, True, '× real time'),
    Target('wmds_bringup.bench_graph:bench_graph', 'separate.graph_to_ceiling',
           'sim graph steps/s over ping-pong round trips/s', 0.5, True, 'of the ceiling'),
    Target('wmds_bringup.bench_graph:bench_graph', 'dropped_messages',
           'messages lost by recorder and evaluator', 0.0, False, 'messages'),
)


def _machine() -> dict[str, Any]:
    model = ''
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as cpuinfo:
            model = next((line.split(':', 1)[1].strip() for line in cpuinfo
                          if line.startswith('model name')), '')
    except OSError:
        pass
    return {'cpu': model or platform.processor(), 'cores': os.cpu_count(),
            'python': platform.python_version(), 'machine': platform.machine()}


def _ratio(value: float, target: Target) -> float:
    """Measured over target (or target over measured when lower is better); ≥ 1 meets it."""
    if target.higher_is_better:
        return value / target.target
    if value > 0:
        return target.target / value
    # Nothing measured where nothing is allowed (dropped messages): met exactly.
    return 1.0 if target.target == 0 else math.inf


def run_benchmarks(suites: list[str] | None = None) -> dict[str, Any]:
    """Run each benchmark suite once; return raw results, the target table and the machine."""
    wanted = list(dict.fromkeys(target.suite for target in TARGETS))
    wanted += [suite for suite in ('wmds_sim.bench_plant:bench_plant',
                                   'wmds_control.bench_motion:bench_motion') if suite not in wanted]
    if suites:
        wanted = [suite for suite in wanted if any(part in suite for part in suites)]
    results: dict[str, dict[str, float]] = {}
    durations: dict[str, float] = {}
    for suite in wanted:
        module, _, function = suite.partition(':')
        started = time.monotonic()
        results[suite] = getattr(importlib.import_module(module), function)()
        durations[suite] = time.monotonic() - started
    rows = []
    for target in TARGETS:
        if target.suite not in results:
            continue
        value = results[target.suite]
        for part in target.key.split('.'):
            value = value[part]
        value = float(value)
        ratio = _ratio(value, target)
        rows.append({'label': target.label, 'value': value, 'target': target.target,
                     'unit': target.unit, 'higher_is_better': target.higher_is_better,
                     'ratio': ratio, 'met': ratio >= 1.0})
    return {'machine': _machine(), 'targets': rows, 'results': results,
            'suite_wall_s': durations}


def register(subparsers: argparse._SubParsersAction) -> None:
    from wmds_sim.cli_args import output_file

    parser = subparsers.add_parser(
        'bench', help='measure the speed targets and print ratios (>= 1 meets the target)',
        description=__doc__.splitlines()[0])
    parser.add_argument('--only', action='append', metavar='NAME',
                        help='run only the suites whose name contains NAME (repeatable)')
    parser.add_argument('--json', type=output_file, metavar='FILE',
                        help='also write all numbers to FILE')
    parser.set_defaults(func=run_bench)


def run_bench(args: argparse.Namespace) -> int:
    report = run_benchmarks(args.only)
    machine = report['machine']
    print(f'machine: {machine["cpu"]}, {machine["cores"]} cores, Python {machine["python"]}')
    width = max((len(row['label']) for row in report['targets']), default=10)
    print(f'{"benchmark":<{width}}  {"measured":>12}  {"target":>12}  ratio')
    for row in report['targets']:
        relation = '≥' if row['higher_is_better'] else '≤'
        print(f'{row["label"]:<{width}}  {row["value"]:>12.4g}  '
              f'{relation}{row["target"]:>11.4g}  {row["ratio"]:5.2f} '
              f'{"ok" if row["met"] else "MISSED"}  ({row["unit"]})')
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as handle:
            json.dump(report, handle, indent=2)
        print(f'all numbers: {args.json}', file=sys.stderr)
    return 0
