"""`wmds launch` starts node sets as real processes, supervises them and shuts down cleanly."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.ros
pytest.importorskip('rclpy')

FIXTURES = Path(__file__).resolve().parents[1] / 'fixtures'


def nodeset(tmp_path: Path, nodes: dict, end_with: list[str], **groups: list[str]) -> Path:
    path = tmp_path / 'graph.yaml'
    path.write_text(yaml.safe_dump({'schema_version': 1, 'nodes': nodes, 'end_with': end_with,
                                    **groups}, sort_keys=False))
    return path


def launch(path: Path, run_dir: Path, *extra: str, wait: bool = True):
    env = dict(os.environ)
    env['PYTHONPATH'] = f'{FIXTURES}{os.pathsep}{env.get("PYTHONPATH", "")}'
    command = [sys.executable, '-m', 'wmds_bringup.cli', 'launch', str(path), '--out',
               str(run_dir), *extra]
    if not wait:
        return subprocess.Popen(command, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
    return subprocess.run(command, env=env, capture_output=True, text=True, timeout=120,
                          check=False)


def chatter(tmp_path: Path, ticks: int = 20) -> Path:
    return nodeset(tmp_path, {
        'finisher': {'package': 'wmds_fixture_nodes', 'executable': 'finisher',
                     'parameters': {'ticks': ticks}},
        'listener': {'package': 'wmds_fixture_nodes', 'executable': 'listener',
                     'parameters': {'out_file': str(tmp_path / 'count.txt')}},
    }, ['finisher'])


@pytest.mark.parametrize('single_process', [False, True])
def test_the_run_ends_with_its_end_node_and_every_node_shuts_down_cleanly(
        tmp_path: Path, single_process: bool) -> None:
    extra = ('--single-process',) if single_process else ()
    result = launch(chatter(tmp_path), tmp_path / 'run', *extra)
    assert result.returncode == 0, result.stderr
    assert 'all nodes ended cleanly' in result.stderr
    assert 'interrupted' not in result.stderr
    assert not (tmp_path / 'run' / 'interrupted').exists()
    # The listener's close() ran: it was shut down, not killed, and it heard the talker.
    assert int((tmp_path / 'count.txt').read_text()) > 0
    logs = sorted(path.name for path in (tmp_path / 'run' / 'logs').iterdir())
    assert logs == (['composed.log'] if single_process else ['finisher.log', 'listener.log'])
    params = yaml.safe_load((tmp_path / 'run' / 'params' / 'finisher.yaml').read_text())
    assert params['/finisher']['ros__parameters']['ticks'] == 20


def test_a_dying_node_leaves_the_others_running_and_the_exit_code_names_it(
        tmp_path: Path) -> None:
    path = nodeset(tmp_path, {
        'finisher': {'package': 'wmds_fixture_nodes', 'executable': 'finisher',
                     'parameters': {'ticks': 30}},
        'crasher': {'package': 'wmds_fixture_nodes', 'executable': 'crasher'},
        'listener': {'package': 'wmds_fixture_nodes', 'executable': 'listener',
                     'parameters': {'out_file': str(tmp_path / 'count.txt')}},
    }, ['finisher'])
    result = launch(path, tmp_path / 'run')
    # 10 + index of crasher in the node set.
    assert result.returncode == 11, result.stderr
    assert 'node crasher failed (crasher: exit status 3)' in result.stderr
    # The others ran to the end: the finisher completed the run and the listener closed.
    assert int((tmp_path / 'count.txt').read_text()) >= 20


def test_a_node_that_ends_before_the_run_is_a_failure_named_by_the_exit_code(
        tmp_path: Path) -> None:
    path = nodeset(tmp_path, {
        'finisher': {'package': 'wmds_fixture_nodes', 'executable': 'finisher',
                     'parameters': {'ticks': 100}},
        'quitter': {'package': 'wmds_fixture_nodes', 'executable': 'finisher',
                    'parameters': {'ticks': 5}},
    }, ['finisher'])
    result = launch(path, tmp_path / 'run')
    assert result.returncode == 11, result.stderr
    assert 'node quitter ended before the run did\n' in result.stderr
    assert 'node quitter ended before the run did (quitter: exit status 0); logs in' \
        in result.stderr


def test_sigterm_makes_a_node_write_its_stacks_and_still_stop_cleanly(tmp_path: Path) -> None:
    # The launcher's SIGTERM comes only after a node ignored SIGINT for its whole grace period:
    # the stacks say where it hung (a node blocked in a C call never runs a Python handler).
    env = dict(os.environ)
    env['PYTHONPATH'] = f'{FIXTURES}{os.pathsep}{env.get("PYTHONPATH", "")}'
    out_file = tmp_path / 'count.txt'
    process = subprocess.Popen(
        [sys.executable, '-m', 'wmds_fixture_nodes.nodes.listener', '--ros-args', '-p',
         f'out_file:={out_file}'], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True)

    def has_a_participant() -> bool:   # created after main_for installed the handlers
        try:
            return any((task / 'comm').read_text().startswith('dds.')
                       for task in Path(f'/proc/{process.pid}/task').iterdir())
        except OSError:   # not yet, or a thread ended while being read
            return False

    try:
        deadline = time.monotonic() + 30
        while not has_a_participant() and time.monotonic() < deadline:
            time.sleep(0.1)
        process.send_signal(signal.SIGTERM)
        output, _ = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == 0, output
    assert 'most recent call first' in output, output
    assert 'in main_for' in output, output
    assert out_file.read_text() == '0'   # close() ran: the stop was clean


def test_sigint_shuts_everything_down_cleanly(tmp_path: Path) -> None:
    process = launch(chatter(tmp_path, ticks=100_000), tmp_path / 'run', wait=False)
    deadline = time.monotonic() + 30
    log = tmp_path / 'run' / 'logs' / 'listener.log'
    while time.monotonic() < deadline and not log.exists():
        time.sleep(0.1)
    time.sleep(2.0)
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=60)
    # Ctrl-C is how a node set without an end (hw) is stopped: not a failure of wmds launch.
    assert process.returncode == 0, output
    assert 'received SIGINT: shutting down' in output
    assert (tmp_path / 'count.txt').exists()
    # ... but the run did not reach its end, and says so (wmds run exits 130 for it).
    assert "interrupted by SIGINT before the run's end; all nodes ended cleanly" in output
    assert (tmp_path / 'run' / 'interrupted').read_text() == 'SIGINT'


def test_nodes_are_stopped_one_after_another_and_the_stop_last_ones_at_the_end(
        tmp_path: Path) -> None:
    # One at a time, so that no participant leaves while another one is torn down (the Fast DDS
    # teardown hang, TEARDOWN_LIMIT_S in wmds_sim.ros_adapter.runner).
    close_log = tmp_path / 'close.log'

    def slow_closer(name: str) -> dict:
        return {'package': 'wmds_fixture_nodes', 'executable': 'listener',
                'parameters': {'out_file': str(tmp_path / f'{name}.txt'),
                               'close_log': str(close_log), 'close_s': 0.5}}

    path = nodeset(tmp_path, {
        'finisher': {'package': 'wmds_fixture_nodes', 'executable': 'finisher',
                     'parameters': {'ticks': 20}},
        'first': slow_closer('first'), 'keeper': slow_closer('keeper'),
        'second': slow_closer('second'),
    }, ['finisher'], stop_last=['keeper'])
    result = launch(path, tmp_path / 'run')
    assert result.returncode == 0, result.stderr
    closes = [line.split() for line in close_log.read_text().splitlines()]
    assert [name for name, _, _ in closes] == ['first', 'second', 'keeper']
    # Each close() began only after the one before had ended: with the old simultaneous
    # SIGINT the three 0.5 s closes overlapped.
    for (_, _, previous_end), (name, start, _) in zip(closes, closes[1:]):
        assert float(start) > float(previous_end), (name, closes)


@pytest.mark.parametrize('stopped_by', ['its own end', 'the shutdown'])
def test_a_node_that_closed_and_then_hung_in_its_dds_teardown_did_its_work(
        tmp_path: Path, stopped_by: str) -> None:
    hanger = {'package': 'wmds_fixture_nodes', 'executable': 'teardown_failer',
              'parameters': {'failure': 'hang'}}
    if stopped_by == 'its own end':
        nodes, end_with = {'hanger': hanger}, ['hanger']
    else:
        hanger['parameters']['ticks'] = 100_000
        nodes = {'finisher': {'package': 'wmds_fixture_nodes', 'executable': 'finisher',
                              'parameters': {'ticks': 20}}, 'hanger': hanger}
        end_with = ['finisher']
    nodes['listener'] = {'package': 'wmds_fixture_nodes', 'executable': 'listener',
                         'parameters': {'out_file': str(tmp_path / 'count.txt')}}
    result = launch(nodeset(tmp_path, nodes, end_with), tmp_path / 'run')
    assert result.returncode == 0, result.stderr
    assert 'all nodes ended cleanly; DDS teardown cut short after close: hanger' \
        in result.stderr
    log = (tmp_path / 'run' / 'logs' / 'hanger.log').read_text()
    assert 'in destroy_node' in log     # the stack of where it hung, from the teardown limit
    assert (tmp_path / 'count.txt').exists()   # the others were stopped as usual


@pytest.mark.parametrize(('failure', 'where'), [('raise', 'destroy_node'),
                                               ('crash', 'a callback')])
def test_a_python_error_in_a_node_is_a_failure_even_after_its_teardown(
        tmp_path: Path, failure: str, where: str) -> None:
    # Exit status 1 as from the teardown limit, but no closed marker: the node did not do its
    # work (a callback raised), or its teardown has a defect of its own.
    path = nodeset(tmp_path, {
        'finisher': {'package': 'wmds_fixture_nodes', 'executable': 'finisher',
                     'parameters': {'ticks': 20}},
        'breaker': {'package': 'wmds_fixture_nodes', 'executable': 'teardown_failer',
                    'parameters': {'failure': failure, 'ticks': 100_000}},
    }, ['finisher'])
    result = launch(path, tmp_path / 'run')
    assert result.returncode == 11, result.stderr
    assert 'breaker: exit status 1' in result.stderr
    assert 'cut short' not in result.stderr
    assert f'failing in {where} as asked' in \
        (tmp_path / 'run' / 'logs' / 'breaker.log').read_text()


def test_a_broken_node_set_is_rejected_with_the_key(tmp_path: Path) -> None:
    path = nodeset(tmp_path, {'talker': {'package': 'x', 'executable': 'y', 'colour': 'red'}},
                   [])
    result = launch(path, tmp_path / 'run')
    assert result.returncode == 1
    assert 'nodes.talker.colour: unknown key' in result.stderr


STUCK_TEARDOWN = '''
import re, sys
from pathlib import Path
import rclpy
from rclpy.node import Node
from wmds_sim.ros_adapter.runner import spin_nodes


class StuckInTeardown(Node):
    def __init__(self):
        super().__init__('stuck_in_teardown')
        self.run_complete = True

    def close(self):
        Path(sys.argv[1]).write_text('closed')

    def destroy_node(self):
        # A C call that holds the GIL for minutes, as the hung DDS teardown does: catastrophic
        # backtracking in the regular-expression engine.
        re.match(r'(a+)+$', 'a' * 40 + 'b')


rclpy.init()
node = StuckInTeardown()
sys.exit(spin_nodes([node], end_with=[node], teardown_limit_s=1.0))
'''


def test_a_node_process_stuck_in_its_dds_teardown_exits_after_the_limit(tmp_path: Path) -> None:
    closed = tmp_path / 'closed.txt'
    started = time.monotonic()
    result = subprocess.run([sys.executable, '-c', STUCK_TEARDOWN, str(closed)],
                            capture_output=True, text=True, timeout=120, check=False)
    # 1 s limit + start-up; the stuck teardown alone would take far longer.
    assert time.monotonic() - started < 30
    assert result.returncode == 1, result.stderr
    assert 'closed; DDS teardown (limit 1 s)' in result.stderr
    assert 'in destroy_node' in result.stderr     # the stack of where it hung
    assert closed.read_text() == 'closed'
