"""SIGKILL each node of the sim graph in turn: the rest degrades safely and says what died.

Issue #8 (fault part). The sim node set runs through the launcher as ``wmds launch`` runs it
(lockstep, every node in its own process); one node gets SIGKILL once simulated time has
advanced. Then:

- the launcher's exit status is ``10 + index`` of the dead node and its summary says
  ``node <name> died (SIGKILL)``; no other node failed;
- every survivor kept publishing ``/diagnostics`` for a while after the kill, and every input
  status of a survivor that reads a topic of the dead node reports it stale (wall-time
  staleness: in lockstep a dead plant stops simulated time);
- plant killed: the launcher ends the run by itself after its grace period, and the hexapod
  controller's set-point ramps to neutral within the hexapod's velocity and acceleration limits;
- recorder killed: ``recover_bag`` gets back >= 99 % of the messages published before the kill,
  and what it lost is the tail of each stream, not a sample in the middle.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.slow]
rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from support.graph_runs import (  # noqa: E402
    input_topic,
    log_times,
    recorded,
    started_pids,
    statuses,
)
from wmds_bringup.launcher import (  # noqa: E402
    END_NODE_FAILURE_GRACE_S,
    FAILED_NODE_EXIT_BASE,
    nodeset_path,
)
from wmds_bringup.recording import bag_info, recover_bag  # noqa: E402
from wmds_sim.core.hexapod import rpy_from_quaternion  # noqa: E402
from wmds_sim.ros_adapter.contract import load_contract, qos_profile  # noqa: E402

SIM = yaml.safe_load(nodeset_path('sim').read_text())
NODES = list(SIM['nodes'])
#: Simulated time the graph runs before the kill: every node has reported in /diagnostics by
#: then (1 Hz wall).
RUN_BEFORE_KILL_S = 0.6
#: ... and before the recorder's kill. The recorder is outside the lockstep loop, which does not
#: wait for it: on this 2-core machine it was measured 40-60 ms of simulated time behind the loop
#: at the kill: its process went 40-160 ms of wall time without taking a message while the loop
#: ran on (up to 270 ms with a second graph on the machine), runnable but waiting for a core all
#: that time (/proc schedstat). A SIGKILL loses what it had not yet taken plus one flush period;
#: >= 99 % is a statement about a run at least a hundred times that long. After 0.6 s one such
#: stall alone was 10 % of the messages.
RECORDER_RUN_BEFORE_KILL_S = 10.0
#: A survivor's report counts as one "after the kill" this long after it: the 1 s input
#: staleness of the nodes (plant.lockstep_timeout_s) plus one 1-Hz diagnostics period.
REPORT_AFTER_KILL_S = 2.0
#: Wall time the survivors are watched after the kill, at least: two diagnostics periods more.
WATCH_AFTER_KILL_S = 3.0
#: ... and at most, waiting for a report of every survivor stamped REPORT_AFTER_KILL_S after the
#: kill: a node starved of a core (a second graph on this 2-core machine) reports late, and
#: that it reports at all is what the test asks.
LATE_REPORT_LIMIT_S = 30.0
#: Recorder flush period of these runs. A SIGKILL loses the messages of up to one flush period
#: besides the recorder's lag; 20 ms keeps that well under 1 % of the recorder's run here (the
#: 0.25 s default needs a run of more than 25 s of wall time).
FLUSH_PERIOD_S = 0.02
#: Messages of the lockstep loop stamped this long before the last /clock the test saw were
#: certainly published before the kill: the plant steps t only with the set-point of t - 5 ms
#: and the wheel command of the 10-ms period before.
IN_LOOP_MARGIN_NS = 20_000_000
MODE_SAFE = 4


def graph_file(tmp_path: Path) -> Path:
    """The shipped sim node set, with the recorder flushing every FLUSH_PERIOD_S."""
    document = yaml.safe_load(nodeset_path('sim').read_text())
    document['nodes']['recorder'].setdefault('parameters', {})['flush_period_s'] = FLUSH_PERIOD_S
    path = tmp_path / 'sim.yaml'
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


class GraphWatch:
    """The newest /clock of the graph and each node's newest /diagnostics stamp, seen live."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('kill_test_watch', context=self.context)
        self.node.create_subscription(Clock, '/clock', self._on_clock, qos_profile('clock'))
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      qos_profile('status'))
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.sim_ns = 0
        self.reported_wall_s: dict[str, float] = {}

    def _on_clock(self, message: Clock) -> None:
        self.sim_ns = max(self.sim_ns, message.clock.sec * 10**9 + message.clock.nanosec)

    def _on_diagnostics(self, array: DiagnosticArray) -> None:
        stamp_s = array.header.stamp.sec + array.header.stamp.nanosec * 1e-9
        for status in array.status:
            self.reported_wall_s[status.hardware_id] = max(
                stamp_s, self.reported_wall_s.get(status.hardware_id, 0.0))

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def run_and_kill(tmp_path: Path, victim: str, run_before_kill_s: float) -> dict:
    """Run the graph, SIGKILL ``victim``, end the run; what the test needs to know about it."""
    run_dir = tmp_path / 'run'
    output = tmp_path / 'launcher.txt'
    clock = GraphWatch()
    with output.open('w') as sink:
        launcher = subprocess.Popen(
            [sys.executable, '-m', 'wmds_bringup.cli', 'launch', str(graph_file(tmp_path)),
             '--duration', '600', '--out', str(run_dir)], stdout=sink, stderr=subprocess.STDOUT,
            text=True, env=dict(os.environ))
    try:
        deadline = time.monotonic() + 90 + 5 * run_before_kill_s   # >= 0.2x real time
        while clock.sim_ns < run_before_kill_s * 1e9:
            assert launcher.poll() is None, output.read_text()[-3000:]
            assert time.monotonic() < deadline, 'the graph did not advance simulated time'
            clock.spin_for(0.1)
        pid = started_pids(output.read_text())[victim]
        os.kill(pid, signal.SIGKILL)
        killed_wall_s, killed_sim_ns = time.time(), clock.sim_ns
        clock.spin_for(WATCH_AFTER_KILL_S)
        survivors = set(NODES) - {victim}
        late_limit = time.monotonic() + LATE_REPORT_LIMIT_S
        while (launcher.poll() is None and time.monotonic() < late_limit
               and any(clock.reported_wall_s.get(node, 0.0) <= killed_wall_s + REPORT_AFTER_KILL_S
                       for node in survivors)):
            clock.spin_for(0.1)
        if victim not in SIM['end_with']:
            launcher.send_signal(signal.SIGINT)
        launcher.wait(timeout=END_NODE_FAILURE_GRACE_S + 60)
    finally:
        if launcher.poll() is None:
            launcher.kill()
            launcher.wait()
        clock.close()
    return {'run_dir': run_dir, 'exit_code': launcher.returncode, 'output': output.read_text(),
            'killed_wall_s': killed_wall_s, 'killed_sim_ns': killed_sim_ns}


@pytest.mark.parametrize('victim', NODES)
def test_a_killed_node_is_named_and_the_others_degrade_safely(tmp_path: Path,
                                                              victim: str) -> None:
    run = run_and_kill(tmp_path, victim, RECORDER_RUN_BEFORE_KILL_S if victim == 'recorder'
                       else RUN_BEFORE_KILL_S)
    output = run['output']
    assert run['exit_code'] == FAILED_NODE_EXIT_BASE + NODES.index(victim), output[-3000:]
    assert f'node {victim} died (SIGKILL) ({victim}: killed by SIGKILL); logs in' in output, \
        output[-3000:]
    bag = run['run_dir'] / 'bag'
    if victim == 'recorder':
        check_recovered_bag(bag, tmp_path / 'recovered', run['killed_sim_ns'])
        return
    info = bag_info(bag)
    assert info['complete'], info['problems']
    check_survivors_report_stale_input(bag, victim, run['killed_wall_s'])
    if victim == 'plant':
        assert 'plant ends the run: shutting down the others in' in output
        check_setpoint_ramps_to_neutral(bag, run['run_dir'])


def check_survivors_report_stale_input(bag: Path, victim: str, killed_wall_s: float) -> None:
    every = list(statuses(bag))
    survivors = set(NODES) - {victim}
    # Alive well after the kill: their diagnostics timers kept firing (the recorder heard them).
    late = {status.node for status in every
            if status.wall_s > killed_wall_s + REPORT_AFTER_KILL_S}
    assert survivors <= late, f'no diagnostics after the kill from {survivors - late}'
    topics = {spec.name for spec in load_contract().published_by(victim)}
    watched = {(status.node, input_topic(status.name)) for status in every
               if status.wall_s < killed_wall_s and input_topic(status.name) in topics}
    if victim not in ('evaluator', 'recorder'):   # their outputs are nobody's input
        assert watched, f'no survivor reads a topic of {victim}'
    # The newest report of every watched input, at least 2 s after the kill: 1 s of wall-time
    # staleness (plant.lockstep_timeout_s) plus a 1-Hz report period.
    newest = {}
    for status in every:
        key = (status.node, input_topic(status.name))
        if key in watched and status.wall_s > killed_wall_s + REPORT_AFTER_KILL_S:
            newest[key] = status
    for key in watched:
        assert key in newest, f'{key}: no input report after the kill'
        assert newest[key].values['stale'] == 'yes', (key, newest[key])


def check_setpoint_ramps_to_neutral(bag: Path, run_dir: Path) -> None:
    setpoints = sorted(recorded(bag, 'hexapod/setpoint'), key=lambda item: item[0])
    # The controller's last step on a plant state is its last set-point outside safe mode (the
    # plant's own last samples may be missing from the bag: what its DDS writer had not yet
    # delivered to the recorder died with it).
    last_state_ns = max(stamp for stamp, message in setpoints
                        if tuple(message.mode) != (MODE_SAFE,) * 3)
    hexapod = yaml.safe_load((run_dir / 'config.yaml').read_text())['plant']['hexapod']
    # heave, roll, pitch: entries 2, 3, 4 of the 6-DoF limits (x, y, z, roll, pitch, yaw).
    velocity_limit = [hexapod['velocity_limit'][index] for index in (2, 3, 4)]
    acceleration_limit = [hexapod['acceleration_limit'][index] for index in (2, 3, 4)]
    ramp = [message for stamp, message in setpoints if stamp > last_state_ns]
    assert len(ramp) >= 100, f'{len(ramp)} set-points after the plant died'
    stamps = [stamp for stamp, _ in setpoints]
    period_ns = 1_000_000
    assert all(b - a == period_ns for a, b in zip(stamps, stamps[1:])), \
        'the ramp does not continue the 1-ms grid'
    assert tuple(ramp[-1].mode) == (MODE_SAFE,) * 3
    poses = [(message.pose.position.z, *rpy_from_quaternion(
        message.pose.orientation.x, message.pose.orientation.y, message.pose.orientation.z,
        message.pose.orientation.w)[:2]) for _, message in setpoints]
    # The ramp had somewhere to go (more than 1 um or 1 urad), and it ends neutral to round-off:
    # the limiter lands exactly on its target.
    assert max(abs(value) for value in poses[-len(ramp) - 1]) > 1e-6, poses[-len(ramp) - 1]
    assert max(abs(value) for value in poses[-1]) < 1e-9, poses[-1]
    dt = period_ns * 1e-9
    start = len(setpoints) - len(ramp) - 2   # the limits hold across the hand-over too
    for dof in range(3):
        q = [pose[dof] for pose in poses[start:]]
        v = [(b - a) / dt for a, b in zip(q, q[1:])]
        a = [(d - c) / dt for c, d in zip(v, v[1:])]
        # 1e-6 relative: the quaternion round trip of the published angles (about 1e-15 rad)
        # becomes about 1e-9 rad/s^2 after dividing by dt^2 = 1e-6 s^2.
        assert max(map(abs, v)) <= velocity_limit[dof] * (1 + 1e-6), ('velocity', dof)
        assert max(map(abs, a)) <= acceleration_limit[dof] * (1 + 1e-6), ('acceleration', dof)


def check_recovered_bag(bag: Path, destination: Path, killed_sim_ns: int) -> None:
    recovered = recover_bag(bag, destination)
    assert not recovered.complete
    assert not recovered.lost_data, recovered.damage
    reference_ns = killed_sim_ns - IN_LOOP_MARGIN_NS
    contract = load_contract()
    # The lockstep loop's streams (plant, controller, cueing, motion control) at 100 Hz and
    # more: their stamps before the reference were published before the kill, one per grid
    # point from 0 on. The evaluator (outside the loop, it may lag) and the 1-Hz wall-clock
    # streams are left out.
    loop = ('plant', 'hexapod_controller', 'motion_cueing', 'motion_control')
    times = log_times(destination)
    expected = recovered_count = 0
    shortfalls, holes = {}, {}
    for spec in contract.topics.values():
        if spec.publisher not in loop or spec.rate_hz < 100:
            continue
        name = spec.name if spec.name.startswith('/') else f'/{spec.name}'
        period_ns = round(1e9 / spec.rate_hz)
        grid = set(range(0, reference_ns + 1, period_ns))
        stamps = set(times.get(name, ())) & grid
        expected += len(grid)
        recovered_count += len(stamps)
        if missing := sorted(grid - stamps):
            shortfalls[name] = (f'{len(missing)} missing, first at {missing[0] * 1e-6:.0f} ms, '
                                f'last at {missing[-1] * 1e-6:.0f} ms')
            # What the recorder had not taken or flushed is the newest; a gap before the last
            # recovered sample would be a loss of a different kind (history, chunk, recovery).
            newest = max(stamps, default=-1)
            if missing[0] < newest:
                holes[name] = [stamp * 1e-6 for stamp in missing if stamp < newest][:10]
    assert expected > 2500, expected   # long enough for one message in a hundred to matter
    assert recovered_count >= 0.99 * expected, \
        (recovered_count, expected, f'reference {reference_ns * 1e-6:.0f} ms', shortfalls)
    assert not holes, f'samples missing before the last recovered one (ms): {holes}'
