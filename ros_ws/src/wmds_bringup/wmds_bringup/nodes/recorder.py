"""recorder: writes every contract topic into a rosbag2-conformant MCAP bag.

The bag goes to ``<run.directory>/bag``. Subscriptions are raw (no deserialisation), so the
recorder's cost per message is one copy and one append. On shutdown it closes the bag (summary,
``metadata.yaml``; the run manifest again with ``interrupted_by`` when the launcher marked the run
interrupted) and writes ``<run.directory>/recorded.json`` with the count per topic.

Log times (``wmds_bringup.recording``): the header stamps. In lockstep the wall-stamped health
topic (``/diagnostics``) is logged at the latest ``/clock`` received, so the bag has one time axis.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import sys
from pathlib import Path

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from wmds_sim.core.run import RunConfig
from wmds_sim.core.schema import ConfigError, param
from wmds_sim.ros_adapter.contract import load_contract
from wmds_sim.ros_adapter.diagnostics import DiagnosticsPublisher
from wmds_sim.ros_adapter.parameters import declare_config
from wmds_sim.ros_adapter.publishers import subscribe
from wmds_sim.ros_adapter.runner import main_for

from wmds_bringup.recording import INTERRUPTED_KEY, BagRecorder, interrupted_by, stamp_from_cdr


# The recorder must never be the one that drops: a queue of several seconds at 1 kHz.
RECORDER_QUEUE_DEPTH = 10_000
# Stamped by the nodes' wall clock, also in lockstep: health must advance when the simulation
# stalls. In lockstep they are logged at the simulated time of receipt (the latest /clock).
WALL_CLOCK_TOPICS = frozenset({'/diagnostics'})


@dataclasses.dataclass(frozen=True, kw_only=True)
class RecorderConfig:
    topics: tuple[str, ...] = param((), doc='contract topics to record; empty: all of them')
    flush_period_s: float = param(0.25, unit='s', gt=0.0,
                                  doc='longest time a message waits in memory before its chunk '
                                      'is written (bounds the loss on SIGKILL)')
    chunk_size_bytes: int = param(256 * 1024, unit='B', ge=4096, doc='uncompressed chunk size')


class RecorderNode(Node):
    def __init__(self, node_name: str = 'recorder') -> None:
        # No parameter services: six services in the executor's wait set, which is rebuilt for
        # every wait (the parameters are read-only and written in the run's parameter file).
        super().__init__(node_name, start_parameter_services=False)
        self.run = declare_config(self, RunConfig, prefix='run.')
        self.config = declare_config(self, RecorderConfig)
        if not self.run.directory:
            msg = f'{node_name}.run.directory: the recorder needs a run directory'
            raise ConfigError(msg)
        from wmds_eval.bagio import make_typestore

        contract = load_contract()
        topics = self.config.topics or tuple(contract.topics)
        manifest = {'run_name': self.run.name, 'seed': str(self.run.seed),
                    'config_hash': self.run.config_hash, 'time_mode': self.run.time_mode}
        config_file = Path(self.run.directory) / 'config.yaml'
        if config_file.exists():
            manifest['config_yaml'] = config_file.read_text(encoding='utf-8')
        self.bag = BagRecorder(Path(self.run.directory) / 'bag', typestore=make_typestore(),
                               manifest=manifest, chunk_size=self.config.chunk_size_bytes,
                               flush_period_s=self.config.flush_period_s)
        self._written = 0
        self._simulated_ns = 0   # the latest /clock: the simulated time of receipt (lockstep)
        lockstep = self.run.time_mode == 'lockstep'
        self._recording_subscriptions = []
        for topic in topics:
            spec = contract.topic(topic)
            name = self.resolve_topic_name(topic)
            channel = self.bag.add_topic(name, spec.type, contract.qos[spec.qos])
            write = self._write
            if lockstep and name == '/clock':
                write = self._write_clock
            elif lockstep and name in WALL_CLOCK_TOPICS:
                write = self._write_at_simulated_time
            self._recording_subscriptions.append(subscribe(
                self, topic, functools.partial(write, channel), contract=contract, raw=True,
                depth=RECORDER_QUEUE_DEPTH, drain=True))
        # Steady time: the flush bounds wall-clock loss on SIGKILL, whatever simulated time does.
        self.create_timer(self.config.flush_period_s, self.bag.flush_if_due,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.diagnostics = DiagnosticsPublisher(self)
        self.diagnostics.add('bag', lambda: ('ok', f'{sum(self.bag.counts().values())} messages',
                                             {topic: str(count) for topic, count
                                              in self.bag.counts().items()}))

    def activity(self) -> int:
        """Messages written so far: the runner drains the queue until this stops moving."""
        return self._written

    def _write(self, channel: int, data: bytes) -> None:
        self._written += 1
        self.bag.write(channel, data, receive_ns=self.get_clock().now().nanoseconds)

    def _write_clock(self, channel: int, data: bytes) -> None:
        stamp = stamp_from_cdr(data)   # rosgraph_msgs/Clock starts with its time, like a header
        if stamp is not None:
            self._simulated_ns = max(self._simulated_ns, stamp)
        self._write(channel, data)

    def _write_at_simulated_time(self, channel: int, data: bytes) -> None:
        self._written += 1
        self.bag.write(channel, data, receive_ns=self._simulated_ns, log_ns=self._simulated_ns)

    def close(self) -> None:
        signal_name = interrupted_by(Path(self.run.directory))
        summary = self.bag.close(
            manifest_update={INTERRUPTED_KEY: signal_name} if signal_name else None)
        counts = {topic.name: topic.count for topic in summary.topics}
        (Path(self.run.directory) / 'recorded.json').write_text(json.dumps(counts, indent=2))


NODE_CLASS = RecorderNode


def main() -> int:
    return main_for(RecorderNode, 'recorder')


if __name__ == '__main__':
    sys.exit(main())
