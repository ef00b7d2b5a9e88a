"""The hexapod_controller node against a fake plant in the test process (real node processes).

The fake plant publishes ``imu/subject``, ``imu/base`` and ``hexapod/state`` at exact 1-ms stamps
and ``motion/tilt`` every 10 ms, keeping a bounded number of steps in flight like the plant's
command latency does; the test replays the same inputs through the core controller offline.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.slow]
rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from wmds_control.core.hexapod_controller import (  # noqa: E402
    MODE_CLC,
    MODE_OFF,
    MODE_PREVIEW,
    MODE_SAFE,
    ControllerInputs,
    HexapodController,
    HexapodControllerConfig,
    default_parameter_file,
    limits_for_plant,
    load_controller_parameters,
)
from wmds_msgs.msg import HexapodSetpoint, HexapodState, TiltCommand  # noqa: E402
from wmds_sim.core.hexapod import quaternion_from_rpy, rpy_from_quaternion  # noqa: E402
from wmds_sim.core.params import GRAVITY_MPS2, load_vehicle_parameters  # noqa: E402
from wmds_sim.core.plant import PlantConfig  # noqa: E402
from wmds_sim.core.schema import to_mapping  # noqa: E402
from wmds_sim.ros_adapter.contract import qos_profile  # noqa: E402

G = GRAVITY_MPS2
MS = 1_000_000
STEPS = 300
DRIVE_STEPS = 600       # realtime test: 0.6 s of inputs
IN_FLIGHT = 20          # steps published ahead of the last set-point received
NAN_SUBJECT_STEP = 50   # the subject sample of this step is NaN (rejected)
WILD_SUBJECT_STEP = 80  # ... and of this one 100 m/s² (outside the ±60 m/s² contract bounds)


def _flatten(prefix: str, value, out: dict) -> None:
    if isinstance(value, dict):
        for key, item in value.items():
            _flatten(f'{prefix}{key}.', item, out)
    elif isinstance(value, (list, tuple)):
        if value:
            out[prefix.rstrip('.')] = list(value)
    elif value is not None:
        out[prefix.rstrip('.')] = value


def _params_file(tmp_path: Path, time_mode: str, controller: dict,
                 extra: dict | None = None) -> Path:
    flat: dict = {}
    _flatten('vehicle.', to_mapping(load_vehicle_parameters('morpheus')), flat)
    _flatten('hexapod_controller.', controller, flat)
    _flatten('', extra or {}, flat)
    flat.update({'run.time_mode': time_mode, 'run.name': 'test', 'run.directory': str(tmp_path)})
    path = tmp_path / 'hexapod_controller.yaml'
    path.write_text(yaml.safe_dump({'/hexapod_controller': {'ros__parameters': flat}}))
    return path


def _start_node(params: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', 'wmds_control.nodes.hexapod_controller',
                             '--ros-args', '--params-file', str(params)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ))


def _stop_node(process: subprocess.Popen) -> str:
    if process.poll() is None:
        process.send_signal(2)  # SIGINT: the runner closes the node cleanly
    try:
        output, _ = process.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        process.kill()
        output, _ = process.communicate()
    return output


def _stamp(message, time_ns: int) -> None:
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(time_ns, 10**9)


# Inputs of step k (t = k ms): smooth, inside every plausible bound, exactly representable.
def subject_sample(k: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    t = k * 1e-3
    return ((0.1 * math.sin(2 * math.pi * 3 * t), 0.0, G + 0.5 * math.sin(2 * math.pi * 7 * t)),
            (0.02 * math.sin(2 * math.pi * 5 * t), 0.01 * math.cos(2 * math.pi * 4 * t), 0.0))


def base_sample(k: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    t = k * 1e-3
    return ((0.0, 0.0, G + 0.3 * math.sin(2 * math.pi * 9 * t)),
            (0.01 * math.sin(2 * math.pi * 6 * t), -0.01 * math.sin(2 * math.pi * 2 * t), 0.0))


def state_sample(k: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    t = k * 1e-3
    pose = (0.0, 0.0, 1e-3 * math.sin(2 * math.pi * 2 * t), 2e-3 * math.sin(2 * math.pi * 3 * t),
            -1e-3 * math.sin(2 * math.pi * 1 * t), 0.0)
    velocity = (0.0, 0.0, 1e-3 * 4 * math.pi * math.cos(2 * math.pi * 2 * t),
                2e-3 * 6 * math.pi * math.cos(2 * math.pi * 3 * t),
                -1e-3 * 2 * math.pi * math.cos(2 * math.pi * 1 * t), 0.0)
    return pose, velocity


def tilt_sample(k: int, roll: float | None = None) -> tuple[float, float, float, float]:
    t = k * 1e-3
    if roll is not None:
        return (roll, 0.0, 0.0, 0.0)
    return (0.02 * math.sin(2 * math.pi * 0.5 * t), 0.01 * math.sin(2 * math.pi * 0.3 * t),
            0.02 * math.pi * math.cos(2 * math.pi * 0.5 * t),
            0.006 * math.pi * math.cos(2 * math.pi * 0.3 * t))


class FakePlant:
    """Publishes the controller's inputs and collects its set-points and diagnostics."""

    def __init__(self, *, odom: bool = False) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('fake_plant', context=self.context)
        sensor = qos_profile('sensor')
        command = qos_profile('command')
        self.subject = self.node.create_publisher(Imu, 'imu/subject', sensor)
        self.base = self.node.create_publisher(Imu, 'imu/base', sensor)
        self.state = self.node.create_publisher(HexapodState, 'hexapod/state', sensor)
        self.tilt = self.node.create_publisher(TiltCommand, 'motion/tilt', command)
        self.odom = self.node.create_publisher(Odometry, 'odom', sensor) if odom else None
        self.setpoints: list[HexapodSetpoint] = []
        self.diagnostics: list[DiagnosticArray] = []
        command.depth = 10_000
        self.setpoint_subscription = self.node.create_subscription(
            HexapodSetpoint, 'hexapod/setpoint', self.setpoints.append, command)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self.diagnostics.append,
                                      qos_profile('status'))
        # Received on a thread of its own, so that collecting never lags behind publishing (the
        # node's set-point writer keeps only 50 unacknowledged samples).
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._spinner = threading.Thread(target=self._spin_forever, daemon=True)
        self._spinner.start()

    def _spin_forever(self) -> None:
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.01)
        except Exception:  # noqa: BLE001 - shutdown races end the thread quietly
            return

    def spin(self, seconds: float = 0.0) -> None:
        time.sleep(max(seconds, 1e-4))

    def wait_for_node(self, process: subprocess.Popen, timeout_s: float = 30.0) -> None:
        deadline = time.monotonic() + timeout_s
        publishers = [self.subject, self.base, self.state, self.tilt] + (
            [self.odom] if self.odom is not None else [])
        while time.monotonic() < deadline:
            self.spin(0.05)
            if process.poll() is not None:
                msg = f'the node exited with {process.returncode}: {process.stdout.read()}'
                raise RuntimeError(msg)
            if all(p.get_subscription_count() for p in publishers) and \
                    self.setpoint_subscription.get_publisher_count():
                self.spin(0.2)   # let both ends finish the reliable handshake
                return
        msg = 'the hexapod_controller node did not come up'
        raise TimeoutError(msg)

    def publish_imu(self, publisher, k: int, sample, frame: str) -> None:
        message = Imu()
        _stamp(message, k * MS)
        message.header.frame_id = frame
        (message.linear_acceleration.x, message.linear_acceleration.y,
         message.linear_acceleration.z) = sample[0]
        (message.angular_velocity.x, message.angular_velocity.y,
         message.angular_velocity.z) = sample[1]
        publisher.publish(message)

    def publish_state(self, k: int, sample, frame: str = 'hexapod_base_link') -> None:
        pose, velocity = sample
        message = HexapodState()
        _stamp(message, k * MS)
        message.header.frame_id = frame
        message.pose.position.z = pose[2]
        q = message.pose.orientation
        q.x, q.y, q.z, q.w = quaternion_from_rpy(pose[3], pose[4], pose[5])
        message.velocity.linear.z = velocity[2]
        message.velocity.angular.x, message.velocity.angular.y = velocity[3], velocity[4]
        message.pod_length_m = [math.nan] * 6
        self.state.publish(message)

    def publish_tilt(self, k: int, sample, time_ns: int | None = None) -> None:
        message = TiltCommand()
        _stamp(message, k * MS if time_ns is None else time_ns)
        message.header.frame_id = 'base_link'
        (message.roll_rad, message.pitch_rad, message.roll_rate_radps,
         message.pitch_rate_radps) = sample
        self.tilt.publish(message)

    def publish_odom(self, k: int, speed: float) -> None:
        """Straight run along x at ``speed``, yaw 0, from x = 0 at t = 0."""
        message = Odometry()
        _stamp(message, k * MS)
        message.header.frame_id, message.child_frame_id = 'odom', 'base_link'
        message.pose.pose.position.x = speed * (k * 1e-3)
        message.pose.pose.orientation.w = 1.0
        message.twist.twist.linear.x = speed
        self.odom.publish(message)

    def close(self) -> None:
        rclpy.shutdown(context=self.context)
        self._spinner.join(timeout=5.0)
        self.executor.shutdown()
        self.node.destroy_node()


def _statuses(plant: FakePlant) -> dict[str, dict]:
    """The newest status of each diagnostics source of the node: name -> (message, values)."""
    newest = {}
    for array in plant.diagnostics:
        for status in array.status:
            if 'hexapod_controller' in status.name:
                newest[status.name.split(': ', 1)[1]] = {
                    'level': status.level, 'message': status.message,
                    'values': {kv.key: kv.value for kv in status.values}}
    return newest


def _wait_diagnostics(plant: FakePlant, timeout_s: float = 5.0) -> dict[str, dict]:
    plant.diagnostics.clear()
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not _statuses(plant):
        plant.spin(0.05)
    return _statuses(plant)


# --- lockstep -----------------------------------------------------------------------------------
LOCKSTEP_CONTROLLER = {'mode_heave': 'clc', 'mode_roll': 'clc', 'mode_pitch': 'clc'}


def _drive_lockstep(tmp_path: Path, controller: dict, *, garbage: bool,
                    extra: dict | None = None, odom_speed: float | None = None) -> dict:
    """Start the node in lockstep, feed STEPS steps (garbage injected if asked), collect."""
    node = _start_node(_params_file(tmp_path, 'lockstep', controller, extra))
    plant = FakePlant(odom=odom_speed is not None)
    try:
        plant.wait_for_node(node)
        for k in range(STEPS):
            while k - len(plant.setpoints) > IN_FLIGHT:
                plant.spin(0.002)
            if k % 10 == 0:
                if garbage and k == 120:
                    # Backwards stamp on the tilt: rejected, the sample of 120 ms follows.
                    plant.publish_tilt(k, tilt_sample(k), time_ns=50 * MS)
                plant.publish_tilt(k, tilt_sample(k))
                if odom_speed is not None:
                    plant.publish_odom(k, odom_speed)
            if garbage and k == 60:
                plant.publish_imu(plant.base, k, ((math.nan, 0.0, G), (0.0, 0.0, 0.0)),
                                  'hexapod_base_link')   # NaN: rejected, the valid one follows
            plant.publish_imu(plant.base, k, base_sample(k), 'hexapod_base_link')
            if garbage and k == 70:
                plant.publish_state(k, state_sample(k), frame='odom')   # wrong frame
            plant.publish_state(k, state_sample(k))
            subject = subject_sample(k)
            if garbage and k == NAN_SUBJECT_STEP:
                subject = ((0.0, 0.0, math.inf), subject[1])
            elif garbage and k == WILD_SUBJECT_STEP:
                subject = ((0.0, 0.0, 100.0), subject[1])
            plant.publish_imu(plant.subject, k, subject, 'subject_link')
            plant.spin()
        deadline = time.monotonic() + 20.0
        while len(plant.setpoints) < STEPS and time.monotonic() < deadline:
            plant.spin(0.01)
        count_at_end = len(plant.setpoints)
        plant.spin(1.3)   # > plant.lockstep_timeout_s (1 s) of silence: stale in lockstep
        diagnostics = _wait_diagnostics(plant)
        alive = node.poll() is None
    finally:
        plant.close()
        output = _stop_node(node)
    return {'setpoints': list(plant.setpoints), 'count_at_end': count_at_end,
            'diagnostics': diagnostics, 'alive': alive, 'output': output}


@pytest.fixture(scope='module')
def lockstep_run(tmp_path_factory):
    return _drive_lockstep(tmp_path_factory.mktemp('lockstep'), LOCKSTEP_CONTROLLER,
                           garbage=True)


def _offline_commands(controller_section: dict, *, garbage: bool, heights=None) -> list:
    """The core stepped on the inputs the lockstep rule selects for each stamp."""
    config = HexapodControllerConfig(**controller_section)
    controller = HexapodController(config, limits_for_plant(PlantConfig()),
                                   load_controller_parameters(default_parameter_file()))
    commands = []
    for k in range(STEPS):
        valid = not garbage or k not in (NAN_SUBJECT_STEP, WILD_SUBJECT_STEP)
        subject = subject_sample(k)
        base = base_sample(k)
        pose, velocity = state_sample(k)
        # The node reads the angles back from the quaternion it received.
        pose = (*pose[:3], *rpy_from_quaternion(*quaternion_from_rpy(*pose[3:])))
        # motion/tilt: period 10 ms, latency 10 ms -> the sample of floor((t - 10)/10)·10 ms.
        tilt = tilt_sample((k - 10) // 10 * 10) if k >= 10 else (0.0,) * 4
        inputs = ControllerInputs(k * MS * 1e-9, valid, subject[0], subject[1], base[0],
                                  base[1], tilt, pose, velocity,
                                  None if heights is None else heights(k, controller))
        commands.append(controller.step(inputs, 1e-3))
    return commands


def _assert_bit_identical(received: list, offline: list) -> None:
    assert len(received) == len(offline)
    for k, (message, command) in enumerate(zip(received, offline, strict=True)):
        p, q = message.pose.position, message.pose.orientation
        acc = message.commanded_acceleration
        assert (p.x, p.y, p.z) == command.pose[:3], k
        assert (q.x, q.y, q.z, q.w) == quaternion_from_rpy(*command.pose[3:]), k
        assert (acc.linear.x, acc.linear.y, acc.linear.z, acc.angular.x, acc.angular.y,
                acc.angular.z) == command.acceleration, k
        assert tuple(message.mode) == command.mode, k


def test_lockstep_publishes_one_setpoint_per_imu_stamp_with_that_stamp(lockstep_run):
    assert lockstep_run['alive'], lockstep_run['output']
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
              for m in lockstep_run['setpoints']]
    # Also for the two stamps whose subject sample was rejected (computed as invalid steps).
    assert stamps == [k * MS for k in range(STEPS)]
    assert {m.header.frame_id for m in lockstep_run['setpoints']} == {'hexapod_base_link'}


def test_lockstep_setpoints_are_bit_identical_to_the_core_stepped_offline(lockstep_run):
    offline = _offline_commands(LOCKSTEP_CONTROLLER, garbage=True)
    _assert_bit_identical(lockstep_run['setpoints'], offline)
    assert tuple(lockstep_run['setpoints'][-1].mode) == (MODE_CLC,) * 3
    # The comparison is not between two neutral poses.
    assert sum(abs(command.pose[2]) > 1e-6 for command in offline) > STEPS // 2


def test_garbage_inputs_are_rejected_counted_in_diagnostics_and_never_reach_the_core(
        lockstep_run):
    statuses = lockstep_run['diagnostics']
    subject = statuses['imu/subject input']['values']
    assert subject['rejected: not finite'] == '1'
    assert subject['rejected: out of range'] == '1'
    assert subject['accepted'] == str(STEPS - 2)
    assert statuses['imu/base input']['values']['rejected: not finite'] == '1'
    assert statuses['hexapod/state input']['values']['rejected: wrong frame'] == '1'
    assert statuses['motion/tilt input']['values']['rejected: stamp went backwards'] == '1'
    lockstep = statuses['lockstep']['values']
    assert lockstep['invalid_steps'] == '2'
    assert lockstep['steps'] == str(STEPS)
    for message in lockstep_run['setpoints']:
        values = (message.pose.position.z, message.pose.orientation.x,
                  message.pose.orientation.y, message.pose.orientation.w,
                  message.commanded_acceleration.linear.z,
                  message.commanded_acceleration.angular.x)
        assert all(math.isfinite(v) for v in values)


def test_when_the_plant_stops_lockstep_outputs_nothing_more_and_reports_stale(lockstep_run):
    assert len(lockstep_run['setpoints']) == lockstep_run['count_at_end'] == STEPS
    safety = lockstep_run['diagnostics']['safety']
    assert safety['message'] == 'imu/subject stale: no output (lockstep)'
    assert safety['values']['subject input stale'] == 'yes'
    # The plant default (tyre-sprung, solid) picked the shipped design made for it.
    assert safety['values']['design matches the plant'] == 'yes'
    assert safety['values']['parameter file'].endswith('hexapod_controller_params.yaml')


# --- preview ------------------------------------------------------------------------------------
PREVIEW_CONTROLLER = {'mode_heave': 'preview', 'mode_roll': 'preview', 'mode_pitch': 'preview'}
SINE_ROAD = {'road.kind': 'sine', 'road.sine_amplitude_m': 0.002, 'road.sine_wavelength_m': 1.5}
SPEED = 2.0


def test_preview_samples_the_road_ahead_of_each_wheel_from_the_odometry(tmp_path):
    run = _drive_lockstep(tmp_path, PREVIEW_CONTROLLER, garbage=False, extra=SINE_ROAD,
                          odom_speed=SPEED)
    assert run['alive'], run['output']
    wheels = np.array(load_vehicle_parameters('morpheus').wheel_positions_m())
    wavenumber = 2.0 * math.pi / SINE_ROAD['road.sine_wavelength_m']

    def heights(k: int, controller: HexapodController) -> tuple[float, float, float]:
        # odom: period 10 ms, latency 0 -> the sample of floor(t/10)·10 ms; the wheels sit at
        # x_odom + v·(t − t_odom + look-ahead) + x_i on the sine road z = A sin(2π x/λ).
        t_odom = k // 10 * 10
        ahead = (k - t_odom) * MS * 1e-9 + controller.preview_lookahead_s
        x = SPEED * (t_odom * 1e-3) + SPEED * ahead + wheels[:, 0]
        return tuple(float(h) for h in SINE_ROAD['road.sine_amplitude_m']
                     * np.sin(wavenumber * x))

    offline = _offline_commands(PREVIEW_CONTROLLER, garbage=False, heights=heights)
    _assert_bit_identical(run['setpoints'], offline)
    assert tuple(run['setpoints'][-1].mode) == (MODE_PREVIEW,) * 3
    # The feed-forward acts: without the road the same inputs give another heave set-point.
    clc_only = _offline_commands(LOCKSTEP_CONTROLLER, garbage=False)
    assert max(abs(a.pose[2] - b.pose[2]) for a, b in zip(offline, clc_only, strict=True)) > 1e-5


# --- realtime -----------------------------------------------------------------------------------
def test_in_realtime_stale_inputs_ramp_the_setpoint_to_neutral_within_the_limits(tmp_path):
    roll_command = 0.1
    # Off: the hexapod follows the tilt command; 0.2 s stale timeout tolerates scheduling hiccups
    # of the shared test machine while driving.
    params = _params_file(tmp_path, 'realtime', {
        'mode_heave': 'off', 'mode_roll': 'off', 'mode_pitch': 'off', 'stale_timeout_s': 0.2})
    node = _start_node(params)
    plant = FakePlant()
    limits = limits_for_plant(PlantConfig())
    try:
        plant.wait_for_node(node)
        start = time.monotonic()
        for k in range(DRIVE_STEPS):
            if k % 10 == 0:
                plant.publish_tilt(k, tilt_sample(k, roll=roll_command))
            plant.publish_imu(plant.base, k, base_sample(k), 'hexapod_base_link')
            plant.publish_state(k, state_sample(k))
            plant.publish_imu(plant.subject, k, subject_sample(k), 'subject_link')
            pause = start + (k + 1) * 1e-3 - time.monotonic()
            if pause > 0.0:
                time.sleep(pause)
        plant.spin(1.0)   # stale after 0.2 s, then 0.1 rad at <= 25 deg/s takes < 0.4 s
        diagnostics = _wait_diagnostics(plant)
        alive = node.poll() is None
    finally:
        plant.close()
        output = _stop_node(node)
    assert alive, output
    received = plant.setpoints
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in received]
    # Realtime uses what arrives: on the shared machine DDS may drop input samples while the node
    # is descheduled (reliable keep-last), so the driven part may have gaps; stamps stay on the
    # grid and increase.
    assert all(stamp % MS == 0 for stamp in stamps)
    assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False))
    modes = [tuple(m.mode) for m in received]
    first_safe = modes.index((MODE_SAFE,) * 3)
    assert all(mode == (MODE_OFF,) * 3 for mode in modes[:first_safe])
    roll = [rpy_from_quaternion(m.pose.orientation.x, m.pose.orientation.y,
                                m.pose.orientation.z, m.pose.orientation.w)[0] for m in received]
    # It followed the command (reached within 0.3 s at 25 deg/s) and held it while the input was
    # invalid but not yet stale; 1e-9: quaternion round trip.
    assert roll[first_safe - 1] == pytest.approx(roll_command, abs=1e-9), (
        f'{len(received)} set-points, first safe at {first_safe} '
        f'({stamps[first_safe] * 1e-6:.0f} ms), roll before: {roll[first_safe - 5:first_safe]}',
        diagnostics.get('safety'))
    # The ramp: stepped by the watchdog on the 1-ms grid, in MODE_SAFE to the end, to neutral.
    ramp = slice(first_safe - 1, len(received))
    assert all(b - a == MS for a, b in zip(stamps[ramp], stamps[ramp][1:], strict=False))
    assert all(mode == (MODE_SAFE,) * 3 for mode in modes[first_safe:])
    assert len(received) - first_safe > 300
    assert roll[-1] == pytest.approx(0.0, abs=1e-12)
    # Set-point differences over the 1-ms grid are velocities and accelerations; 1e-9 relative
    # for the quaternion round trip of the angle (differencing amplifies it by 1/dt: 1e-6).
    velocity = [(b - a) / 1e-3 for a, b in zip(roll[ramp], roll[ramp][1:], strict=False)]
    assert max(abs(v) for v in velocity) <= limits.velocity[1] * (1 + 1e-9)
    acceleration = [(b - a) / 1e-3 for a, b in zip(velocity, velocity[1:], strict=False)]
    assert max(abs(a) for a in acceleration) <= limits.acceleration[1] * (1 + 1e-6)
    assert all(abs(m.commanded_acceleration.angular.x) <= limits.acceleration[1] * (1 + 1e-12)
               for m in received[ramp])
    safety = diagnostics['safety']
    assert safety['message'] == 'imu/subject stale: ramping to neutral'
    assert safety['values']['state'] == 'stale'


@pytest.mark.parametrize(('controller', 'expected'), [
    ({'mode_heave': 'bogus'}, r"hexapod_controller.mode_heave.*got 'bogus'"),
    ({'rate_hz': 500.0}, r'hexapod_controller.rate_hz: .* must equal plant.imu_subject.rate_hz '
                         r'\(1000.0 Hz\), got 500.0 Hz'),
])
def test_an_invalid_configuration_ends_the_node_with_status_2_naming_the_key(tmp_path,
                                                                              controller,
                                                                              expected):
    params = _params_file(tmp_path, 'lockstep', controller)
    result = subprocess.run([sys.executable, '-m', 'wmds_control.nodes.hexapod_controller',
                             '--ros-args', '--params-file', str(params)], capture_output=True,
                            text=True, timeout=60, check=False)
    assert result.returncode == 2, result.stderr
    assert re.search(expected, result.stderr), result.stderr
