"""Benchmark of the running node graph: lockstep speed against ping-pong, losses, memory.

``bench_graph()`` measures, in one ROS domain reserved for it (``domain_coordinator``, as the test
suite does) with localhost-only discovery:

- the **ceiling**: round trips per second of bare rclpy ping-pong between two processes
  (:mod:`wmds_bringup.pingpong`) with the contract's sensor and command QoS, before and after
  the graph runs (their mean is the ceiling);
- the **sim graph** (``wmds run``'s node set and machinery: :func:`prepare_run`,
  :func:`launch`, :func:`compare_counts`) in lockstep over ``duration_s`` of simulated time,
  evaluator and recorder included, once in separate processes and once composed in one
  process. The stepping phase is timed by a ``/clock`` listener in this process (first to last
  ``/clock`` message, i.e. plant start to run end, without process start-up and discovery):
  real-time factor, lockstep steps per second and graph/ceiling ratio (steps per second over
  round trips per second: one lockstep step costs the plant at least the hop of its outputs to
  the controller and of the set-point back);
- **losses**: every topic's published count (the nodes' ``published/*.json``) against the
  recorder's count and, for the evaluator's inputs, against what the evaluator received
  (accepted, rejected or dropped by it, from its ``evaluation_summary.json``);
- **CPU and memory** of every node process, sampled from ``/proc/<pid>`` every launcher poll
  (about 100 ms): the CPU share of one core during the stepping phase (user + system time) and
  the peak resident set (``VmHWM``, the kernel's own high-water mark, so no peak between two
  samples is missed; only growth in the last ~100 ms before a process exits is).

Nothing here is asserted; ``wmds bench`` compares the numbers with their targets.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, NamedTuple

__all__ = ['BenchError', 'ClockWatch', 'ProcessMonitor', 'ProcessSample', 'bench_graph',
           'delivery', 'isolated_ros_environment', 'lockstep_timeout_events', 'lockstep_timeouts',
           'measure_ceiling', 'measure_graph', 'parse_cpu_ticks', 'parse_status_kib',
           'speed_figures', 'stepping_cpu_shares']

CEILING_WARMUP_S = 1.0
# How the launcher reports a started unit; the node processes' pids come from these events.
_STARTED_EVENT = re.compile(r'^started (?P<name>\S+) \(pid (?P<pid>\d+)\)$')
_EVALUATOR_INPUTS = ('imu/subject', 'motion/demanded_acceleration', 'motion/tilt',
                     'motion/reference_specific_force')


class BenchError(RuntimeError):
    """A benchmark run failed (a node failed, the ping-pong did not complete)."""


# -- pure helpers (unit-tested) ----------------------------------------------------------------

def parse_status_kib(status_text: str, field: str) -> int:
    """A memory field in KiB (``VmHWM``: peak resident set, ``VmRSS``: resident set now) from the
    text of ``/proc/<pid>/status``."""
    for line in status_text.splitlines():
        if line.startswith(f'{field}:'):
            return int(line.split()[1])
    msg = f'no {field} line in /proc/<pid>/status (not a Linux process status?)'
    raise BenchError(msg)


def parse_cpu_ticks(stat_text: str) -> int:
    """User + system CPU time in clock ticks from the text of ``/proc/<pid>/stat``.

    The command name (field 2) is in parentheses and may contain spaces, so the fields are
    counted after its closing parenthesis: utime and stime are fields 14 and 15.
    """
    fields = stat_text[stat_text.rindex(')') + 2:].split()
    return int(fields[11]) + int(fields[12])


class ProcessSample(NamedTuple):
    wall_s: float                 # time.monotonic() of the sample
    cpu_s: Mapping[str, float]    # unit name -> CPU time so far
    rss_kib: Mapping[str, int] = {}  # unit name -> resident set now (VmRSS)


def stepping_cpu_shares(samples: list[ProcessSample], start_s: float,
                        end_s: float) -> dict[str, float]:
    """CPU share of one core per unit between the first sample at or after ``start_s`` and the
    last at or before ``end_s`` (the stepping phase, without start-up and shutdown)."""
    inside = [sample for sample in samples if start_s <= sample.wall_s <= end_s]
    if len(inside) < 2 or inside[-1].wall_s <= inside[0].wall_s:
        msg = (f'fewer than two process samples in the stepping phase ({end_s - start_s:.2f} s '
               'of wall time): run longer')
        raise BenchError(msg)
    first, last = inside[0], inside[-1]
    span = last.wall_s - first.wall_s
    return {name: (last.cpu_s[name] - first.cpu_s[name]) / span
            for name in last.cpu_s if name in first.cpu_s}


def speed_figures(simulated_s: float, stepping_wall_s: float, step_rate_hz: float,
                  ceiling_round_trips_per_s: float) -> dict[str, float]:
    """Real-time factor, lockstep steps per second and their ratio to the ping-pong ceiling."""
    if stepping_wall_s <= 0 or ceiling_round_trips_per_s <= 0:
        msg = (f'stepping wall time {stepping_wall_s!r} s and ceiling '
               f'{ceiling_round_trips_per_s!r} round trips/s must be positive')
        raise BenchError(msg)
    real_time_factor = simulated_s / stepping_wall_s
    steps_per_s = real_time_factor * step_rate_hz
    return {'simulated_s': simulated_s, 'stepping_wall_s': stepping_wall_s,
            'real_time_factor': real_time_factor, 'steps_per_s': steps_per_s,
            'graph_to_ceiling': steps_per_s / ceiling_round_trips_per_s}


def delivery(counts: Mapping[str, Mapping[str, int]],
             evaluator_inputs: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """Messages lost on the way to the recorder and to the evaluator.

    ``counts``: ``compare_counts`` (absolute topic -> published, recorded);
    ``evaluator_inputs``: the ``inputs`` section of ``evaluation_summary.json`` (relative topic
    -> accepted, rejected by reason, dropped by the node). A sample the evaluator rejected or
    dropped itself was received, so it is not lost.
    """
    recorder_lost = {topic: count['published'] - count['recorded']
                     for topic, count in counts.items()}
    evaluator_lost = {}
    for topic in _EVALUATOR_INPUTS:
        if topic not in evaluator_inputs:
            msg = f'the evaluator summary has no input {topic!r}'
            raise BenchError(msg)
        entry = evaluator_inputs[topic]
        received = (entry['accepted'] + sum(entry.get('rejected', {}).values())
                    + entry.get('dropped', 0))
        evaluator_lost[f'/{topic}'] = counts.get(f'/{topic}', {}).get('published', 0) - received
    return {
        'published': sum(count['published'] for count in counts.values()),
        'recorded': sum(count['recorded'] for count in counts.values()),
        'recorder_lost': {topic: lost for topic, lost in recorder_lost.items() if lost},
        'evaluator_lost': {topic: lost for topic, lost in evaluator_lost.items() if lost},
        'dropped_messages': sum(recorder_lost.values()) + sum(evaluator_lost.values()),
        'evaluator_received_imu': evaluator_inputs['imu/subject']['accepted'],
    }


# -- measurement -------------------------------------------------------------------------------

@contextlib.contextmanager
def isolated_ros_environment() -> Iterator[dict[str, str]]:
    """A free ROS domain (reserved until the benchmark ends), localhost-only discovery and the
    node processes' transport settings (the ping-pong ceiling runs on the graph's)."""
    import domain_coordinator

    from wmds_bringup.launcher import node_environment

    with domain_coordinator.domain_id() as domain:
        environment = node_environment(dict(os.environ, ROS_DOMAIN_ID=str(domain),
                                            ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST'))
        environment.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
        yield environment


def measure_ceiling(environment: Mapping[str, str], duration_s: float) -> dict[str, float]:
    """Round trips per second of bare rclpy ping-pong between two processes."""
    command = [sys.executable, '-m', 'wmds_bringup.pingpong']
    pong = subprocess.Popen([*command, 'pong'], env=dict(environment),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        ping = subprocess.run([*command, 'ping', '--warmup', str(CEILING_WARMUP_S),
                               '--duration', str(duration_s)], env=dict(environment),
                              capture_output=True, text=True, timeout=120 + duration_s,
                              check=False)
    finally:
        pong.terminate()
        _, pong_errors = pong.communicate(timeout=30)
    if ping.returncode != 0:
        msg = (f'ping-pong failed (exit {ping.returncode}): {ping.stderr.strip()[-500:]} '
               f'{pong_errors.decode(errors="replace").strip()[-500:]}')
        raise BenchError(msg)
    return json.loads(ping.stdout)


class ClockWatch:
    """Wall time of the first and the last ``/clock`` message: the graph's stepping phase."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock

        from wmds_sim.ros_adapter.contract import qos_profile

        self._rclpy = rclpy
        self.first: tuple[float, int] | None = None   # (monotonic s, stamp ns)
        self.last: tuple[float, int] | None = None
        self._context = Context()
        rclpy.init(context=self._context, domain_id=domain_id)
        self._node = rclpy.create_node('wmds_bench_clock', context=self._context,
                                       start_parameter_services=False)
        self._node.create_subscription(Clock, '/clock', self._on_clock, qos_profile('clock'))
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self._node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name='wmds-bench-clock', daemon=True)
        self._thread.start()

    def _on_clock(self, message: Any) -> None:
        sample = (time.monotonic(), message.clock.sec * 1_000_000_000 + message.clock.nanosec)
        if self.first is None:
            self.first = sample
        self.last = sample

    def _spin(self) -> None:
        while not self._stop.is_set():
            self._executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self._executor.shutdown()
        self._node.destroy_node()
        self._rclpy.shutdown(context=self._context)


class ProcessMonitor:
    """CPU time, resident set and peak RSS of the launched node processes (from ``/proc``).

    ``period_s`` > 0 keeps one sample per period instead of one per launcher poll (a long run's
    samples would otherwise grow the launcher process, which hosts this monitor).
    """

    def __init__(self, period_s: float = 0.0) -> None:
        # This process too: the launcher's supervision and the /clock listener share the cores.
        self.pids: dict[str, int] = {'launcher': os.getpid()}
        self.samples: list[ProcessSample] = []
        self.peak_rss_kib: dict[str, int] = {}
        self.period_s = period_s
        self._next_s = 0.0
        self._tick_s = 1.0 / os.sysconf('SC_CLK_TCK')

    def on_event(self, line: str) -> None:
        started = _STARTED_EVENT.match(line)
        if started:
            self.pids[started['name']] = int(started['pid'])

    def poll(self) -> None:
        now = time.monotonic()
        if now < self._next_s:
            return
        self._next_s = now + self.period_s
        cpu, rss = {}, {}
        for name, pid in self.pids.items():
            try:
                status = Path(f'/proc/{pid}/status').read_text()
                stat = Path(f'/proc/{pid}/stat').read_text()
            except OSError:
                continue  # ended (a zombie has no VmHWM line either: reading it fails below)
            if 'VmHWM:' not in status:
                continue
            self.peak_rss_kib[name] = max(self.peak_rss_kib.get(name, 0),
                                          parse_status_kib(status, 'VmHWM'))
            cpu[name] = parse_cpu_ticks(stat) * self._tick_s
            rss[name] = parse_status_kib(status, 'VmRSS')
        self.samples.append(ProcessSample(now, cpu, rss))


def measure_graph(environment: Mapping[str, str], duration_s: float, *, single_process: bool,
                  config: str = 'default', run_dir: Path,
                  monitor: ProcessMonitor | None = None) -> dict[str, Any]:
    """One lockstep run of the sim graph; speed, losses, CPU shares and peak memory.

    The graph/ceiling ratio is added by :func:`bench_graph`, which knows the ceiling.
    ``monitor``: the caller's, to read its samples afterwards (the soak run);
    ``stepping_window_s`` in the result is the stepping phase on its clock (``time.monotonic``).
    """
    import yaml

    from wmds_bringup.cli_launch import prepare_run
    from wmds_bringup.cli_run import compare_counts
    from wmds_bringup.launcher import launch

    nodeset, run_dir, params = prepare_run('sim', config, run_dir, duration_s=duration_s,
                                           time_mode='lockstep')
    plant = yaml.safe_load(params['plant'].read_text())['/plant']['ros__parameters']
    monitor = ProcessMonitor() if monitor is None else monitor
    clock = ClockWatch(int(environment['ROS_DOMAIN_ID']))
    started = time.monotonic()
    try:
        result = launch(nodeset, params, run_dir, single_process=single_process,
                        on_event=monitor.on_event, poll=monitor.poll, env=environment)
    finally:
        clock.close()
    wall_s = time.monotonic() - started
    if result.exit_code != 0:
        msg = f'sim graph ({"single process" if single_process else "separate processes"}): ' \
              f'{result.summary}'
        raise BenchError(msg)
    if clock.first is None or clock.last is None or clock.last[0] <= clock.first[0]:
        msg = f'no /clock messages heard during the run (logs in {run_dir / "logs"})'
        raise BenchError(msg)
    simulated_s = (clock.last[1] - clock.first[1]) / 1e9
    stepping = clock.last[0] - clock.first[0]
    steps_per_s = simulated_s / stepping * plant['plant.rate_hz']
    evaluation = json.loads((run_dir / 'evaluation_summary.json').read_text())
    losses = delivery(compare_counts(run_dir), evaluation['inputs'])
    shares = stepping_cpu_shares(monitor.samples, clock.first[0], clock.last[0])
    return {
        'simulated_s': simulated_s, 'stepping_wall_s': stepping,
        'stepping_window_s': (clock.first[0], clock.last[0]),
        'step_rate_hz': plant['plant.rate_hz'],
        'wall_s_with_start_up': wall_s,
        **losses,
        'recorder_messages_per_s': losses['recorded'] / stepping,
        'evaluator_samples_per_s': losses['evaluator_received_imu'] / stepping,
        'cpu_share': shares,
        # CPU per lockstep step: what a node costs, nearly independent of other load.
        'cpu_ms_per_step': {name: share / steps_per_s * 1e3 for name, share in shares.items()},
        'peak_rss_mb': {name: kib / 1024 for name, kib in monitor.peak_rss_kib.items()},
        'lockstep_timeouts': lockstep_timeouts(run_dir / 'logs'),
        'lockstep_timeout_events': lockstep_timeout_events(run_dir / 'logs'),
    }


def lockstep_timeout_events(logs: Path) -> list[dict[str, Any]]:
    """The lockstep timeouts the plant logged, in simulated time: ``at_s`` and the inputs it
    held (``holding``: the ones whose sample had not come). The plant throttles the warning to
    one a second of wall time, so a long stall shows once."""
    events: list[dict[str, Any]] = []
    for log in logs.glob('*.log'):
        for at_s, holding in re.findall(
                r'lockstep timeout at (\d+(?:\.\d+)?) s: holding the last ([^\n]*)',
                log.read_text()):
            events.append({'at_s': float(at_s),
                           'holding': [topic.strip() for topic in holding.split(',')
                                       if topic.strip()]})
    return sorted(events, key=lambda event: event['at_s'])


def lockstep_timeouts(logs: Path) -> int:
    """Lockstep timeouts the plant reported at the end of the run (its 'run complete' line)."""
    for log in logs.glob('*.log'):
        found = re.search(r'run complete at .*?, (\d+) lockstep timeouts\)', log.read_text())
        if found:
            return int(found[1])
    msg = f'no "run complete" line in the logs of {logs}'
    raise BenchError(msg)


def bench_graph(duration_s: float = 10.0, ceiling_s: float = 3.0, config: str = 'default',
                run_root: Path | None = None) -> dict[str, Any]:
    """Ceiling, sim graph in separate processes and in one process; see the module docstring.

    Returns ``ceiling`` (the ping-pong ``before`` and ``after`` the graph runs and the mean of
    their ``round_trips_per_s``), ``separate`` and
    ``single_process`` (speed, losses, CPU shares and per step, peak RSS per process) and, as
    headline numbers, ``separate.real_time_factor``, ``separate.graph_to_ceiling`` and
    ``dropped_messages`` (both runs). ``run_root``: keep the two run directories (bags, logs)
    there, to look into a loss; by default they are deleted.
    """
    with isolated_ros_environment() as environment, contextlib.ExitStack() as stack:
        root = Path(run_root) if run_root is not None else Path(stack.enter_context(
            tempfile.TemporaryDirectory(prefix='wmds-bench-graph-')))
        before = measure_ceiling(environment, ceiling_s)
        runs = {layout: measure_graph(environment, duration_s, single_process=single,
                                      config=config, run_dir=root / layout)
                for layout, single in (('separate', False), ('single_process', True))}
        after = measure_ceiling(environment, ceiling_s)
    # The mean of one ceiling before and one after the graph runs follows a load that changes
    # meanwhile (other jobs on a shared machine) better than a single measurement.
    rate = (before['round_trips_per_s'] + after['round_trips_per_s']) / 2
    for run in runs.values():
        run.update(speed_figures(run['simulated_s'], run['stepping_wall_s'], run['step_rate_hz'],
                                 rate))
    return {'ceiling': {'round_trips_per_s': rate, 'before': before, 'after': after},
            **runs,
            'dropped_messages': sum(run['dropped_messages'] for run in runs.values())}
