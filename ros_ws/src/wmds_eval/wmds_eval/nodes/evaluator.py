"""evaluator: ISO 2631-1 vibration and Weber ratio of the subject, online (``docs/evaluation.md``).

Inputs (``docs/node-graph.md``):

- ``imu/subject`` (1 kHz): the evaluated signal. Every accepted sample is one evaluation step,
  processed strictly in stamp order.
- ``motion/demanded_acceleration``, ``motion/tilt``, ``motion/reference_specific_force``
  (10 ms, latency 10 ms): the intended cue as the plant applies it — one cueing period after its
  stamp, the lockstep latency of ``wheels/command`` and ``motion/tilt`` — each through an
  ``Inbox``; the step at ``t`` uses the samples stamped ``floor((t − 10 ms) / 10 ms) * 10 ms``,
  so the result does not
  depend on the order in which the topics arrive. In lockstep a step waits for them. If a
  required sample can never come (a later one of that input is already there: it was rejected
  or lost) or the subject IMU has run ``evaluation.reference_wait_s`` of simulated time ahead of
  a missing one (the input is absent, e.g. a bag without motion cueing), the step holds the
  sample used last (before any, zeros) and counts it (``held``). At shutdown the waiting steps
  are evaluated the same way. In realtime mode (hardware) nothing waits: every IMU sample is
  evaluated at once with the newest reference samples.
- ``wheels/states`` is not subscribed: the online evaluation needs no wheel loads (the tyre
  Weber analysis of §4.4.2 runs offline in ``wmds analyze``).

Every step goes through :func:`wmds_eval.core.vibration.disturbance_inputs` and
:func:`wmds_eval.core.weber.horizontal_cue_deviation`, the definitions ``wmds analyze`` uses,
in blocks of one publish period fed to one streaming
:class:`~wmds_eval.core.vibration.VibrationEvaluator`.

Outputs at ``evaluation.publish_rate_hz`` (10 Hz) of *simulated* time: a block ends at every
boundary ``k * 100 ms``; the sample stamped on the boundary is its last one. When the block is
complete (the boundary's sample is evaluated, or a later one arrives) the node publishes, stamped
with the boundary,

- ``evaluation/vibration`` (VibrationMetrics): running r.m.s. per DoF and TVV at the end of the
  block, max TVV and exceedance share so far, evaluated time, samples rejected so far;
- ``evaluation/weber`` (WeberRatio): kappa, delta_a, a_ref and direction deviation of the last
  sample of the block. The direction deviation is undefined while the felt or intended force
  is below ``evaluation.weber.direction_min_reference_mps2`` (a direction nobody perceives);
  it is then published as 0 (every published number is finite; the whole-run statistics leave
  those samples out, as ``wmds analyze`` does).

Screening: every input runs through an ``InputGuard`` (contract bounds and frame; for the cueing
topics, which the contract gives no bounds, :data:`REFERENCE_BOUNDS`). Rejected samples are
counted by reason in ``/diagnostics`` and in ``samples_rejected``, together with the samples the
node drops itself (a repeated IMU stamp; a cueing sample off the 10 ms grid or not newer than
the last one: the first of a stamp wins).

On shutdown (``close()``) the node evaluates what is still pending and writes
``<run.directory>/evaluation_summary.json`` (the whole-run statistics, with the same keys as the
``vibration`` and ``weber_online`` sections of ``wmds analyze``'s summary, which reproduces them
from the recorded bag to 1e-9 relative) and its publication counts. The whole-run quantiles
are counted in fixed-size histograms (:mod:`wmds_eval.core.distribution`), so the node's memory
does not grow with the length of the run.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from collections import deque
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from rclpy.node import Node
from wmds_sim.core.input_guard import InputGuard
from wmds_sim.core.lockstep import MISSING, Inbox
from wmds_sim.core.run import RunConfig
from wmds_sim.ros_adapter.contract import load_contract
from wmds_sim.ros_adapter.diagnostics import DiagnosticsPublisher
from wmds_sim.ros_adapter.messages import imu_values, stamp_ns, to_stamp
from wmds_sim.ros_adapter.parameters import declare_config
from wmds_sim.ros_adapter.publishers import ContractPublishers, message_type, subscribe
from wmds_sim.ros_adapter.runner import main_for

from wmds_eval.bagio import rpy_from_quaternion
from wmds_eval.core.analysis import WeberOnlineStatistics
from wmds_eval.core.vibration import (EvaluationConfig, VibrationError, VibrationEvaluator,
                                      disturbance_inputs)
from wmds_eval.core.weber import horizontal_cue_deviation, level_to_subject
from wmds_eval.report import json_ready

__all__ = ['REFERENCE_BOUNDS', 'REFERENCE_TOPICS', 'SUMMARY_FILE', 'EvaluatorNode', 'main']

SUMMARY_FILE = 'evaluation_summary.json'
IMU_TOPIC = 'imu/subject'
REFERENCE_TOPICS = ('motion/demanded_acceleration', 'motion/tilt',
                    'motion/reference_specific_force')
#: Plausible ranges of the cueing inputs (the contract states none for them). Generous: the
#: IMU's own bound for accelerations (60 m/s^2, six times what any driving cue demands), tilt
#: below +-90 deg (tilt coordination stays below about 20 deg) and the IMU's rate bound.
REFERENCE_BOUNDS: dict[str, dict[str, tuple[float, float]]] = {
    'motion/demanded_acceleration': {'accel.linear': (-60.0, 60.0),
                                     'accel.angular': (-100.0, 100.0)},
    'motion/tilt': {'roll_rad': (-math.pi / 2, math.pi / 2),
                    'pitch_rad': (-math.pi / 2, math.pi / 2),
                    'roll_rate_radps': (-10.0, 10.0), 'pitch_rate_radps': (-10.0, 10.0)},
    'motion/reference_specific_force': {'vector': (-60.0, 60.0)},
}
#: Wall time without an accepted sample after which an input is reported stale.
STALE_AFTER_S = 1.0
#: Subscription queue: a few seconds of 1 kHz, so a busy executor does not drop samples.
QUEUE_DEPTH = 5000
_NS = 1_000_000_000
_ZERO2 = (0.0, 0.0)


class ImuSample(NamedTuple):
    stamp_ns: int
    felt: tuple[float, float, float]  # specific force, leveled axes, m/s^2
    rates: tuple[float, float]  # roll, pitch rate, rad/s
    attitude: tuple[float, float]  # roll, pitch of the subject, rad


class _Block:
    """Rows of the steps evaluated since the last publication (one publish period)."""

    def __init__(self) -> None:
        self.felt: list[tuple[float, float, float]] = []
        self.rates: list[tuple[float, float]] = []
        self.attitude: list[tuple[float, float]] = []
        self.demanded: list[tuple[float, float]] = []
        self.tilt_rates: list[tuple[float, float]] = []
        self.intended: list[tuple[float, float]] = []

    def __len__(self) -> int:
        return len(self.felt)


def reference_values(topic: str, message: Any) -> tuple[dict[str, Any], tuple[float, float]]:
    """Screened values and the pair the evaluation uses of one cueing message."""
    if topic == 'motion/demanded_acceleration':
        lin, ang = message.accel.linear, message.accel.angular
        return ({'accel.linear': (lin.x, lin.y, lin.z), 'accel.angular': (ang.x, ang.y, ang.z)},
                (lin.x, lin.y))
    if topic == 'motion/tilt':
        values = {'roll_rad': message.roll_rad, 'pitch_rad': message.pitch_rad,
                  'roll_rate_radps': message.roll_rate_radps,
                  'pitch_rate_radps': message.pitch_rate_radps}
        return values, (message.roll_rate_radps, message.pitch_rate_radps)
    vector = message.vector
    return {'vector': (vector.x, vector.y, vector.z)}, (vector.x, vector.y)


class EvaluatorNode(Node):
    def __init__(self, node_name: str = 'evaluator') -> None:
        super().__init__(node_name)
        self.run = declare_config(self, RunConfig, prefix='run.')
        declared = declare_config(self, EvaluationConfig, prefix='evaluation.')
        # The IMU reports rates; the evaluator differentiates them (as wmds analyze does).
        self.config = dataclasses.replace(declared, angular_input='rate')
        contract = load_contract()
        self.lockstep = self.run.time_mode == 'lockstep'
        self.reference_period_ns = {topic: round(_NS / contract.topic(topic).rate_hz)
                                    for topic in REFERENCE_TOPICS}
        self.publish_period_ns = round(_NS / self.config.publish_rate_hz)
        self.reference_wait_ns = round(self.config.reference_wait_s * _NS)
        imu_spec = contract.topic(IMU_TOPIC)
        self.input_guards = {IMU_TOPIC: InputGuard(IMU_TOPIC, bounds=imu_spec.plausible,
                                             stale_after_s=STALE_AFTER_S,
                                             expected_frame=imu_spec.frame_id)}
        self.inboxes: dict[str, Inbox[tuple[float, float]]] = {}
        for topic in REFERENCE_TOPICS:
            spec = contract.topic(topic)
            self.input_guards[topic] = InputGuard(topic, bounds={**REFERENCE_BOUNDS[topic],
                                                           **spec.plausible},
                                            stale_after_s=STALE_AFTER_S,
                                            expected_frame=spec.frame_id)
            period = self.reference_period_ns[topic]
            self.inboxes[topic] = Inbox(topic, period_ns=period, latency_ns=period,
                                        default=_ZERO2, lockstep=self.lockstep)
        self.dropped = {topic: 0 for topic in (IMU_TOPIC, *REFERENCE_TOPICS)}
        self.held = {topic: 0 for topic in REFERENCE_TOPICS}
        self._last_pushed_ns: dict[str, int | None] = dict.fromkeys(self.dropped)
        self._pending: deque[ImuSample] = deque()
        self._block = _Block()
        self._boundary_ns: int | None = None
        self._first_ns: int | None = None
        self._last_ns: int | None = None
        self.evaluator = VibrationEvaluator(self.config)
        self.weber_statistics = WeberOnlineStatistics(self.config)
        self._last_cue: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
        self._closed = False
        self._vibration_type = message_type(contract.topic('evaluation/vibration').type)
        self._weber_type = message_type(contract.topic('evaluation/weber').type)
        self._frames = {topic: contract.topic(topic).frame_id
                        for topic in ('evaluation/vibration', 'evaluation/weber')}
        self.outputs = ContractPublishers(self, 'evaluator', contract=contract)
        # Not drained (subscribe(..., drain=True)): a drained IMU backlog would run ahead of
        # the reference topics by more than reference_wait_ns and make the evaluator hold
        # references that are still on their way — results would depend on delivery timing.
        self._input_subscriptions = [
            subscribe(self, IMU_TOPIC, self._on_imu, contract=contract, depth=QUEUE_DEPTH)]
        for topic in REFERENCE_TOPICS:
            self._input_subscriptions.append(subscribe(
                self, topic, lambda message, topic=topic: self._on_reference(topic, message),
                contract=contract, depth=QUEUE_DEPTH))
        self.diagnostics = DiagnosticsPublisher(self)
        for topic in self.input_guards:
            self.diagnostics.add(f'{topic} input', lambda topic=topic: self._input_status(topic))
        self.diagnostics.add('lockstep', self._lockstep_status)
        self.diagnostics.add('outputs', self._outputs_status)
        self.diagnostics.add('vibration', self._vibration_status)
        self.get_logger().info(
            f'evaluator ready: {self.run.time_mode}, {self.config.sample_rate_hz:g} Hz, '
            f'publishing at {self.config.publish_rate_hz:g} Hz of simulated time')

    # -- input ---------------------------------------------------------------------------------

    @property
    def samples_rejected(self) -> int:
        """Input samples rejected by the guards or dropped by the node, all inputs."""
        return (sum(guard.rejected_total for guard in self.input_guards.values())
                + sum(self.dropped.values()))

    def _on_imu(self, message: Any) -> None:
        stamp = stamp_ns(message.header.stamp)
        guard = self.input_guards[IMU_TOPIC]
        if guard.check(stamp, imu_values(message), now_ns=self.get_clock().now().nanoseconds,
                       frame_id=message.header.frame_id) is not None:
            return
        last = self._last_pushed_ns[IMU_TOPIC]
        if last is not None and stamp <= last:
            self.dropped[IMU_TOPIC] += 1  # a repeated stamp: the first sample counts
            return
        self._last_pushed_ns[IMU_TOPIC] = stamp
        a, w, q = message.linear_acceleration, message.angular_velocity, message.orientation
        roll, pitch, _ = rpy_from_quaternion(q.w, q.x, q.y, q.z)
        self._pending.append(ImuSample(stamp, (a.x, a.y, a.z), (w.x, w.y), (roll, pitch)))
        self._drain()

    def _on_reference(self, topic: str, message: Any) -> None:
        stamp = stamp_ns(message.header.stamp)
        values, pair = reference_values(topic, message)
        if self.input_guards[topic].check(stamp, values, now_ns=self.get_clock().now().nanoseconds,
                                    frame_id=message.header.frame_id) is not None:
            return
        last = self._last_pushed_ns[topic]
        if (self.lockstep and stamp % self.reference_period_ns[topic]) or (
                last is not None and stamp <= last):
            self.dropped[topic] += 1  # off the grid, or not newer: the first of a stamp wins
            return
        self._last_pushed_ns[topic] = stamp
        self.inboxes[topic].push(stamp, pair)
        self._drain()

    # -- steps ---------------------------------------------------------------------------------

    def _drain(self, *, final: bool = False) -> None:
        """Evaluate every pending IMU sample whose reference samples are decided."""
        while self._pending:
            sample = self._pending[0]
            newest_ns = self._pending[-1].stamp_ns
            chosen = []
            held = []
            for topic, inbox in self.inboxes.items():
                value = inbox.take(sample.stamp_ns)
                if value is MISSING:
                    # Never coming: a later sample is there (this one was rejected or lost), the
                    # IMU is far ahead (the input is absent) or the run is over.
                    if not (len(inbox) or final
                            or newest_ns - sample.stamp_ns > self.reference_wait_ns):
                        return
                    value = inbox.hold_last()
                    held.append(topic)
                chosen.append(value)
            for topic in held:  # counted once the step is decided, not on every attempt
                self.held[topic] += 1
            self._pending.popleft()
            self._step(sample, *chosen)

    def _step(self, sample: ImuSample, demanded: tuple[float, float],
              tilt_rates: tuple[float, float], intended: tuple[float, float]) -> None:
        stamp = sample.stamp_ns
        if self._boundary_ns is None:
            self._first_ns = stamp
            self._boundary_ns = stamp - stamp % self.publish_period_ns + self.publish_period_ns
        if stamp > self._boundary_ns:
            # The boundary's own sample is missing: the block ends with the samples before it.
            self._flush(publish=True)
            self._boundary_ns = -(-stamp // self.publish_period_ns) * self.publish_period_ns
        block = self._block
        block.felt.append(sample.felt)
        block.rates.append(sample.rates)
        block.attitude.append(sample.attitude)
        block.demanded.append(demanded)
        block.tilt_rates.append(tilt_rates)
        block.intended.append(intended)
        self._last_ns = stamp
        if stamp == self._boundary_ns:
            self._flush(publish=True)
            self._boundary_ns += self.publish_period_ns

    def _flush(self, *, publish: bool) -> None:
        """Evaluate the block (one publish period of steps) and publish its end values."""
        block = self._block
        if not len(block):
            return
        self._block = _Block()
        felt = np.array(block.felt)
        attitude = np.array(block.attitude)
        translational, angular = disturbance_inputs(
            felt, np.array(block.rates), np.array(block.demanded), np.array(block.tilt_rates),
            gravity_mps2=self.config.weber.gravity_mps2)
        self.evaluator.process(translational, angular)
        felt_subject = level_to_subject(felt, attitude[:, 0], attitude[:, 1])[:, :2]
        cue = horizontal_cue_deviation(felt_subject, np.array(block.intended), self.config.weber)
        self.weber_statistics.add(cue)
        direction = float(cue.direction_rad[-1])
        if not math.isfinite(direction):
            direction = 0.0  # undefined (imperceptible forces): published as no deviation
        self._last_cue = (float(cue.kappa[-1]), float(cue.delta_a_mps2[-1]),
                          float(cue.a_ref_mps2[-1]), direction)
        if publish:
            self._publish(self._boundary_ns)

    def _publish(self, boundary_ns: int) -> None:
        stamp = to_stamp(boundary_ns)
        metrics = self._vibration_type()
        metrics.header.stamp = stamp
        metrics.header.frame_id = self._frames['evaluation/vibration']
        for key, value in self.evaluator.latest().items():
            setattr(metrics, key, value)
        metrics.samples_rejected = self.samples_rejected
        self.outputs['evaluation/vibration'].publish(metrics)
        weber = self._weber_type()
        weber.header.stamp = stamp
        weber.header.frame_id = self._frames['evaluation/weber']
        weber.kappa, weber.delta_a_mps2, weber.a_ref_mps2, weber.direction_deviation_rad = \
            self._last_cue
        weber.direction_threshold_rad = math.radians(self.config.weber.direction_threshold_deg)
        self.outputs['evaluation/weber'].publish(weber)

    # -- whole run -----------------------------------------------------------------------------

    def summary(self) -> dict[str, Any]:
        """Whole-run statistics (``evaluation_summary.json``)."""
        try:
            vibration = self.evaluator.statistics().to_dict()
        except VibrationError:
            vibration = None  # nothing evaluated
        weber = (self.weber_statistics.summary('motion/reference_specific_force')
                 if self.weber_statistics.samples else None)
        return {
            'source': f'evaluator node {self.get_fully_qualified_name()}',
            'quantity': ('superposition: the whole measured disturbance, road-induced and '
                         'motion-rendering parts together (wmds analyze separates them)'),
            'run': {'name': self.run.name, 'seed': self.run.seed,
                    'config_hash': self.run.config_hash, 'time_mode': self.run.time_mode},
            'sample_rate_hz': self.config.sample_rate_hz,
            'samples': self.evaluator.samples,
            'first_stamp_ns': self._first_ns,
            'last_stamp_ns': self._last_ns,
            'vibration': vibration,
            'weber_online': weber,
            'samples_rejected': self.samples_rejected,
            'inputs': {topic: {'accepted': guard.accepted,
                               'rejected': {reason.value: count for reason, count
                                            in guard.rejected.items() if count},
                               'dropped': self.dropped[topic],
                               'held': self.held.get(topic, 0)}
                       for topic, guard in self.input_guards.items()},
            'published': self.outputs.counts(),
        }

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._drain(final=True)
        self._flush(publish=False)
        if not self.run.directory:
            return
        directory = Path(self.run.directory)
        directory.mkdir(parents=True, exist_ok=True)
        (directory / SUMMARY_FILE).write_text(
            json.dumps(json_ready(self.summary()), indent=2) + '\n', encoding='utf-8')
        self.outputs.write_counts(self.run.directory)

    # -- diagnostics ---------------------------------------------------------------------------

    def _input_status(self, topic: str) -> tuple[str, str, dict[str, str]]:
        guard = self.input_guards[topic]
        values = guard.summary()
        values['dropped by the node'] = str(self.dropped[topic])
        if topic in self.held:
            values['steps held'] = str(self.held[topic])
        stale = guard.is_stale(self.get_clock().now().nanoseconds)
        values['stale'] = 'yes' if stale else 'no'
        bad = guard.rejected_total + self.dropped[topic]
        values['rejected or dropped'] = str(bad)
        if guard.accepted == 0:
            return 'stale', 'no sample accepted yet', values
        level = 'warn' if bad or stale or self.held.get(topic, 0) else 'ok'
        return level, f'{guard.accepted} accepted, {bad} rejected or dropped', values

    def _lockstep_status(self) -> tuple[str, str, dict[str, str]]:
        values = {'mode': self.run.time_mode, 'pending IMU samples': str(len(self._pending)),
                  'evaluated samples': str(self.evaluator.samples),
                  'last evaluated stamp ns': str(self._last_ns)}
        values.update({f'held {topic}': str(count) for topic, count in self.held.items()})
        held = sum(self.held.values())
        return ('warn' if held else 'ok'), f'{len(self._pending)} pending, {held} held', values

    def _outputs_status(self) -> tuple[str, str, dict[str, str]]:
        """Publications and matched subscriptions per output topic."""
        values = {}
        for topic, count in self.outputs.counts().items():
            publisher = self.outputs[topic]
            matched = getattr(publisher, 'get_subscription_count', None) or getattr(
                publisher, '_publisher').get_subscription_count
            values[f'{topic} published'] = str(count)
            values[f'{topic} subscribers'] = str(matched())
        unread = [key for key, value in values.items()
                  if key.endswith('subscribers') and value == '0']
        return (('warn', f'{len(unread)} topics without subscribers', values) if unread
                else ('ok', 'every topic has subscribers', values))

    def _vibration_status(self) -> tuple[str, str, dict[str, str]]:
        latest = self.evaluator.latest()
        values = {key: f'{value:.6g}' for key, value in latest.items()}
        values['samples rejected'] = str(self.samples_rejected)
        above = latest['total_vibration_value_mps2'] > self.config.threshold_mps2
        # Online the road-induced part is not separated (it needs the configuration's linear
        # closed loop and the surface): this is the superposition, wmds analyze splits it.
        message = (f"TVV (superposition of road and rendering) "
                   f"{latest['total_vibration_value_mps2']:.4f} m/s^2 "
                   f"({'above' if above else 'below'} {self.config.threshold_mps2:g})")
        return 'ok', message, values


NODE_CLASS = EvaluatorNode


def main() -> int:
    return main_for(EvaluatorNode, 'evaluator')


if __name__ == '__main__':
    sys.exit(main())
