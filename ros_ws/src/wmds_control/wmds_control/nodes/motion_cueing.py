"""motion_cueing: the classical washout of :mod:`wmds_control.core.motion_cueing` on the odometry.

Triggered by ``odom`` (100 Hz, latency 0, ``docs/node-graph.md``): for the odometry sample stamped
``t_j`` the node takes the virtual vehicle's demand at scenario time ``t_j``, steps the cueing by
one odometry period with the *measured* platform state (position washout, direction-rate limit
and boundary guard act on the odometry) and publishes, all stamped ``t_j``:

- ``motion/demanded_acceleration`` (AccelStamped, base_link): platform acceleration x, y and yaw
  acceleration (angular z),
- ``motion/tilt`` (TiltCommand): tilt-coordination roll/pitch and their rates,
- ``motion/reference_specific_force`` (Vector3Stamped, subject_link): a_ref of the Weber ratio,
  the horizontal specific force the *commanded* platform acceleration and tilt produce at the
  subject (subject frame, what a perfect plant delivers; z = 0), ``CueingSample.cue_force``.

Scenario: built at start-up from ``scenario.*`` and the master seed ``run.seed``. The urban
course's generator is ``numpy.random.default_rng(run.seed + scenario.seed_offset)`` (a
``SeedSequence`` with an empty spawn key, independent of the plant's and the road's streams,
which all carry a spawn key); the other kinds are deterministic. In lockstep the scenario time of
a step is its stamp (the plant's time starts at 0); in realtime it is the time since the first
accepted odometry sample. After the end of the scenario the vehicle demands nothing.

Lockstep: strictly one output per odometry stamp, in stamp order, on the 10 ms grid. A stamp whose
sample was rejected (the next one has already arrived, so it can never come) is computed with the
last accepted odometry and counted (``held``); samples off the grid or not newer than the last
accepted one are dropped and counted (of two samples with one stamp the first wins, so the outcome
does not depend on delivery timing). Realtime: each accepted sample is processed at once.
"""

from __future__ import annotations

import math
import sys
from typing import Any

from rclpy.node import Node
from wmds_sim.core.hexapod import rpy_from_quaternion
from wmds_sim.core.lockstep import MISSING, Inbox
from wmds_sim.core.params import VehicleParams
from wmds_sim.core.platform import wheel_positions
from wmds_sim.core.run import RunConfig
from wmds_sim.core.schema import ConfigError
from wmds_sim.ros_adapter.contract import load_contract
from wmds_sim.ros_adapter.diagnostics import DiagnosticsPublisher, guard_status, outputs_status
from wmds_sim.ros_adapter.messages import odom_guard, odom_values, stamp_ns, to_stamp
from wmds_sim.ros_adapter.parameters import declare_config
from wmds_sim.ros_adapter.publishers import ContractPublishers, message_type, subscribe
from wmds_sim.ros_adapter.runner import main_for

from wmds_control.core.motion_cueing import (
    CueingSample,
    MotionCueing,
    MotionCueingConfig,
    PlatformState,
    VehicleSample,
)
from wmds_control.core.scenario import ScenarioConfig, ScenarioError, demand_at, make_scenario

__all__ = ['MotionCueingNode', 'main', 'platform_state']

_NS = 1_000_000_000

def platform_state(message: Any) -> PlatformState:
    """Odometry -> the cueing's measured platform state (yaw from the quaternion, ZYX)."""
    pose, twist = message.pose.pose, message.twist.twist
    q = pose.orientation
    # Scale-invariant yaw of the ZYX Euler angles (exact for a planar rotation about z).
    yaw = rpy_from_quaternion(q.x, q.y, q.z, q.w)[2]
    return PlatformState(position_x_m=pose.position.x, position_y_m=pose.position.y, yaw_rad=yaw,
                         velocity_x_mps=twist.linear.x, velocity_y_mps=twist.linear.y)


class MotionCueingNode(Node):
    def __init__(self, node_name: str = 'motion_cueing') -> None:
        super().__init__(node_name)
        self.run = declare_config(self, RunConfig, prefix='run.')
        self.scenario_config = declare_config(self, ScenarioConfig, prefix='scenario.')
        self.config = declare_config(self, MotionCueingConfig, prefix='motion_cueing.')
        try:
            self.scenario = make_scenario(self.scenario_config, seed=self.run.seed)
        except ScenarioError as err:
            msg = f'{node_name}.scenario: {err}'
            raise ConfigError(msg) from None
        # The direction-rate limit bounds the steering rate of the platform's wheels.
        vehicle = declare_config(self, VehicleParams, prefix='vehicle.')
        self.cueing = MotionCueing(self.config,
                                   wheel_positions_m=wheel_positions(vehicle.wheel_distance_m))
        contract = load_contract()
        odom = contract.topic('odom')
        self.period_ns = round(_NS / odom.rate_hz)
        self.dt_s = self.period_ns / _NS
        self.lockstep = self.run.time_mode == 'lockstep'
        self.frames = {topic: contract.topic(topic).frame_id for topic in (
            'motion/demanded_acceleration', 'motion/tilt', 'motion/reference_specific_force')}
        self.odom_guard = odom_guard()
        self.odom_inbox: Inbox[PlatformState] = Inbox(
            'odom', period_ns=self.period_ns, latency_ns=0,
            default=PlatformState(0.0, 0.0, 0.0, 0.0, 0.0), lockstep=self.lockstep)
        self.counts = {'steps': 0, 'held': 0, 'off_grid': 0, 'late': 0, 'beyond_scenario': 0,
                       'boundary_guard': 0, 'direction_governed': 0}
        self._next_ns: int | None = None
        self._last_pushed_ns: int | None = None
        self._origin_ns: int | None = None
        self._scenario_end_s = float(self.scenario.time_s[-1])
        self.last_cue: CueingSample | None = None
        self._accel_type = message_type(contract.topic('motion/demanded_acceleration').type)
        self._tilt_type = message_type(contract.topic('motion/tilt').type)
        self._force_type = message_type(contract.topic('motion/reference_specific_force').type)
        self.outputs = ContractPublishers(self, 'motion_cueing', contract=contract)
        self._odom_subscription = subscribe(self, 'odom', self._on_odom, contract=contract)
        self.diagnostics = DiagnosticsPublisher(self)
        self.diagnostics.add('odom input', lambda: guard_status(
            self.odom_guard, self.get_clock().now().nanoseconds,
            off_grid=self.counts['off_grid'], late=self.counts['late']))
        self.diagnostics.add('lockstep', self._lockstep_status)
        self.diagnostics.add('cueing', self._cueing_status)
        self.diagnostics.add('outputs', lambda: outputs_status(self.outputs))
        self.get_logger().info(
            f'motion cueing ready: scenario {self.scenario_config.kind} '
            f'({self._scenario_end_s:.1f} s, seed {self.scenario.seed}), scaling '
            f'{self.config.scaling}, {self.run.time_mode}')

    # -- input ---------------------------------------------------------------------------------

    def _on_odom(self, message: Any) -> None:
        stamp = stamp_ns(message.header.stamp)
        if self.odom_guard.check(stamp, odom_values(message),
                                 now_ns=self.get_clock().now().nanoseconds,
                                 frame_id=message.header.frame_id) is not None:
            return
        state = platform_state(message)
        if not self.lockstep:
            if self._origin_ns is None:
                self._origin_ns = stamp
            self._step(stamp, (stamp - self._origin_ns) / _NS, state)
            return
        if stamp % self.period_ns:
            self.counts['off_grid'] += 1
            return
        if self._last_pushed_ns is not None and stamp <= self._last_pushed_ns:
            # A repeated stamp: the first sample wins, whenever its step is computed.
            self.counts['late'] += 1
            return
        if self._next_ns is None:
            self._next_ns = stamp
        self._last_pushed_ns = stamp
        self.odom_inbox.push(stamp, state)
        self._drain()

    def _drain(self) -> None:
        """Compute every pending step whose odometry is decided, in stamp order."""
        while self._next_ns is not None:
            step_ns = self._next_ns
            state = self.odom_inbox.take(step_ns)
            if state is MISSING:
                if not len(self.odom_inbox):
                    return  # wait for it
                # A later sample is there: this one was rejected and can never come.
                state = self.odom_inbox.hold_last()
                self.counts['held'] += 1
            self._step(step_ns, step_ns / _NS, state)
            self._next_ns = step_ns + self.period_ns

    # -- step ----------------------------------------------------------------------------------

    def _step(self, step_ns: int, scenario_time_s: float, state: PlatformState) -> None:
        if scenario_time_s > self._scenario_end_s + 1e-9:
            self.counts['beyond_scenario'] += 1
        demand = VehicleSample(*demand_at(self.scenario, scenario_time_s))
        cue = self.cueing.step(demand, self.dt_s, platform=state)
        self.counts['steps'] += 1
        self.counts['boundary_guard'] += int(cue.guard_active)
        self.counts['direction_governed'] += int(cue.direction_governed)
        self.last_cue = cue
        stamp = to_stamp(step_ns)

        accel = self._accel_type()
        accel.header.stamp = stamp
        accel.header.frame_id = self.frames['motion/demanded_acceleration']
        accel.accel.linear.x = cue.accel_x_mps2
        accel.accel.linear.y = cue.accel_y_mps2
        accel.accel.angular.z = cue.yaw_accel_radps2
        self.outputs['motion/demanded_acceleration'].publish(accel)

        tilt = self._tilt_type()
        tilt.header.stamp = stamp
        tilt.header.frame_id = self.frames['motion/tilt']
        tilt.roll_rad = cue.roll_rad
        tilt.pitch_rad = cue.pitch_rad
        tilt.roll_rate_radps = cue.roll_rate_radps
        tilt.pitch_rate_radps = cue.pitch_rate_radps
        self.outputs['motion/tilt'].publish(tilt)

        force = self._force_type()
        force.header.stamp = stamp
        force.header.frame_id = self.frames['motion/reference_specific_force']
        force.vector.x = cue.cue_force_x_mps2
        force.vector.y = cue.cue_force_y_mps2
        self.outputs['motion/reference_specific_force'].publish(force)

    # -- diagnostics ---------------------------------------------------------------------------

    def _lockstep_status(self) -> tuple[str, str, dict[str, str]]:
        values = {'mode': self.run.time_mode, 'steps': str(self.counts['steps']),
                  'held': str(self.counts['held']), 'waiting samples': str(len(self.odom_inbox)),
                  'next step ns': str(self._next_ns)}
        level = 'warn' if self.counts['held'] else 'ok'
        return level, f'{self.counts["steps"]} steps, {self.counts["held"]} held', values

    def _cueing_status(self) -> tuple[str, str, dict[str, str]]:
        values = {'scenario': self.scenario_config.kind, 'scenario seed': str(self.scenario.seed),
                  'scenario duration s': repr(self._scenario_end_s),
                  'steps beyond scenario': str(self.counts['beyond_scenario']),
                  'boundary guard steps': str(self.counts['boundary_guard']),
                  'direction rate limited steps': str(self.counts['direction_governed'])}
        cue = self.last_cue
        if cue is not None:
            values.update({'position x m': f'{cue.position_x_m:.3f}',
                           'position y m': f'{cue.position_y_m:.3f}',
                           'tilt roll deg': f'{math.degrees(cue.roll_rad):.3f}',
                           'tilt pitch deg': f'{math.degrees(cue.pitch_rad):.3f}'})
        return 'ok', f'{self.counts["boundary_guard"]} steps braked by the boundary guard', values

    def close(self) -> None:
        self.outputs.write_counts(self.run.directory)


NODE_CLASS = MotionCueingNode


def main() -> int:
    return main_for(MotionCueingNode, 'motion_cueing')


if __name__ == '__main__':
    sys.exit(main())
