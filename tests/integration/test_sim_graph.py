"""End to end: the sim graph in separate processes, recorded, analysed, reproducible."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.slow]
pytest.importorskip('rclpy')

from wmds_bringup.recording import bag_info  # noqa: E402
from wmds_eval.mcap_records import scan  # noqa: E402

DURATION_S = 2.0
# Topics whose payloads depend only on configuration and seed (diagnostics carry wall time).
DETERMINISTIC = ('/imu/subject', '/imu/base', '/hexapod/state', '/hexapod/setpoint',
                 '/wheels/states', '/wheels/command', '/odom', '/motion/demanded_acceleration',
                 '/motion/tilt', '/motion/reference_specific_force', '/evaluation/vibration',
                 '/evaluation/weber', '/clock', '/run_info')


def wmds(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, '-m', 'wmds_bringup.cli', *args], capture_output=True,
                          text=True, timeout=timeout, check=False, env=dict(os.environ))


@pytest.fixture(scope='module')
def two_runs(tmp_path_factory) -> tuple[Path, Path, dict]:
    root = tmp_path_factory.mktemp('sim')
    first = wmds('run', '--duration', str(DURATION_S), '--out', str(root / 'a'), '--json')
    assert first.returncode == 0, first.stdout[-3000:] + first.stderr[-2000:]
    second = wmds('run', '--duration', str(DURATION_S), '--out', str(root / 'b'), '--json')
    assert second.returncode == 0, second.stdout[-3000:] + second.stderr[-2000:]
    return root / 'a', root / 'b', json.loads(first.stdout)


def payloads(bag: Path) -> dict[str, list[bytes]]:
    result = scan(next(bag.glob('*.mcap')))
    topics = {channel_id: channel.topic for channel_id, channel in result.channels.items()}
    streams: dict[str, list[tuple[int, bytes]]] = {}
    for message in result.messages:
        streams.setdefault(topics[message.channel_id], []).append(
            (message.log_time, message.data))
    return {topic: [data for _, data in sorted(items, key=lambda item: item[0])]
            for topic, items in streams.items()}


def test_a_short_run_records_every_contract_topic_at_its_rate(two_runs) -> None:
    run_dir, _, summary = two_runs
    info = bag_info(run_dir / 'bag')
    assert info['complete'], info['problems']
    counts = {topic['name']: topic['count'] for topic in info['topics']}
    steps = int(DURATION_S * 1000)
    # 1 kHz streams: one message per plant step (the state after each step, plus the initial).
    for topic in ('/imu/subject', '/imu/base', '/hexapod/state'):
        assert steps <= counts[topic] <= steps + 1, topic
    assert steps - 10 <= counts['/hexapod/setpoint'] <= steps + 1
    for topic in ('/wheels/states', '/odom', '/clock', '/motion/demanded_acceleration',
                  '/motion/tilt', '/motion/reference_specific_force', '/wheels/command'):
        assert steps // 10 - 2 <= counts[topic] <= steps // 10 + 1, topic
    for topic in ('/evaluation/vibration', '/evaluation/weber'):
        assert steps // 100 - 1 <= counts[topic] <= steps // 100 + 1, topic
    assert counts['/run_info'] == 1
    assert summary['messages_not_recorded'] == {}
    assert summary['analysis']['report'].endswith('report.html')


def test_the_bag_has_one_time_axis_the_simulated_one(two_runs) -> None:
    run_dir, _, _ = two_runs
    result = scan(next((run_dir / 'bag').glob('*.mcap')))
    topics = {channel_id: channel.topic for channel_id, channel in result.channels.items()}
    log_times: dict[str, list[int]] = {}
    for message in result.messages:
        log_times.setdefault(topics[message.channel_id], []).append(message.log_time)
    # The nodes stamp /diagnostics with the wall clock (epoch: ~1.8e18 ns); the recorder logs
    # it at the simulated time of receipt, so every log time lies in the run (2 s, from 0).
    assert len(log_times['/diagnostics']) >= 6   # six nodes, at least one second of run
    end_ns = max(log_times['/clock'])
    for topic, times in log_times.items():
        assert 0 <= min(times) and max(times) <= end_ns + 10**9, topic
    info = yaml.safe_load((run_dir / 'bag' / 'metadata.yaml').read_text())
    duration_ns = info['rosbag2_bagfile_information']['duration']['nanoseconds']
    assert duration_ns <= (DURATION_S + 1.0) * 1e9


def test_the_same_seed_gives_bit_identical_payloads(two_runs) -> None:
    first, second, _ = two_runs
    a, b = payloads(first / 'bag'), payloads(second / 'bag')
    for topic in DETERMINISTIC:
        assert topic in a, topic
        assert a[topic] == b[topic], f'{topic} differs between two runs of the same seed'


def test_wmds_analyze_reads_the_recorded_bag(two_runs, tmp_path: Path) -> None:
    run_dir, _, _ = two_runs
    result = wmds('analyze', str(run_dir / 'bag'), '--report', str(tmp_path / 'report'),
                  '--json', str(tmp_path / 'summary.json'))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / 'report' / 'index.md').exists()
    assert (tmp_path / 'report' / 'report.html').exists()
    assert json.loads((tmp_path / 'summary.json').read_text())


def test_sigint_shuts_the_graph_down_with_a_complete_bag(tmp_path: Path) -> None:
    process = subprocess.Popen(
        [sys.executable, '-m', 'wmds_bringup.cli', 'launch', 'sim', '--duration', '600',
         '--out', str(tmp_path / 'run')], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, env=dict(os.environ))
    deadline = time.monotonic() + 120
    counts = tmp_path / 'run' / 'bag'
    while time.monotonic() < deadline and not counts.exists():
        time.sleep(0.2)
    time.sleep(8.0)
    process.send_signal(signal.SIGINT)
    output, _ = process.communicate(timeout=120)
    assert process.returncode == 0, output[-3000:]
    info = bag_info(tmp_path / 'run' / 'bag')
    assert info['complete'], info['problems']
    assert info['message_count'] > 0
    assert yaml.safe_load((tmp_path / 'run' / 'bag' / 'metadata.yaml').read_text())


STEP_RUN_S = 3.0


@pytest.fixture(scope='module')
def step_run(tmp_path_factory) -> tuple[Path, dict]:
    """The default configuration on class A driving off with a 2 m/s² step from 0.2 s: the
    platform moves from the start, so the road under its wheels excites it."""
    from wmds_bringup.system_config import system_config_path

    root = tmp_path_factory.mktemp('step')
    document = yaml.safe_load(system_config_path('default').read_text())
    document['scenario'] = {'kind': 'step', 'step_magnitude_mps2': 2.0, 'step_start_s': 0.2,
                            'step_rise_s': 0.3, 'step_hold_s': 1.0, 'duration_s': STEP_RUN_S}
    config = root / 'step.yaml'
    config.write_text(yaml.safe_dump(document))
    result = wmds('run', '--config', str(config), '--out', str(root / 'run'), '--json')
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    return root / 'run', json.loads(result.stdout)


def test_the_road_induced_part_agrees_between_the_graph_the_engine_and_the_sweep_model(
        step_run) -> None:
    from wmds_bringup.engine import run_offline
    from wmds_bringup.road_induced import road_under_wheels
    from wmds_bringup.road_response import road_response
    from wmds_bringup.system_config import load_system_config
    from wmds_eval.bagio import read_bag

    run_dir, summary = step_run
    graph = summary['analysis']['summary']['road_induced']
    config = load_system_config(run_dir / 'config.yaml')
    engine = run_offline(config, duration_s=STEP_RUN_S).summary()['road_induced']
    wheels = read_bag(run_dir / 'bag')['wheels']
    sweep_model = road_response(config, road=road_under_wheels(
        config, wheels.stamp_ns, wheels.fields['contact_point_m'][:, :, :2]))
    # The engine and the graph compute the same trajectory (docs/engine.md); the three feed the
    # same contact points through the same linear loop, so only the float64 round trip of the
    # bag's contact points could separate them: far below 1e-6 relative.
    assert graph['roughness_cm3'] == config['road'].roughness_coefficient_cm3
    for level, value in graph['tvv_quantiles'].items():
        assert engine['tvv_quantiles'][level] == pytest.approx(value, rel=1e-6)
    assert engine['max_tvv_mps2'] == pytest.approx(graph['max_tvv_mps2'], rel=1e-6)
    assert float(np.max(sweep_model.total_vibration_value_mps2)) == pytest.approx(
        graph['max_tvv_mps2'], rel=1e-6)
    assert graph['max_tvv_mps2'] > 1e-3          # class A: a real road part to compare


def test_sustained_tilt_coordination_leaves_the_heave_at_rest_in_the_graph(tmp_path) -> None:
    from wmds_bringup.system_config import system_config_path
    from wmds_eval.bagio import read_bag

    # A flat floor and a sustained 2 m/s² demand: the cueing holds ≈ 8.2° of pitch for 9 s.
    # imu/subject is leveled, so nothing in the heave channel may move (the engine gives
    # 0.3 mm). Forming the heave against the tilted HTP axis instead read g(1 − cos 8.2°) =
    # 0.1 m/s² as a vertical acceleration and drove the heave 44 mm down within these 10 s.
    document = yaml.safe_load(system_config_path('default').read_text())
    document['road'] = {'kind': 'stochastic_2d', 'roughness_cm3': 1e-6}
    document['scenario'] = {'kind': 'step', 'step_magnitude_mps2': 2.0, 'step_start_s': 0.2,
                            'step_rise_s': 0.5, 'step_hold_s': 20.0, 'duration_s': 10.0}
    config = tmp_path / 'tilt.yaml'
    config.write_text(yaml.safe_dump(document))
    result = wmds('run', '--config', str(config), '--out', str(tmp_path / 'run'), '--json')
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    hexapod = read_bag(tmp_path / 'run' / 'bag')['hexapod']
    pitch = np.degrees(hexapod.fields['orientation_rpy'][:, 1])
    assert np.max(np.abs(pitch)) > 8.0                  # the tilt coordination did act
    assert np.max(np.abs(hexapod.fields['position_m'][:, 2])) < 0.005
