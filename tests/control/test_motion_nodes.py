"""The motion_cueing and motion_control nodes: lockstep outputs equal to the cores, robust inputs.

Both nodes run as real processes. The test plays the plant: it publishes ``odom`` on the 10 ms
grid (the platform moving exactly as the cueing's own ideal platform model moves, so the measured
state fed back equals the model state) and records what the nodes publish.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.slow]
rclpy = pytest.importorskip('rclpy')

from geometry_msgs.msg import AccelStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from wmds_bringup.launcher import NodeSpec, node_parameters  # noqa: E402
from wmds_control.core.motion_control import (  # noqa: E402
    MotionControl,
    MotionControlConfig,
    SingularStates,
    geometry_for_plant,
)
from wmds_control.core.motion_cueing import (  # noqa: E402
    MotionCueing,
    MotionCueingConfig,
    VehicleSample,
    motion_cueing,
)
from wmds_control.core.scenario import (  # noqa: E402
    ScenarioConfig,
    demand_at,
    make_scenario,
    save_scenario_csv,
    urban_scenario,
)
from wmds_control.nodes.motion_cueing import platform_state  # noqa: E402
from wmds_sim.core.params import load_vehicle_parameters  # noqa: E402
from wmds_sim.core.plant import PlantConfig  # noqa: E402
from wmds_sim.core.platform import wheel_positions  # noqa: E402
from wmds_sim.core.schema import to_mapping  # noqa: E402
from wmds_sim.ros_adapter.contract import qos_profile  # noqa: E402
from wmds_sim.ros_adapter.publishers import subscribe  # noqa: E402

from support.processes import running  # noqa: E402

PERIOD_NS = 10_000_000
STEPS = 500
SEED = 11
OUTPUTS = ('motion/demanded_acceleration', 'motion/tilt', 'motion/reference_specific_force',
           'wheels/command')
#: Step whose odometry is replaced by a NaN sample: the nodes hold the previous odometry. In the
#: turn, where position, velocity and yaw all change, so that holding is visible in the output.
HELD_STEP = 420
#: The test never has more than this many odometry samples ahead of the last wheel command, far
#: below the queue depths of the contract (1000): nothing can be dropped.
WINDOW = 20


# ------------------------------------------------------------------------------------------------
# Configuration and inputs
# ------------------------------------------------------------------------------------------------


def turning_excerpt(path: Path) -> Path:
    """6 s of the urban course: braking for its first intersection, then entering the turn."""
    course = urban_scenario(ScenarioConfig(duration_s=300.0), seed=5)
    start = int(np.argmax(np.abs(course.yaw_rate_radps) > 0.05)) - 350
    window = slice(start, start + 600)
    excerpt = course._replace(**{name: getattr(course, name)[window] for name in (
        'speed_mps', 'accel_x_mps2', 'accel_y_mps2', 'yaw_rate_radps', 'yaw_accel_radps2')},
        time_s=np.arange(600) / 100.0)
    save_scenario_csv(excerpt, path)
    return path


def configs(tmp_path: Path) -> dict[str, Any]:
    return {
        'scenario': ScenarioConfig(kind='csv', duration_s=6.0,
                                   csv_path=str(turning_excerpt(tmp_path / 'turn.csv'))),
        # Scaling 1 and a small area make the washout and the boundary guard work in 5 s.
        'motion_cueing': MotionCueingConfig(scaling=1.0, area_radius_m=3.0),
        'motion_control': MotionControlConfig(),
        'vehicle': load_vehicle_parameters('morpheus'),
    }


def write_params(tmp_path: Path, name: str, sections: tuple[str, ...],
                 sections_config: dict[str, Any], run_dir: Path,
                 parameters: dict[str, Any] | None = None) -> Path:
    """The parameter file the launcher writes (same flattening, same common ``run.*``)."""
    resolved = {section: to_mapping(sections_config[section]) for section in sections}
    spec = NodeSpec(name=name, package='wmds_control', executable=name, sections=sections,
                    parameters=parameters or {})
    common = {'run.name': 'motion_nodes_test', 'run.seed': SEED, 'run.directory': str(run_dir)}
    path = tmp_path / f'{name}.yaml'
    path.write_text(yaml.safe_dump({f'/{name}': {'ros__parameters': node_parameters(
        spec, resolved, common)}}))
    return path


def node_command(name: str, params: Path) -> list[str]:
    return [sys.executable, '-m', f'wmds_control.nodes.{name}', '--ros-args', '--params-file',
            str(params)]


def odom_message(stamp_ns: int, x: float, y: float, yaw: float, vx: float, vy: float,
                 yaw_rate: float, *, frame_id: str = 'odom') -> Odometry:
    message = Odometry()
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    message.header.frame_id = frame_id
    message.child_frame_id = 'base_link'
    message.pose.pose.position.x, message.pose.pose.position.y = x, y
    message.pose.pose.orientation.z = math.sin(0.5 * yaw)
    message.pose.pose.orientation.w = math.cos(0.5 * yaw)
    message.twist.twist.linear.x, message.twist.twist.linear.y = vx, vy
    message.twist.twist.angular.z = yaw_rate
    return message


def wheels(config: dict[str, Any]) -> Any:
    """The wheel contact points the cueing node's direction-rate limit bounds."""
    return wheel_positions(config['vehicle'].wheel_distance_m)


def ideal_platform(config: dict[str, Any]) -> Any:
    """The cueing's own platform model over the stream: what a perfect platform would do."""
    scenario = make_scenario(config['scenario'], seed=SEED)
    demand = [getattr(scenario, name)[:STEPS] for name in (
        'accel_x_mps2', 'accel_y_mps2', 'yaw_rate_radps', 'yaw_accel_radps2')]
    return motion_cueing(config['motion_cueing'], *demand, PERIOD_NS / 1e9,
                         wheel_positions_m=wheels(config))


def odom_stream(record: Any) -> tuple[list[Odometry], dict[int, Odometry]]:
    """Odometry of the ideal platform with garbage mixed in; and the sample used per step."""
    good = {k: odom_message(k * PERIOD_NS, record.position_x_m[k], record.position_y_m[k],
                            record.yaw_rad[k], record.velocity_x_mps[k], record.velocity_y_mps[k],
                            record.yaw_rate_radps[k]) for k in range(STEPS)}
    stream: list[Odometry] = []
    for k in range(STEPS):
        if k == HELD_STEP:
            broken = odom_message(k * PERIOD_NS, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0)
            stream.append(broken)                       # not finite: the step is held
            continue
        stream.append(good[k])
        extra = {
            100: lambda k=k: _with(good[k], twist_x=math.inf),            # not finite
            120: lambda k=k: _with(good[k], position_x=5000.0),           # out of range
            150: lambda k=k: good[k - 3],                                 # stamp backwards
            180: lambda k=k: _with(good[k], frame_id='map'),              # wrong frame
            200: lambda k=k: _with(good[k], quaternion=(0.0, 0.0, 0.0, 0.0)),  # out of range
            210: lambda k=k: _with(good[k], stamp_ns=k * PERIOD_NS + 5_000_000),  # off the grid
            220: lambda k=k: good[k],                                     # repeated stamp
        }.get(k)
        if extra is not None:
            stream.append(extra())
    used = {k: good[HELD_STEP - 1 if k == HELD_STEP else k] for k in range(STEPS)}
    return stream, used


def _with(message: Odometry, *, twist_x: float | None = None, position_x: float | None = None,
          frame_id: str | None = None, quaternion: tuple[float, ...] | None = None,
          stamp_ns: int | None = None) -> Odometry:
    """A deep copy of ``message`` with one thing broken."""
    copy = deserialize_message(serialize_message(message), Odometry)
    if twist_x is not None:
        copy.twist.twist.linear.x = twist_x
    if position_x is not None:
        copy.pose.pose.position.x = position_x
    if frame_id is not None:
        copy.header.frame_id = frame_id
    if quaternion is not None:
        q = copy.pose.pose.orientation
        q.x, q.y, q.z, q.w = quaternion
    if stamp_ns is not None:
        copy.header.stamp.sec, copy.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    return copy


# ------------------------------------------------------------------------------------------------
# The test's own ROS node: publishes the inputs, records the outputs
# ------------------------------------------------------------------------------------------------


def _payload(topic: str, message: Any) -> tuple[float, ...]:
    if topic == 'motion/demanded_acceleration':
        a = message.accel
        return (a.linear.x, a.linear.y, a.linear.z, a.angular.x, a.angular.y, a.angular.z)
    if topic == 'motion/tilt':
        return (message.roll_rad, message.pitch_rad, message.roll_rate_radps,
                message.pitch_rate_radps)
    if topic == 'motion/reference_specific_force':
        return (message.vector.x, message.vector.y, message.vector.z)
    return (*message.steering_angle_rad, *message.steering_rate_radps, *message.drive_torque_nm,
            *message.force_x_n, *message.force_y_n, *(float(m) for m in message.distribution_mode))


class Plant:
    """Stands in for the plant (odometry) and listens to everything the nodes publish."""

    def __init__(self) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('motion_nodes_test', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.odom = self.node.create_publisher(Odometry, 'odom', qos_profile('sensor'))
        self.demand = self.node.create_publisher(AccelStamped, 'motion/demanded_acceleration',
                                                 qos_profile('command'))
        self.received: dict[str, list[tuple[int, str, tuple[float, ...]]]] = {
            topic: [] for topic in OUTPUTS}
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.deaf: set[str] = set()  # topics the test itself publishes to now
        self._keep = [subscribe(self.node, topic, lambda message, topic=topic: self._on(
            topic, message), depth=5000) for topic in OUTPUTS]
        self._keep.append(subscribe(self.node, '/diagnostics', self._on_diagnostics))

    def _on(self, topic: str, message: Any) -> None:
        if topic in self.deaf:
            return
        stamp = message.header.stamp.sec * 10**9 + message.header.stamp.nanosec
        self.received[topic].append((stamp, message.header.frame_id, _payload(topic, message)))

    def _on_diagnostics(self, message: Any) -> None:
        for status in message.status:
            self.diagnostics[status.name] = {value.key: value.value for value in status.values}

    def spin_until(self, condition: Any, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.005)
        return True

    def wait_for_graph(self, odom_subscribers: int, demand_subscribers: int,
                       matched: dict[tuple[str, str], int],
                       processes: tuple[subprocess.Popen, ...]) -> None:
        """Wait until every link of the test graph is matched, as the writers see it.

        ``matched`` maps (node, topic) to the number of subscriptions the node's publisher of
        ``topic`` must have matched (reported in its ``outputs`` diagnostics): a lockstep run
        must not lose its first samples to endpoint discovery still under way.
        """
        def connected() -> bool:
            for process in processes:
                if process.poll() is not None:
                    output = process.stdout.read() if process.stdout else ''
                    pytest.fail(f'{process.args!r} exited with {process.returncode}: {output}')
            return (self.odom.get_subscription_count() == odom_subscribers
                    and self.demand.get_subscription_count() >= demand_subscribers
                    and all(self.status(node, 'outputs').get(f'{topic} subscribers') == str(count)
                            for (node, topic), count in matched.items()))

        assert self.spin_until(connected, 30.0), f'nodes never connected: {self.diagnostics}'

    def feed(self, stream: list[Any], publisher: Any, progress_topic: str, *,
             stamp_of: Any = None) -> None:
        """Publish with flow control: at most WINDOW grid samples ahead of the last output.

        ``stamp_of`` maps a stamp to its step index (default: stamp / 10 ms).
        """
        for message in stream:
            stamp = message.header.stamp.sec * 10**9 + message.header.stamp.nanosec
            step = stamp // PERIOD_NS if stamp_of is None else stamp_of(stamp)
            assert self.spin_until(lambda step=step: len(self.received[progress_topic])
                                   >= step - WINDOW, 20.0), (
                f'no output for step {step - WINDOW}: received '
                f'{ {topic: len(items) for topic, items in self.received.items()} }')
            publisher.publish(message)

    def status(self, node: str, source: str) -> dict[str, str]:
        return self.diagnostics.get(f'/{node}: {source}', {})

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def run_chain(tmp_path: Path, run_name: str) -> dict[str, Any]:
    """Start both nodes, play the odometry stream, return every output and the diagnostics."""
    config = configs(tmp_path)
    run_dir = tmp_path / run_name
    record = ideal_platform(config)
    stream, used = odom_stream(record)
    cueing_params = write_params(tmp_path, 'motion_cueing',
                                 ('vehicle', 'scenario', 'motion_cueing'),
                                 config, run_dir)
    control_params = write_params(tmp_path, 'motion_control', ('vehicle', 'motion_control'),
                                  config, run_dir)
    plant = Plant()
    try:
        # Both start at once; the graph check below waits for them (and fails if one dies).
        with running(node_command('motion_cueing', cueing_params)) as cueing, \
                running(node_command('motion_control', control_params)) as control:
            # The test listens to everything; motion_control also to the demand.
            plant.wait_for_graph(2, 1, {
                ('motion_cueing', 'motion/demanded_acceleration'): 2,
                ('motion_cueing', 'motion/tilt'): 1,
                ('motion_cueing', 'motion/reference_specific_force'): 1,
                ('motion_control', 'wheels/command'): 1}, (cueing, control))
            plant.feed(stream, plant.odom, 'wheels/command')
            assert plant.spin_until(lambda: all(
                len(plant.received[topic]) >= STEPS for topic in OUTPUTS), 20.0)
            # Garbage demands straight into motion_control (after the stream: deterministic).
            # The test hears them too: from now on the demand record is the cueing's only.
            plant.deaf.add('motion/demanded_acceleration')
            last = (STEPS - 1) * PERIOD_NS
            for stamp, values, frame in ((last + PERIOD_NS, (math.nan, 0.0, 0.0), 'base_link'),
                                         (last + PERIOD_NS, (100.0, 0.0, 0.0), 'base_link'),
                                         (last + PERIOD_NS, (0.1, 0.0, 0.0), 'odom'),
                                         (0, (0.1, 0.0, 0.0), 'base_link')):
                message = AccelStamped()
                message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp, 10**9)
                message.header.frame_id = frame
                message.accel.linear.x, message.accel.linear.y, message.accel.angular.z = values
                plant.demand.publish(message)
            # Diagnostics come at 1 Hz: wait for a report with every rejection in it.
            assert plant.spin_until(lambda: plant.status(
                'motion_control', 'demand input').get('rejected') == '4' and plant.status(
                'motion_cueing', 'lockstep').get('steps') == str(STEPS), 10.0), plant.diagnostics
            plant.spin_until(lambda: False, 0.3)  # anything published late would show up here
    finally:
        plant.close()
    published = {name: json.loads((run_dir / 'published' / f'{name}.json').read_text())
                 for name in ('motion_cueing', 'motion_control')}
    return {'received': plant.received, 'diagnostics': plant.diagnostics, 'config': config,
            'record': record, 'used': used, 'published': published}


@pytest.fixture(scope='module')
def runs(tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, Any]]:
    folder = tmp_path_factory.mktemp('motion_nodes')
    return [run_chain(folder, 'first'), run_chain(folder, 'second')]


# ------------------------------------------------------------------------------------------------
# Offline references: the cores stepped with the same inputs
# ------------------------------------------------------------------------------------------------


def offline_cueing(run: dict[str, Any]) -> list[tuple[tuple[float, ...], ...]]:
    config = run['config']
    scenario = make_scenario(config['scenario'], seed=SEED)
    cueing = MotionCueing(config['motion_cueing'], wheel_positions_m=wheels(config))
    rows = []
    for k in range(STEPS):
        demand = VehicleSample(*demand_at(scenario, k * PERIOD_NS / 1e9))
        cue = cueing.step(demand, PERIOD_NS / 1e9, platform=platform_state(run['used'][k]))
        rows.append(((cue.accel_x_mps2, cue.accel_y_mps2, 0.0, 0.0, 0.0, cue.yaw_accel_radps2),
                     (cue.roll_rad, cue.pitch_rad, cue.roll_rate_radps, cue.pitch_rate_radps),
                     (cue.cue_force_x_mps2, cue.cue_force_y_mps2, 0.0)))
    return rows


def offline_control(vehicle: Any, config: MotionControlConfig,
                    demands: list[tuple[float, ...]],
                    velocities: list[tuple[float, float, float]]) -> list[tuple[float, ...]]:
    # The node takes radius and cornering stiffness from its plant.* parameters (defaults here).
    control = MotionControl(geometry_for_plant(PlantConfig(), vehicle), config)
    rows = []
    for (ax, ay, _, _, _, yaw_acc), velocity in zip(demands, velocities, strict=True):
        c = control.step(ax, ay, yaw_acc, PERIOD_NS / 1e9, velocity=velocity)
        rows.append((*c.steering_angle_rad, *c.steering_rate_radps, *c.drive_torque_nm,
                     *c.force_x_n, *c.force_y_n, *(float(m) for m in c.distribution_mode)))
    return [tuple(float(value) for value in row) for row in rows]


def twist(message: Odometry) -> tuple[float, float, float]:
    t = message.twist.twist
    return (t.linear.x, t.linear.y, t.angular.z)


# ------------------------------------------------------------------------------------------------
# Tests
# ------------------------------------------------------------------------------------------------


def test_every_odometry_stamp_gives_exactly_one_output_per_topic_with_that_stamp(
        runs: list[dict[str, Any]]) -> None:
    expected = [k * PERIOD_NS for k in range(STEPS)]
    frames = {'motion/demanded_acceleration': 'base_link', 'motion/tilt': 'base_link',
              'motion/reference_specific_force': 'subject_link', 'wheels/command': 'base_link'}
    for run in runs:
        for topic in OUTPUTS:
            assert [stamp for stamp, _, _ in run['received'][topic]] == expected, topic
            assert {frame for _, frame, _ in run['received'][topic]} == {frames[topic]}
        # What the nodes counted as published is what arrived: nothing was dropped or doubled.
        assert run['published']['motion_cueing'] == {f'/{topic}': STEPS for topic in OUTPUTS[:3]}
        assert run['published']['motion_control'] == {'/wheels/command': STEPS}


def test_the_cueing_node_publishes_what_the_core_computes_from_the_same_odometry(
        runs: list[dict[str, Any]]) -> None:
    run = runs[0]
    reference = offline_cueing(run)
    for index, topic in enumerate(OUTPUTS[:3]):
        # Same floats through the same code: equal to the last bit.
        assert [payload for _, _, payload in run['received'][topic]] == [
            row[index] for row in reference], topic


def test_fed_its_own_ideal_platform_the_cueing_node_reproduces_the_offline_record(
        runs: list[dict[str, Any]]) -> None:
    run = runs[0]
    record = run['record']
    accel = np.array([payload for _, _, payload in run['received'][
        'motion/demanded_acceleration']])
    tilt = np.array([payload for _, _, payload in run['received']['motion/tilt']])
    # The odometry is the model's own state: the closed loop equals the open-loop record up to
    # the rounding of the quaternion and of the platform/floor velocity rotations (~1e-16
    # relative), amplified by nothing (the washout gains are < 1). At the held step the
    # odometry is 10 ms old: the washout/guard see a state 10 ms stale.
    keep = np.arange(STEPS) != HELD_STEP
    np.testing.assert_allclose(accel[keep, 0], record.accel_x_mps2[keep], rtol=0, atol=1e-12)
    np.testing.assert_allclose(accel[keep, 1], record.accel_y_mps2[keep], rtol=0, atol=1e-12)
    # ... and the held step differs (the stale state is really used: the platform moves).
    assert accel[HELD_STEP, 0] != record.accel_x_mps2[HELD_STEP]
    np.testing.assert_allclose(accel[:, 5], record.yaw_accel_radps2, rtol=0, atol=0)
    np.testing.assert_array_equal(tilt[:, 0], record.roll_rad)   # tilt ignores the odometry
    np.testing.assert_array_equal(tilt[:, 1], record.pitch_rad)
    # The stream is not trivial: braking, the turn's lateral demand, yaw and the guard all act.
    assert np.min(record.ref_force_x_mps2) < -1.0
    assert np.max(np.abs(record.ref_force_y_mps2)) > 1.0
    assert np.max(np.abs(record.yaw_rate_radps)) > 0.2
    assert np.any(record.guard_active)


def test_the_control_node_publishes_what_the_core_computes_from_the_same_inputs(
        runs: list[dict[str, Any]]) -> None:
    run = runs[0]
    demands = [payload for _, _, payload in run['received']['motion/demanded_acceleration']]
    velocities = [twist(run['used'][k]) for k in range(STEPS)]
    reference = offline_control(run['config']['vehicle'], run['config']['motion_control'],
                                demands, velocities)
    assert [payload for _, _, payload in run['received']['wheels/command']] == reference


def test_the_control_node_reports_the_singular_wheel_states_of_its_commands(
        runs: list[dict[str, Any]]) -> None:
    """/diagnostics carries the core's SingularStates over exactly the published commands."""
    run = runs[0]
    config = run['config']['motion_control']
    demands = [payload for _, _, payload in run['received']['motion/demanded_acceleration']]
    control = MotionControl(geometry_for_plant(PlantConfig(), run['config']['vehicle']), config)
    counter = SingularStates(config)
    for (ax, ay, _, _, _, yaw_acc), k in zip(demands, range(STEPS), strict=True):
        c = control.step(ax, ay, yaw_acc, PERIOD_NS / 1e9, velocity=twist(run['used'][k]))
        counter.update(c.steering_rate_radps, c.rolling_speed_mps,
                       c.drive_torque_nm / control.geometry.rolling_radius_m, PERIOD_NS / 1e9)
    counts = counter.counts()
    status = run['diagnostics']['/motion_control: singular wheel states']
    assert status['steps'] == str(STEPS)
    assert status['rate limit episodes'] == str(counts['rate_limit_episodes'])
    assert status['rate limited steps'] == str(counts['rate_limited_steps'])
    assert status['reversals under force'] == str(counts['reversals_under_force'])
    # The washout reverses the platform in this stream (scaling 1 in a 3 m circle): something
    # to count.
    assert counts['reversals_under_force'] + counts['rate_limited_steps'] > 0
    assert '/motion_cueing: cueing' in run['diagnostics']
    assert 'direction rate limited steps' in run['diagnostics']['/motion_cueing: cueing']


def test_two_runs_of_one_configuration_publish_bit_identical_outputs(
        runs: list[dict[str, Any]]) -> None:
    first, second = runs
    for topic in OUTPUTS:
        assert first['received'][topic] == second['received'][topic], topic


def test_broken_odometry_is_rejected_counted_and_never_reaches_the_outputs(
        runs: list[dict[str, Any]]) -> None:
    for run in runs:
        for node in ('motion_cueing', 'motion_control'):
            odom = run['diagnostics'][f'/{node}: odom input']
            assert odom['rejected: not finite'] == '2', node        # NaN position, Inf twist
            assert odom['rejected: out of range'] == '2', node      # 5000 m, zero quaternion
            assert odom['rejected: stamp went backwards'] == '1', node
            assert odom['rejected: wrong frame'] == '1', node
            assert odom['rejected'] == '6', node
            assert odom['off grid'] == '1', node
        for node in ('motion_cueing', 'motion_control'):
            odom = run['diagnostics'][f'/{node}: odom input']
            assert odom['late'] == '1', node                        # the repeated stamp
            assert odom['accepted'] == str(STEPS + 1), node         # + off grid + repeated − NaN
        assert run['diagnostics']['/motion_cueing: lockstep']['held'] == '1'
        assert run['diagnostics']['/motion_control: lockstep']['held odom'] == '1'
        for topic in OUTPUTS:
            payloads = np.array([payload for _, _, payload in run['received'][topic]])
            assert np.all(np.isfinite(payloads)), topic


def test_broken_demands_are_rejected_and_counted_by_motion_control(
        runs: list[dict[str, Any]]) -> None:
    demand = runs[0]['diagnostics']['/motion_control: demand input']
    assert demand['rejected: not finite'] == '1'
    assert demand['rejected: out of range'] == '1'       # 100 m/s² > 20 m/s²
    assert demand['rejected: wrong frame'] == '1'
    assert demand['rejected: stamp went backwards'] == '1'
    assert demand['accepted'] == str(STEPS)
    # None of them produced a command.
    assert len(runs[0]['received']['wheels/command']) == STEPS


def test_steering_stays_within_its_rate_limit_through_a_washout_reversal(tmp_path: Path) -> None:
    """The front wheel passes 1 cm/s beside standstill and reverses while the platform yaws."""
    config = configs(tmp_path)
    control_config = config['motion_control']
    front_x = geometry_for_plant(PlantConfig(), config['vehicle']).wheel_positions_m[0, 0]
    count = 200
    dt = PERIOD_NS / 1e9
    t = np.arange(count) * dt
    yaw_rate = np.full(count, 0.05)
    # Platform velocity (base_link): v_x reverses at t = 1 s under a = 0.4 m/s²; v_y is chosen
    # so that the front wheel's lateral velocity v_y + ψ̇·x_front is only 1 cm/s.
    vx, vy = -0.4 + 0.4 * t, 0.01 - yaw_rate * front_x
    demands = [(0.4, 0.0, 0.0, 0.0, 0.0, 0.0)] * count
    odom = [odom_message(k * PERIOD_NS, 0.0, 0.0, 0.0, vx[k], vy[k], yaw_rate[k])
            for k in range(count)]
    accel_stream = []
    for k in range(count):
        message = AccelStamped()
        message.header.stamp.sec, message.header.stamp.nanosec = divmod(k * PERIOD_NS, 10**9)
        message.header.frame_id = 'base_link'
        message.accel.linear.x = demands[k][0]
        accel_stream.append(message)
    params = write_params(tmp_path, 'motion_control', ('vehicle', 'motion_control'), config,
                          tmp_path / 'run')
    plant = Plant()
    try:
        with running(node_command('motion_control', params)) as control:
            plant.wait_for_graph(1, 1, {('motion_control', 'wheels/command'): 1}, (control,))
            for k in range(count):
                assert plant.spin_until(lambda k=k: len(plant.received['wheels/command'])
                                        >= k - WINDOW, 20.0)
                plant.odom.publish(odom[k])
                plant.demand.publish(accel_stream[k])
            assert plant.spin_until(lambda: len(plant.received['wheels/command']) >= count, 20.0)
    finally:
        plant.close()
    received = plant.received['wheels/command']
    assert [stamp for stamp, _, _ in received] == [k * PERIOD_NS for k in range(count)]
    payload = np.array([row for _, _, row in received])
    reference = offline_control(config['vehicle'], control_config, demands,
                                [(vx[k], vy[k], yaw_rate[k]) for k in range(count)])
    assert [tuple(row) for row in payload.tolist()] == reference
    angles, rates = payload[:, 0:3], payload[:, 3:6]
    limit = control_config.steering_rate_limit_radps
    # The case is singular: the front wheel's velocity direction turns by far more than the
    # steering may in one step (it sweeps ~180° within a few steps around t = 1 s).
    front = np.unwrap(np.arctan2(vy + yaw_rate * front_x, vx))
    assert np.max(np.abs(np.diff(front))) > 5.0 * limit * dt
    # Yet every commanded rate is within the limit (1e-12 covers the rounding of change/dt),
    # and the angles move by at most limit·dt per step (no jump, also not through ±π).
    assert np.max(np.abs(rates)) <= limit * (1.0 + 1e-12)
    steps = np.abs((np.diff(angles, axis=0) + math.pi) % (2.0 * math.pi) - math.pi)
    assert np.max(steps) <= limit * dt * (1.0 + 1e-9)
    assert np.all(np.isfinite(payload))


def test_in_realtime_mode_every_sample_is_processed_at_once_on_its_own_stamp(
        tmp_path: Path) -> None:
    """Hardware-in-the-loop: wall-clock stamps with jitter, no grid, nobody waits."""
    config = configs(tmp_path)
    count = 40
    base_ns = time.time_ns() - 10**9  # stamps of a real clock (a second ago: not from the future)
    jitter = np.random.default_rng(2).integers(-2_000_000, 2_000_000, count)
    stamps = [base_ns + k * PERIOD_NS + int(jitter[k]) for k in range(count)]
    odom = [odom_message(stamp, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0) for stamp in stamps]
    overrides = {'run.time_mode': 'realtime'}
    cueing_params = write_params(tmp_path, 'motion_cueing',
                                 ('vehicle', 'scenario', 'motion_cueing'),
                                 config, tmp_path / 'run', overrides)
    control_params = write_params(tmp_path, 'motion_control', ('vehicle', 'motion_control'),
                                  config, tmp_path / 'run', overrides)
    plant = Plant()
    try:
        with running(node_command('motion_cueing', cueing_params)) as cueing, \
                running(node_command('motion_control', control_params)) as control:
            plant.wait_for_graph(2, 1, {
                ('motion_cueing', 'motion/demanded_acceleration'): 2,
                ('motion_control', 'wheels/command'): 1}, (cueing, control))
            plant.feed(odom, plant.odom, 'wheels/command', stamp_of=stamps.index)
            assert plant.spin_until(lambda: all(
                len(plant.received[topic]) >= count for topic in OUTPUTS), 20.0)
    finally:
        plant.close()
    for topic in OUTPUTS:
        assert [stamp for stamp, _, _ in plant.received[topic]] == stamps, topic
    # The scenario time is the time since the first sample; each step is one nominal period.
    scenario = make_scenario(config['scenario'], seed=SEED)
    cueing = MotionCueing(config['motion_cueing'], wheel_positions_m=wheels(config))
    expected = []
    for stamp, message in zip(stamps, odom, strict=True):
        cue = cueing.step(VehicleSample(*demand_at(scenario, (stamp - stamps[0]) / 1e9)),
                          PERIOD_NS / 1e9, platform=platform_state(message))
        expected.append((cue.accel_x_mps2, cue.accel_y_mps2, 0.0, 0.0, 0.0,
                         cue.yaw_accel_radps2))
    assert [payload for _, _, payload in plant.received['motion/demanded_acceleration']] == expected
    assert np.all(np.isfinite([payload for _, _, payload in plant.received['wheels/command']]))


def test_the_urban_course_of_the_cueing_node_is_seeded_with_run_seed_plus_its_offset(
        tmp_path: Path) -> None:
    config = {'scenario': ScenarioConfig(duration_s=600.0, seed_offset=4),
              'motion_cueing': MotionCueingConfig(),
              'vehicle': load_vehicle_parameters('morpheus')}
    params = write_params(tmp_path, 'motion_cueing', ('vehicle', 'scenario', 'motion_cueing'),
                          config, tmp_path / 'run')
    process = subprocess.Popen(node_command('motion_cueing', params), stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
    try:
        lines = []
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not any('ready' in line for line in lines):
            line = process.stdout.readline()
            if not line:
                break
            lines.append(line)
    finally:
        process.send_signal(signal.SIGINT)
        process.communicate(timeout=30)
    assert 'motion cueing ready: scenario urban (600.0 s, seed 15)' in ''.join(lines)
    # ... which is the course urban_scenario builds offline for seed 11 + offset 4.
    assert urban_scenario(config['scenario'], seed=SEED).seed == 15


def test_motion_control_without_vehicle_parameters_exits_with_status_2_naming_the_key(
        tmp_path: Path) -> None:
    params = tmp_path / 'broken.yaml'
    params.write_text(yaml.safe_dump({'/motion_control': {'ros__parameters': {
        'motion_control.distribution': 'efmc'}}}))
    result = subprocess.run(node_command('motion_control', params), capture_output=True,
                            text=True, timeout=60, check=False)
    assert result.returncode == 2, result.stderr
    assert 'ERROR: motion_control: invalid configuration: motion_control.vehicle' in result.stderr


def test_motion_cueing_with_a_broken_scenario_file_exits_with_status_2_naming_the_file(
        tmp_path: Path) -> None:
    broken = tmp_path / 'broken.csv'
    broken.write_text('time_s,speed_mps,accel_x_mps2,accel_y_mps2,yaw_rate_radps\n0,0,x,0,0\n')
    params = tmp_path / 'cueing.yaml'
    params.write_text(yaml.safe_dump({'/motion_cueing': {'ros__parameters': {
        'scenario.kind': 'csv', 'scenario.csv_path': str(broken)}}}))
    result = subprocess.run(node_command('motion_cueing', params), capture_output=True,
                            text=True, timeout=60, check=False)
    assert result.returncode == 2, result.stderr
    assert f"{broken}:2: column 'accel_x_mps2': not a number: 'x'" in result.stderr
