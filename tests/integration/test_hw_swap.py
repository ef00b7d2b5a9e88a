"""The hw node set runs against drivers in place of the plant, and check-driver vouches for them."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.slow]
pytest.importorskip('rclpy')

from wmds_bringup.launcher import load_nodeset  # noqa: E402
from wmds_bringup.recording import bag_info  # noqa: E402

FIXTURES = Path(__file__).resolve().parents[1] / 'fixtures'


def environment() -> dict[str, str]:
    env = dict(os.environ)
    env['PYTHONPATH'] = f'{FIXTURES}{os.pathsep}{env.get("PYTHONPATH", "")}'
    return env


def start_fake_driver(tmp_path: Path, fault: str) -> subprocess.Popen:
    params = tmp_path / f'driver_{fault}.yaml'
    params.write_text(yaml.safe_dump({'/fake_driver': {'ros__parameters': {'fault': fault}}}))
    return subprocess.Popen([sys.executable, '-m', 'wmds_fixture_nodes.nodes.fake_driver',
                             '--ros-args', '--params-file', str(params)], env=environment(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def test_the_hw_graph_commands_the_drivers_and_the_drivers_pass_the_contract(
        tmp_path: Path) -> None:
    driver = start_fake_driver(tmp_path, 'none')
    graph = subprocess.Popen([sys.executable, '-m', 'wmds_bringup.cli', 'launch', 'hw',
                              '--out', str(tmp_path / 'run')], env=environment(),
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        # Six node processes start at once on a small machine: the window of check-driver and
        # the counts below must begin once every node has subscribed, not when it was spawned.
        nodes = load_nodeset('hw').nodes
        ready = tmp_path / 'run' / 'ready'
        deadline = time.monotonic() + 60.0
        while (not all((ready / node.name).exists() for node in nodes)
               and graph.poll() is None and time.monotonic() < deadline):
            time.sleep(0.1)
        check = subprocess.run([sys.executable, '-m', 'wmds_bringup.cli', 'check-driver',
                                '--live', '--duration', '6'], env=environment(),
                               capture_output=True, text=True, timeout=120, check=False)
        time.sleep(2.0)
    finally:
        graph.send_signal(signal.SIGINT)
        output, _ = graph.communicate(timeout=120)
        driver.terminate()
        driver.wait(timeout=10)
    assert check.returncode == 0, check.stdout
    assert check.stdout.rstrip().endswith('contract satisfied')
    logs = '\n'.join(f'--- {log.name}\n{log.read_text()[-1500:]}'
                     for log in sorted((tmp_path / 'run' / 'logs').glob('*.log')))
    assert graph.returncode == 0, output[-2000:] + logs
    counts = {topic['name']: topic['count'] for topic in bag_info(tmp_path / 'run' / 'bag')['topics']}
    # The graph answered the drivers: set-points for the hexapod, commands for the wheels.
    assert counts['/hexapod/setpoint'] > 100
    assert counts['/wheels/command'] > 10
    assert counts['/evaluation/vibration'] > 0


@pytest.mark.parametrize(('fault', 'topic'), [('nan', 'wheels/states'), ('slow', 'imu/base')])
def test_a_broken_driver_in_front_of_the_hw_graph_is_named(tmp_path: Path, fault: str,
                                                           topic: str) -> None:
    driver = start_fake_driver(tmp_path, fault)
    try:
        check = subprocess.run([sys.executable, '-m', 'wmds_bringup.cli', 'check-driver',
                                '--live', '--duration', '4'], env=environment(),
                               capture_output=True, text=True, timeout=120, check=False)
    finally:
        driver.terminate()
        driver.wait(timeout=10)
    assert check.returncode == 1
    assert f'[FAIL] {topic}' in check.stdout
