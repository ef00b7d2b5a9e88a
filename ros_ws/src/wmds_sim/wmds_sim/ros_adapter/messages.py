"""Message ↔ number conversions that every node needs, written once.

Stamps are integer nanoseconds everywhere in wmds; the screened values are keyed like the
``plausible`` field paths of the interface contract, so an :class:`InputGuard` checks them
directly.
"""

from __future__ import annotations

import math
from typing import Any

from builtin_interfaces.msg import Time

from wmds_sim.core.input_guard import InputGuard
from wmds_sim.ros_adapter.contract import load_contract

__all__ = ['QUATERNION_NORM_BOUNDS', 'QUATERNION_NORM_KEY', 'imu_values', 'odom_guard',
           'odom_values', 'stamp_ns', 'to_stamp']

_NS = 1_000_000_000
#: A unit quaternion's norm is 1 to rounding; anything far from it is a broken message.
QUATERNION_NORM_KEY = 'pose.pose.orientation (norm)'
QUATERNION_NORM_BOUNDS = (0.99, 1.01)
#: Wall time without an accepted odometry sample after which the input is reported stale.
ODOM_STALE_AFTER_S = 1.0
#: Plausible yaw (and roll, pitch) rate of the platform until the contract states one for the
#: odometry twist: the IMUs' angular-rate bound, which the platform's body rates cannot exceed.
ODOM_ANGULAR_KEY = 'twist.twist.angular'
ODOM_ANGULAR_BOUNDS = (-10.0, 10.0)


def stamp_ns(stamp: Any) -> int:
    """``builtin_interfaces/Time`` -> integer nanoseconds."""
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def to_stamp(time_ns: int) -> Time:
    """Integer nanoseconds -> ``builtin_interfaces/Time``."""
    sec, nanosec = divmod(int(time_ns), _NS)
    return Time(sec=sec, nanosec=nanosec)


def imu_values(message: Any) -> dict[str, tuple[float, ...]]:
    """The numbers of a ``sensor_msgs/Imu``, keyed like the contract bounds."""
    a, w, q = message.linear_acceleration, message.angular_velocity, message.orientation
    return {'linear_acceleration': (a.x, a.y, a.z), 'angular_velocity': (w.x, w.y, w.z),
            'orientation': (q.x, q.y, q.z, q.w)}


def odom_values(message: Any) -> dict[str, tuple[float, ...] | float]:
    """The numbers of a ``nav_msgs/Odometry``, keyed like the contract bounds."""
    pose, twist = message.pose.pose, message.twist.twist
    q = pose.orientation
    return {
        'pose.pose.position': (pose.position.x, pose.position.y, pose.position.z),
        'pose.pose.orientation': (q.x, q.y, q.z, q.w),
        QUATERNION_NORM_KEY: math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w),
        'twist.twist.linear': (twist.linear.x, twist.linear.y, twist.linear.z),
        'twist.twist.angular': (twist.angular.x, twist.angular.y, twist.angular.z),
    }


def odom_guard(name: str = 'odom') -> InputGuard:
    """The screening of ``odom``: contract bounds and frame, the quaternion norm, the rates."""
    spec = load_contract().topic('odom')
    bounds = {ODOM_ANGULAR_KEY: ODOM_ANGULAR_BOUNDS, **spec.plausible,
              QUATERNION_NORM_KEY: QUATERNION_NORM_BOUNDS}
    return InputGuard(name, bounds=bounds,
                      stale_after_s=ODOM_STALE_AFTER_S, expected_frame=spec.frame_id)
