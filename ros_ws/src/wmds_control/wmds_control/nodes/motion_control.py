"""motion_control: tyre-force distribution and steering of :mod:`wmds_control.core.motion_control`.

For the ``motion/demanded_acceleration`` stamped ``t_j`` and the ``odom`` of the same stamp (both
latency 0, ``docs/node-graph.md``) the node steps the motion control by one period with the
measured platform velocity (odometry twist: v_x, v_y, ψ̇ in base_link) and publishes
``wheels/command`` (WheelCommand) stamped ``t_j``: steering angles and rates, drive torques,
demanded tyre forces and the distribution mode per wheel. The steering-rate limit of the core
holds for every published step, also through near-standstill and washout reversals.

Vehicle numbers (m_tot, J_z, ℓ, h_CG,tot) come from the ``vehicle.*`` parameters
(``wmds_sim.core.params.VehicleParams``: every field is required, the launcher passes the
resolved parameter set); rolling radius and cornering stiffness from the ``plant.*`` section the
plant runs with (``geometry_for_plant``, the engine's source too).

Lockstep: strictly in stamp order, one command per demand stamp; samples off the 10 ms grid or
not newer than the input's last accepted one are dropped and counted. When the sample of one
input for a stamp was rejected (a later one has arrived, so it can never come) the last accepted
sample of that input is used and counted (``held``). Realtime: every accepted demand is
processed at once with the newest odometry.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
from rclpy.node import Node
from wmds_sim.core.input_guard import InputGuard
from wmds_sim.core.lockstep import MISSING, Inbox
from wmds_sim.core.params import VehicleParams
from wmds_sim.core.plant import PlantConfig
from wmds_sim.core.run import RunConfig
from wmds_sim.ros_adapter.contract import load_contract
from wmds_sim.ros_adapter.diagnostics import DiagnosticsPublisher, guard_status, outputs_status
from wmds_sim.ros_adapter.messages import odom_guard, odom_values, stamp_ns, to_stamp
from wmds_sim.ros_adapter.parameters import declare_config
from wmds_sim.ros_adapter.publishers import ContractPublishers, message_type, subscribe
from wmds_sim.ros_adapter.runner import main_for

from wmds_control.core.motion_control import (
    MotionControl,
    MotionControlConfig,
    SingularStates,
    WheelCommands,
    geometry_for_plant,
)

__all__ = ['DEMAND_BOUNDS', 'MotionControlNode', 'main']

#: Plausible demand until the contract states bounds for ``motion/demanded_acceleration``: 2.5 ×
#: the platform's 8 m/s² horizontal capability (digest §1.1); yaw 10 rad/s² (≈ 570 °/s²).
DEMAND_BOUNDS = {'accel.linear': (-20.0, 20.0), 'accel.angular': (-10.0, 10.0)}
#: Wall time without an accepted demand after which the input is reported stale.
DEMAND_STALE_AFTER_S = 1.0

_NS = 1_000_000_000
_Demand = tuple[float, float, float]
_Velocity = tuple[float, float, float]


class MotionControlNode(Node):
    def __init__(self, node_name: str = 'motion_control') -> None:
        super().__init__(node_name)
        self.run = declare_config(self, RunConfig, prefix='run.')
        self.vehicle = declare_config(self, VehicleParams, prefix='vehicle.')
        self.config = declare_config(self, MotionControlConfig, prefix='motion_control.')
        # Rolling radius and cornering stiffness of the tyres the platform rolls on.
        plant = declare_config(self, PlantConfig, prefix='plant.')
        self.geometry = geometry_for_plant(plant, self.vehicle)
        self.control = MotionControl(self.geometry, self.config)
        self.singular = SingularStates(self.config)
        contract = load_contract()
        demand_spec = contract.topic('motion/demanded_acceleration')
        odom_spec = contract.topic('odom')
        self.period_ns = round(_NS / demand_spec.rate_hz)
        self.dt_s = self.period_ns / _NS
        self.lockstep = self.run.time_mode == 'lockstep'
        self.command_frame = contract.topic('wheels/command').frame_id
        self.odom_guard = odom_guard()
        self.demand_guard = InputGuard(
            'motion/demanded_acceleration', bounds={**DEMAND_BOUNDS, **demand_spec.plausible},
            stale_after_s=DEMAND_STALE_AFTER_S, expected_frame=demand_spec.frame_id)
        self.odom_inbox: Inbox[_Velocity] = Inbox(
            'odom', period_ns=round(_NS / odom_spec.rate_hz), latency_ns=0,
            default=(0.0, 0.0, 0.0), lockstep=self.lockstep)
        self.demand_inbox: Inbox[_Demand] = Inbox(
            'motion/demanded_acceleration', period_ns=self.period_ns, latency_ns=0,
            default=(0.0, 0.0, 0.0), lockstep=self.lockstep)
        self.counts = {'steps': 0, 'held_odom': 0, 'held_demand': 0, 'odom_off_grid': 0,
                       'odom_late': 0, 'demand_off_grid': 0, 'demand_late': 0,
                       'rate_limited': 0, 'friction_limit': 0}
        self.max_utilisation = 0.0
        self.last_commands: WheelCommands | None = None
        self._next_ns: int | None = None
        self._last_pushed_ns: dict[str, int | None] = {'odom': None, 'demand': None}
        self._command_type = message_type(contract.topic('wheels/command').type)
        self.outputs = ContractPublishers(self, 'motion_control', contract=contract)
        self._odom_subscription = subscribe(self, 'odom', self._on_odom, contract=contract)
        self._demand_subscription = subscribe(self, 'motion/demanded_acceleration',
                                              self._on_demand, contract=contract)
        self.diagnostics = DiagnosticsPublisher(self)
        self.diagnostics.add('odom input', lambda: guard_status(
            self.odom_guard, self._now_ns(), off_grid=self.counts['odom_off_grid'],
            late=self.counts['odom_late']))
        self.diagnostics.add('demand input', lambda: guard_status(
            self.demand_guard, self._now_ns(), off_grid=self.counts['demand_off_grid'],
            late=self.counts['demand_late']))
        self.diagnostics.add('lockstep', self._lockstep_status)
        self.diagnostics.add('saturation', self._saturation_status)
        self.diagnostics.add('singular wheel states', self._singular_status)
        self.diagnostics.add('outputs', lambda: outputs_status(self.outputs))
        self.get_logger().info(
            f'motion control ready: {self.config.distribution}, m_tot {self.geometry.mass_kg} '
            f'kg, ell {self.geometry.wheel_distance_m} m, {self.run.time_mode}')

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    # -- inputs --------------------------------------------------------------------------------

    def _on_grid(self, stamp: int, name: str) -> bool:
        """Lockstep admission: on the grid and newer than this input's last accepted sample.

        Of two samples with one stamp the first wins, so the outcome does not depend on whether
        the step was computed between their arrivals.
        """
        if stamp % self.period_ns:
            self.counts[f'{name}_off_grid'] += 1
            return False
        last = self._last_pushed_ns[name]
        if last is not None and stamp <= last:
            self.counts[f'{name}_late'] += 1
            return False
        self._last_pushed_ns[name] = stamp
        return True

    def _on_odom(self, message: Any) -> None:
        stamp = stamp_ns(message.header.stamp)
        if self.odom_guard.check(stamp, odom_values(message), now_ns=self._now_ns(),
                                 frame_id=message.header.frame_id) is not None:
            return
        if self.lockstep and not self._on_grid(stamp, 'odom'):
            return
        twist = message.twist.twist
        self.odom_inbox.push(stamp, (twist.linear.x, twist.linear.y, twist.angular.z))
        if self.lockstep:
            self._drain()

    def _on_demand(self, message: Any) -> None:
        stamp = stamp_ns(message.header.stamp)
        accel = message.accel
        values = {'accel.linear': (accel.linear.x, accel.linear.y, accel.linear.z),
                  'accel.angular': (accel.angular.x, accel.angular.y, accel.angular.z)}
        if self.demand_guard.check(stamp, values, now_ns=self._now_ns(),
                                   frame_id=message.header.frame_id) is not None:
            return
        demand = (accel.linear.x, accel.linear.y, accel.angular.z)
        if not self.lockstep:
            velocity = self.odom_inbox.take(stamp)
            self._step(stamp, demand, velocity)
            return
        if not self._on_grid(stamp, 'demand'):
            return
        if self._next_ns is None:
            self._next_ns = stamp
        self.demand_inbox.push(stamp, demand)
        self._drain()

    def _drain(self) -> None:
        """Compute every pending step whose inputs are decided, in stamp order."""
        while self._next_ns is not None:
            step_ns = self._next_ns
            demand, held_demand = self.demand_inbox.take_or_hold(step_ns)
            velocity, held_odom = self.odom_inbox.take_or_hold(step_ns)
            if demand is MISSING or velocity is MISSING:
                return  # wait; nothing was counted yet
            self.counts['held_demand'] += int(held_demand)
            self.counts['held_odom'] += int(held_odom)
            self._step(step_ns, demand, velocity)
            self._next_ns = step_ns + self.period_ns

    # -- step ----------------------------------------------------------------------------------

    def _step(self, step_ns: int, demand: _Demand, velocity: _Velocity) -> None:
        accel_x, accel_y, yaw_accel = demand
        commands = self.control.step(accel_x, accel_y, yaw_accel, self.dt_s, velocity=velocity)
        self.counts['steps'] += 1
        self.singular.update(commands.steering_rate_radps, commands.rolling_speed_mps,
                             commands.drive_torque_nm / self.geometry.rolling_radius_m,
                             self.dt_s)
        rate_limit = self.config.steering_rate_limit_radps
        if np.any(np.abs(commands.steering_rate_radps) >= rate_limit * (1.0 - 1e-9)):
            self.counts['rate_limited'] += 1
        utilisation = float(np.max(commands.friction_utilisation))
        self.max_utilisation = max(self.max_utilisation, utilisation)
        if utilisation > self.config.friction_limit * (1.0 + 1e-9):
            self.counts['friction_limit'] += 1
        self.last_commands = commands
        message = self._command_type()
        message.header.stamp = to_stamp(step_ns)
        message.header.frame_id = self.command_frame
        message.steering_angle_rad = commands.steering_angle_rad.tolist()
        message.steering_rate_radps = commands.steering_rate_radps.tolist()
        message.drive_torque_nm = commands.drive_torque_nm.tolist()
        message.force_x_n = commands.force_x_n.tolist()
        message.force_y_n = commands.force_y_n.tolist()
        message.distribution_mode = [int(mode) for mode in commands.distribution_mode]
        self.outputs['wheels/command'].publish(message)

    # -- diagnostics ---------------------------------------------------------------------------

    def _lockstep_status(self) -> tuple[str, str, dict[str, str]]:
        counts = self.counts
        values = {'mode': self.run.time_mode, 'steps': str(counts['steps']),
                  'held odom': str(counts['held_odom']),
                  'held demand': str(counts['held_demand']),
                  'waiting odom': str(len(self.odom_inbox)),
                  'waiting demand': str(len(self.demand_inbox)),
                  'next step ns': str(self._next_ns)}
        held = counts['held_odom'] + counts['held_demand']
        return ('warn' if held else 'ok'), f'{counts["steps"]} steps, {held} held', values

    def _saturation_status(self) -> tuple[str, str, dict[str, str]]:
        counts = self.counts
        values = {'steering rate limited steps': str(counts['rate_limited']),
                  'friction limit exceeded steps': str(counts['friction_limit']),
                  'max friction utilisation': f'{self.max_utilisation:.4f}',
                  'friction limit': repr(self.config.friction_limit)}
        if self.last_commands is not None:
            values['distribution mode'] = ' '.join(
                str(int(mode)) for mode in self.last_commands.distribution_mode)
            values['blend'] = f'{float(self.last_commands.blend):.4f}'
        level = 'warn' if counts['friction_limit'] else 'ok'
        return level, (f'{counts["rate_limited"]} steps at the steering rate limit, '
                       f'{counts["friction_limit"]} above the friction limit'), values

    def _singular_status(self) -> tuple[str, str, dict[str, str]]:
        counts = self.singular.counts()
        values = {'rate limit episodes': str(counts['rate_limit_episodes']),
                  'rate limited steps': str(counts['rate_limited_steps']),
                  'rate limited time s': f'{counts["rate_limited_time_s"]:.2f}',
                  'reversals under force': str(counts['reversals_under_force']),
                  'steps': str(counts['steps'])}
        return 'ok', (f'{counts["rate_limit_episodes"]} rate-limit episodes, '
                      f'{counts["reversals_under_force"]} reversals under force'), values

    def close(self) -> None:
        self.outputs.write_counts(self.run.directory)


NODE_CLASS = MotionControlNode


def main() -> int:
    return main_for(MotionControlNode, 'motion_control')


if __name__ == '__main__':
    sys.exit(main())
