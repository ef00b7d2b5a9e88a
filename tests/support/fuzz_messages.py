"""Valid and broken messages of the contract topics, for feeding one node alone.

A valid message has the contract frame, its stamp, unit quaternions and gravity in the IMUs'
specific force; everything else is zero. The broken ones are what issue #8 lists: NaN, +-Inf and
absurd magnitudes in a payload field, a stamp from the past, two stamps out of order, a repeated
stamp and a wrong frame_id.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from typing import Any, NamedTuple

from wmds_sim.core.params import GRAVITY_MPS2
from wmds_sim.ros_adapter.contract import TopicSpec
from wmds_sim.ros_adapter.publishers import message_type

#: Far beyond every plausible bound the contract and the nodes state (the widest is the
#: 30 kN wheel load; odometry positions end at 1 km).
ABSURD = 1.0e6
WRONG_FRAME = 'not_a_contract_frame'

#: Payload fields per message type, and whether a physical bound applies (``True``: NaN, +-Inf
#: and ABSURD must be rejected; ``False``: no plausible bound is stated, NaN and +-Inf must be).
#: Quaternion components bound the norm. Covariances, modes and flags are not payload.
PAYLOAD_FIELDS: dict[str, tuple[tuple[str, bool], ...]] = {
    'sensor_msgs/msg/Imu': (('linear_acceleration.z', True), ('angular_velocity.x', True),
                            ('orientation.w', False)),
    'nav_msgs/msg/Odometry': (('pose.pose.position.x', True), ('pose.pose.orientation.w', True),
                              ('twist.twist.linear.x', True), ('twist.twist.angular.z', True)),
    'wmds_msgs/msg/HexapodState': (('pose.position.z', True), ('pose.orientation.w', True),
                                   ('velocity.linear.z', True), ('velocity.angular.x', True)),
    'wmds_msgs/msg/HexapodSetpoint': (('pose.position.z', True), ('pose.orientation.w', True),
                                      ('commanded_acceleration.linear.z', False)),
    'wmds_msgs/msg/WheelCommand': (('steering_angle_rad[0]', True),
                                   ('steering_rate_radps[1]', True),
                                   ('drive_torque_nm[2]', True), ('force_x_n[0]', False)),
    'wmds_msgs/msg/TiltCommand': (('roll_rad', True), ('pitch_rad', True),
                                  ('roll_rate_radps', True), ('pitch_rate_radps', True)),
    'geometry_msgs/msg/AccelStamped': (('accel.linear.x', True), ('accel.angular.z', True)),
    'geometry_msgs/msg/Vector3Stamped': (('vector.x', True), ('vector.y', True)),
}
_INDEX = re.compile(r'^(?P<name>\w+)\[(?P<index>\d+)\]$')


class Fault(NamedTuple):
    """One broken message: published after the valid sample ``after`` of its topic."""

    kind: str                 # 'nan', '+inf', '-inf', 'absurd', 'past', 'duplicate', 'frame'
    field: str | None = None


def faults_for(spec: TopicSpec) -> list[Fault]:
    """Every fault of issue #8 for one topic (the out-of-order swap is separate)."""
    faults = []
    for field, bounded in PAYLOAD_FIELDS.get(spec.type, ()):
        faults += [Fault('nan', field), Fault('+inf', field), Fault('-inf', field)]
        if bounded:
            faults.append(Fault('absurd', field))
    faults += [Fault('past'), Fault('duplicate')]
    if spec.frame_id is not None:
        faults.append(Fault('frame'))
    return faults


def _set(message: Any, path: str, value: float) -> None:
    *parents, leaf = path.split('.')
    for name in parents:
        message = getattr(message, name)
    indexed = _INDEX.match(leaf)
    if indexed:
        values = list(getattr(message, indexed['name']))
        values[int(indexed['index'])] = value
        setattr(message, indexed['name'], values)
    else:
        setattr(message, leaf, value)


def _unit_quaternions(message: Any) -> None:
    for field, field_type in message.get_fields_and_field_types().items():
        if field_type == 'geometry_msgs/Quaternion':
            getattr(message, field).w = 1.0
        elif '/' in field_type and '[' not in field_type and '<' not in field_type:
            _unit_quaternions(getattr(message, field))


def valid_message(spec: TopicSpec, stamp_ns: int) -> Any:
    message = message_type(spec.type)()
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    if hasattr(message, 'header'):
        message.header.stamp.sec, message.header.stamp.nanosec = sec, nanosec
        message.header.frame_id = spec.frame_id or ''
    elif hasattr(message, 'clock'):
        message.clock.sec, message.clock.nanosec = sec, nanosec
    if spec.child_frame_id is not None:
        message.child_frame_id = spec.child_frame_id
    _unit_quaternions(message)
    if spec.type == 'sensor_msgs/msg/Imu':
        message.linear_acceleration.z = GRAVITY_MPS2
    return message


def broken_message(spec: TopicSpec, fault: Fault, stamp_ns: int, period_ns: int) -> Any:
    """The broken message of ``fault`` following the valid sample stamped ``stamp_ns``."""
    if fault.kind == 'past':
        return valid_message(spec, stamp_ns - 3 * period_ns)
    message = valid_message(spec, stamp_ns)
    if fault.kind == 'frame':
        message.header.frame_id = WRONG_FRAME
    elif fault.kind != 'duplicate':
        value = {'nan': math.nan, '+inf': math.inf, '-inf': -math.inf, 'absurd': ABSURD}
        _set(message, fault.field, value[fault.kind])
    return message


def numbers(message: Any, prefix: str = '') -> Iterator[tuple[str, float]]:
    """Every floating-point number of a message, with its field path."""
    for field, field_type in message.get_fields_and_field_types().items():
        value = getattr(message, field)
        path = f'{prefix}{field}'
        if field_type in ('double', 'float'):
            yield path, value
        elif field_type.startswith(('double[', 'float[', 'sequence<double', 'sequence<float')):
            for index, item in enumerate(value):
                yield f'{path}[{index}]', float(item)
        elif '/' in field_type:
            items = value if isinstance(value, (list, tuple)) else [value]
            for index, item in enumerate(items):
                yield from numbers(item, f'{path}[{index}].' if item is not value else f'{path}.')
