"""The evaluator node: online metrics equal to the offline analysis of the bag, robust inputs.

The node runs as a real process. The test plays the plant and motion cueing: it publishes 2 s of
a 1 kHz subject IMU with a known vibration and the three 10 ms cueing topics (the reference
specific force three slots late, so the node has to wait for it), and records the same clean
stream into a bag with the project's ``BagRecorder``. Garbage samples (NaN, absurd values, a
stamp going backwards, a wrong frame) go to the node only: the node must reject and count them,
keep running, and end with exactly the whole-run numbers ``wmds analyze`` computes from the bag.
One cueing sample exists only as garbage, so the node holds the previous one for its slot, and
the analysis must select the same.
"""

from __future__ import annotations

import json
import math
import signal
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.slow]
rclpy = pytest.importorskip('rclpy')

from geometry_msgs.msg import AccelStamped, Vector3Stamped  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from wmds_bringup.launcher import NodeSpec, node_parameters  # noqa: E402
from wmds_bringup.recording import BagRecorder  # noqa: E402
from wmds_eval.bagio import make_typestore  # noqa: E402
from wmds_eval.cli_analyze import analyse_bag  # noqa: E402
from wmds_eval.core.analysis import REFERENCE_PERIOD_NS  # noqa: E402
from wmds_eval.core.vibration import EvaluationConfig  # noqa: E402
from wmds_msgs.msg import TiltCommand  # noqa: E402
from wmds_sim.core.params import GRAVITY_MPS2  # noqa: E402
from wmds_sim.core.schema import to_mapping  # noqa: E402
from wmds_sim.ros_adapter.contract import load_contract, qos_profile  # noqa: E402
from wmds_sim.ros_adapter.publishers import subscribe  # noqa: E402

from support.processes import running  # noqa: E402

G = GRAVITY_MPS2
IMU_NS = 1_000_000
SLOT_NS = 10_000_000
DURATION_NS = 2_000_000_000  # IMU samples 0 .. 2000 ms; the last one ends the last block
FORCE_LAG_SLOTS = 3  # reference specific force published three slots late
HELD_SLOT = 150  # its tilt sample exists only as NaN garbage: the node holds slot 149
THRESHOLD = 0.02  # not the default, to show the evaluation section reaches the node
REFERENCES = ('motion/demanded_acceleration', 'motion/tilt', 'motion/reference_specific_force')


# ------------------------------------------------------------------------------------------------
# The stream
# ------------------------------------------------------------------------------------------------


def header(message: Any, stamp_ns: int, frame: str) -> Any:
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    message.header.frame_id = frame
    return message


def cue_of_slot(slot: int) -> tuple[float, float, float]:
    """Demanded x acceleration, commanded pitch rate and intended x force of a 10 ms slot.

    Every slot differs, so selecting another slot's sample would change every number.
    """
    t = slot * SLOT_NS * 1e-9
    return 0.8 * min(t / 1.5, 1.0) + 0.002 * (slot % 7), 0.02 * math.sin(2 * math.pi * 0.7 * t), \
        0.75 * min(t / 1.5, 1.0) + 0.001 * (slot % 5)


def imu_message(k: int, *, frame: str = 'subject_link') -> Imu:
    """Subject IMU at k ms: the slot's demand, a 6 Hz heave vibration, small roll and pitch."""
    t = k * IMU_NS * 1e-9
    demand, pitch_rate, _ = cue_of_slot(k * IMU_NS // SLOT_NS)
    message = header(Imu(), k * IMU_NS, frame)
    roll = 0.004 * math.sin(2 * math.pi * 0.5 * t)
    message.orientation.x, message.orientation.w = math.sin(roll / 2), math.cos(roll / 2)
    message.linear_acceleration.x = demand + 0.05 * math.sin(2 * math.pi * 3.0 * t)
    message.linear_acceleration.y = 0.02 * math.sin(2 * math.pi * 5.0 * t)
    message.linear_acceleration.z = G + 0.3 * math.sin(2 * math.pi * 6.0 * t)
    message.angular_velocity.x = 0.01 * math.sin(2 * math.pi * 2.0 * t)
    message.angular_velocity.y = pitch_rate + 0.005 * math.sin(2 * math.pi * 4.0 * t)
    return message


def reference_messages(slot: int) -> dict[str, Any]:
    demand, pitch_rate, force = cue_of_slot(slot)
    stamp = slot * SLOT_NS
    accel = header(AccelStamped(), stamp, 'base_link')
    accel.accel.linear.x = demand
    tilt = header(TiltCommand(), stamp, 'base_link')
    tilt.pitch_rate_radps = pitch_rate
    vector = header(Vector3Stamped(), stamp, 'subject_link')
    vector.vector.x = force
    return dict(zip(REFERENCES, (accel, tilt, vector), strict=True))


def garbage() -> dict[tuple[str, int], list[Any]]:
    """Samples the node must reject, keyed by (topic, the IMU ms or slot before which they go).

    The IMU ones go out just before the good sample of the same stamp (or, the backwards one,
    after a later sample); each is rejected for exactly one reason.
    """
    nan_imu = imu_message(500)
    nan_imu.linear_acceleration.z = math.nan
    absurd_imu = imu_message(700)
    absurd_imu.linear_acceleration.x = 1e6
    backwards_imu = imu_message(100)  # published after the 900 ms sample
    wrong_frame_imu = imu_message(1100, frame='base_link')
    nan_tilt = reference_messages(50)['motion/tilt']
    nan_tilt.pitch_rate_radps = math.nan
    absurd_force = reference_messages(80)['motion/reference_specific_force']
    absurd_force.vector.x = 1e3
    backwards_demand = reference_messages(10)['motion/demanded_acceleration']  # after slot 120
    held_tilt = reference_messages(HELD_SLOT)['motion/tilt']
    held_tilt.roll_rad = math.inf
    return {('imu/subject', 500): [nan_imu], ('imu/subject', 700): [absurd_imu],
            ('imu/subject', 901): [backwards_imu], ('imu/subject', 1100): [wrong_frame_imu],
            ('motion/tilt', 50): [nan_tilt],
            ('motion/reference_specific_force', 80): [absurd_force],
            ('motion/demanded_acceleration', 121): [backwards_demand],
            ('motion/tilt', HELD_SLOT): [held_tilt]}


REJECTED = {'not finite': 3, 'out of range': 2, 'stamp went backwards': 2, 'wrong frame': 1}


class Harness:
    """Publishes the stream, records the clean part, listens to the evaluator."""

    def __init__(self, bag_dir: Path) -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('evaluator_test', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        contract = load_contract()
        self.publishers_by_topic = {}
        for topic, message_type in (('imu/subject', Imu), ('motion/demanded_acceleration',
                                                           AccelStamped),
                                    ('motion/tilt', TiltCommand),
                                    ('motion/reference_specific_force', Vector3Stamped)):
            qos = qos_profile(contract.topic(topic).qos)
            qos.depth = 5000  # the whole test stream: the writer never overwrites a sample
            self.publishers_by_topic[topic] = self.node.create_publisher(message_type, topic, qos)
        self.bag = BagRecorder(bag_dir, typestore=make_typestore())
        self.channels = {topic: self.bag.add_topic(f'/{topic}', contract.topic(topic).type,
                                                   contract.qos[contract.topic(topic).qos])
                         for topic in self.publishers_by_topic}
        self.vibration: list[Any] = []
        self.weber: list[Any] = []
        self.diagnostics: dict[str, dict[str, str]] = {}
        # The node's outputs go into the bag too, as the recorder would record them, so that
        # the analysis compares them with its own per-sample values.
        for topic in ('evaluation/vibration', 'evaluation/weber'):
            spec = contract.topic(topic)
            self.channels[topic] = self.bag.add_topic(f'/{topic}', spec.type,
                                                      contract.qos[spec.qos])
        self._keep = [
            subscribe(self.node, 'evaluation/vibration', lambda message: self._on_output(
                'evaluation/vibration', self.vibration, message), depth=1000),
            subscribe(self.node, 'evaluation/weber', lambda message: self._on_output(
                'evaluation/weber', self.weber, message), depth=1000),
            subscribe(self.node, '/diagnostics', self._on_diagnostics)]

    def _on_output(self, topic: str, into: list[Any], message: Any) -> None:
        into.append(message)
        self.bag.write(self.channels[topic], serialize_message(message), receive_ns=0)

    def _on_diagnostics(self, message: Any) -> None:
        for status in message.status:
            self.diagnostics[status.name] = {value.key: value.value for value in status.values}

    def status(self, source: str) -> dict[str, str]:
        return self.diagnostics.get(f'/evaluator: {source}', {})

    def spin_until(self, condition: Any, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.005)
        return True

    def publish(self, topic: str, message: Any, *, record: bool = True) -> None:
        self.publishers_by_topic[topic].publish(message)
        if record:
            self.bag.write(self.channels[topic], serialize_message(message), receive_ns=0)

    def play(self) -> None:
        bad = garbage()
        last_slot = DURATION_NS // SLOT_NS
        for slot in range(last_slot + 1):
            references = reference_messages(slot)
            for topic in ('motion/demanded_acceleration', 'motion/tilt'):
                for message in bad.get((topic, slot), []):
                    self.publish(topic, message, record=False)
                if not (topic == 'motion/tilt' and slot == HELD_SLOT):
                    self.publish(topic, references[topic])
            for k in range(slot * 10, min(slot * 10 + 10, DURATION_NS // IMU_NS + 1)):
                for message in bad.get(('imu/subject', k), []):
                    self.publish('imu/subject', message, record=False)
                self.publish('imu/subject', imu_message(k))
            late = slot - FORCE_LAG_SLOTS
            for message in bad.get(('motion/reference_specific_force', late), []):
                self.publish('motion/reference_specific_force', message, record=False)
            if late >= 0:
                self.publish('motion/reference_specific_force',
                             reference_messages(late)['motion/reference_specific_force'])
            self.executor.spin_once(timeout_sec=0.002)  # paces the stream, takes the outputs
        for late in range(last_slot - FORCE_LAG_SLOTS + 1, last_slot + 1):
            self.publish('motion/reference_specific_force',
                         reference_messages(late)['motion/reference_specific_force'])

    def close(self) -> None:
        self.bag.close()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture(scope='module')
def evaluated(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Run the node on the stream once; everything the tests look at."""
    tmp = tmp_path_factory.mktemp('evaluator')
    run_dir = tmp / 'run'
    config = EvaluationConfig(threshold_mps2=THRESHOLD)
    system = tmp / 'system.yaml'
    system.write_text(yaml.safe_dump({'evaluation': to_mapping(config)}))
    spec = NodeSpec(name='evaluator', package='wmds_eval', executable='evaluator',
                    sections=('evaluation',), parameters={})
    params = tmp / 'evaluator.yaml'
    params.write_text(yaml.safe_dump({'/evaluator': {'ros__parameters': node_parameters(
        spec, {'evaluation': to_mapping(config)},
        {'run.name': 'evaluator_test', 'run.directory': str(run_dir)})}}))
    harness = Harness(tmp / 'bag')
    command = [sys.executable, '-m', 'wmds_eval.nodes.evaluator', '--ros-args', '--params-file',
               str(params)]
    try:
        with running(command, ready_line='evaluator ready') as process:
            def connected() -> bool:
                return (all(publisher.get_subscription_count() == 1
                            for publisher in harness.publishers_by_topic.values())
                        and harness.status('outputs').get('evaluation/vibration subscribers')
                        == '1' and harness.status('outputs').get('evaluation/weber subscribers')
                        == '1')

            assert harness.spin_until(connected, 30.0), harness.diagnostics
            harness.play()
            end = DURATION_NS // 10**9
            assert harness.spin_until(lambda: harness.vibration and harness.weber
                                      and harness.weber[-1].header.stamp.sec == end, 20.0), (
                f'last output never came: {len(harness.vibration)} metrics received')
            # Diagnostics come at 1 Hz: wait for a report that has seen every sample.
            assert harness.spin_until(lambda: harness.status('imu/subject input').get(
                'accepted') == str(DURATION_NS // IMU_NS + 1), 10.0), harness.diagnostics
            diagnostics = dict(harness.diagnostics)
            process.send_signal(signal.SIGINT)
            output, _ = process.communicate(timeout=20)
            exit_code = process.returncode
    finally:
        harness.close()
    return {'run_dir': run_dir, 'bag': tmp / 'bag', 'system': system, 'tmp': tmp,
            'vibration': harness.vibration, 'weber': harness.weber, 'diagnostics': diagnostics,
            'exit_code': exit_code, 'output': output}


def stamp_of(message: Any) -> int:
    return message.header.stamp.sec * 10**9 + message.header.stamp.nanosec


# ------------------------------------------------------------------------------------------------
# Tests
# ------------------------------------------------------------------------------------------------


def compare(node: Any, offline: Any, path: str = '') -> list[str]:
    """Paths where two JSON trees differ (numbers by more than 1e-9 relative)."""
    if isinstance(node, dict):
        if set(node) != set(offline):
            return [f'{path}: keys {sorted(node)} != {sorted(offline)}']
        return [issue for key in node for issue in compare(node[key], offline[key],
                                                               f'{path}.{key}')]
    if isinstance(node, float) or isinstance(offline, float):
        if node is None or offline is None or node != pytest.approx(offline, rel=1e-9, abs=0):
            return [f'{path}: node {node!r} != offline {offline!r}']
        return []
    return [] if node == offline else [f'{path}: node {node!r} != offline {offline!r}']


def test_the_node_summary_equals_the_offline_analysis_of_the_bag(evaluated: dict) -> None:
    assert evaluated['exit_code'] == 0, evaluated['output']
    summary = json.loads((evaluated['run_dir'] / 'evaluation_summary.json').read_text())
    outcome = analyse_bag(evaluated['bag'], report_dir=evaluated['tmp'] / 'report',
                          config_file=evaluated['system'])
    offline = outcome['summary']
    # Every accepted IMU sample was evaluated, the garbage left no trace.
    assert summary['samples'] == offline['samples'] == DURATION_NS // IMU_NS + 1
    # Hard requirement (docs/evaluation.md): the same core on the same inputs, selected by the
    # same lockstep rule; only the summation order of the whole-run sums differs (rounding
    # ~1e-16 relative per addition), so 1e-9 relative holds with a wide margin.
    assert compare(summary['vibration'], offline['vibration'], 'vibration') == []
    assert compare(summary['weber_online'], offline['weber_online'], 'weber_online') == []
    assert summary['weber_online']['intended_cue_from'] == 'motion/reference_specific_force'
    # Not trivially equal: the vibration is felt (6 Hz, 0.3 m/s^2 amplitude, W_k(6.3 Hz) ~ 1.05:
    # overall r.m.s. ~ 0.3 / sqrt(2) * 1.05 = 0.22 m/s^2) and above the threshold.
    assert summary['vibration']['overall_rms']['z'] == pytest.approx(0.3 / math.sqrt(2) * 1.05,
                                                                     rel=0.1)
    assert summary['vibration']['threshold_mps2'] == THRESHOLD
    assert summary['vibration']['exceedance_share'] > 0.5
    assert Path(outcome['report']).is_file()
    assert any(line.startswith('superposition max TVV') for line in outcome['table'])


def test_the_held_slot_uses_the_previous_sample_online_and_offline(evaluated: dict) -> None:
    summary = json.loads((evaluated['run_dir'] / 'evaluation_summary.json').read_text())
    # The tilt sample of slot 150 never came (only as garbage): its 10 IMU steps held slot 149.
    assert summary['inputs']['motion/tilt']['held'] == 10
    assert summary['inputs']['motion/demanded_acceleration']['held'] == 0
    assert summary['inputs']['motion/reference_specific_force']['held'] == 0
    assert REFERENCE_PERIOD_NS == round(1e9 / load_contract().topic('motion/tilt').rate_hz)


def test_garbage_is_rejected_counted_and_the_node_keeps_publishing(evaluated: dict) -> None:
    summary = json.loads((evaluated['run_dir'] / 'evaluation_summary.json').read_text())
    rejected: dict[str, int] = {}
    for entry in summary['inputs'].values():
        for reason, count in entry['rejected'].items():
            rejected[reason] = rejected.get(reason, 0) + count
    assert rejected == REJECTED
    total = sum(REJECTED.values())
    assert summary['samples_rejected'] == total
    last = evaluated['vibration'][-1]
    assert last.samples_rejected == total
    diagnostics = evaluated['diagnostics']
    imu = diagnostics['/evaluator: imu/subject input']
    assert imu['rejected: not finite'] == '1'
    assert imu['rejected: out of range'] == '1'
    assert imu['rejected: stamp went backwards'] == '1'
    assert imu['rejected: wrong frame'] == '1'
    assert 'imu/subject: wrong frame' in imu['last rejection']
    assert diagnostics['/evaluator: motion/tilt input']['rejected: not finite'] == '2'


def test_outputs_come_every_100_ms_of_simulated_time_and_are_finite(evaluated: dict) -> None:
    vibration, weber = evaluated['vibration'], evaluated['weber']
    expected = [k * 100_000_000 for k in range(1, DURATION_NS // 100_000_000 + 1)]
    assert [stamp_of(m) for m in vibration] == expected
    assert [stamp_of(m) for m in weber] == expected
    published = json.loads((evaluated['run_dir'] / 'published' / 'evaluator.json').read_text())
    assert published == {'/evaluation/vibration': len(expected),
                         '/evaluation/weber': len(expected)}
    for message in vibration:
        values = [getattr(message, name) for name in message.get_fields_and_field_types()
                  if name not in ('header', 'samples_rejected')]
        assert all(math.isfinite(value) for value in values), message
        assert message.header.frame_id == 'subject_link'
    for message in weber:
        assert all(math.isfinite(value) for value in (
            message.kappa, message.delta_a_mps2, message.a_ref_mps2,
            message.direction_deviation_rad)), message
    # The first block ends at 100 ms with 101 samples; evaluated time counts them.
    assert vibration[0].evaluated_time_s == pytest.approx(0.101, abs=1e-12)
    assert vibration[-1].evaluated_time_s == pytest.approx(2.001, abs=1e-12)
    # At 2 s the intended cue is the one the plant applies then: slot 199's (one cueing period
    # after its stamp), 0.75 m/s^2 + the slot's offset; the felt one differs by the 3 Hz sine
    # and the demand/force offset: kappa = delta_a / a_PT stays well below 1.
    assert weber[-1].a_ref_mps2 == pytest.approx(cue_of_slot(199)[2], rel=1e-12)
    assert 0.0 < weber[-1].kappa < 1.0
    assert weber[-1].direction_threshold_rad == pytest.approx(math.radians(6.0), rel=1e-12)
    assert all(m.total_vibration_value_mps2 > 0.0 for m in vibration)


def test_published_running_values_equal_the_offline_ones_at_their_stamps(evaluated: dict) -> None:
    offline = analyse_bag(evaluated['bag'], report_dir=None,
                          config_file=evaluated['system'])['summary']
    # Each output is stamped with the IMU sample that ends its block, where the analysis has
    # the same per-sample value: equal to rounding (1e-12 m/s^2 on values of ~0.2 m/s^2).
    assert offline['node_metrics']['messages'] == len(evaluated['vibration'])
    assert offline['node_metrics']['max_abs_tvv_difference_mps2'] < 1e-12
    assert offline['node_weber']['messages'] == len(evaluated['weber'])
    assert offline['node_weber']['max_abs_kappa_difference'] < 1e-12
    published_max = max(m.max_total_vibration_value_mps2 for m in evaluated['vibration'])
    assert published_max == pytest.approx(
        offline['vibration']['max_total_vibration_value_mps2'], rel=1e-12)


# ------------------------------------------------------------------------------------------------
# The waiting rules, in-process (callbacks called directly, no transport)
# ------------------------------------------------------------------------------------------------


class InProcess:
    """An EvaluatorNode in this process (default context), outputs captured, not published."""

    def __init__(self, tmp_path: Path, *parameters: str) -> None:
        from wmds_eval.nodes.evaluator import EvaluatorNode

        arguments = ['evaluator', '--ros-args', '-p', f'run.directory:={tmp_path}']
        for parameter in parameters:
            arguments += ['-p', parameter]
        rclpy.init(args=arguments)
        self.node = EvaluatorNode()
        self.out: dict[str, list[Any]] = {'evaluation/vibration': [], 'evaluation/weber': []}
        for topic, into in self.out.items():
            self.node.outputs[topic].publish = into.append

    def imu(self, k: int) -> None:
        self.node._on_imu(imu_message(k))  # noqa: SLF001 - the subscription callback

    def references(self, slot: int) -> None:
        for topic, message in reference_messages(slot).items():
            self.node._on_reference(topic, message)  # noqa: SLF001

    def close(self) -> dict[str, Any]:
        self.node.close()
        summary = json.loads((Path(self.node.run.directory) / 'evaluation_summary.json')
                             .read_text())
        self.node.destroy_node()
        rclpy.shutdown()
        return summary


def test_lockstep_waits_for_the_cue_and_holds_an_absent_one_after_the_wait(
        tmp_path: Path) -> None:
    node = InProcess(tmp_path, 'evaluation.reference_wait_s:=0.2')
    try:
        for k in range(100):
            node.imu(k)
        # No cueing sample yet, the IMU only 99 ms ahead: the first 10 ms run with the neutral
        # default (the plant applies a cue one 10 ms period after its stamp, so none is applied
        # before 10 ms; they wait only for the block to end); every later step waits.
        assert node.node.evaluator.samples == 0 and len(node.node._pending) == 90  # noqa: SLF001
        for k in range(100, 400):
            node.imu(k)
        # 399 ms ahead: the steps more than 200 ms behind the newest IMU sample ran with the
        # neutral default (the input is absent) and were counted as held: 10 … 198 ms.
        assert node.node._pending[0].stamp_ns == 199 * IMU_NS  # noqa: SLF001
        assert node.node.held['motion/tilt'] == 189
        for slot in range(18, 40):
            node.references(slot)
        # The cue arrived: every waiting step from 199 ms on has its slot's sample now (the
        # evaluator is fed per block, up to the 300 ms boundary).
        assert len(node.node._pending) == 0  # noqa: SLF001
        assert node.node.evaluator.samples == 301
        assert node.node.held['motion/tilt'] == 189
    finally:
        summary = node.close()
    assert summary['samples'] == 400
    assert [stamp_of(m) for m in node.out['evaluation/vibration']] == [
        100_000_000, 200_000_000, 300_000_000]


def test_realtime_evaluates_each_sample_at_once_with_the_newest_cue(tmp_path: Path) -> None:
    node = InProcess(tmp_path, 'run.time_mode:=realtime')
    try:
        node.references(0)
        node.references(5)  # newest: used by every step from now on, whatever its stamp
        for k in range(101):
            node.imu(k)
        assert node.node.evaluator.samples == 101  # the first block, 0 .. 100 ms
        assert len(node.node._pending) == 0  # noqa: SLF001
        weber = node.out['evaluation/weber']
        assert [stamp_of(m) for m in weber] == [100_000_000]
        assert weber[0].a_ref_mps2 == pytest.approx(cue_of_slot(5)[2], rel=1e-12)
        # a_ref = 0.025 m/s^2 < a_PT: no perceivable direction, published as 0 (finite).
        assert weber[0].a_ref_mps2 < 0.2 and weber[0].direction_deviation_rad == 0.0
    finally:
        summary = node.close()
    assert summary['run']['time_mode'] == 'realtime'
    assert summary['inputs']['motion/tilt']['held'] == 0
