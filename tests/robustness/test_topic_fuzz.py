"""Every topic every node subscribes to gets garbage: no crash, counted, finite outputs.

Issue #8 (fault part). Each node of the sim node set runs alone in its own process (lockstep,
the parameters ``wmds launch sim`` writes). The test finds the node's subscriptions in the ROS
graph (so the list cannot go stale) and asserts they are contract topics, then feeds every one
of them a valid stream on its contract grid, as the graph would, and, topic by topic, interleaves
the faults of :func:`support.fuzz_messages.faults_for` (NaN, +-Inf and absurd magnitudes in the
payload fields, a stamp from the past, a repeated stamp, a wrong frame) and one pair of stamps
out of order. Then:

- the process is alive and ends cleanly on SIGINT;
- the node's input status of the topic in ``/diagnostics`` counts exactly one rejected or
  dropped sample per fault (``rejected or dropped``: the guard's rejections plus the node's own
  drops; a repeated stamp passes the guard and is dropped by the node, first sample wins; the
  out-of-order pair costs its older sample), and each for its reason: NaN and Inf as not
  finite, absurd magnitudes as out of range (the plant's own command checks count with those),
  past and out-of-order stamps as going backwards, wrong frames as such. The broken payloads
  carry the stamp of the valid sample before them, so the reasons are what tells a rejected
  value from a dropped repeat;
- every number of every message the node published is finite.

The recorder interprets nothing: it must record every message verbatim (its bag counts).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import pytest
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.slow]
rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from support.fuzz_messages import (  # noqa: E402
    PAYLOAD_FIELDS,
    broken_message,
    faults_for,
    numbers,
    valid_message,
)
from support.graph_runs import input_topic  # noqa: E402
from support.processes import stop  # noqa: E402
from wmds_bringup.cli_launch import prepare_run  # noqa: E402
from wmds_bringup.launcher import nodeset_path  # noqa: E402
from wmds_sim.ros_adapter.contract import load_contract, qos_profile  # noqa: E402
from wmds_sim.ros_adapter.publishers import message_type  # noqa: E402

SIM = yaml.safe_load(nodeset_path('sim').read_text())
CONTRACT = load_contract()
STEP_NS = 1_000_000
#: Valid samples of the fuzzed topic before its first fault and after its last.
LEAD_SAMPLES = 4
#: The feed runs at most this far ahead of the node's newest output: 20 valid samples of a
#: 1-kHz topic plus at most one fault each stay inside the 50-deep command queues, so the node
#: never loses a sample to a full queue.
WINDOW_NS = 20_000_000
#: Topics slower than this are fed at this period (only the recorder reads them, and it
#: interprets no grid): a 1-Hz feed would take seconds per fault.
SLOWEST_FEED_NS = 10_000_000
#: Wall time per plant step of a feed that is not paced by the node's output (what keeps the
#: publishers' queues from overrunning the node's).
UNPACED_STEP_S = 0.001
#: Wall time the feed waits for a node's output to catch up before it goes on regardless.
CATCH_UP_S = 5.0
#: The first output of each node: what the feed paces itself on (None: the node's input
#: queues are deep enough for the whole feed, so it is not paced).
PACED_BY = {'plant': 'imu/subject', 'hexapod_controller': 'hexapod/setpoint',
            'motion_cueing': 'motion/demanded_acceleration', 'motion_control': 'wheels/command',
            'evaluator': None, 'recorder': None}
ROS_INTERNAL = {'/parameter_events'}
#: A node's subscriptions are complete once discovery reports no change for this long (they are
#: all created in the constructor, before the node spins, so they appear within one
#: discovery round).
SETTLED_S = 0.5


def period_ns(topic: str) -> int:
    """The feed's period of a topic: its contract rate, at most SLOWEST_FEED_NS."""
    rate = CONTRACT.topic(topic).rate_hz
    return min(round(1e9 / rate), SLOWEST_FEED_NS) if rate > 0 else SLOWEST_FEED_NS


class Harness:
    """The test's side of the graph: publishers for the node's inputs, readers of its outputs."""

    def __init__(self, node_name: str) -> None:
        self.name = node_name
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(f'fuzz_{node_name}', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.publishers: dict[str, Any] = {}
        self.published: dict[str, int] = defaultdict(int)
        self.received: dict[str, int] = defaultdict(int)
        self.non_finite: list[str] = []
        self.newest_output_ns: int | None = None
        self.statuses: dict[str, dict[str, str]] = {}
        self.outputs = [spec.name for spec in CONTRACT.published_by(node_name)]
        for topic in self.outputs:
            self.node.create_subscription(
                message_type(CONTRACT.topic(topic).type), topic,
                lambda message, topic=topic: self._on_output(topic, message),
                qos_profile(CONTRACT.topic(topic).qos))
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      qos_profile('status'))

    def _on_output(self, topic: str, message: Any) -> None:
        self.received[topic] += 1
        self.non_finite += [f'{topic}: {path} = {value!r}' for path, value in numbers(message)
                            if not math.isfinite(value)]
        if topic == PACED_BY[self.name]:
            stamp = message.header.stamp
            self.newest_output_ns = stamp.sec * 10**9 + stamp.nanosec

    def _on_diagnostics(self, array: DiagnosticArray) -> None:
        for status in array.status:
            if status.hardware_id == self.name:
                _, _, name = status.name.partition(': ')
                self.statuses[name] = {item.key: item.value for item in status.values}

    def spin(self, seconds: float = 0.0) -> None:
        deadline = time.monotonic() + seconds
        self.executor.spin_once(timeout_sec=0.0)
        while (remaining := deadline - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=min(remaining, 0.01))

    def subscriptions(self, timeout_s: float = 20.0) -> set[str]:
        """The node's subscriptions once discovery has settled (unchanged for SETTLED_S)."""
        deadline = time.monotonic() + timeout_s
        seen: set[str] = set()
        stable_since = time.monotonic()
        while time.monotonic() < deadline:
            self.spin(0.1)
            try:
                found = {topic for topic, _ in self.node.get_subscriber_names_and_types_by_node(
                    self.name, '/')} - ROS_INTERNAL
            except rclpy.node.NodeNameNonExistentError:
                found = set()
            if found != seen:
                seen, stable_since = found, time.monotonic()
            elif seen and time.monotonic() - stable_since > SETTLED_S:
                return seen
        msg = f'{self.name}: subscriptions did not settle: {sorted(seen)}'
        raise TimeoutError(msg)

    def connect(self, topics: set[str], timeout_s: float = 20.0) -> None:
        for topic in topics:
            spec = CONTRACT.topic(contract_name(topic))
            self.publishers[topic] = self.node.create_publisher(
                message_type(spec.type), spec.name, qos_profile(spec.qos))
        deadline = time.monotonic() + timeout_s
        while any(publisher.get_subscription_count() == 0
                  for publisher in self.publishers.values()):
            assert time.monotonic() < deadline, f'{self.name} did not match every publisher'
            self.spin(0.05)

    def publish(self, topic: str, message: Any) -> None:
        self.publishers[topic].publish(message)
        self.published[topic] += 1

    def pace(self, stamp_ns: int) -> None:
        """Wait until the node's output is within WINDOW_NS of ``stamp_ns``."""
        if PACED_BY[self.name] is None:
            self.spin(UNPACED_STEP_S)
            return
        deadline = time.monotonic() + CATCH_UP_S
        newest = -1 if self.newest_output_ns is None else self.newest_output_ns
        while newest < stamp_ns - WINDOW_NS and time.monotonic() < deadline:
            self.spin(0.002)
            newest = -1 if self.newest_output_ns is None else self.newest_output_ns

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def contract_name(graph_topic: str) -> str:
    """``/imu/subject`` -> ``imu/subject``; the contract names /clock and /diagnostics absolute."""
    return graph_topic if graph_topic in CONTRACT.topics else graph_topic.lstrip('/')


class Feed:
    """A valid stream of every input on its contract grid, with faults on one topic at a time."""

    def __init__(self, harness: Harness, topics: list[str]) -> None:
        self.harness = harness
        self.topics = topics
        self.step = 0
        self.faults: dict[str, dict[str, int]] = {}

    def _valid(self, topic: str, stamp_ns: int) -> None:
        self.harness.publish(topic, valid_message(CONTRACT.topic(contract_name(topic)), stamp_ns))

    def advance(self, steps: int, *, fuzz: str | None = None, plan: list | None = None,
                swap_at: int | None = None) -> None:
        """Publish ``steps`` plant steps of every input; faults on ``fuzz`` per ``plan``."""
        samples = 0
        for _ in range(steps):
            stamp = self.step * STEP_NS
            self.harness.pace(stamp)
            for topic in self.topics:
                period = period_ns(contract_name(topic))
                if stamp % period:
                    continue
                if topic != fuzz:
                    self._valid(topic, stamp)
                    continue
                if swap_at is not None and samples == swap_at:
                    # Out of order: the next sample overtakes this one, which then comes late.
                    self._valid(topic, stamp + period)
                    self._valid(topic, stamp)
                elif not (swap_at is not None and samples == swap_at + 1):
                    self._valid(topic, stamp)
                if plan and samples >= LEAD_SAMPLES:
                    fault = plan.pop(0)
                    spec = CONTRACT.topic(contract_name(topic))
                    self.harness.publish(topic, broken_message(spec, fault, stamp, period))
                samples += 1
            self.step += 1
        self.harness.spin()

    def fuzz(self, topic: str) -> None:
        """Run the faults of one topic; ``faults[topic]``: what the node must count."""
        spec = CONTRACT.topic(contract_name(topic))
        plan = faults_for(spec)
        kinds = [fault.kind for fault in plan]
        self.faults[topic] = {
            'rejected or dropped': len(plan) + 1,   # + the late sample of the out-of-order pair
            'not finite': sum(kind in ('nan', '+inf', '-inf') for kind in kinds),
            'out of range': kinds.count('absurd'),
            'stamp went backwards': kinds.count('past') + 1,
            'wrong frame': kinds.count('frame')}
        swap_at = LEAD_SAMPLES + len(plan) + 1
        samples_needed = swap_at + 2 + LEAD_SAMPLES
        self.advance(samples_needed * period_ns(spec.name) // STEP_NS, fuzz=topic, plan=plan,
                     swap_at=swap_at)
        assert not plan, f'{topic}: {len(plan)} faults not sent'


def start_node(name: str, run_root: Path) -> subprocess.Popen[str]:
    _, run_dir, params = prepare_run('sim', 'default', run_root / name)
    spec = SIM['nodes'][name]
    command = [sys.executable, '-m', f'{spec["package"]}.nodes.{spec["executable"]}',
               '--ros-args', '-r', f'__node:={name}', '--params-file', str(params[name])]
    log = (run_dir / f'{name}.log').open('w')
    return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ))


@pytest.mark.parametrize('name', list(SIM['nodes']))
def test_a_node_survives_garbage_on_every_input_and_counts_it(name: str,
                                                              tmp_path: Path) -> None:
    process = start_node(name, tmp_path)
    harness = Harness(name)
    try:
        subscribed = harness.subscriptions()
        # The contract knows every subscription (this is also what makes the list complete).
        unknown = {topic for topic in subscribed if contract_name(topic) not in CONTRACT.topics}
        assert not unknown, f'{name} subscribes to topics outside the contract: {unknown}'
        if name != 'recorder':   # it interprets nothing, so it needs no payload to break
            types = {CONTRACT.topic(contract_name(topic)).type for topic in subscribed}
            missing = types - set(PAYLOAD_FIELDS)
            assert not missing, f'no payload fields to break for {missing}'
        harness.connect(subscribed)
        topics = sorted(subscribed)
        feed = Feed(harness, topics)
        feed.advance(20)   # a clean start: every lockstep partner has begun
        for topic in topics:
            feed.fuzz(topic)
        feed.advance(20)
        assert process.poll() is None, (tmp_path / name / f'{name}.log').read_text()[-3000:]
        assert set(feed.faults) == subscribed   # every subscription was fuzzed
        if name == 'recorder':
            check_recorded_verbatim(harness, feed)
        else:
            check_counted(harness, feed)
        # The node kept computing through the faults, and all of it is finite.
        silent = [topic for topic in harness.outputs if not harness.received[topic]]
        assert not silent, f'{name} published nothing on {silent}'
        assert not harness.non_finite, harness.non_finite[:10]
    finally:
        harness.close()
        stop(process, timeout_s=30.0)
    assert process.returncode == 0, (tmp_path / name / f'{name}.log').read_text()[-3000:]


def _input_status(harness: Harness, topic: str) -> dict[str, str] | None:
    return next((values for status, values in harness.statuses.items()
                 if input_topic(status) == contract_name(topic)), None)


def _counts(values: dict[str, str]) -> dict[str, int]:
    """The counters of an input status that the faults must move, by reason."""
    def count(key: str) -> int:
        return int(values.get(key, 0))

    return {'rejected or dropped': count('rejected or dropped'),
            'not finite': count('rejected: not finite'),
            'out of range': count('rejected: out of range') + count('rejected by plant checks'),
            'stamp went backwards': count('rejected: stamp went backwards'),
            'wrong frame': count('rejected: wrong frame')}


def check_counted(harness: Harness, feed: Feed) -> None:
    """Each topic's input status counts exactly its faults (diagnostics come at 1 Hz)."""
    def counted() -> dict[str, dict[str, int] | None]:
        return {topic: _counts(status) if (status := _input_status(harness, topic)) else None
                for topic in feed.faults}

    deadline = time.monotonic() + 5.0
    while counted() != feed.faults and time.monotonic() < deadline:
        harness.spin(0.1)
    wrong = {topic: {'counted': counted()[topic], 'expected': expected}
             for topic, expected in feed.faults.items() if counted()[topic] != expected}
    assert not wrong, wrong


def check_recorded_verbatim(harness: Harness, feed: Feed) -> None:
    """The recorder's bag holds every message the test published, bad ones included."""
    def recorded() -> dict[str, int]:
        bag = harness.statuses.get('bag', {})
        return {topic: int(bag.get(topic, 0)) for topic in feed.faults}

    published = {topic: harness.published[topic] for topic in feed.faults}
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        harness.spin(0.1)
        counts = recorded()
        # /diagnostics also carries the recorder's own reports.
        if all(counts[topic] == published[topic] or (topic == '/diagnostics'
                                                     and counts[topic] > published[topic])
               for topic in published):
            return
    assert recorded() == published
