"""A drained subscription takes its whole queue, in order, in one executor callback."""

from __future__ import annotations

import time

import pytest

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip('rclpy')

from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from wmds_sim.ros_adapter.contract import qos_profile  # noqa: E402
from wmds_sim.ros_adapter.publishers import DRAIN_LIMIT, subscribe  # noqa: E402

QUEUED = 60  # below DRAIN_LIMIT: one callback takes all of them


@pytest.fixture
def queued_imu_samples():
    """A subscriber node whose subscription has ``QUEUED`` IMU samples waiting (stamps 0..)."""
    assert QUEUED < DRAIN_LIMIT
    context = Context()
    rclpy.init(context=context)
    source = rclpy.create_node('drain_source', context=context)
    sink = rclpy.create_node('drain_sink', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(sink)
    publisher = source.create_publisher(Imu, 'imu/subject', qos_profile('sensor'))
    received: list[int] = []

    def make_subscription(*, drain: bool) -> None:
        subscription = subscribe(sink, 'imu/subject',
                                 lambda message: received.append(message.header.stamp.nanosec),
                                 drain=drain)
        deadline = time.monotonic() + 10.0
        while subscription.get_publisher_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        message = Imu()
        for index in range(QUEUED):
            message.header.stamp.nanosec = index
            publisher.publish(message)
        # Acknowledged means in the subscriber's queue; the executor has not taken any yet.
        assert publisher.wait_for_all_acked(rclpy.duration.Duration(seconds=10))

    yield make_subscription, executor, received
    executor.shutdown()
    sink.destroy_node()
    source.destroy_node()
    rclpy.shutdown(context=context)


def test_one_callback_of_a_drained_subscription_takes_the_whole_queue_in_order(
        queued_imu_samples) -> None:
    make_subscription, executor, received = queued_imu_samples
    make_subscription(drain=True)
    executor.spin_once(timeout_sec=5.0)
    assert received == list(range(QUEUED))


def test_without_draining_the_executor_takes_one_message_per_callback(
        queued_imu_samples) -> None:
    make_subscription, executor, received = queued_imu_samples
    make_subscription(drain=False)
    executor.spin_once(timeout_sec=5.0)
    assert received == [0]
