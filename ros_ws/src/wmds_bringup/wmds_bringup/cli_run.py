"""``wmds run``: the main job — the full graph over a scenario, recorded, analysed, summarised."""

from __future__ import annotations

import argparse
import json
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

__all__ = ['EXIT_STATUS_HELP', 'RUN_ERROR_EXIT_CODE', 'SIGNAL_EXIT_BASE', 'compare_counts',
           'interruption_line', 'interruption_text', 'recorded_until_s', 'register',
           'run_exit_code']

#: Exit status of a run that did not work: configuration, a node failed, messages were lost, the
#: analysis failed.
RUN_ERROR_EXIT_CODE = 1
#: A run stopped by a signal exits 128 + its number, as a shell reports it (SIGINT: 130).
SIGNAL_EXIT_BASE = 128

EXIT_STATUS_HELP = """exit status:
  0    the run ended and was analysed, whatever the verdicts
  1    an error: configuration, a node failed, messages were lost, the analysis failed
  2    a bad command line (nothing was started)
  3    with --fail-on-criteria: the run worked and a criterion failed
  130  interrupted (Ctrl-C / SIGINT; 143 for SIGTERM): the recorded part is analysed and
       the summary says so"""


def register(subparsers: argparse._SubParsersAction) -> None:
    from wmds_sim.cli_args import new_run_directory, number

    parser = subparsers.add_parser(
        'run', help='run the full node graph over a scenario, record it and analyse the bag',
        # Raw text keeps the exit-status table of the epilog; the description is wrapped here.
        description=textwrap.fill(
            'Runs the sim node set (every node in its own process, lockstep simulated time) '
            'with a system configuration, shows simulated time and real-time factor, records '
            'to bags/<time>_<name>/bag, then analyses the bag offline and prints the summary '
            'and the path of the report.', width=79),
        epilog=EXIT_STATUS_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--config', default='default',
                        help='system configuration name or path (default: %(default)s)')
    parser.add_argument('--duration', type=number('s', gt=0.0), default=None, metavar='S',
                        help='simulated duration in s (default: the scenario length)')
    parser.add_argument('--out', type=new_run_directory, metavar='DIR',
                        help='run directory, missing or empty (default: bags/<time>_<name>)')
    parser.add_argument('--single-process', action='store_true',
                        help='compose the nodes in one process')
    parser.add_argument('--json', action='store_true', help='print the summary as JSON')
    parser.add_argument('--fail-on-criteria', dest='fail_on_criteria', action='store_true',
                        help='exit 3 when the run worked but a criterion failed')
    parser.set_defaults(func=run_main)


class ClockProgress:
    """Follows /clock from the launcher process and prints simulated time and real-time factor."""

    def __init__(self, duration_s: float, *, stream: Any = sys.stderr) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock

        from wmds_sim.ros_adapter.contract import qos_profile

        self._rclpy = rclpy
        self.duration_s = duration_s
        self.stream = stream
        self.sim_s = 0.0
        self.started = time.monotonic()
        self._last_print = 0.0
        self._context = Context()
        rclpy.init(context=self._context)
        self._node = rclpy.create_node('wmds_run_progress', context=self._context)
        self._node.create_subscription(Clock, '/clock', self._on_clock, qos_profile('clock'))
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self._node)

    def _on_clock(self, message: Any) -> None:
        self.sim_s = message.clock.sec + message.clock.nanosec * 1e-9

    @property
    def real_time_factor(self) -> float:
        wall = time.monotonic() - self.started
        return self.sim_s / wall if wall > 0 else 0.0

    def poll(self) -> None:
        self._executor.spin_once(timeout_sec=0.0)
        now = time.monotonic()
        # A terminal gets one line updated in place every second; a log a line every 10 s.
        interactive = self.stream.isatty()
        if now - self._last_print >= (1.0 if interactive else 10.0):
            self._last_print = now
            share = self.sim_s / self.duration_s if self.duration_s > 0 else 0.0
            line = (f'  simulated {self.sim_s:7.1f} / {self.duration_s:.0f} s  ({share:4.0%})  '
                    f'real-time factor {self.real_time_factor:4.2f}')
            print(f'\r{line}' if interactive else line, end='' if interactive else '\n',
                  file=self.stream, flush=True)

    def close(self) -> None:
        if self.stream.isatty():
            print('', file=self.stream)
        self._executor.shutdown()
        self._node.destroy_node()
        self._rclpy.shutdown(context=self._context)


def compare_counts(run_dir: Path) -> dict[str, dict[str, int]]:
    """Published versus recorded messages per topic (from the nodes' and recorder's counts)."""
    published: dict[str, int] = {}
    for path in sorted((run_dir / 'published').glob('*.json')):
        for topic, count in json.loads(path.read_text()).items():
            published[topic] = published.get(topic, 0) + count
    recorded_file = run_dir / 'recorded.json'
    recorded = json.loads(recorded_file.read_text()) if recorded_file.exists() else {}
    return {topic: {'published': published.get(topic, 0), 'recorded': recorded.get(topic, 0)}
            for topic in sorted(set(published) | set(recorded))
            if topic in published}


def recorded_until_s(bag: Path) -> float | None:
    """Simulated time of the last message of a closed bag (its ``metadata.yaml``), else None."""
    import yaml

    metadata = bag / 'metadata.yaml'
    if not metadata.exists():
        return None
    information = yaml.safe_load(metadata.read_text(encoding='utf-8'))[
        'rosbag2_bagfile_information']
    end_ns = (information['starting_time']['nanoseconds_since_epoch']
              + information['duration']['nanoseconds'])
    return end_ns * 1e-9


def interruption_text(signal_name: str) -> str:
    """How a summary names the signal that stopped a run before its end."""
    return (f'interrupted by the user ({signal_name})' if signal_name == 'SIGINT'
            else f'stopped by {signal_name}')


def interruption_line(summary: dict[str, Any]) -> str | None:
    """The first line of an interrupted run's summary: what was simulated of what was planned."""
    if summary['interrupted'] is None:
        return None
    simulated = summary['simulated_s']
    return (f"INTERRUPTED: {summary['interrupted']} after {simulated:.1f} s of the "
            f"{summary['planned_s']:.0f} s planned; everything below covers the recorded "
            f'{simulated:.1f} s')


def run_exit_code(summary: dict[str, Any], *, interrupted_by: str | None,
                  fail_on_criteria: bool) -> int:
    """The documented exit status (:data:`EXIT_STATUS_HELP`) of a run and its analysis."""
    import signal

    from wmds_eval.verdicts import exit_code_for_criteria

    if interrupted_by is not None:
        return SIGNAL_EXIT_BASE + signal.Signals[interrupted_by].value
    analysis = summary.get('analysis')
    if summary['launcher_exit_code'] or summary['messages_not_recorded'] or analysis is None \
            or 'error' in analysis:
        return RUN_ERROR_EXIT_CODE
    return exit_code_for_criteria(analysis['summary'], fail_on_criteria=fail_on_criteria)


def run_main(args: argparse.Namespace) -> int:
    from wmds_sim.core.schema import ConfigError

    from wmds_bringup.cli_launch import prepare_run
    from wmds_bringup.launcher import launch

    try:
        nodeset, run_dir, params = prepare_run('sim', args.config, args.out,
                                               duration_s=args.duration)
    except ConfigError as err:
        print(f'ERROR: {err}', file=sys.stderr)
        return RUN_ERROR_EXIT_CODE
    import yaml

    duration = yaml.safe_load((run_dir / 'params' / 'plant.yaml').read_text())[
        '/plant']['ros__parameters']['run.duration_s']
    print(f'wmds run: {args.config}, {duration:.0f} s simulated, run directory {run_dir}',
          file=sys.stderr)
    progress = ClockProgress(duration)
    started = time.monotonic()
    try:
        result = launch(nodeset, params, run_dir, single_process=args.single_process,
                        poll=progress.poll, on_event=lambda line: None)
    finally:
        progress.close()
    wall = time.monotonic() - started
    # What was simulated, not what was asked for: an interrupted or failed run ends early.
    recorded = recorded_until_s(run_dir / 'bag')
    simulated = recorded if recorded is not None else progress.sim_s
    interrupted = (interruption_text(result.interrupted_by)
                   if result.interrupted_by is not None else None)
    if interrupted is not None:
        print(f'{interrupted} at {simulated:.1f} s of {duration:.0f} s simulated: analysing the '
              f'recorded part', file=sys.stderr)
    counts = compare_counts(run_dir)
    lost = {topic: count for topic, count in counts.items()
            if count['published'] != count['recorded']}
    summary: dict[str, Any] = {
        'run_directory': str(run_dir), 'bag': str(run_dir / 'bag'),
        'interrupted': interrupted,
        'launcher_exit_code': result.exit_code, 'nodes': result.summary,
        'planned_s': duration, 'simulated_s': simulated, 'wall_s': round(wall, 2),
        'real_time_factor': round(simulated / wall, 3) if wall > 0 else None,
        'messages': counts, 'messages_not_recorded': lost,
    }
    if result.exit_code == 0:
        summary['analysis'] = analyse(run_dir)
    code = run_exit_code(summary, interrupted_by=result.interrupted_by,
                         fail_on_criteria=args.fail_on_criteria)
    summary['exit_code'] = code
    if args.json:
        print(json.dumps(summary, indent=2, default=str))
    else:
        headline = interruption_line(summary)
        if headline is not None:
            print(headline)
        print_summary(summary)
    return code


def analyse(run_dir: Path) -> dict[str, Any]:
    """Offline analysis of the run's bag, with the report written into the run directory."""
    from wmds_eval.cli_analyze import analyse_bag, analysis_errors

    try:
        return analyse_bag(run_dir / 'bag', report_dir=run_dir / 'report',
                           config_file=run_dir / 'config.yaml')
    except analysis_errors() as err:
        return {'error': str(err), 'answer': [f'analysis failed: {err}'], 'table': [],
                'report': None}


def print_summary(summary: dict[str, Any]) -> None:
    analysis = summary.get('analysis')
    if analysis:
        for line in analysis.get('answer', []):
            print(line)
        print()
    print(f'nodes:       {summary["nodes"]}')
    print(f'simulated:   {summary["simulated_s"]:.1f} s in {summary["wall_s"]:.1f} s wall '
          f'(real-time factor {summary["real_time_factor"]})')
    lost = summary['messages_not_recorded']
    total = sum(count['published'] for count in summary['messages'].values())
    print(f'messages:    {total} published, '
          + ('all recorded' if not lost else f'NOT all recorded: {lost}'))
    if analysis:
        for line in analysis.get('table', []):
            print(line)
        print(f'report:      {analysis.get("report")}')
    print(f'bag:         {summary["bag"]}')
