"""plant: the simulated WMDS and the time master of the node graph.

A thin adapter around :class:`wmds_sim.core.plant.Plant` (docs/node-graph.md,
docs/hexapod-and-platform.md#plant-node):

- **Time.** The state after ``k`` steps is published with the stamp ``k · step_ns`` (integer
  nanoseconds, never accumulated floats): ``imu/subject``, ``imu/base`` and ``hexapod/state``
  every step; ``wheels/states``, ``odom`` and ``/clock`` on the 10 ms grid; ``run_info`` once
  (latched) when the run starts; ``/diagnostics`` at 1 Hz.
- **Start.** The node waits (at most ``plant.start_timeout_s``) until discovery has matched
  every endpoint the other nodes of the run declared in their ready markers (readers of each
  published topic, writers of each command topic), so the first samples are not lost to
  discovery; without markers, until every command topic has a publisher and ``imu/subject``
  and ``odom`` have a subscriber and then no reader count changes for 0.5 s. Then it publishes
  ``run_info`` and the state at t_0.
- **Lockstep** (``run.time_mode: lockstep``). The step from ``t_k`` to ``t_(k+1)`` uses the
  inputs the data-flow rule assigns to ``t_k``: ``hexapod/setpoint`` stamped
  ``t_k - plant.command_latency_s``, ``wheels/command`` (or ``motion/demanded_acceleration`` with
  ``plant.platform.ideal_tracking``) of the 10 ms period before; neutral defaults before those
  exist. The plant steps whenever a command arrives (and at start) as far as its inboxes allow;
  a steady-clock watchdog holds the last command and steps once whenever it has waited longer
  than ``plant.lockstep_timeout_s`` (counted and reported).
- **Realtime** (``run.time_mode: realtime``): a steady-clock timer steps as many steps as wall
  time has advanced, with the newest command of every input; nothing waits.
- **Screening.** Every command goes through an :class:`InputGuard` (contract frame and bounds,
  finite values, stamps not backwards) and the core's command checks. A rejected command with a
  usable stamp (on its period grid, newer than the last one, not from the future) is replaced at
  that stamp by the last accepted command, so the lockstep does not stall on garbage; both the
  rejection and the replacement are counted in ``/diagnostics``. Nothing rejected is integrated. A
  step whose command can never come (a newer one is there: it was rejected for its stamp or lost)
  holds the last one without waiting for the timeout (counted). Of two samples with one stamp the
  first wins (the second is dropped and counted), so the outcome does not depend on delivery
  timing.
- **Staleness.** An input is reported stale once it is due and no sample was accepted for 0.1 s
  of simulated time or for ``plant.lockstep_timeout_s`` of wall time (a dead producer stops
  simulated time in lockstep, so only the wall clock notices it).
- **End.** At ``run.duration_s`` (> 0) of simulated time the node waits (bounded) until its
  reliable publications are acknowledged, then sets ``run_complete``; ``close()`` writes the
  publication counts to ``<run.directory>/published/<node>.json``.

Vehicle parameters: ``vehicle_parameters`` (a shipped set name or a path, default ``morpheus``)
is loaded first and serves as the default of every ``vehicle.*`` parameter, so a parameter file
may give the whole resolved ``vehicle`` section (the launcher does), a part of it, or none.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from geometry_msgs.msg import Point
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node

from wmds_sim.core.hexapod import DOF_NAMES, HexapodError, quaternion_from_rpy, rpy_from_quaternion
from wmds_sim.core.input_guard import InputGuard, Rejection
from wmds_sim.core.lockstep import MISSING, Inbox
from wmds_sim.core.params import VehicleParams, load_vehicle_parameters
from wmds_sim.core.plant import (
    Plant,
    PlantCommands,
    PlantConfig,
    PlantInputError,
    PlantOutputs,
    check_demanded_motion,
    check_hexapod_setpoint,
    check_wheel_commands,
)
from wmds_sim.core.platform import DemandedMotion, WheelCommands
from wmds_sim.core.road import RoadConfig
from wmds_sim.core.run import RunConfig
from wmds_sim.core.schema import to_mapping
from wmds_sim.ros_adapter.contract import load_contract
from wmds_sim.ros_adapter.diagnostics import DiagnosticsPublisher
from wmds_sim.ros_adapter.messages import stamp_ns as message_stamp_ns
from wmds_sim.ros_adapter.parameters import declare_config
from wmds_sim.ros_adapter.publishers import ContractPublishers, message_type, subscribe
from wmds_sim.ros_adapter.runner import ExpectedEndpoints, expected_endpoints, main_for

__all__ = ['NODE_CLASS', 'PlantNode', 'main']

SETPOINT = 'hexapod/setpoint'
WHEELS = 'wheels/command'
DEMANDED = 'motion/demanded_acceleration'
SLOW_GRID_NS = 10_000_000
"""wheels/states, odom and /clock are published on this grid (100 Hz)."""
WATCHDOG_PERIOD_S = 0.005
REALTIME_PERIOD_S = 0.010
REALTIME_MAX_CATCH_UP_S = 0.1
"""realtime mode steps at most this much simulated time per timer tick (then it drops behind)"""
ACK_TIMEOUT_S = 2.0
DISCOVERY_SETTLE_S = 0.5
_LIMIT_NAMES = ('stroke', 'velocity', 'acceleration')
_REPLACEABLE = (Rejection.NOT_FINITE, Rejection.OUT_OF_RANGE, Rejection.WRONG_FRAME)


def _set_stamp(header: Any, stamp_ns: int) -> None:
    header.stamp.sec, header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)


def _declare_vehicle(node: Node) -> VehicleParams:
    name = node.declare_parameter('vehicle_parameters', 'morpheus').value
    base = load_vehicle_parameters(name)
    return declare_config(node, VehicleParams, prefix='vehicle.', defaults=base)


class _Input:
    """One command stream: guard, inbox, counters and the message → sample conversion."""

    def __init__(self, topic: str, *, period_ns: int, latency_ns: int, default: Any,
                 lockstep: bool, guard: InputGuard) -> None:
        self.topic = topic
        self.period_ns = period_ns
        self.inbox: Inbox = Inbox(topic, period_ns=period_ns, latency_ns=latency_ns,
                                  default=default, lockstep=lockstep)
        self.guard = guard
        self.last_accepted = default
        self.last_pushed_ns = -1
        self.last_accept_wall_ns: int | None = None
        self.core_rejected = 0
        self.repeated = 0
        self.last_core_rejection = ''
        self.replaced = 0
        self.skipped = 0
        self.held_steps = 0
        self.timeouts = 0

    @property
    def rejected_or_dropped(self) -> int:
        return self.guard.rejected_total + self.core_rejected + self.repeated

    def summary(self) -> dict[str, str]:
        values = self.guard.summary()
        values['rejected by plant checks'] = str(self.core_rejected)
        values['repeated or older stamps dropped'] = str(self.repeated)
        values['rejected or dropped'] = str(self.rejected_or_dropped)
        if self.last_core_rejection:
            values['last plant-check rejection'] = self.last_core_rejection
        values['rejected samples replaced by the last accepted one'] = str(self.replaced)
        values['steps with the last command held (lockstep timeout)'] = str(self.held_steps)
        values['steps with the last command held (sample rejected)'] = str(self.skipped)
        return values


class PlantNode(Node):
    """The plant node; see the module docstring."""

    def __init__(self, node_name: str = 'plant') -> None:
        # No parameter services: their six services would join the executor's wait set, which
        # is rebuilt for every message at 1 kHz (the parameters are read-only and written down
        # in the run's parameter file anyway).
        super().__init__(node_name, start_parameter_services=False)
        self.run = declare_config(self, RunConfig, prefix='run.')
        self.config: PlantConfig = declare_config(self, PlantConfig, prefix='plant.')
        self.road: RoadConfig = declare_config(self, RoadConfig, prefix='road.')
        self.vehicle = _declare_vehicle(self)
        self.plant = Plant(self.config, self.vehicle, self.road, self.run.seed)
        self.contract = load_contract()
        self.step_ns = self.config.step_ns
        self.lockstep = self.run.time_mode == 'lockstep'
        self.duration_ns = round(self.run.duration_s * 1e9)
        self.run_complete = False
        self.exit_code = 0
        self.steps = 0
        self.lockstep_timeouts = 0
        self.realtime_overruns = 0

        ideal = self.config.platform.ideal_tracking
        setpoint_spec = self.contract.topic(SETPOINT)
        motion_topic = DEMANDED if ideal else WHEELS
        motion_spec = self.contract.topic(motion_topic)
        setpoint_period = round(1e9 / setpoint_spec.rate_hz)
        motion_period = round(1e9 / motion_spec.rate_hz)
        self.setpoint = _Input(
            SETPOINT, period_ns=setpoint_period,
            latency_ns=round(self.config.command_latency_s * 1e9), default=np.zeros(6),
            lockstep=self.lockstep,
            guard=InputGuard(SETPOINT, bounds=setpoint_spec.plausible,
                             expected_frame=setpoint_spec.frame_id))
        motion_default: Any = (DemandedMotion(np.zeros(2), 0.0) if ideal else
                               WheelCommands(np.zeros(3), np.zeros(3), np.zeros(3)))
        self.motion = _Input(
            motion_topic, period_ns=motion_period, latency_ns=motion_period,
            default=motion_default, lockstep=self.lockstep,
            guard=InputGuard(motion_topic, bounds=motion_spec.plausible,
                             expected_frame=motion_spec.frame_id))
        self.inputs = (self.setpoint, self.motion)

        self.contract_publishers = ContractPublishers(self, 'plant')
        self._build_messages()
        self._setpoint_subscription = subscribe(self, SETPOINT, self._on_setpoint)
        self._motion_subscription = subscribe(
            self, motion_topic, self._on_demanded if ideal else self._on_wheels)

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._started = False
        self._created_wall_ns = time.monotonic_ns()
        self._last_progress_wall_ns = self._created_wall_ns
        self._start_wall_ns = 0
        self._discovered_wall_ns: int | None = None
        self._discovered_counts: tuple[int, ...] = ()
        self._expected: ExpectedEndpoints | None = None
        self._markers_read = False
        self._rate_mark = (time.monotonic_ns(), 0)
        self._steps_per_s = 0.0
        self._saturation_reported = np.zeros_like(self.plant.hexapod.saturation_counts)
        self.create_timer(WATCHDOG_PERIOD_S, self._on_watchdog, clock=steady)
        if not self.lockstep:
            self.create_timer(REALTIME_PERIOD_S, self._on_realtime_tick, clock=steady)
        self.diagnostics = DiagnosticsPublisher(self)
        for item in self.inputs:
            self.diagnostics.add(f'input {item.topic}',
                                 lambda item=item: self._input_status(item))
        self.diagnostics.add('lockstep', self._lockstep_status)
        self.diagnostics.add('hexapod saturation', self._saturation_status)
        self.diagnostics.add('step rate', self._rate_status)
        self.get_logger().info(
            f'plant ready: {self.run.time_mode}, {self.config.rate_hz:g} Hz, '
            f'{self.config.vertical.model}/{self.config.vertical.tyre}, '
            f'{"ideal tracking" if ideal else "tyre model"}, seed {self.run.seed}')

    # -- messages -----------------------------------------------------------------------------

    def _build_messages(self) -> None:
        """Pre-built messages; each step only fills in numbers."""
        contract = self.contract
        imu_type = message_type(contract.topic('imu/subject').type)
        self._imu_messages = {}
        for topic, imu_config in (('imu/subject', self.config.imu_subject),
                                  ('imu/base', self.config.imu_base)):
            message = imu_type()
            message.header.frame_id = contract.topic(topic).frame_id
            if topic == 'imu/base':
                message.orientation_covariance[0] = -1.0  # orientation not provided
            accel_variance = (imu_config.accel_noise_density**2 * imu_config.rate_hz
                              + imu_config.accel_bias_sigma**2)
            gyro_variance = (imu_config.gyro_noise_density**2 * imu_config.rate_hz
                             + imu_config.gyro_bias_sigma**2)
            for index in (0, 4, 8):
                message.linear_acceleration_covariance[index] = accel_variance
                message.angular_velocity_covariance[index] = gyro_variance
            self._imu_messages[topic] = message
        self._hexapod_message = message_type(contract.topic('hexapod/state').type)()
        self._hexapod_message.header.frame_id = contract.topic('hexapod/state').frame_id
        wheels = message_type(contract.topic('wheels/states').type)()
        wheels.header.frame_id = contract.topic('wheels/states').frame_id
        wheels.contact_point = [Point() for _ in range(3)]
        self._wheels_message = wheels
        odom = message_type(contract.topic('odom').type)()
        odom.header.frame_id = contract.topic('odom').frame_id
        odom.child_frame_id = contract.topic('odom').child_frame_id
        self._odom_message = odom
        self._clock_message = message_type(contract.topic('/clock').type)()
        publishers = self.contract_publishers
        self._publish_imu_subject = publishers['imu/subject'].publish
        self._publish_imu_base = publishers['imu/base'].publish
        self._publish_hexapod = publishers['hexapod/state'].publish
        # The lockstep partners: the controller reads imu/subject, motion control reads odom.
        wanted = {self.resolve_topic_name(topic) for topic in ('imu/subject', 'odom')}
        self._trigger_publishers = [publisher for publisher in self.publishers
                                    if publisher.topic_name in wanted]

    def _publish(self, outputs: PlantOutputs, stamp_ns: int) -> None:
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        for topic, sample, publish in (
                ('imu/subject', outputs.imu_subject, self._publish_imu_subject),
                ('imu/base', outputs.imu_base, self._publish_imu_base)):
            message = self._imu_messages[topic]
            message.header.stamp.sec, message.header.stamp.nanosec = sec, nanosec
            force = message.linear_acceleration
            force.x, force.y, force.z = sample.specific_force_mps2.tolist()
            rate = message.angular_velocity
            rate.x, rate.y, rate.z = sample.angular_rate_radps.tolist()
            if topic == 'imu/subject':
                # The subject's attitude (body + hexapod tilt, platform yaw): what the evaluator
                # needs to put the felt specific force into the subject frame.
                orientation = message.orientation
                yaw = float(outputs.odometry.orientation_rpy_rad[2])
                orientation.x, orientation.y, orientation.z, orientation.w = quaternion_from_rpy(
                    *outputs.subject_attitude_rad.tolist(), yaw)
            publish(message)
        hexapod = outputs.hexapod
        message = self._hexapod_message
        message.header.stamp.sec, message.header.stamp.nanosec = sec, nanosec
        pose = hexapod.pose.tolist()
        position = message.pose.position
        position.x, position.y, position.z = pose[0], pose[1], pose[2]
        orientation = message.pose.orientation
        orientation.x, orientation.y, orientation.z, orientation.w = quaternion_from_rpy(*pose[3:])
        velocity = hexapod.velocity.tolist()
        linear, angular = message.velocity.linear, message.velocity.angular
        linear.x, linear.y, linear.z = velocity[0], velocity[1], velocity[2]
        angular.x, angular.y, angular.z = velocity[3], velocity[4], velocity[5]
        message.pod_length_m = hexapod.pod_lengths_m
        message.saturation = hexapod.saturation
        self._publish_hexapod(message)
        if stamp_ns % SLOW_GRID_NS == 0:
            self._publish_slow(outputs, sec, nanosec)

    def _publish_slow(self, outputs: PlantOutputs, sec: int, nanosec: int) -> None:
        wheels = outputs.wheels
        message = self._wheels_message
        message.header.stamp.sec, message.header.stamp.nanosec = sec, nanosec
        message.vertical_load_n = wheels.vertical_load_n
        for point, (x, y, z) in zip(message.contact_point, wheels.contact_point_m.tolist(),
                                    strict=True):
            point.x, point.y, point.z = x, y, z
        message.road_height_m = wheels.road_height_m
        message.road_slope_x = wheels.road_slope_x
        message.road_slope_y = wheels.road_slope_y
        message.suspension_stroke_m = wheels.suspension_stroke_m
        message.tyre_deflection_m = wheels.tyre_deflection_m
        message.steering_angle_rad = wheels.steering_angle_rad
        message.longitudinal_force_n = wheels.longitudinal_force_n
        message.lateral_force_n = wheels.lateral_force_n
        self.contract_publishers['wheels/states'].publish(message)
        odometry = outputs.odometry
        odom = self._odom_message
        odom.header.stamp.sec, odom.header.stamp.nanosec = sec, nanosec
        position = odom.pose.pose.position
        position.x, position.y, position.z = odometry.position_m.tolist()
        orientation = odom.pose.pose.orientation
        orientation.x, orientation.y, orientation.z, orientation.w = quaternion_from_rpy(
            *odometry.orientation_rpy_rad.tolist())
        linear, angular = odom.twist.twist.linear, odom.twist.twist.angular
        linear.x, linear.y, linear.z = odometry.linear_velocity_body_mps.tolist()
        angular.x, angular.y, angular.z = odometry.angular_velocity_radps.tolist()
        self.contract_publishers['odom'].publish(odom)
        clock = self._clock_message
        clock.clock.sec, clock.clock.nanosec = sec, nanosec
        self.contract_publishers['/clock'].publish(clock)

    def _publish_run_info(self) -> None:
        message = message_type(self.contract.topic('run_info').type)()
        _set_stamp(message.header, 0)
        message.run_name = self.run.name
        message.config_hash = self.run.config_hash
        message.seed = self.run.seed
        message.wmds_version = _version()
        config_file = Path(self.run.directory) / 'config.yaml' if self.run.directory else None
        if config_file is not None and config_file.is_file():
            message.config_yaml = config_file.read_text(encoding='utf-8')
            try:
                scenario = (yaml.safe_load(message.config_yaml) or {}).get('scenario') or {}
            except yaml.YAMLError:
                scenario = {}
            message.scenario = str(scenario.get('kind', '')) if isinstance(scenario, dict) else ''
        else:
            # Without the launcher's resolved file: what this node itself was configured with.
            message.config_yaml = yaml.safe_dump({
                'name': self.run.name, 'seed': self.run.seed,
                'vehicle': to_mapping(self.vehicle), 'plant': to_mapping(self.config),
                'road': to_mapping(self.road)}, sort_keys=False)
        self.contract_publishers['run_info'].publish(message)

    # -- inputs -------------------------------------------------------------------------------

    def _receive(self, item: _Input, message: Any, values: dict[str, Any], convert: Any) -> None:
        stamp_ns = message_stamp_ns(message.header.stamp)
        now_ns = self.steps * self.step_ns
        reason = item.guard.check(stamp_ns, values, now_ns=now_ns,
                                  frame_id=message.header.frame_id)
        sample = None
        if reason is None:
            try:
                sample = convert(message)
            except (PlantInputError, HexapodError) as err:
                item.core_rejected += 1
                item.last_core_rejection = f'{item.topic}: {err}'
        if sample is not None:
            if stamp_ns <= item.last_pushed_ns:
                # A repeated stamp (or one a replacement already took): the first sample wins.
                item.repeated += 1
                return
            item.last_accepted = sample
            item.last_accept_wall_ns = time.monotonic_ns()
        else:
            # Rejected. Garbage with a usable stamp is replaced by the last accepted sample, so
            # the lockstep does not wait for a sample that will never come; samples rejected
            # for their stamp are dropped.
            replaceable = reason is None or reason in _REPLACEABLE
            usable_stamp = (stamp_ns % item.period_ns == 0 and stamp_ns > item.last_pushed_ns
                            and stamp_ns <= now_ns + item.guard.future_tolerance_ns)
            if not (replaceable and usable_stamp):
                return
            sample = item.last_accepted
            item.replaced += 1
        item.last_pushed_ns = stamp_ns
        item.inbox.push(stamp_ns, sample)
        if self._started:
            self._advance()

    def _on_setpoint(self, message: Any) -> None:
        pose = message.pose
        p, q = pose.position, pose.orientation
        acceleration = message.commanded_acceleration
        values = {'pose.position': (p.x, p.y, p.z), 'pose.orientation': (q.x, q.y, q.z, q.w),
                  'commanded_acceleration.linear': (acceleration.linear.x, acceleration.linear.y,
                                                    acceleration.linear.z),
                  'commanded_acceleration.angular': (acceleration.angular.x,
                                                     acceleration.angular.y,
                                                     acceleration.angular.z)}
        self._receive(self.setpoint, message, values, _setpoint_from_message)

    def _on_wheels(self, message: Any) -> None:
        values = {'steering_angle_rad': message.steering_angle_rad.tolist(),
                  'steering_rate_radps': message.steering_rate_radps.tolist(),
                  'drive_torque_nm': message.drive_torque_nm.tolist(),
                  'force_x_n': message.force_x_n.tolist(), 'force_y_n': message.force_y_n.tolist()}
        self._receive(self.motion, message, values, _wheels_from_message)

    def _on_demanded(self, message: Any) -> None:
        accel = message.accel
        values = {'accel.linear': (accel.linear.x, accel.linear.y, accel.linear.z),
                  'accel.angular': (accel.angular.x, accel.angular.y, accel.angular.z)}
        self._receive(self.motion, message, values, _demanded_from_message)

    # -- stepping -----------------------------------------------------------------------------

    def _start(self) -> None:
        self._started = True
        self._publish_run_info()
        self._publish(self.plant.outputs, 0)
        now = time.monotonic_ns()
        self._start_wall_ns = self._last_progress_wall_ns = now
        self._rate_mark = (now, 0)
        if self.lockstep:
            self._advance()

    def _unmatched_endpoints(self, now_ns: int) -> list[str]:
        """What discovery has not matched yet (empty: the first samples reach every reader).

        In a launched run the other nodes' ready markers say how many readers each published
        topic and how many writers each command topic will have; the plant waits for exactly
        those. Without markers (a plant started on its own) it waits for the lockstep partners
        and then until no reader count has changed for ``DISCOVERY_SETTLE_S``.
        """
        if not self._markers_read and self.run.directory:
            # Once, at the first watchdog tick: every marker exists by then (the launcher starts
            # the plant last; one process writes all markers before it spins).
            self._markers_read = True
            self._expected = expected_endpoints(self.run.directory, exclude=self.get_name())
            if self._expected is not None and self._expected.unreadable:
                self.get_logger().warning(
                    f'ready markers not readable, their endpoints not waited for: '
                    f'{", ".join(self._expected.unreadable)}')
        subscriptions = (self._setpoint_subscription, self._motion_subscription)
        if self._expected is not None:
            unmatched = [f'{p.topic_name} {p.get_subscription_count()} of {wanted} readers'
                         for p in self.publishers
                         if p.get_subscription_count()
                         < (wanted := self._expected.subscriptions[p.topic_name])]
            unmatched += [f'{s.topic_name} {s.get_publisher_count()} of {wanted} writers'
                          for s in subscriptions
                          if s.get_publisher_count()
                          < (wanted := max(1, self._expected.publishers[s.topic_name]))]
            return unmatched
        unmatched = [f'{s.topic_name} no writer' for s in subscriptions
                     if s.get_publisher_count() == 0]
        unmatched += [f'{p.topic_name} no reader' for p in self._trigger_publishers
                      if p.get_subscription_count() == 0]
        if unmatched:
            return unmatched
        counts = tuple(publisher.get_subscription_count() for publisher in self.publishers)
        if self._discovered_wall_ns is None or counts != self._discovered_counts:
            self._discovered_wall_ns, self._discovered_counts = now_ns, counts
        if now_ns - self._discovered_wall_ns < DISCOVERY_SETTLE_S * 1e9:
            return ['reader counts still changing']
        return []

    def _ready(self, step_ns: int) -> bool:
        """Every input's sample for the step is there, or can never come (a newer one is)."""
        return all(item.inbox.take_or_hold(step_ns)[0] is not MISSING for item in self.inputs)

    def _advance(self) -> None:
        while not self.run_complete and self._ready(self.steps * self.step_ns):
            self._step()

    def _take(self, item: _Input, step_ns: int) -> Any:
        sample, never_came = item.inbox.take_or_hold(step_ns)
        if sample is MISSING:
            item.held_steps += 1
            item.timeouts += 1
            return item.inbox.hold_last()
        item.skipped += int(never_came)
        return sample

    def _step(self) -> None:
        """One plant step from t_k with the inputs of t_k; publishes the state at t_(k+1)."""
        step_ns = self.steps * self.step_ns
        if self.duration_ns > 0 and step_ns >= self.duration_ns:
            self._complete()
            return
        setpoint = self._take(self.setpoint, step_ns)
        motion = self._take(self.motion, step_ns)
        if isinstance(motion, DemandedMotion):
            commands = PlantCommands(setpoint, demanded=motion)
        else:
            commands = PlantCommands(setpoint, wheels=motion)
        outputs = self.plant.step(commands, self.plant.step_s)
        self.steps += 1
        self._last_progress_wall_ns = time.monotonic_ns()
        self._publish(outputs, self.steps * self.step_ns)
        if self.duration_ns > 0 and self.steps * self.step_ns >= self.duration_ns:
            self._complete()

    def _complete(self) -> None:
        if self.run_complete:
            return
        deadline = time.monotonic() + ACK_TIMEOUT_S
        for publisher in self.publishers:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            publisher.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9)))
        self.get_logger().info(
            f'run complete at {self.steps * self.step_ns / 1e9:.3f} s simulated time '
            f'({self.steps} steps, {self.lockstep_timeouts} lockstep timeouts)')
        self.run_complete = True

    def _on_watchdog(self) -> None:
        now = time.monotonic_ns()
        if not self._started:
            unmatched = self._unmatched_endpoints(now)
            if not unmatched:
                self._start()
            elif now - self._created_wall_ns > self.config.start_timeout_s * 1e9:
                self.get_logger().warning(
                    f'starting after {(now - self._created_wall_ns) / 1e9:.1f} s with '
                    f'endpoints still unmatched: {"; ".join(unmatched)}')
                self._start()
            return
        if self.run_complete or not self.lockstep:
            return
        if now - self._last_progress_wall_ns > self.config.lockstep_timeout_s * 1e9:
            step_ns = self.steps * self.step_ns
            missing = [item.topic for item in self.inputs if not item.inbox.ready(step_ns)]
            self.lockstep_timeouts += 1
            self.get_logger().warning(
                f'lockstep timeout at {step_ns / 1e9:.3f} s: holding the last '
                f'{", ".join(missing)}', throttle_duration_sec=1.0)
            self._step()
            self._advance()

    def _on_realtime_tick(self) -> None:
        if self.run_complete or not self._started:
            return
        target = (time.monotonic_ns() - self._start_wall_ns) // self.step_ns
        behind = target - self.steps
        limit = round(REALTIME_MAX_CATCH_UP_S * 1e9 / self.step_ns)
        if behind > limit:
            self.realtime_overruns += 1
            self._start_wall_ns += (behind - limit) * self.step_ns
            behind = limit
        for _ in range(behind):
            self._step()
            if self.run_complete:
                break

    # -- diagnostics --------------------------------------------------------------------------

    def _input_status(self, item: _Input) -> tuple[str, str, dict[str, str]]:
        rejected = item.rejected_or_dropped
        now_ns = self.steps * self.step_ns
        # Stale: the input is due and nothing was accepted for 0.1 s of simulated time, or for
        # the lockstep timeout of wall time (a dead producer stops simulated time in lockstep).
        silent_ns = time.monotonic_ns() - (item.last_accept_wall_ns or self._start_wall_ns)
        stale = (self._started and item.inbox.required_stamp(now_ns) is not None
                 and (item.guard.is_stale(now_ns)
                      or silent_ns > self.config.lockstep_timeout_s * 1e9))
        values = item.summary()
        values['stale'] = 'yes' if stale else 'no'
        level = 'warn' if rejected or item.held_steps or stale else 'ok'
        message = (f'{rejected} rejected, {item.replaced} replaced, {item.held_steps} held'
                   f'{", stale" if stale else ""}'
                   if level == 'warn' else f'{item.guard.accepted} accepted')
        return level, message, values

    def _lockstep_status(self) -> tuple[str, str, dict[str, str]]:
        values = {'time mode': self.run.time_mode, 'steps': str(self.steps),
                  'simulated time s': f'{self.steps * self.step_ns / 1e9:.3f}',
                  'started': str(self._started), 'run complete': str(self.run_complete),
                  'lockstep timeouts': str(self.lockstep_timeouts),
                  'realtime overruns': str(self.realtime_overruns)}
        for item in self.inputs:
            values[f'lockstep timeouts {item.topic}'] = str(item.timeouts)
        if self.lockstep and self._started and not self.run_complete:
            step_ns = self.steps * self.step_ns
            values['waiting for'] = ', '.join(
                f'{item.topic} @ {item.inbox.required_stamp(step_ns)} ns'
                for item in self.inputs if not item.inbox.ready(step_ns))
        level = 'warn' if self.lockstep_timeouts or self.realtime_overruns else 'ok'
        return level, f'{self.lockstep_timeouts} lockstep timeouts', values

    def _saturation_status(self) -> tuple[str, str, dict[str, str]]:
        counts = self.plant.hexapod.saturation_counts
        values = {f'{dof} {limit} steps': str(int(counts[row, column]))
                  for row, limit in enumerate(_LIMIT_NAMES)
                  for column, dof in enumerate(DOF_NAMES)}
        recent = counts - self._saturation_reported
        self._saturation_reported = counts.copy()
        active = [f'{DOF_NAMES[column]} {_LIMIT_NAMES[row]}'
                  for row, column in zip(*np.nonzero(recent), strict=True)]
        if active:
            return 'warn', 'limits reached since the last report: ' + ', '.join(active), values
        return 'ok', 'no limit reached since the last report', values

    def _rate_status(self) -> tuple[str, str, dict[str, str]]:
        now = time.monotonic_ns()
        then, steps = self._rate_mark
        if now > then:
            self._steps_per_s = (self.steps - steps) / ((now - then) / 1e9)
        self._rate_mark = (now, self.steps)
        factor = self._steps_per_s * self.step_ns / 1e9
        return 'ok', f'{self._steps_per_s:.0f} steps/s ({factor:.2f} x real time)', {
            'steps per second': f'{self._steps_per_s:.1f}', 'real-time factor': f'{factor:.3f}'}

    def close(self) -> None:
        self.contract_publishers.write_counts(self.run.directory)


def _setpoint_from_message(message: Any) -> np.ndarray:
    p, q = message.pose.position, message.pose.orientation
    return check_hexapod_setpoint([p.x, p.y, p.z, *rpy_from_quaternion(q.x, q.y, q.z, q.w)])


def _wheels_from_message(message: Any) -> WheelCommands:
    return check_wheel_commands(WheelCommands(
        np.array(message.steering_angle_rad, dtype=float),
        np.array(message.steering_rate_radps, dtype=float),
        np.array(message.drive_torque_nm, dtype=float)))


def _demanded_from_message(message: Any) -> DemandedMotion:
    accel = message.accel
    return check_demanded_motion(DemandedMotion(np.array([accel.linear.x, accel.linear.y]),
                                                accel.angular.z))


def _version() -> str:
    try:
        from importlib.metadata import PackageNotFoundError, version

        return version('wmds_sim')
    except (ImportError, PackageNotFoundError):
        return 'unknown'


NODE_CLASS = PlantNode


def main() -> int:
    return main_for(PlantNode, 'plant')


if __name__ == '__main__':
    sys.exit(main())
