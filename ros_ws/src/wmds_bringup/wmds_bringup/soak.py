"""Soak run of the node graph (``wmds soak``): memory growth and lockstep health over a long run.

``soak()`` runs the ``sim`` node set in lockstep over a long stretch of the urban course (default:
all 48 min), every node in its own process, evaluator and recorder included, and samples the
resident set (``VmRSS``) of every process from ``/proc`` while it steps. It reports per process
the resident set once the run has settled (at ``settle_share`` of the stepping phase: imports,
discovery, the first bag chunks and the evaluator's windows are allocated by then) and at the
end, their ratio, the plant's lockstep timeouts and the messages lost between publishers and the
recorder. Criteria (issue #8): memory growth under 10 % for every node process (the launcher,
which runs the sampling itself, is reported but not judged), no lockstep timeout, no message
lost.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from .bench_graph import BenchError, ProcessMonitor, isolated_ros_environment, measure_graph

__all__ = ['GROWTH_LIMIT', 'memory_growth', 'soak']

GROWTH_LIMIT = 0.10
"""Largest allowed growth of a process's resident set from the settled point to the end."""
SAMPLE_PERIOD_S = 1.0
"""Resident-set sampling period of the soak run."""


def memory_growth(samples: list[tuple[float, dict[str, int]]], start_s: float, end_s: float,
                  settle_share: float) -> dict[str, dict[str, float]]:
    """Resident set (MiB) per process at ``start + settle_share·(end − start)`` and at the end.

    ``samples``: (monotonic time, {process: VmRSS KiB}); the settled value is the first sample
    at or after the settle instant, the final one the last sample at or before ``end_s``.
    """
    if not 0.0 <= settle_share < 1.0:
        msg = f'settle_share: expected a share in [0, 1), got {settle_share!r}'
        raise BenchError(msg)
    settle_s = start_s + settle_share * (end_s - start_s)
    settled: dict[str, int] = {}
    final: dict[str, int] = {}
    for stamp, rss in samples:
        if stamp < settle_s or stamp > end_s:
            continue
        for name, kib in rss.items():
            settled.setdefault(name, kib)
            final[name] = kib
    if not final:
        msg = 'no memory samples in the stepping phase: the run ended before it settled'
        raise BenchError(msg)
    return {name: {'settled_mb': settled[name] / 1024, 'final_mb': final[name] / 1024,
                   'growth': final[name] / settled[name] - 1.0} for name in final}


def soak(duration_s: float = 2880.0, *, config: str = 'default', settle_share: float = 0.1,
         run_dir: Path | None = None) -> dict[str, Any]:
    """Run the sim graph over ``duration_s`` simulated seconds; see the module docstring."""
    monitor = ProcessMonitor(period_s=SAMPLE_PERIOD_S)
    with isolated_ros_environment() as environment, tempfile.TemporaryDirectory(
            prefix='wmds-soak-') as scratch:
        run = measure_graph(environment, duration_s, single_process=False, config=config,
                            run_dir=Path(run_dir) if run_dir is not None else Path(scratch),
                            monitor=monitor)
    growth = memory_growth([(sample.wall_s, sample.rss_kib) for sample in monitor.samples],
                           *run['stepping_window_s'], settle_share)
    # the launcher process is this one: it hosts the /clock listener and the sampling
    nodes = [name for name in growth if name != 'launcher']
    worst = max(nodes, key=lambda name: growth[name]['growth'])
    return {
        'config': config, 'simulated_s': run['simulated_s'],
        'stepping_wall_s': run['stepping_wall_s'], 'wall_s': run['wall_s_with_start_up'],
        'real_time_factor': run['simulated_s'] / run['stepping_wall_s'],
        'settle_share': settle_share, 'memory': growth,
        'largest_growth': {'process': worst, 'growth': growth[worst]['growth']},
        'lockstep_timeouts': run['lockstep_timeouts'],
        'lockstep_timeout_events': run['lockstep_timeout_events'],
        'dropped_messages': run['dropped_messages'],
        'recorder_lost': run['recorder_lost'], 'evaluator_lost': run['evaluator_lost'],
        'criteria': {
            'memory_growth_below_10_percent': growth[worst]['growth'] < GROWTH_LIMIT,
            'no_lockstep_timeout': run['lockstep_timeouts'] == 0,
            'no_message_lost': run['dropped_messages'] == 0},
    }
