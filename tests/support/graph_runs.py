"""Read what a node graph left behind: recorded messages by topic, diagnostics, launcher pids."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NamedTuple

_STARTED = re.compile(r'^started (?P<name>\S+) \(pid (?P<pid>\d+)\)$', re.MULTILINE)


class Status(NamedTuple):
    """One ``diagnostic_msgs/DiagnosticStatus`` as plain values."""

    wall_s: float   # header stamp of its array (the publishing node's wall clock)
    node: str       # hardware_id: the node name
    name: str       # what the status is about, without the node prefix
    level: int
    message: str
    values: dict[str, str]


def started_pids(launcher_output: str) -> dict[str, int]:
    """``{node: pid}`` from the launcher's ``started <node> (pid <pid>)`` lines."""
    return {match['name']: int(match['pid']) for match in _STARTED.finditer(launcher_output)}


def recorded(bag: Path, topic: str) -> list[tuple[int, Any]]:
    """``(log time ns, message)`` of ``topic`` in a bag directory (intact chunks only)."""
    from rclpy.serialization import deserialize_message
    from wmds_eval.mcap_records import scan
    from wmds_sim.ros_adapter.contract import load_contract
    from wmds_sim.ros_adapter.publishers import message_type

    result = scan(next(Path(bag).glob('*.mcap')))
    absolute = topic if topic.startswith('/') else f'/{topic}'
    channels = {channel_id for channel_id, channel in result.channels.items()
                if channel.topic == absolute}
    message_class = message_type(load_contract().topic(topic).type)
    return [(message.log_time, deserialize_message(message.data, message_class))
            for message in result.messages if message.channel_id in channels]


def log_times(bag: Path) -> dict[str, list[int]]:
    """Log times (the header stamps, ns) of every message in a bag directory, by topic."""
    from wmds_eval.mcap_records import scan

    result = scan(next(Path(bag).glob('*.mcap')))
    names = {channel_id: channel.topic for channel_id, channel in result.channels.items()}
    times: dict[str, list[int]] = {}
    for message in result.messages:
        times.setdefault(names[message.channel_id], []).append(message.log_time)
    return times


def statuses(bag: Path) -> Iterator[Status]:
    """Every diagnostics status recorded in ``bag``, in recording order."""
    for _, array in recorded(bag, '/diagnostics'):
        wall_s = array.header.stamp.sec + array.header.stamp.nanosec * 1e-9
        for status in array.status:
            _, _, name = status.name.partition(': ')
            yield Status(wall_s, status.hardware_id, name, int(status.level[0])
                         if isinstance(status.level, bytes) else int(status.level),
                         status.message, {item.key: item.value for item in status.values})


#: Input statuses that name their input by role, not by topic.
_INPUT_ALIASES = {'demand': 'motion/demanded_acceleration'}


def input_topic(status_name: str) -> str | None:
    """The topic an input status is about (``'odom input'``, ``'input hexapod/setpoint'``)."""
    words = status_name.split()
    if 'input' not in words or len(words) != 2:
        return None
    word = next(word for word in words if word != 'input')
    return _INPUT_ALIASES.get(word, word)
