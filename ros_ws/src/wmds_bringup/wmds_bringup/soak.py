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

import json
import tempfile
import time
from pathlib import Path
from typing import Any

from .bench_graph import (
    BenchError,
    _ClockWatch,
    _isolated_ros_environment,
    _lockstep_timeouts,
    _ProcessMonitor,
    delivery,
)

__all__ = ['GROWTH_LIMIT', 'memory_growth', 'soak']

GROWTH_LIMIT = 0.10
"""Largest allowed growth of a process's resident set from the settled point to the end."""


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


class _ResidentMonitor(_ProcessMonitor):
    """The node processes' ``VmRSS``, once per ``period_s`` (the benchmark monitor's pid list).

    The benchmark monitor's per-poll CPU samples are not kept: over 48 min they alone would grow
    the launcher process, which hosts this monitor, by tens of MB.
    """

    def __init__(self, period_s: float = 1.0) -> None:
        super().__init__()
        self.period_s = period_s
        self.resident: list[tuple[float, dict[str, int]]] = []
        self._next_s = 0.0

    def poll(self) -> None:
        now = time.monotonic()
        if now < self._next_s:
            return
        self._next_s = now + self.period_s
        rss = {}
        for name, pid in self.pids.items():
            try:
                status = Path(f'/proc/{pid}/status').read_text()
            except OSError:
                continue
            for line in status.splitlines():
                if line.startswith('VmRSS:'):
                    rss[name] = int(line.split()[1])
        self.resident.append((now, rss))


def soak(duration_s: float = 2880.0, *, config: str = 'default', settle_share: float = 0.1,
         run_dir: Path | None = None) -> dict[str, Any]:
    """Run the sim graph over ``duration_s`` simulated seconds; see the module docstring."""
    from wmds_bringup.cli_launch import prepare_run
    from wmds_bringup.cli_run import compare_counts
    from wmds_bringup.launcher import launch

    with _isolated_ros_environment() as environment, tempfile.TemporaryDirectory(
            prefix='wmds-soak-') as scratch:
        root = Path(run_dir) if run_dir is not None else Path(scratch)
        nodeset, root, params = prepare_run('sim', config, root, duration_s=duration_s,
                                            time_mode='lockstep')
        monitor = _ResidentMonitor()
        clock = _ClockWatch(int(environment['ROS_DOMAIN_ID']))
        started = time.monotonic()
        try:
            result = launch(nodeset, params, root, on_event=monitor.on_event,
                            poll=monitor.poll, env=environment)
        finally:
            clock.close()
        if result.exit_code != 0:
            msg = f'soak run: {result.summary}'
            raise BenchError(msg)
        if clock.first is None or clock.last is None or clock.last[0] <= clock.first[0]:
            msg = f'no /clock messages heard during the soak run (logs in {root / "logs"})'
            raise BenchError(msg)
        evaluation = json.loads((root / 'evaluation_summary.json').read_text())
        losses = delivery(compare_counts(root), evaluation['inputs'])
        timeouts = _lockstep_timeouts(root / 'logs')
    simulated_s = (clock.last[1] - clock.first[1]) / 1e9
    stepping_s = clock.last[0] - clock.first[0]
    growth = memory_growth(monitor.resident, clock.first[0], clock.last[0], settle_share)
    # the launcher process is this one: it hosts the /clock listener and the sampling
    nodes = [name for name in growth if name != 'launcher']
    worst = max(nodes, key=lambda name: growth[name]['growth'])
    return {
        'config': config, 'simulated_s': simulated_s, 'stepping_wall_s': stepping_s,
        'wall_s': time.monotonic() - started, 'real_time_factor': simulated_s / stepping_s,
        'settle_share': settle_share, 'memory': growth,
        'largest_growth': {'process': worst, 'growth': growth[worst]['growth']},
        'lockstep_timeouts': timeouts, 'dropped_messages': losses['dropped_messages'],
        'criteria': {'memory_growth_below_10_percent': growth[worst]['growth'] < GROWTH_LIMIT,
                     'no_lockstep_timeout': timeouts == 0,
                     'no_message_lost': losses['dropped_messages'] == 0},
    }
