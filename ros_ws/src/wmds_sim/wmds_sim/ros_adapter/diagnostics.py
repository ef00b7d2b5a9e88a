"""Publish node health on /diagnostics (diagnostic_msgs/DiagnosticArray)."""

from __future__ import annotations

from collections.abc import Callable, Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from wmds_sim.core.input_guard import InputGuard
from wmds_sim.ros_adapter.contract import qos_profile
from wmds_sim.ros_adapter.publishers import ContractPublishers

__all__ = ['DiagnosticsPublisher', 'guard_status', 'outputs_status']

LEVELS = {'ok': DiagnosticStatus.OK, 'warn': DiagnosticStatus.WARN,
          'error': DiagnosticStatus.ERROR, 'stale': DiagnosticStatus.STALE}


class DiagnosticsPublisher:
    """Publishes one status per registered source on a timer of the node's clock.

    A source is a callable returning ``(level, message, values)`` with level one of
    ``'ok' | 'warn' | 'error' | 'stale'``.
    """

    def __init__(self, node: Node, *, period_s: float = 1.0) -> None:
        self._node = node
        self._sources: dict[str, Callable[[], tuple[str, str, Mapping[str, str]]]] = {}
        self._publisher = node.create_publisher(DiagnosticArray, '/diagnostics',
                                                qos_profile('status'))
        self._timer = node.create_timer(period_s, self.publish)

    def add(self, name: str, source: Callable[[], tuple[str, str, Mapping[str, str]]]) -> None:
        self._sources[name] = source

    def publish(self) -> None:
        array = DiagnosticArray()
        array.header.stamp = self._node.get_clock().now().to_msg()
        for name, source in self._sources.items():
            level, message, values = source()
            array.status.append(DiagnosticStatus(
                level=LEVELS[level], name=f'{self._node.get_fully_qualified_name()}: {name}',
                message=message, hardware_id=self._node.get_name(),
                values=[KeyValue(key=key, value=value) for key, value in values.items()]))
        self._publisher.publish(array)


def outputs_status(outputs: ContractPublishers) -> tuple[str, str, dict[str, str]]:
    """Diagnostics source of the node's publishers: count and matched subscriptions per topic.

    The matched count (not the graph's) tells whether a sample published now reaches a reader,
    which is what a lockstep consumer needs from the very first step.
    """
    values = {}
    for topic, count in outputs.counts().items():
        publisher = outputs[topic]
        matched = getattr(publisher, 'get_subscription_count', None) or getattr(
            publisher, '_publisher').get_subscription_count
        values[f'{topic} published'] = str(count)
        values[f'{topic} subscribers'] = str(matched())
    unread = [key for key, value in values.items() if key.endswith('subscribers') and value == '0']
    return ('warn' if unread else 'ok'), (f'{len(unread)} topics without subscribers' if unread
                                          else 'every topic has subscribers'), values


def guard_status(guard: InputGuard, now_ns: int, **extra: int) -> tuple[str, str, dict[str, str]]:
    """Diagnostics source of one screened input (plus node-side drop counters).

    ``rejected or dropped`` is the one number every node reports per input: samples the guard
    rejected plus those the node dropped itself (``extra``: off the grid, a repeated stamp).
    """
    values = guard.summary()
    values.update({key.replace('_', ' '): str(value) for key, value in extra.items()})
    stale = guard.is_stale(now_ns)
    values['stale'] = 'yes' if stale else 'no'
    dropped = guard.rejected_total + sum(extra.values())
    values['rejected or dropped'] = str(dropped)
    message = f'{guard.accepted} accepted, {dropped} rejected or dropped'
    if guard.accepted == 0:
        return 'stale', 'no sample accepted yet', values
    return ('warn' if dropped or stale else 'ok'), message, values
