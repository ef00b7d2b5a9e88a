"""hexapod_controller: the hexapod vertical-dynamics controller (core: ``hexapod_controller``).

Triggered by ``imu/subject`` (1 kHz, latency 0, ``docs/node-graph.md``): for every subject-IMU
stamp ``t_k`` the node steps the core controller once with the inputs the lockstep rule selects
and publishes ``hexapod/setpoint`` stamped ``t_k`` (HTP pose as position + quaternion of
roll/pitch/yaw, commanded accelerations, per-DoF mode; ``MODE_SAFE`` while the safety supervisor
ramps to neutral).

Inputs and when a step waits for them (lockstep):

===================  ======  =======  ========================================================
input                period  latency  required when
===================  ======  =======  ========================================================
``imu/subject``      1 ms    0        always (the trigger)
``imu/base``         1 ms    0        a DoF runs ``olc`` (the HBP motion it compensates)
``hexapod/state``    1 ms    0        a DoF runs ``clc`` or ``preview``: the washout (7.36)
                                      acts on the actual stroke and the heave measurement
                                      removes gravity along the actual HTP tilt
``motion/tilt``      10 ms   10 ms    always (every mode follows the tilt coordination)
``odom``             10 ms   0        a DoF runs ``preview`` (road heights ahead of the wheels)
===================  ======  =======  ========================================================

An input that is not required is neither waited for nor used: the core gets its neutral default,
so the output does not depend on when such samples arrive (in the modes that do not need them
the core does not read them). Every input is screened by an :class:`InputGuard` (contract bounds
and frame, NaN/Inf, stamps going backwards); rejected samples are counted in ``/diagnostics`` and
never reach the core.

Lockstep: one set-point per 1-ms grid stamp from the first accepted subject sample on, in stamp
order. Of two samples of one input with one stamp the first wins (the second is dropped and counted
``late``), so the outcome does not depend on delivery timing. A subject stamp whose sample was
rejected (a later one has arrived, so it can never come) is stepped with ``valid = False`` (the
core holds the command and, after ``stale_timeout_s`` of such steps, ramps to neutral); another
required input whose sample was rejected is replaced by its last accepted sample (counted
``held``). Gaps longer than :data:`MAX_FILL_STEPS` are not filled (counted). When the plant's
stream stops, the node publishes nothing for stamps it has no input for; a steady (wall-clock)
timer reports the input stale in diagnostics after ``plant.lockstep_timeout_s`` (or
``hexapod_controller.stale_timeout_s`` if longer; a shorter silence is a slow machine, and the
50 ms of the realtime default made a lockstep soak on a saturated machine log hundreds of stale
warnings for a healthy graph). A plant that is alive steps at least once per
``plant.lockstep_timeout_s`` (it holds missing commands), so after
:data:`TIME_MASTER_LOST_TIMEOUTS` such timeouts of silence before the end of the run the time
master is taken as lost: the node then steps the core with ``valid = False`` at the controller
rate, as in realtime, so the set-point ramps to neutral within the hexapod limits (stamps continue
the 1-ms grid from the last output). A subject sample newer than the last output ends that; older
ones are dropped (``late``).

Realtime (hardware in the loop): every accepted subject sample is stepped at once with the newest
other inputs. If no valid subject sample arrives for ``stale_timeout_s`` of wall time, the steady
timer steps the core with ``valid = False`` at the controller rate (stamps continuing the 1-ms
grid), so the supervisor ramps the set-point to neutral within the hexapod limits; the first valid
sample after that starts the supervisor's recovery.

Preview: the road ahead is built from ``road.*`` with ``surface_from_config(road, run.seed)``, the
same call and seed as the plant, and sampled under each wheel at ``t_k + look-ahead`` along the
odometry pose extrapolated with its twist (the planned trajectory of a constant-velocity
prediction over the ≈ 29 ms look-ahead). On hardware the same needs a surveyed road map
(``road.kind: grid_csv``) registered to the odometry frame.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any, NamedTuple

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from wmds_sim.core.hexapod import quaternion_from_rpy, rpy_from_quaternion
from wmds_sim.core.input_guard import InputGuard
from wmds_sim.core.lockstep import MISSING, Inbox
from wmds_sim.core.params import GRAVITY_MPS2, VehicleParams
from wmds_sim.core.plant import PlantConfig
from wmds_sim.core.road import RoadConfig, RoadError, surface_from_config
from wmds_sim.core.run import RunConfig
from wmds_sim.core.schema import ConfigError, load_yaml
from wmds_sim.ros_adapter.contract import load_contract
from wmds_sim.ros_adapter.diagnostics import DiagnosticsPublisher, guard_status
from wmds_sim.ros_adapter.messages import (
    QUATERNION_NORM_BOUNDS,
    imu_values,
    odom_guard,
    odom_values,
    stamp_ns,
    to_stamp,
)
from wmds_sim.ros_adapter.parameters import declare_config
from wmds_sim.ros_adapter.publishers import ContractPublishers, message_type, subscribe
from wmds_sim.ros_adapter.runner import main_for

from wmds_control.core.hexapod_controller import (
    ControllerInputs,
    HexapodCommand,
    HexapodControllerConfig,
    HexapodControllerError,
    controller_for_plant,
    parameter_file_for,
)

__all__ = ['HexapodControllerNode', 'main', 'setpoint_message']

_NS = 1_000_000_000
#: Plausible tilt-coordination command until the contract states bounds for ``motion/tilt``:
#: twice the hexapod's largest tilt stroke (20°, plant.hexapod) and 5 rad/s.
TILT_BOUNDS = {'angle': (-0.7, 0.7), 'rate': (-5.0, 5.0)}
#: Longest gap (steps) of the subject grid that lockstep fills with invalid steps; a longer jump
#: (a wild stamp) is not filled.
MAX_FILL_STEPS = 1000
#: Period of the steady watchdog timer (wall clock).
WATCHDOG_PERIOD_S = 0.005
#: Lockstep: plant lockstep timeouts of subject silence after which the plant is taken as dead.
#: Two, because a live plant steps (holding commands) once per timeout at the slowest, and
#: ordinary scheduling hiccups of a loaded machine last about 0.1 s.
TIME_MASTER_LOST_TIMEOUTS = 2.0
_ZERO3 = (0.0, 0.0, 0.0)
_GRAVITY3 = (0.0, 0.0, GRAVITY_MPS2)


class _Imu(NamedTuple):
    specific_force: tuple[float, float, float]
    angular_rate: tuple[float, float, float]


class _State(NamedTuple):
    pose: tuple[float, ...]       # x, y, z, roll, pitch, yaw
    velocity: tuple[float, ...]   # m/s, rad/s


class _Odom(NamedTuple):
    stamp_ns: int
    x: float
    y: float
    yaw: float
    vx: float   # base_link
    vy: float
    yaw_rate: float


def setpoint_message(message_class: type, stamp: int, frame_id: str,
                     command: HexapodCommand) -> Any:
    """``wmds_msgs/HexapodSetpoint`` of a core command (pose m/rad → position + quaternion)."""
    message = message_class()
    message.header.stamp = to_stamp(stamp)
    message.header.frame_id = frame_id
    x, y, z, roll, pitch, yaw = command.pose
    message.pose.position.x, message.pose.position.y, message.pose.position.z = x, y, z
    q = message.pose.orientation
    q.x, q.y, q.z, q.w = quaternion_from_rpy(roll, pitch, yaw)
    acc = command.acceleration
    linear, angular = message.commanded_acceleration.linear, message.commanded_acceleration.angular
    linear.x, linear.y, linear.z = acc[0], acc[1], acc[2]
    angular.x, angular.y, angular.z = acc[3], acc[4], acc[5]
    message.mode = [int(mode) for mode in command.mode]
    return message


class HexapodControllerNode(Node):
    def __init__(self, node_name: str = 'hexapod_controller') -> None:
        super().__init__(node_name)
        self.run = declare_config(self, RunConfig, prefix='run.')
        self.vehicle = declare_config(self, VehicleParams, prefix='vehicle.')
        self.plant = declare_config(self, PlantConfig, prefix='plant.')
        self.config = declare_config(self, HexapodControllerConfig, prefix='hexapod_controller.')
        modes = {self.config.mode(dof) for dof in ('heave', 'roll', 'pitch')}
        self.preview = 'preview' in modes
        self.road = declare_config(self, RoadConfig, prefix='road.') if self.preview else None
        self.lockstep = self.run.time_mode == 'lockstep'
        self.parameter_file = parameter_file_for(self.config, self.plant)
        try:
            self.controller = controller_for_plant(self.config, self.plant)
        except (HexapodControllerError, ConfigError, OSError) as err:
            msg = f'{node_name}.hexapod_controller.parameter_file: {err}'
            raise ConfigError(msg) from None
        header = load_yaml(self.parameter_file)
        designed_for = (header.get('system'), header.get('tyre'))
        self.design_mismatch = designed_for != (self.plant.vertical.model,
                                                self.plant.vertical.tyre)
        if self.design_mismatch:
            self.get_logger().warning(
                f'{self.parameter_file.name} was designed for {designed_for[0]} '
                f'{designed_for[1]}, the plant is {self.plant.vertical.model} '
                f'{self.plant.vertical.tyre}')
        self.period_ns = round(_NS / self.config.rate_hz)
        self.dt_s = self.period_ns / _NS
        if self.plant.imu_subject.rate_hz != self.config.rate_hz:
            msg = (f'{node_name}.hexapod_controller.rate_hz: the controller steps once per '
                   f'subject-IMU sample, so it must equal plant.imu_subject.rate_hz '
                   f'({self.plant.imu_subject.rate_hz!r} Hz), got {self.config.rate_hz!r} Hz')
            raise ConfigError(msg)
        contract = load_contract()
        self.required = {'imu/base': 'olc' in modes, 'hexapod/state': bool(
            modes & {'clc', 'preview'}), 'motion/tilt': True, 'odom': self.preview}
        self.input_guards: dict[str, InputGuard] = {}
        self.inboxes: dict[str, Inbox] = {}
        # In lockstep a live plant steps at least once per plant.lockstep_timeout_s (it holds a
        # missing command), so a shorter silence is a slow machine, not a stale input.
        self.stale_after_s = (max(self.config.stale_timeout_s, self.plant.lockstep_timeout_s)
                              if self.lockstep else self.config.stale_timeout_s)
        for topic, default in (('imu/subject', _Imu(_GRAVITY3, _ZERO3)),
                               ('imu/base', _Imu(_GRAVITY3, _ZERO3)),
                               ('hexapod/state', _State((0.0,) * 6, (0.0,) * 6))):
            spec = contract.topic(topic)
            bounds = dict(spec.plausible)
            if topic == 'hexapod/state':
                bounds['pose.orientation (norm)'] = QUATERNION_NORM_BOUNDS
            self.input_guards[topic] = InputGuard(topic, bounds=bounds,
                                                  stale_after_s=self.stale_after_s,
                                                  expected_frame=spec.frame_id)
            self.inboxes[topic] = Inbox(topic, period_ns=round(_NS / spec.rate_hz), latency_ns=0,
                                        default=default, lockstep=self.lockstep)
        tilt = contract.topic('motion/tilt')
        tilt_period_ns = round(_NS / tilt.rate_hz)
        self.input_guards['motion/tilt'] = InputGuard('motion/tilt', bounds=TILT_BOUNDS,
                                                      stale_after_s=max(self.stale_after_s, 0.1),
                                                      expected_frame=tilt.frame_id)
        self.inboxes['motion/tilt'] = Inbox('motion/tilt', period_ns=tilt_period_ns,
                                            latency_ns=tilt_period_ns, default=(0.0,) * 4,
                                            lockstep=self.lockstep)
        self.surface = None
        if self.preview:
            odom = contract.topic('odom')
            self.input_guards['odom'] = odom_guard()
            self.inboxes['odom'] = Inbox('odom', period_ns=round(_NS / odom.rate_hz),
                                         latency_ns=0, default=_Odom(0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                                                     0.0),
                                         lockstep=self.lockstep)
            try:
                self.surface = surface_from_config(self.road, self.run.seed)
            except RoadError as err:
                msg = f'{node_name}.road: {err}'
                raise ConfigError(msg) from None
            self.wheels = np.array(self.vehicle.wheel_positions_m())
        self.counts = {'steps': 0, 'invalid_steps': 0, 'off_grid': 0, 'gaps_not_filled': 0,
                       'late': 0, 'safe_steps': 0, 'stale_events': 0, 'time_master_lost': 0,
                       **{f'held {topic}': 0 for topic in self.inboxes if topic != 'imu/subject'},
                       **{f'late {topic}': 0 for topic in self.inboxes if topic != 'imu/subject'}}
        self._last_pushed_ns: dict[str, int] = {}
        # (wall time, last output stamp) when the lockstep time master was taken as lost.
        self._master_lost_at: tuple[float, int] | None = None
        self._next_ns: int | None = None       # next grid stamp to compute (lockstep)
        self._last_subject_ns: int | None = None
        self._last_output_ns: int | None = None
        self._last_subject_wall = time.monotonic()
        self._input_stale = False
        self._last_command: HexapodCommand | None = None
        self.frame_id = contract.topic('hexapod/setpoint').frame_id
        self._setpoint_type = message_type(contract.topic('hexapod/setpoint').type)
        self.outputs = ContractPublishers(self, 'hexapod_controller', contract=contract)
        self._input_subscriptions = [
            subscribe(self, 'imu/subject', self._on_subject, contract=contract),
            subscribe(self, 'imu/base', lambda m: self._on_imu('imu/base', m), contract=contract),
            subscribe(self, 'hexapod/state', self._on_state, contract=contract),
            subscribe(self, 'motion/tilt', self._on_tilt, contract=contract)]
        if self.preview:
            self._input_subscriptions.append(subscribe(self, 'odom', self._on_odom,
                                                       contract=contract))
        self._watchdog = self.create_timer(WATCHDOG_PERIOD_S, self._on_watchdog,
                                           clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.diagnostics = DiagnosticsPublisher(self)
        for topic, guard in self.input_guards.items():
            self.diagnostics.add(f'{topic} input', lambda topic=topic, guard=guard: guard_status(
                guard, self._now_ns(), **self._dropped(topic)))
        self.diagnostics.add('safety', self._safety_status)
        self.diagnostics.add('lockstep', self._lockstep_status)
        self.get_logger().info(
            f'hexapod controller ready: modes {self.config.mode_heave}/{self.config.mode_roll}/'
            f'{self.config.mode_pitch}, {self.plant.vertical.model} {self.plant.vertical.tyre}, '
            f'{self.parameter_file.name}, {self.run.time_mode}')

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _dropped(self, topic: str) -> dict[str, int]:
        """The node's own drop counters of one input (for its diagnostics status)."""
        if topic == 'imu/subject':
            return {'off_grid': self.counts['off_grid'], 'late': self.counts['late']}
        return {'late': self.counts[f'late {topic}']}

    # -- inputs --------------------------------------------------------------------------------

    def _screen(self, topic: str, message: Any, values: dict[str, Any]) -> int | None:
        """The stamp of an accepted sample, or None (rejected and counted)."""
        stamp = stamp_ns(message.header.stamp)
        if self.input_guards[topic].check(stamp, values, now_ns=self._now_ns(),
                                    frame_id=message.header.frame_id) is not None:
            return None
        return stamp

    def _admit(self, topic: str, stamp: int | None) -> bool:
        """A screened sample of a non-trigger input, unless its stamp repeats (first wins)."""
        if stamp is None:
            return False
        last = self._last_pushed_ns.get(topic)
        if last is not None and stamp <= last:
            self.counts[f'late {topic}'] += 1
            return False
        self._last_pushed_ns[topic] = stamp
        return True

    def _on_imu(self, topic: str, message: Any) -> None:
        stamp = self._screen(topic, message, imu_values(message))
        if not self._admit(topic, stamp):
            return
        a, w = message.linear_acceleration, message.angular_velocity
        self.inboxes[topic].push(stamp, _Imu((a.x, a.y, a.z), (w.x, w.y, w.z)))
        if self.lockstep:
            self._drain()

    def _on_state(self, message: Any) -> None:
        p, q = message.pose.position, message.pose.orientation
        v, w = message.velocity.linear, message.velocity.angular
        values = {'pose.position': (p.x, p.y, p.z), 'pose.orientation': (q.x, q.y, q.z, q.w),
                  'pose.orientation (norm)': math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z
                                                       + q.w * q.w),
                  'velocity.linear': (v.x, v.y, v.z), 'velocity.angular': (w.x, w.y, w.z)}
        stamp = self._screen('hexapod/state', message, values)
        if not self._admit('hexapod/state', stamp):
            return
        pose = (p.x, p.y, p.z, *rpy_from_quaternion(q.x, q.y, q.z, q.w))
        self.inboxes['hexapod/state'].push(stamp, _State(pose, (v.x, v.y, v.z, w.x, w.y, w.z)))
        if self.lockstep:
            self._drain()

    def _on_tilt(self, message: Any) -> None:
        values = {'angle': (message.roll_rad, message.pitch_rad),
                  'rate': (message.roll_rate_radps, message.pitch_rate_radps)}
        stamp = self._screen('motion/tilt', message, values)
        if not self._admit('motion/tilt', stamp):
            return
        self.inboxes['motion/tilt'].push(stamp, (message.roll_rad, message.pitch_rad,
                                                 message.roll_rate_radps,
                                                 message.pitch_rate_radps))
        if self.lockstep:
            self._drain()

    def _on_odom(self, message: Any) -> None:
        stamp = self._screen('odom', message, odom_values(message))
        if not self._admit('odom', stamp):
            return
        pose, twist = message.pose.pose, message.twist.twist
        q = pose.orientation
        _, _, yaw = rpy_from_quaternion(q.x, q.y, q.z, q.w)
        self.inboxes['odom'].push(stamp, _Odom(stamp, pose.position.x, pose.position.y, yaw,
                                               twist.linear.x, twist.linear.y, twist.angular.z))
        if self.lockstep:
            self._drain()

    def _on_subject(self, message: Any) -> None:
        stamp = self._screen('imu/subject', message, imu_values(message))
        if stamp is None:
            return
        if stamp % self.period_ns:
            self.counts['off_grid'] += 1
            return
        if self._last_subject_ns is not None and stamp <= self._last_subject_ns:
            self.counts['late'] += 1   # a repeated stamp: the first sample wins
            return
        ramped = not self.lockstep or self._master_lost_at is not None
        if ramped and self._last_output_ns is not None and stamp <= self._last_output_ns:
            self.counts['late'] += 1   # the watchdog already stepped past it
            return
        if self._master_lost_at is not None:
            # The time master is back: lockstep resumes after the ramp's last output.
            self._master_lost_at = None
            self._next_ns = stamp
            self.inboxes['imu/subject'].take(stamp)
        self._last_subject_ns = stamp
        self._last_subject_wall = time.monotonic()
        self._input_stale = False
        a, w = message.linear_acceleration, message.angular_velocity
        sample = _Imu((a.x, a.y, a.z), (w.x, w.y, w.z))
        if not self.lockstep:
            self._step(stamp, sample, True, {topic: inbox.take(stamp)
                                             for topic, inbox in self.inboxes.items()
                                             if topic != 'imu/subject'})
            return
        if self._next_ns is None:
            self._next_ns = stamp
        elif stamp - self._next_ns > MAX_FILL_STEPS * self.period_ns:
            self.counts['gaps_not_filled'] += 1
            self._next_ns = stamp
            self.inboxes['imu/subject'].take(stamp)   # drop what the jump skipped
        self.inboxes['imu/subject'].push(stamp, sample)
        self._drain()

    # -- lockstep ------------------------------------------------------------------------------

    def _drain(self) -> None:
        """Compute every pending grid step whose inputs are decided, in stamp order."""
        while self._next_ns is not None and self._last_subject_ns is not None and \
                self._next_ns <= self._last_subject_ns:
            step = self._next_ns
            others: dict[str, Any] = {}
            held = []
            for topic, inbox in self.inboxes.items():
                if topic == 'imu/subject':
                    continue
                if not self.required[topic]:
                    inbox.take(step)   # unread input (e.g. imu/base outside olc): keep it empty
                    others[topic] = inbox.default
                    continue
                sample, was_held = inbox.take_or_hold(step)
                if sample is MISSING:
                    return   # not arrived yet: wait (what was taken stays for this step)
                others[topic] = sample
                if was_held:
                    held.append(topic)
            subject, rejected = self.inboxes['imu/subject'].take_or_hold(step)
            for topic in held:
                self.counts[f'held {topic}'] += 1
            self._step(step, subject, not rejected, others)
            self._next_ns = step + self.period_ns

    # -- step ----------------------------------------------------------------------------------

    def _preview_heights(self, step_ns: int, odom: _Odom) -> tuple[float, float, float]:
        ahead = (step_ns - odom.stamp_ns) * 1e-9 + self.controller.preview_lookahead_s
        yaw0 = odom.yaw
        vx = odom.vx * math.cos(yaw0) - odom.vy * math.sin(yaw0)
        vy = odom.vx * math.sin(yaw0) + odom.vy * math.cos(yaw0)
        yaw = yaw0 + odom.yaw_rate * ahead
        x0, y0 = odom.x + vx * ahead, odom.y + vy * ahead
        c, s = math.cos(yaw), math.sin(yaw)
        xs = x0 + c * self.wheels[:, 0] - s * self.wheels[:, 1]
        ys = y0 + s * self.wheels[:, 0] + c * self.wheels[:, 1]
        heights = self.surface.sample(xs, ys).height_m
        return tuple(float(h) for h in heights)

    def _step(self, step_ns: int, subject: _Imu, valid: bool, others: dict[str, Any]) -> None:
        base, state, tilt = others['imu/base'], others['hexapod/state'], others['motion/tilt']
        heights = None
        if self.preview:
            heights = self._preview_heights(step_ns, others['odom'])
        inputs = ControllerInputs(step_ns * 1e-9, valid, subject.specific_force,
                                  subject.angular_rate, base.specific_force, base.angular_rate,
                                  tilt, state.pose, state.velocity, heights)
        self._publish(step_ns, self.controller.step(inputs, self.dt_s), valid)

    def _publish(self, step_ns: int, command: HexapodCommand, valid: bool) -> None:
        self.counts['steps'] += 1
        self.counts['invalid_steps'] += int(not valid)
        if self.controller.supervisor.safe:
            self.counts['safe_steps'] += 1
        self._last_command = command
        self._last_output_ns = step_ns
        self.outputs['hexapod/setpoint'].publish(
            setpoint_message(self._setpoint_type, step_ns, self.frame_id, command))

    # -- watchdog ------------------------------------------------------------------------------

    def _on_watchdog(self) -> None:
        """Steady-clock staleness of the subject stream; realtime: keep stepping while stale."""
        silent_s = time.monotonic() - self._last_subject_wall
        # The launcher starts the lockstep plant last, once this node is ready: silence before
        # its first sample is the start-up, not a stale input.
        if silent_s <= self.stale_after_s or (self.lockstep and self._last_subject_ns is None):
            return
        if not self._input_stale:
            self._input_stale = True
            self.counts['stale_events'] += 1
            self.get_logger().warning(
                f'imu/subject stale: no valid sample for {silent_s:.3f} s'
                + ('' if self.lockstep else '; ramping the hexapod to neutral'))
        if self._last_output_ns is None:
            return
        if self.lockstep:
            due_ns = self._lockstep_ramp_due_ns(silent_s)
            if due_ns is None:
                return
        else:
            due_ns = self._last_subject_ns + round(silent_s * _NS)
        # The controller periods that elapsed since the last step, stepped invalid so the
        # supervisor ramps to neutral at the controller rate.
        steps = min((due_ns - self._last_output_ns) // self.period_ns, MAX_FILL_STEPS)
        hold = self.inboxes['imu/subject'].default   # not read: the step is invalid
        for _ in range(int(steps)):
            step = self._last_output_ns + self.period_ns
            # Lockstep inboxes would wait for samples that never come: use the last ones.
            others = {topic: inbox.hold_last() if self.lockstep else inbox.take(step)
                      for topic, inbox in self.inboxes.items() if topic != 'imu/subject'}
            self._step(step, hold, False, others)

    def _lockstep_ramp_due_ns(self, silent_s: float) -> int | None:
        """Stamp the lockstep ramp has reached by now, or None while the plant may be alive."""
        if self._master_lost_at is None:
            run_end_ns = round(self.run.duration_s * _NS)
            finished = run_end_ns > 0 and self._last_subject_ns is not None and \
                self._last_subject_ns >= run_end_ns - self.period_ns
            if finished or silent_s <= TIME_MASTER_LOST_TIMEOUTS * self.plant.lockstep_timeout_s:
                return None
            self._master_lost_at = (time.monotonic(), self._last_output_ns)
            self.counts['time_master_lost'] += 1
            self.get_logger().error(
                f'imu/subject silent for {silent_s:.1f} s: the plant is taken as lost; ramping '
                'the hexapod to neutral')
        lost_wall, lost_ns = self._master_lost_at
        return lost_ns + round((time.monotonic() - lost_wall) * _NS)

    # -- diagnostics ---------------------------------------------------------------------------

    def _safety_status(self) -> tuple[str, str, dict[str, str]]:
        info = self.controller.diagnostics()
        values = {key: str(value) for key, value in info.items() if key != 'limiters'}
        for dof, limiter in info['limiters'].items():
            values[f'{dof} set-point'] = f"{limiter['position']:.6g}"
        values['subject input stale'] = 'yes' if self._input_stale else 'no'
        values['safe steps'] = str(self.counts['safe_steps'])
        values['stale events'] = str(self.counts['stale_events'])
        values['parameter file'] = str(self.parameter_file)
        values['design matches the plant'] = 'no' if self.design_mismatch else 'yes'
        values['time master lost'] = 'yes' if self._master_lost_at is not None else 'no'
        if self._input_stale:
            ramping = not self.lockstep or self._master_lost_at is not None
            what = 'ramping to neutral' if ramping else 'no output (lockstep)'
            return 'error', f'imu/subject stale: {what}', values
        if self.controller.supervisor.safe:
            return 'warn', f'safe state: {info["state"]} ({info["reason"]})', values
        if self.design_mismatch:
            return 'warn', f'state {info["state"]}; the design is for another plant', values
        return 'ok', f'state {info["state"]}', values

    def _lockstep_status(self) -> tuple[str, str, dict[str, str]]:
        values = {'mode': self.run.time_mode, 'next step ns': str(self._next_ns),
                  **{key: str(value) for key, value in self.counts.items()},
                  **{f'required {topic}': 'yes' if need else 'no'
                     for topic, need in self.required.items()},
                  **{f'waiting {topic}': str(len(inbox)) for topic, inbox in
                     self.inboxes.items()}}
        held = sum(value for key, value in self.counts.items() if key.startswith('held'))
        dropped = self.counts['off_grid'] + self.counts['late'] + self.counts['gaps_not_filled']
        level = 'warn' if held or dropped or self.counts['invalid_steps'] else 'ok'
        return level, (f"{self.counts['steps']} steps, {self.counts['invalid_steps']} invalid, "
                       f'{held} held, {dropped} dropped'), values

    def close(self) -> None:
        self.outputs.write_counts(self.run.directory)


NODE_CLASS = HexapodControllerNode


def main() -> int:
    return main_for(HexapodControllerNode, 'hexapod_controller')


if __name__ == '__main__':
    sys.exit(main())
