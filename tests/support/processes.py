"""Start and stop real processes for integration tests (launch_testing's ideas, not its code)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

FIXTURES = Path(__file__).resolve().parent.parent / 'fixtures'


@contextmanager
def running(command: list[str], *, ready_line: str | None = None,
            timeout_s: float = 20.0, env: dict[str, str] | None = None,
            ) -> Iterator[subprocess.Popen[str]]:
    """Run ``command`` for the duration of the block; wait for ``ready_line`` on its stdout."""
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True, env=env if env is not None else dict(os.environ))
    try:
        if ready_line is not None:
            deadline = time.monotonic() + timeout_s
            seen = []
            while time.monotonic() < deadline:
                line = process.stdout.readline()
                if not line and process.poll() is not None:
                    break
                seen.append(line)
                if ready_line in line:
                    break
            else:
                msg = f'{command!r} did not print {ready_line!r} within {timeout_s} s'
                raise TimeoutError(msg)
            if process.poll() is not None:
                msg = f'{command!r} exited with {process.returncode}: {"".join(seen)[-2000:]}'
                raise RuntimeError(msg)
        yield process
    finally:
        stop(process, timeout_s=10.0)
        if process.stdout is not None:
            process.stdout.close()


def stop(process: subprocess.Popen, *, timeout_s: float) -> int:
    """SIGINT (a node's clean shutdown), SIGKILL after ``timeout_s``; the exit status."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    return process.returncode


def fixture_command(name: str, *args: str) -> list[str]:
    return [sys.executable, str(FIXTURES / name), *args]


def wait_until(condition: Callable[[], bool], *, timeout_s: float, step: Callable[[], None]) -> bool:
    """Call ``step`` until ``condition`` holds or ``timeout_s`` passes; return the condition."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        step()
    return True
