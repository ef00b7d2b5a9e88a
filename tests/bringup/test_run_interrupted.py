"""Ctrl-C during `wmds run`: the summary tells the truth about the run that was cut short.

Measured before (issue 16): Ctrl-C after 15 s of a 30 s run printed "simulated: 30.0 s", "all
nodes ended cleanly", exit status 0 and passed verdicts for a bag of 0.83 s.
"""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]
pytest.importorskip('rclpy')

from wmds_bringup.cli_run import ClockProgress  # noqa: E402
from wmds_bringup.recording import bag_info  # noqa: E402

PLANNED_S = 30.0
#: Simulated time before the Ctrl-C: a few seconds, so the run is clearly under way and clearly
#: short of its 30 s.
INTERRUPT_AFTER_S = 3.0
#: Wall-time limit for reaching it (the graph runs at >= 0.1x real time on a loaded machine).
START_LIMIT_S = 120.0 + 10.0 * INTERRUPT_AFTER_S


def test_ctrl_c_reports_the_simulated_time_and_exits_130_with_a_complete_bag(
        tmp_path: Path) -> None:
    run_dir = tmp_path / 'run'
    # Its own process group, as a shell gives a foreground job: Ctrl-C signals the whole group.
    process = subprocess.Popen(
        [sys.executable, '-m', 'wmds_bringup.cli', 'run', '--duration', str(PLANNED_S),
         '--out', str(run_dir), '--json'], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, env=dict(os.environ), start_new_session=True)
    clock = ClockProgress(PLANNED_S, stream=io.StringIO())
    try:
        deadline = time.monotonic() + START_LIMIT_S
        while clock.sim_s < INTERRUPT_AFTER_S:
            assert process.poll() is None, process.communicate()[1][-3000:]
            assert time.monotonic() < deadline, 'the graph did not advance simulated time'
            clock.poll()
            time.sleep(0.05)
        os.killpg(process.pid, signal.SIGINT)
        output, errors = process.communicate(timeout=240)
    finally:
        clock.close()
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    assert process.returncode == 130, errors[-3000:]
    summary = json.loads(output)
    assert summary['exit_code'] == 130
    assert summary['interrupted'] == 'interrupted by the user (SIGINT)'
    assert "interrupted by SIGINT before the run's end" in summary['nodes']
    assert 'interrupted by the user (SIGINT) at' in errors
    info = bag_info(run_dir / 'bag')
    assert info['complete'], info['problems']
    assert info['manifest']['interrupted_by'] == 'SIGINT'
    # The simulated time is the recorded one: the bag starts at 0 s and ends where the run was
    # stopped (one 1 ms plant step of slack for its rounding), past the Ctrl-C, short of 30 s.
    assert summary['planned_s'] == PLANNED_S
    assert summary['simulated_s'] == pytest.approx(info['duration_s'], abs=1e-3)
    assert INTERRUPT_AFTER_S <= summary['simulated_s'] < PLANNED_S
    # The recorded part is analysed.
    assert 'error' not in summary['analysis'], summary['analysis']
    assert summary['analysis']['report'].endswith('report.html')
