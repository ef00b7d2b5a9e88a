"""The launcher's Fast DDS profile repairs a sample the transport dropped within milliseconds.

A reader whose process is not scheduled (here: SIGSTOP; on a saturated machine: a starved
receive thread) overflows its receive buffer (with the profile's UDP: the socket's; with Fast
DDS's default shared memory: its port's 512 descriptors), and the samples that did not fit are
dropped below the reliability protocol. When the writer has fallen silent since - the lockstep
partner waiting for the answer to the sample it lost - only the writer's next periodic heartbeat
starts the repair: 3 s by default, longer than the plant's 1 s lockstep timeout and than the
writers' 1000-sample histories last at 1 kHz. wmds's profile
(ros_ws/src/wmds_bringup/config/fastdds_profiles.xml) sets 20 ms. (With shared memory a loss in
the middle of a burst waited for the periodic heartbeat too, 1.8-2.3 s after the writer's last
sample; over UDP the samples that follow it repair it.)
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]
pytest.importorskip('rclpy')

from support.processes import FIXTURES, fixture_command, running  # noqa: E402
from wmds_bringup.launcher import DDS_PROFILES_ENV, node_environment  # noqa: E402

SAMPLES = 3000
#: The reader is stopped from shortly after the burst's start until this long after its end, so
#: the samples it loses include the last ones: only a heartbeat can then start their repair.
RESUME_AFTER_END_S = 0.3
CONTROL_ATTEMPTS = 4
#: Repairs slower than this did not come from the 20 ms heartbeat. Measured over UDP: with it
#: 0.29-0.30 s on an idle machine (each round of resends, heartbeat-started, overflows the
#: buffer again: several rounds for these ~2700 samples), 1.5 s with a kill test's graph on the
#: same two cores; with the 10 s control 5.4-5.8 s. A graph's losses are a few samples: one round.
SLOW_REPAIR_S = 2.0


def repair_delay_s(environment: dict[str, str]) -> float:
    """Seconds from the stalled reader's resumption until it has every sample (inf: never)."""
    command = [sys.executable, str(FIXTURES / 'burst_link.py')]
    reader = subprocess.Popen([*command, 'read', str(SAMPLES)], stdout=subprocess.PIPE,
                              text=True, env=environment)
    writer = subprocess.Popen([*command, 'write', str(SAMPLES)], stdout=subprocess.PIPE,
                              text=True, env=environment)
    try:
        assert reader.stdout.readline().startswith('FIRST')
        time.sleep(0.3)
        # The rest of the 3 s burst at 1 kHz: far more than the reader's 208 kB UDP socket
        # buffer (kernel default) holds - `ss` counted ~2000 datagrams dropped 1.5 s into the
        # stall - and five times a shared-memory port's 512 descriptors.
        os.kill(reader.pid, signal.SIGSTOP)
        assert writer.stdout.readline().startswith('END')
        time.sleep(RESUME_AFTER_END_S)
        resumed = time.monotonic()
        os.kill(reader.pid, signal.SIGCONT)
        output, _ = reader.communicate(timeout=120)
    finally:
        for process in (reader, writer):
            if process.poll() is None:
                os.kill(process.pid, signal.SIGCONT)
                process.kill()
            process.wait(timeout=30)
    done = [float(line.split()[1]) for line in output.splitlines() if line.startswith('ALL')]
    return done[0] - resumed if done else math.inf


def test_the_profile_repairs_a_dropped_sample_of_a_silent_writer_within_its_heartbeat(
        tmp_path: Path) -> None:
    environment = node_environment(os.environ)
    assert environment[DDS_PROFILES_ENV].endswith('fastdds_profiles.xml')
    # The control: with a 10 s heartbeat the repair waits for the writer's periodic heartbeats
    # (the first 10 s after its creation, about 6 s after its end; one per round of resends that
    # overflow the buffer again), or never comes while the writer lives. Whether anything is
    # lost depends on scheduling, so the control tries until it sees a loss: that the scenario
    # loses samples at all is what it proves.
    slow = tmp_path / 'slow_heartbeat.xml'
    slow.write_text(Path(environment[DDS_PROFILES_ENV]).read_text(encoding='utf-8').replace(
        '<sec>0</sec>\n        <nanosec>20000000</nanosec>',
        '<sec>10</sec>\n        <nanosec>0</nanosec>'), encoding='utf-8')
    assert '<sec>10</sec>' in slow.read_text(encoding='utf-8')
    slow_environment = dict(environment, **{DDS_PROFILES_ENV: str(slow)})
    control = []
    while len(control) < CONTROL_ATTEMPTS and not any(delay > SLOW_REPAIR_S for delay in control):
        control.append(repair_delay_s(slow_environment))
    assert max(control) > SLOW_REPAIR_S, f'no sample was lost in {len(control)} runs: {control}'
    delays = [repair_delay_s(environment) for _ in range(2)]
    assert max(delays) < SLOW_REPAIR_S, delays


def test_a_profile_the_user_names_is_left_alone_and_the_shipped_one_exists(tmp_path) -> None:
    own = tmp_path / 'site_profiles.xml'
    assert node_environment({DDS_PROFILES_ENV: str(own)})[DDS_PROFILES_ENV] == str(own)
    shipped = Path(node_environment({})[DDS_PROFILES_ENV])
    assert shipped.is_file()
    assert '<heartbeatPeriod>' in shipped.read_text(encoding='utf-8')
    assert node_environment({})['PYTHONUNBUFFERED'] == '1'


def receive_threads(environment: dict[str, str]) -> set[str]:
    """Names of the Fast DDS receive threads (``dds.<transport>.<port>``) of a node process."""
    with running(fixture_command('echo_node.py'), ready_line='echo ready',
                 env=environment) as process:
        names = {(task / 'comm').read_text().strip()
                 for task in Path(f'/proc/{process.pid}/task').iterdir()}
    return {name for name in names
            if name.startswith(('dds.shm.', 'dds.udp.')) and name.split('.')[-1].isdigit()}


@pytest.mark.skipif(not Path('/proc/self/task').is_dir(), reason='reads thread names in /proc')
def test_with_the_profile_a_node_receives_over_udp_only(tmp_path: Path) -> None:
    # A shared-memory port's lock dies with a reader killed while holding it, and every writer
    # sending to it then stalls (docs/node-graph.md#start-and-transport).
    environment = node_environment(os.environ)
    assert environment['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    threads = receive_threads(environment)
    assert any(name.startswith('dds.udp.') for name in threads), threads
    assert not any(name.startswith('dds.shm.') for name in threads), threads
    # The control: Fast DDS's defaults (rmw_fastrtps adds shared memory with LOCALHOST too).
    defaults = tmp_path / 'defaults.xml'
    defaults.write_text('<?xml version="1.0" encoding="UTF-8"?>\n<profiles xmlns='
                        '"http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"/>\n',
                        encoding='utf-8')
    control = receive_threads(dict(environment, **{DDS_PROFILES_ENV: str(defaults)}))
    assert any(name.startswith('dds.shm.') for name in control), control
