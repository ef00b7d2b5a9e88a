"""Publishers and subscriptions as the interface contract defines them, with counting.

Every node publishes through :class:`ContractPublishers`, so topic names, types and QoS come
from one place, and the number of messages each node published is known at the end of a run
(written to ``<run.directory>/published/<node>.json`` on close, where the run summary compares
it with what the recorder wrote).
"""

from __future__ import annotations

import importlib
import json
from pathlib import Path
from typing import Any

from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node

from wmds_sim.ros_adapter.contract import Contract, load_contract, qos_profile

__all__ = ['ContractPublishers', 'message_type', 'subscribe']


def message_type(type_name: str) -> type:
    """``'sensor_msgs/msg/Imu'`` -> the rclpy message class."""
    package, _, name = type_name.rpartition('/')
    return getattr(importlib.import_module(package.replace('/', '.')), name)


class _CountingPublisher:
    def __init__(self, publisher: Any) -> None:
        self._publisher = publisher
        self.count = 0

    def publish(self, message: Any) -> None:
        self._publisher.publish(message)
        self.count += 1


class ContractPublishers:
    """The publishers of ``role`` in the contract (``'plant'``, ``'motion_cueing'``, ...)."""

    def __init__(self, node: Node, role: str, *, topics: list[str] | None = None,
                 contract: Contract | None = None) -> None:
        self._node = node
        self._contract = contract or load_contract()
        wanted = topics if topics is not None else [
            spec.name for spec in self._contract.published_by(role)]
        self._publishers: dict[str, _CountingPublisher] = {}
        for name in wanted:
            spec = self._contract.topic(name)
            # No QoS-event handlers (rclpy's default: two per publisher, incompatible QoS and
            # type, each a waitable that every executor wait enters, sizes and polls: about
            # a fifth of the plant's executor overhead). Contract QoS and types are compatible
            # among wmds nodes; a foreign reader with incompatible QoS or type is reported by
            # the subscription side, which keeps its handlers (subscribe()).
            self._publishers[name] = _CountingPublisher(node.create_publisher(
                message_type(spec.type), name, qos_profile(spec.qos, self._contract),
                event_callbacks=PublisherEventCallbacks(use_default_callbacks=False)))

    def __getitem__(self, topic: str) -> _CountingPublisher:
        return self._publishers[topic]

    def counts(self) -> dict[str, int]:
        return {topic: publisher.count for topic, publisher in self._publishers.items()}

    def write_counts(self, run_directory: str) -> None:
        """Record what was published, for the run's published-vs-recorded comparison."""
        if not run_directory:
            return
        folder = Path(run_directory) / 'published'
        folder.mkdir(parents=True, exist_ok=True)
        resolved = {self._node.resolve_topic_name(topic): count
                    for topic, count in self.counts().items()}
        (folder / f'{self._node.get_name()}.json').write_text(json.dumps(resolved, indent=2))


DRAIN_LIMIT = 200
"""Most messages one drained callback takes, so that timers and stop requests still run."""


def subscribe(node: Node, topic: str, callback: Any, *, contract: Contract | None = None,
              raw: bool = False, depth: int | None = None, drain: bool = False) -> Any:
    """Subscribe to a contract topic with its type and QoS (``depth`` overrides the queue).

    With ``drain``, each callback of the executor also takes what else is queued on the
    subscription (up to :data:`DRAIN_LIMIT` messages) and calls ``callback`` for each, in
    order: rclpy's executor takes one message per subscription per wait, and rebuilding its
    wait set costs more than a consumer's (recorder, evaluator) whole work on a message.
    """
    contract = contract or load_contract()
    spec = contract.topic(topic)
    qos = qos_profile(spec.qos, contract)
    if depth is not None:
        qos.depth = depth
    msg_type = message_type(spec.type)
    if not drain:
        return node.create_subscription(msg_type, topic, callback, qos, raw=raw)
    created: list[Any] = []

    def take_queued(message: Any) -> None:
        callback(message)
        handle = created[0].handle
        with handle:
            for _ in range(DRAIN_LIMIT):
                taken = handle.take_message(msg_type, raw)
                if taken is None:
                    return
                callback(taken[0])

    created.append(node.create_subscription(msg_type, topic, take_queued, qos, raw=raw))
    return created[0]
