"""The plant node steps in lockstep with its commands, screens garbage and ends the run.

Every test starts the real node process (``python -m wmds_sim.nodes.plant``) and plays the
hexapod controller and motion control from the test process: a fake controller answers each
``imu/subject`` stamp t_k with a ``hexapod/setpoint`` stamped t_k and each ``odom`` stamp with a
``wheels/command`` stamped alike.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.slow]
rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from wmds_sim.ros_adapter.contract import qos_profile  # noqa: E402
from wmds_sim.ros_adapter.publishers import message_type, subscribe  # noqa: E402
from wmds_sim.ros_adapter.runner import write_ready_marker  # noqa: E402

MS = 1_000_000
PROFILE = os.environ.get('WMDS_PROFILE', '').split() if os.environ.get('WMDS_PROFILE') else []
GRAVITY_MPS2 = 9.81


def _stamp_ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def without_cdr_padding(data: bytes) -> bytes:
    """A serialised Imu with its one alignment gap zeroed.

    CDR pads the header's frame_id string to the 8-byte alignment of the next float64;
    ``serialize_message`` leaves those bytes uninitialised, so they differ between processes even
    for equal messages (the DDS writer zeroes them: see the wire comparison). Every other byte is
    a value.
    """
    length = int.from_bytes(data[12:16], 'little')
    end = 16 + length
    padded = 4 + -(-(end - 4) // 8) * 8
    return data[:end] + bytes(padded - end) + data[padded:]


def write_params(run_dir: Path, **overrides) -> Path:
    parameters = {'run.directory': str(run_dir), 'run.name': 'plant_node_test', 'run.seed': 7,
                  'road.kind': 'flat', 'plant.start_timeout_s': 20.0,
                  'plant.lockstep_timeout_s': 30.0}
    parameters.update(overrides)
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / 'plant.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': parameters}}))
    return path


def start_plant(params: Path, namespace: str = '') -> subprocess.Popen:
    """The node process; a namespace (with /clock and /diagnostics remapped into it) lets
    several plants run side by side."""
    remaps = ['-r', f'__ns:={namespace}', '-r', f'/clock:={namespace}/clock',
              '-r', f'/diagnostics:={namespace}/diagnostics'] if namespace else []
    return subprocess.Popen([sys.executable, *PROFILE, '-m', 'wmds_sim.nodes.plant', '--ros-args',
                             *remaps, '--params-file', str(params)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=dict(os.environ))


def stop(process: subprocess.Popen) -> str:
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
    try:
        output, _ = process.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        process.kill()
        output, _ = process.communicate()
    return output


class FakeController:
    """Hexapod controller and motion control of the test: records what the plant publishes.

    ``setpoint(stamp_ns)`` returns the set-point message to publish for an ``imu/subject`` stamp
    (``None``: stay silent); wheel commands answer every odom stamp below ``wheels_until_ns``.
    """

    def __init__(self, setpoint: Callable[[int], object] | None = None,
                 wheels_until_ns: int = 2**62, demanded_mps2: float | None = None,
                 namespace: str = '') -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('fake_controller', context=self.context,
                                      namespace=namespace or None)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.setpoint_type = message_type('wmds_msgs/msg/HexapodSetpoint')
        self.wheels_type = message_type('wmds_msgs/msg/WheelCommand')
        self.setpoint = setpoint if setpoint is not None else self.neutral
        self.wheels_until_ns = wheels_until_ns
        self.demanded_mps2 = demanded_mps2
        self.nan_torque_at: set[int] = set()
        self.odom_x: list[float] = []
        self.answering = False
        self.unanswered: list[int] = []
        self.imu: list[tuple[int, bytes, float]] = []
        self.stamps: dict[str, list[int]] = {}
        self.hexapod_heave: list[float] = []
        self.diagnostics: DiagnosticArray | None = None
        self.run_info = None
        self.setpoints = self.node.create_publisher(self.setpoint_type, 'hexapod/setpoint',
                                                    qos_profile('command'))
        self.wheels = self.node.create_publisher(self.wheels_type, 'wheels/command',
                                                 qos_profile('command'))
        self.accel_type = message_type('geometry_msgs/msg/AccelStamped')
        self.demanded = self.node.create_publisher(
            self.accel_type, 'motion/demanded_acceleration', qos_profile('command'))
        self._subscriptions_kept = [
            subscribe(self.node, 'imu/subject', self._on_imu),
            subscribe(self.node, 'odom', self._on_odom),
            subscribe(self.node, 'hexapod/state', self._on_hexapod),
            subscribe(self.node, 'run_info', self._on_run_info),
            self.node.create_subscription(DiagnosticArray, f'{namespace}/diagnostics',
                                          self._on_diagnostics, qos_profile('status')),
            self.node.create_subscription(message_type('rosgraph_msgs/msg/Clock'),
                                          f'{namespace}/clock',
                                          lambda message: self._record('/clock', message),
                                          qos_profile('clock')),
        ]
        # The bytes on the wire, as the recorder writes them into the bag.
        self.imu_wire: list[bytes] = []
        self._subscriptions_kept.append(subscribe(
            self.node, 'imu/subject', lambda data: self.imu_wire.append(bytes(data)), raw=True))
        for topic in ('imu/base', 'wheels/states'):
            self._subscriptions_kept.append(subscribe(
                self.node, topic, lambda message, topic=topic: self._record(topic, message)))

    def neutral(self, stamp_ns: int):  # noqa: ANN201 - message
        message = self.setpoint_type()
        message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp_ns, 10**9)
        message.header.frame_id = 'hexapod_base_link'
        return message

    def _record(self, topic: str, message) -> None:
        header = message.header if hasattr(message, 'header') else None
        stamp = _stamp_ns(header) if header is not None else (
            message.clock.sec * 10**9 + message.clock.nanosec)
        self.stamps.setdefault(topic, []).append(stamp)

    def _on_imu(self, message) -> None:
        stamp = _stamp_ns(message.header)
        self._record('imu/subject', message)
        self.imu.append((stamp, without_cdr_padding(bytes(serialize_message(message))),
                         message.linear_acceleration.z))
        self.unanswered.append(stamp)
        if self.answering:
            self.answer()

    def answer(self) -> None:
        for stamp in self.unanswered:
            reply = self.setpoint(stamp)
            if reply is not None:
                self.setpoints.publish(reply)
        self.unanswered.clear()

    def _on_odom(self, message) -> None:
        self._record('odom', message)
        self.odom_x.append(message.pose.pose.position.x)
        stamp = _stamp_ns(message.header)
        if self.demanded_mps2 is not None:
            accel = self.accel_type()
            accel.header.stamp = message.header.stamp
            accel.header.frame_id = 'base_link'
            accel.accel.linear.x = self.demanded_mps2
            self.demanded.publish(accel)
        elif stamp < self.wheels_until_ns:
            command = self.wheels_type()
            command.header.stamp = message.header.stamp
            command.header.frame_id = 'base_link'
            if stamp in self.nan_torque_at:
                command.drive_torque_nm[1] = math.nan
            self.wheels.publish(command)

    def _on_hexapod(self, message) -> None:
        self._record('hexapod/state', message)
        self.hexapod_heave.append(message.pose.position.z)

    def _on_run_info(self, message) -> None:
        self.run_info = message

    def _on_diagnostics(self, message: DiagnosticArray) -> None:
        if any(status.hardware_id == 'plant' for status in message.status):
            self.diagnostics = message

    def spin_until(self, condition: Callable[[], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.01)
        return True

    def spin_for(self, duration_s: float) -> None:
        self.spin_until(lambda: False, duration_s)

    def diagnostic_values(self, name_part: str) -> dict[str, str]:
        assert self.diagnostics is not None, 'no /diagnostics from the plant'
        for status in self.diagnostics.status:
            if name_part in status.name:
                return {item.key: item.value for item in status.values}
        msg = f'no diagnostic status named like {name_part!r}'
        raise AssertionError(msg)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


class PlantRun:
    """One plant process for ``run.duration_s`` with its fake controller, in a namespace."""

    def __init__(self, run_dir: Path, *, namespace: str = '', stall_first: bool = False,
                 controller: FakeController | None = None, **overrides) -> None:
        self.dir = run_dir
        self.stall_first = stall_first
        self.controller = controller or FakeController(namespace=namespace)
        self.process = start_plant(write_params(run_dir, **overrides), namespace)
        self.code: int | None = None
        self.output = ''

    def spin_once(self) -> bool:
        """Advance the run; False once it is over."""
        controller = self.controller
        controller.executor.spin_once(timeout_sec=0.005)
        if self.stall_first and not controller.answering:
            # Only the latency lets the plant run ahead of its commands: 5 steps of neutral
            # default set-point after t_0, then it waits for the set-point stamped 0.
            if len(controller.imu) >= 6 and not hasattr(self, 'stall_seen_at'):
                self.stall_seen_at = time.monotonic()
            if hasattr(self, 'stall_seen_at') and time.monotonic() > self.stall_seen_at + 0.5:
                controller.stalled_at = [stamp for stamp, _, _ in controller.imu]
                controller.answering = True
                controller.answer()
        elif not controller.answering:
            controller.answering = True
            controller.answer()
        return self.process.poll() is None

    def finish(self) -> None:
        self.controller.spin_for(0.1)
        self.output = stop(self.process)
        self.code = self.process.returncode
        self.controller.close()


def run_all(runs: list[PlantRun], timeout_s: float = 90.0) -> None:
    deadline = time.monotonic() + timeout_s
    try:
        pending = list(runs)
        while pending and time.monotonic() < deadline:
            pending = [run for run in pending if run.spin_once()]
    finally:
        for run in runs:
            run.finish()


@pytest.fixture(scope='module')
def reference_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, PlantRun]:
    """Side by side: two runs of seed 7 (the first stalls for 0.5 s at the start), one of 8."""
    runs = {name: PlantRun(tmp_path_factory.mktemp(name), namespace=f'/{name}',
                           stall_first=(name == 'first'),
                           **{'run.duration_s': 0.2, 'run.seed': seed})
            for name, seed in (('first', 7), ('second', 7), ('other_seed', 8))}
    run_all(list(runs.values()))
    return runs


def test_without_commands_the_plant_runs_only_as_far_as_the_latency_allows_then_runs_on(
        reference_runs: dict) -> None:
    first = reference_runs['first']
    controller = first.controller
    assert first.code == 0, first.output
    # t_0 at start, then the steps from t_0..t_4 on the neutral default (5 ms command latency).
    assert controller.stalled_at == [k * MS for k in range(6)]
    # Then 200 steps to run.duration_s = 0.2 s: every step, stamps exact multiples of 1 ms.
    for topic in ('imu/subject', 'imu/base', 'hexapod/state'):
        assert controller.stamps[topic] == [k * MS for k in range(201)], topic
    for topic in ('odom', 'wheels/states', '/clock'):
        assert controller.stamps[topic] == [k * 10 * MS for k in range(21)], topic
    assert controller.run_info is not None
    assert controller.run_info.seed == 7
    assert controller.run_info.run_name == 'plant_node_test'


def test_on_a_flat_road_at_rest_the_subject_feels_gravity(reference_runs: dict) -> None:
    forces = [force for _, _, force in reference_runs['first'].controller.imu]
    mean = sum(forces) / len(forces)
    # Static equilibrium: 9.81 m/s² plus the seeded turn-on bias (σ 1e-3 m/s²) and white noise
    # (σ 6.3e-3 m/s² per sample, 4.5e-4 over 201 samples): 1e-2 is > 5σ of both together.
    assert mean == pytest.approx(GRAVITY_MPS2, abs=1e-2)
    assert all(abs(force - GRAVITY_MPS2) < 0.05 for force in forces)  # 8σ of the noise
    assert reference_runs['first'].controller.hexapod_heave[-1] == 0.0


def test_two_runs_with_one_seed_publish_bit_identical_imu_payloads(reference_runs: dict) -> None:
    first = [payload for _, payload, _ in reference_runs['first'].controller.imu]
    second = [payload for _, payload, _ in reference_runs['second'].controller.imu]
    other = [payload for _, payload, _ in reference_runs['other_seed'].controller.imu]
    assert len(first) == len(second) == 201
    # The first run stalled 0.5 s at the start, the second did not: scheduling does not matter.
    assert first == second
    # On the wire (what the recorder stores) the payloads are identical byte for byte, padding
    # included (the DDS serialiser zeroes it).
    assert reference_runs['first'].controller.imu_wire == (
        reference_runs['second'].controller.imu_wire)
    assert len(reference_runs['first'].controller.imu_wire) == 201
    # The comparison can fail: another seed draws other IMU noise.
    assert len(other) == 201
    assert sum(a != b for a, b in zip(first, other, strict=True)) > 190


def test_duration_ends_the_node_with_exit_0_and_a_counts_file(reference_runs: dict) -> None:
    first = reference_runs['first']
    assert first.code == 0, first.output
    assert 'run complete at 0.200 s simulated time' in first.output
    counts = json.loads((first.dir / 'published' / 'plant.json').read_text())
    assert counts == {'/first/imu/subject': 201, '/first/imu/base': 201,
                      '/first/hexapod/state': 201, '/first/wheels/states': 21,
                      '/first/odom': 21, '/first/clock': 21, '/first/run_info': 1}


def _garbage(stamp_ns: int, controller: FakeController):  # noqa: ANN202 - message
    message = controller.neutral(stamp_ns)
    if stamp_ns == 10 * MS:
        message.pose.position.z = math.nan
    elif stamp_ns == 20 * MS:
        message.pose.position.z = 10.0          # 10 m heave: rejected by the plant's checks
    elif stamp_ns == 30 * MS:
        message.header.frame_id = 'base_link'
    elif stamp_ns == 40 * MS:
        message.pose.orientation.w = 0.0        # zero quaternion: not a rotation
    return message


def test_garbage_setpoints_are_rejected_counted_and_never_integrated(tmp_path: Path) -> None:
    controller = FakeController()
    controller.setpoint = lambda stamp: _garbage(stamp, controller)
    controller.nan_torque_at = {20 * MS}
    controller.answering = True
    process = start_plant(write_params(tmp_path))
    try:
        assert controller.spin_until(lambda: len(controller.imu) >= 60, 30.0), stop(process)
        # A stamp that goes backwards.
        controller.setpoints.publish(controller.neutral(5 * MS))
        controller.answering = False
        controller.spin_for(1.5)   # let the 1 Hz diagnostics report the state after it
        values = controller.diagnostic_values('input hexapod/setpoint')
        wheels = controller.diagnostic_values('input wheels/command')
    finally:
        stop(process)
        controller.close()
    assert values['rejected: not finite'] == '1'
    assert values['rejected: wrong frame'] == '1'
    assert values['rejected: stamp went backwards'] == '1'
    assert values['rejected by plant checks'] == '2'
    assert 'expected a unit quaternion, got norm 0.0' in values['last plant-check rejection']
    # The four garbage samples with usable stamps were replaced by the last good one, so the
    # lockstep never waited for them.
    assert values['rejected samples replaced by the last accepted one'] == '4'
    assert values['steps with the last command held (lockstep timeout)'] == '0'
    # A NaN drive torque is screened the same way.
    assert wheels['rejected: not finite'] == '1'
    assert wheels['rejected samples replaced by the last accepted one'] == '1'
    assert 'drive_torque_nm = nan' in wheels['last rejection']
    assert all(math.isfinite(heave) for heave in controller.hexapod_heave)
    assert max(abs(heave) for heave in controller.hexapod_heave) == 0.0
    assert all(math.isfinite(force) for _, _, force in controller.imu)


def test_a_silent_controller_makes_the_plant_time_out_hold_the_last_command_and_go_on(
        tmp_path: Path) -> None:
    def lifted(stamp_ns: int):  # noqa: ANN202 - message
        if stamp_ns > 20 * MS:
            return None            # the controller falls silent after 20 ms
        message = controller.neutral(stamp_ns)
        message.pose.position.z = 0.001
        return message

    controller = FakeController(setpoint=lifted, wheels_until_ns=30 * MS)
    controller.answering = True
    process = start_plant(write_params(tmp_path, **{'plant.lockstep_timeout_s': 0.03}))
    try:
        assert controller.spin_until(lambda: len(controller.imu) >= 80, 30.0), stop(process)
        controller.spin_for(1.2)
        lockstep = controller.diagnostic_values('lockstep')
        setpoint = controller.diagnostic_values('input hexapod/setpoint')
    finally:
        stop(process)
        controller.close()
    # Set-points up to 20 ms serve the steps up to 25 ms; every later step is a timeout.
    # The steps from t_26 to t_78 (53) gave the 80 stamps seen so far.
    assert int(lockstep['lockstep timeouts']) >= 53
    assert int(lockstep['lockstep timeouts hexapod/setpoint']) >= 53
    assert int(setpoint['steps with the last command held (lockstep timeout)']) >= 53
    # The plant kept stepping with the held 1 mm heave (a neutral default would pull it back to
    # 0): 20 ms dead time, then the linear actuator response (1 mm: 116 mm/s, below the 150 mm/s
    # limit; slowest time constant 1/V_Pos = 8.6 ms), 59 ms later within 1 % of 1 mm.
    assert controller.stamps['imu/subject'][:80] == [k * MS for k in range(80)]
    assert controller.hexapod_heave[79] == pytest.approx(0.001, rel=1e-2)


def test_ideal_tracking_follows_the_demanded_acceleration_after_its_latency(
        tmp_path: Path) -> None:
    run = PlantRun(tmp_path, controller=FakeController(demanded_mps2=1.0),
                   **{'run.duration_s': 0.2, 'plant.platform.ideal_tracking': True,
                      'vehicle.mass_htp_kg': 200.0})
    run_all([run])
    controller = run.controller
    assert run.code == 0, run.output
    # The demand stamped 0 acts from t = 10 ms (one motion-control period of latency); ideal
    # tracking integrates it exactly: x(0.2 s) = a (0.19 s)² / 2.
    assert controller.stamps['odom'] == [k * 10 * MS for k in range(21)]
    assert controller.odom_x[-1] == pytest.approx(0.5 * 1.0 * 0.19**2, rel=1e-9)
    assert controller.odom_x[1] == 0.0
    # A vehicle.* parameter overrides the named parameter set (morpheus: 189.4 kg); without a
    # config.yaml in the run directory run_info carries the node's own resolved sections.
    resolved = yaml.safe_load(controller.run_info.config_yaml)
    assert resolved['vehicle']['mass_htp_kg'] == 200.0
    assert resolved['vehicle']['mass_hbp_kg'] == 1009.6
    assert resolved['plant']['platform']['ideal_tracking'] is True


def test_realtime_mode_steps_with_wall_time_without_waiting_for_commands(tmp_path: Path) -> None:
    controller = FakeController(setpoint=lambda stamp: None, wheels_until_ns=0)
    process = start_plant(write_params(tmp_path, **{'run.time_mode': 'realtime',
                                                    'run.duration_s': 0.5}))
    try:
        assert controller.spin_until(lambda: len(controller.imu) >= 1, 30.0), stop(process)
        started = time.monotonic()
        controller.spin_until(lambda: process.poll() is not None, 30.0)
        elapsed = time.monotonic() - started
        controller.spin_for(0.2)
        output = stop(process)
    finally:
        controller.close()
    assert process.returncode == 0, output
    assert controller.stamps['imu/subject'] == [k * MS for k in range(501)]
    # Paced by the steady clock: 0.5 s of simulated time cannot take less wall time (the 20 ms
    # margin covers the first sample arriving late at the test process).
    assert elapsed >= 0.48


def declare_endpoints(run_dir: Path, node) -> None:
    """The ready marker a launched node writes, for a node of the test process."""
    write_ready_marker(run_dir, node.get_name(),
                       subscriptions=[item.topic_name for item in node.subscriptions],
                       publishers=[item.topic_name for item in node.publishers])


def test_the_plant_starts_only_once_every_declared_reader_is_matched(tmp_path: Path) -> None:
    """A reader that discovery matches late must still get the run from t_0.

    The late reader declares its subscription in a ready marker and subscribes 2 s later, as a
    node does whose endpoints a loaded machine discovers late. 0.5 s of samples are more than
    the 200 of the transient-local history, so a plant that started without it would have cost
    it the first 300 samples.
    """
    run_dir = tmp_path / 'run'
    controller = FakeController(namespace='/late')
    declare_endpoints(run_dir, controller.node)
    write_ready_marker(run_dir, 'late_reader', subscriptions=['/late/imu/subject'], publishers=[])
    controller.answering = True
    process = start_plant(write_params(run_dir, **{'run.duration_s': 0.5}), '/late')
    late_stamps: list[int] = []
    try:
        controller.spin_for(2.0)
        early = list(controller.stamps.get('imu/subject', []))
        late = rclpy.create_node('late_reader', namespace='/late', context=controller.context)
        subscribe(late, 'imu/subject', lambda message: late_stamps.append(
            _stamp_ns(message.header)))
        controller.executor.add_node(late)
        assert controller.spin_until(lambda: process.poll() is not None, 60.0), stop(process)
        controller.spin_for(0.2)
        output = stop(process)
    finally:
        controller.close()
    assert process.returncode == 0, output
    assert early == [], 'the plant started before the declared reader was matched'
    assert late_stamps == [k * MS for k in range(501)]
    assert controller.stamps['imu/subject'] == [k * MS for k in range(501)]


def test_a_declared_reader_that_never_comes_delays_the_start_by_the_timeout_and_is_named(
        tmp_path: Path) -> None:
    run_dir = tmp_path / 'run'
    controller = FakeController(namespace='/absent')
    declare_endpoints(run_dir, controller.node)
    write_ready_marker(run_dir, 'absent_reader', subscriptions=['/absent/imu/subject'],
                       publishers=[])
    (run_dir / 'ready' / 'broken').write_text('not json', encoding='utf-8')
    controller.answering = True
    process = start_plant(write_params(run_dir, **{'run.duration_s': 0.05,
                                                   'plant.start_timeout_s': 1.0}), '/absent')
    try:
        assert controller.spin_until(lambda: process.poll() is not None, 60.0), stop(process)
        output = stop(process)
    finally:
        controller.close()
    assert process.returncode == 0, output
    assert 'ready markers not readable, their endpoints not waited for: broken' in output
    # The fake controller reads imu/subject twice (messages and raw bytes), the marker adds one.
    assert 'endpoints still unmatched: /absent/imu/subject 2 of 3 readers' in output
    assert controller.stamps['imu/subject'] == [k * MS for k in range(51)]


def test_an_invalid_configuration_exits_with_status_2_naming_the_key(tmp_path: Path) -> None:
    process = start_plant(write_params(tmp_path, **{'plant.command_latency_s': 0.03}))
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 2
    assert ('ERROR: plant: invalid configuration: plant.plant: command_latency_s: the hexapod '
            'dead time (0.02 s) includes the transport latency') in output
