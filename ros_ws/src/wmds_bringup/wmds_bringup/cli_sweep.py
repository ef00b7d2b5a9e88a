"""``wmds sweep``: acceptable roughness per configuration, scaling and exceedance (docs/sweep.md).

    wmds sweep [--configs PATTERN] [--scalings 0.5,0.7,1] [--exceedances 0,10,50] [--seeds N]
               [--quick] [--duration S] [--model linear|engine] [--verify-duration S]
               [--jobs N] [--cache FILE] [--json FILE] [--report docs/reproduction.md]

PATTERN: comma-separated glob patterns over the 12 configurations (``'suspension_*_clc'``).
Runs are cached in FILE (JSON lines, default ``bags/sweep_cache.jsonl``); a second call with the
same arguments does no engine run.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Any

__all__ = ['register']

DEFAULT_CACHE = 'bags/sweep_cache.jsonl'


def register(subparsers: Any) -> None:
    """Add ``sweep`` to an argparse sub-parser collection."""
    from wmds_sim.cli_args import integer, number, numbers, output_file_with_parents

    parser = subparsers.add_parser(
        'sweep', help='acceptable roughness per configuration, scaling and exceedance '
                      '(Table 9-1, digest §9)')
    parser.add_argument('--configs', metavar='PATTERN',
                        help='comma-separated glob patterns of configurations (default: all 12)')
    parser.add_argument('--scalings', type=numbers(gt=0.0, le=1.0), default='0.5,0.7,1',
                        metavar='LIST', help='motion-cueing scaling factors (default 0.5,0.7,1)')
    parser.add_argument('--exceedances', type=numbers('%', ge=0.0, lt=100.0), default='0,10,50',
                        metavar='LIST',
                        help='allowed shares of time above 0.015 m/s^2, %% (default 0,10,50)')
    parser.add_argument('--seeds', type=integer(ge=1), default=5, metavar='N',
                        help='road seeds (road.seed_offset 0..N-1) per point (default 5)')
    parser.add_argument('--quick', action='store_true',
                        help='short scenario (8 s of the urban course) instead of 48 min')
    parser.add_argument('--duration', type=number('s', gt=0.0), metavar='S',
                        help='simulated time per run in s (overrides --quick)')
    parser.add_argument('--tvv-source', dest='tvv_source', default='road_induced',
                        choices=('road_induced', 'total'),
                        help='road_induced (default): TVV of run minus flat-road run, the '
                             "dissertation's direct criterion; total: everything the subject "
                             'IMU reports (motion-induced vibration and IMU noise included)')
    parser.add_argument('--model', default='linear', choices=('linear', 'engine'),
                        help="linear (default): the configuration's linear closed loop driven by "
                             'the road over the whole course, exact in sqrt(Phi), verified '
                             'against the engine on a window; engine: an engine run per Phi '
                             '(nonlinear tyre, limits, brush-tyre platform; slow)')
    parser.add_argument('--verify-duration', dest='verify_duration', type=number('s', ge=0.0),
                        metavar='S',
                        help='linear model: seconds of the course on which the engine verifies '
                             'one acceptable Phi per configuration (default 30, --quick: the '
                             'quick duration; 0: no verification)')
    parser.add_argument('--jobs', type=integer(ge=1), default=os.cpu_count() or 1, metavar='N',
                        help='parallel worker processes (default: the number of cores)')
    parser.add_argument('--cache', type=_cache_file, default=DEFAULT_CACHE, metavar='FILE',
                        help=f'run cache, JSON lines (default {DEFAULT_CACHE}); "" for none')
    parser.add_argument('--json', type=output_file_with_parents, metavar='FILE',
                        help='write every number to FILE')
    parser.add_argument('--report', type=output_file_with_parents, metavar='FILE',
                        help='write the reproduction report (markdown) to FILE')
    parser.add_argument('--from-json', dest='from_json', metavar='FILE',
                        help='no runs: rebuild the report (--report) and the summary from a '
                             'document written by --json')
    parser.add_argument('--no-tables', dest='tables', action='store_false',
                        help='leave Tables 7-1/8-1 (controller design, ~5 s) out of the report')
    parser.set_defaults(func=_sweep)


def _cache_file(text: str) -> Path | str:
    """The run cache: a writable file, or "" for none."""
    from wmds_sim.cli_args import output_file_with_parents

    return output_file_with_parents(text) if text else ''


def _progress_bar(start: float) -> Any:
    def show(done: int, total: int, result: Any) -> None:
        width = 30
        filled = round(width * done / total)
        elapsed = time.perf_counter() - start
        eta = elapsed / done * (total - done)
        task = result.task
        line = (f'[{"#" * filled}{"." * (width - filled)}] {done}/{total} '
                f'{task.name} scaling {task.scaling:g} seed {task.seed}: '
                f'{result.engine_runs} runs, elapsed {elapsed:.0f} s, eta {eta:.0f} s')
        print(line, file=sys.stderr, flush=True)
    return show


def _sweep(args: Any) -> int:
    from wmds_sim.core.schema import ConfigError

    from .engine import EngineError
    from .sweep import (
        DEFAULT_VERIFY_DURATION_S,
        QUICK_DURATION_S,
        SearchSettings,
        SweepError,
        aggregate,
        controller_tables,
        make_tasks,
        reproduction_report,
        run_sweep,
        run_verification,
        select_configurations,
        verification_points,
    )

    start = time.perf_counter()
    if args.from_json:
        return _from_json(args)
    try:
        names = select_configurations(args.configs)
        duration = args.duration if args.duration is not None else (
            QUICK_DURATION_S if args.quick else None)
        tasks = make_tasks(names, args.scalings, args.seeds,
                           [p / 100.0 for p in args.exceedances],
                           duration, args.tvv_source, args.model)
        settings = SearchSettings()
        results = run_sweep(tasks, cache_path=args.cache or None, jobs=args.jobs,
                            settings=settings, progress=_progress_bar(start))
        verify = args.verify_duration
        if verify is None:
            verify = QUICK_DURATION_S if args.quick else DEFAULT_VERIFY_DURATION_S
        verification = []
        if args.model == 'linear' and verify > 0.0:
            points = verification_points(results)
            print(f'verifying {len(points)} acceptable surfaces with the engine '
                  f'({verify:g} s each)', file=sys.stderr, flush=True)
            verification = run_verification(points, verify, jobs=args.jobs)
        document = aggregate(results, settings=settings,
                             wall_time_s=time.perf_counter() - start,
                             verification=verification)
        document['command'] = 'wmds sweep ' + ' '.join(_argv(args))
        if args.json:
            Path(args.json).parent.mkdir(parents=True, exist_ok=True)
            Path(args.json).write_text(json.dumps(document, indent=1) + '\n', encoding='utf-8')
        if args.report:
            tables = controller_tables() if args.tables else None
            command = document['command']
            Path(args.report).parent.mkdir(parents=True, exist_ok=True)
            Path(args.report).write_text(reproduction_report(document, tables=tables,
                                                             command=command),
                                         encoding='utf-8')
    except (ConfigError, EngineError, SweepError) as err:
        print(f'ERROR: {err}')
        return 1
    print(_text(document))
    return 0


def _from_json(args: Any) -> int:
    from .sweep import controller_tables, reproduction_report

    try:
        document = json.loads(Path(args.from_json).read_text(encoding='utf-8'))
        if document.get('format') != 'wmds_sweep/1':
            msg = (f"{args.from_json}: not a sweep document (format {document.get('format')!r}, "
                   "expected 'wmds_sweep/1')")
            raise ValueError(msg)
    except (OSError, ValueError) as err:
        print(f'ERROR: {err}')
        return 1
    if args.report:
        tables = controller_tables() if args.tables else None
        command = document.get('command') or f'wmds sweep (document {args.from_json})'
        Path(args.report).parent.mkdir(parents=True, exist_ok=True)
        Path(args.report).write_text(reproduction_report(document, tables=tables,
                                                         command=command), encoding='utf-8')
    print(_text(document))
    return 0


def _argv(args: Any) -> list[str]:
    parts = []
    for flag, value in (('--configs', args.configs), ('--scalings', args.scalings),
                        ('--exceedances', args.exceedances), ('--seeds', args.seeds),
                        ('--duration', args.duration), ('--tvv-source', args.tvv_source),
                        ('--model', args.model), ('--verify-duration', args.verify_duration)):
        if isinstance(value, list):
            parts.append(f'{flag} {",".join(f"{item:g}" for item in value)}')
        elif value is not None:
            parts.append(f'{flag} {value}')
    if args.quick:
        parts.append('--quick')
    return parts


def _text(document: dict[str, Any]) -> str:
    wall = document.get('wall_time_s')
    lines = [f"{document['tasks']} tasks, {document['evaluations']} evaluations "
             f"({document['engine_runs']} runs, the rest cached)"
             + (f', {wall:.0f} s' if wall is not None else '')]
    for name, config in document['configurations'].items():
        for scaling, entry in config['scalings'].items():
            cells = []
            for share, block in entry['exceedances'].items():
                phi = block['phi_mm3']['geometric_mean']
                rho = block['depth_gauge_mm']['geometric_mean']
                cells.append(f'{share} %: {phi:.3g} mm^3 / {rho:.3g} mm'
                             if phi is not None else f'{share} %: -')
            lines.append(f'  {name} scaling {scaling}: ' + ', '.join(cells))
    return '\n'.join(lines)
