"""Bare rclpy ping-pong between two processes: the round-trip ceiling of ``wmds bench``.

``python -m wmds_bringup.pingpong pong`` echoes every message it receives on ``bench/ping``
back on ``bench/pong``; ``python -m wmds_bringup.pingpong ping --duration S`` sends one message,
waits for its echo, sends the next, and prints the round trips per second as JSON.

The QoS is the contract's: ``bench/ping`` has the ``sensor`` profile (plant to controller),
``bench/pong`` the ``command`` profile (controller to plant), both reliable and transient-local.
Both processes spin a ``SingleThreadedExecutor`` with ``spin_once`` as every wmds node does
(:func:`wmds_sim.ros_adapter.runner.spin_nodes`), so the ceiling is what one message hop costs a
wmds node, without any node work.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

__all__ = ['PING_TOPIC', 'PONG_TOPIC', 'main']

PING_TOPIC = 'bench/ping'
PONG_TOPIC = 'bench/pong'
MATCH_TIMEOUT_S = 30.0
ROUND_TRIP_TIMEOUT_S = 5.0


def _wait_for_match(executor, publisher, subscription, timeout_s: float) -> bool:  # noqa: ANN001
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if publisher.get_subscription_count() and subscription.get_publisher_count():
            return True
        executor.spin_once(timeout_sec=0.05)
    return False


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='wmds_bringup.pingpong', description=__doc__)
    parser.add_argument('role', choices=('ping', 'pong'))
    parser.add_argument('--warmup', type=float, default=1.0, help='s of round trips not counted')
    parser.add_argument('--duration', type=float, default=3.0, help='s of counted round trips')
    args = parser.parse_args(argv)

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import Header

    from wmds_sim.ros_adapter.contract import qos_profile
    from wmds_sim.ros_adapter.runner import StopRequest

    stop = StopRequest()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f'wmds_bench_{args.role}', start_parameter_services=False)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    received: list[Header] = []
    try:
        if args.role == 'pong':
            echo = node.create_publisher(Header, PONG_TOPIC, qos_profile('command'))
            node.create_subscription(Header, PING_TOPIC, echo.publish, qos_profile('sensor'))
            while rclpy.ok() and not stop:
                executor.spin_once(timeout_sec=0.1)
            return 0
        ping = node.create_publisher(Header, PING_TOPIC, qos_profile('sensor'))
        echoes = node.create_subscription(Header, PONG_TOPIC, received.append,
                                          qos_profile('command'))
        if not _wait_for_match(executor, ping, echoes, MATCH_TIMEOUT_S):
            print(f'ERROR: no pong process matched {PING_TOPIC} and {PONG_TOPIC} within '
                  f'{MATCH_TIMEOUT_S:.0f} s', file=sys.stderr)
            return 1
        message = Header(frame_id='bench')
        counted = 0
        started = time.monotonic()
        measuring_since = None
        while True:
            now = time.monotonic()
            if measuring_since is None and now - started >= args.warmup:
                measuring_since, counted = now, 0
            if measuring_since is not None and now - measuring_since >= args.duration:
                break
            message.stamp.nanosec = counted % 1_000_000_000
            ping.publish(message)
            deadline = now + ROUND_TRIP_TIMEOUT_S
            while not received and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=ROUND_TRIP_TIMEOUT_S)
            if not received:
                print(f'ERROR: no echo within {ROUND_TRIP_TIMEOUT_S:.0f} s', file=sys.stderr)
                return 1
            echoed = received.pop()
            if echoed.stamp.nanosec != message.stamp.nanosec:
                print(f'ERROR: echo of round trip {echoed.stamp.nanosec} received during round '
                      f'trip {message.stamp.nanosec}', file=sys.stderr)
                return 1
            counted += 1
        elapsed = time.monotonic() - measuring_since
        print(json.dumps({'round_trips': counted, 'wall_s': elapsed,
                          'round_trips_per_s': counted / elapsed}))
        return 0
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
