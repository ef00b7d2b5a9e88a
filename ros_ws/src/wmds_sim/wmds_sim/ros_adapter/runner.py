"""Run wmds nodes: the ``main()`` of every node module and the single-process composition.

A wmds node class takes ``node_name`` as its only required argument and may expose
``run_complete`` (True when its part of the run is over: the plant at the end of the scenario)
and ``exit_code`` (non-zero when it ended because of an error). :func:`spin_nodes` spins until
one of the ``end_with`` nodes completes, or SIGINT/SIGTERM, and then destroys every node, so that
for example the recorder closes its bag.
"""

from __future__ import annotations

import dataclasses
import faulthandler
import json
import os
import signal
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path

import rclpy
from rclpy.signals import SignalHandlerOptions
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from wmds_sim.core.run import CLOSED_MARKER_ENV
from wmds_sim.core.schema import ConfigError

__all__ = ['ExpectedEndpoints', 'StopRequest', 'expected_endpoints', 'main_for', 'mark_ready',
           'process_stop_request', 'spin_nodes', 'write_ready_marker']


class StopRequest:
    """SIGINT/SIGTERM handlers that only set a flag, installed for the life of the process.

    rclpy's own handlers are switched off (``SignalHandlerOptions.NO``): a KeyboardInterrupt
    raised inside rclpy's C calls (in the middle of a take) surfaces as an unrelated
    RuntimeError and a failed exit, so a node stops between two executor turns instead.
    """

    def __init__(self) -> None:
        self.signals: list[int] = []
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda signum, frame: self.signals.append(signum))

    def __bool__(self) -> bool:
        return bool(self.signals)


def process_stop_request() -> StopRequest:
    """The :class:`StopRequest` of a node process, which also says where it hangs on SIGTERM.

    The launcher sends SIGTERM only to a process that ignored its SIGINT for the whole grace
    period. One stuck in a C call never runs the flag handler, so SIGTERM writes every thread's
    Python stack to stderr (the node's log) at once; the flag handler then runs as well. A
    plain SIGTERM, as from ``docker stop``, costs a dozen log lines.
    """
    stop = StopRequest()
    faulthandler.register(signal.SIGTERM, file=sys.stderr, all_threads=True, chain=True)
    return stop


def mark_ready(node: Node) -> None:
    """Tell the launcher that ``node`` is constructed: ``<run.directory>/ready/<node name>``.

    The launcher starts the time master (``start_last``) only once every other node of a run
    has subscribed, so that no lockstep sample is published before its readers exist. The
    marker lists the node's endpoints (JSON: ``subscriptions`` and ``publishers``, one resolved
    topic name per endpoint): the time master waits until DDS discovery has matched every one
    of them (:func:`expected_endpoints`), however long discovery takes on a loaded machine.
    """
    run = getattr(node, 'run', None)
    directory = getattr(run, 'directory', '')
    if directory:
        write_ready_marker(directory, node.get_name(),
                           subscriptions=[item.topic_name for item in node.subscriptions],
                           publishers=[item.topic_name for item in node.publishers])


def write_ready_marker(directory: str | Path, name: str, *, subscriptions: Sequence[str],
                       publishers: Sequence[str]) -> Path:
    """``<directory>/ready/<name>``: the endpoints (resolved topic names) of a ready node."""
    ready = Path(directory) / 'ready'
    ready.mkdir(parents=True, exist_ok=True)
    endpoints = {'subscriptions': sorted(subscriptions), 'publishers': sorted(publishers)}
    # Written whole, then renamed: the launcher polls for the name, the plant reads it.
    partial = ready / f'.{name}.partial'
    partial.write_text(json.dumps(endpoints), encoding='utf-8')
    os.replace(partial, ready / name)
    return ready / name


@dataclasses.dataclass(frozen=True)
class ExpectedEndpoints:
    """What the other nodes of a run declared in their ready markers, counted per topic."""

    subscriptions: Counter[str]
    publishers: Counter[str]
    unreadable: tuple[str, ...]


def expected_endpoints(directory: str | Path, *, exclude: str) -> ExpectedEndpoints | None:
    """The endpoints of every node with a ready marker in ``directory`` except ``exclude``.

    None when there is no marker at all (a node started outside a launched run). A marker that
    is not the JSON :func:`mark_ready` writes is named in ``unreadable`` and counts as no
    endpoint.
    """
    ready = Path(directory) / 'ready'
    markers = sorted(path for path in ready.glob('*')
                     if path.is_file() and not path.name.startswith('.')
                     and path.name != exclude) if ready.is_dir() else []
    if not markers:
        return None
    subscriptions: Counter[str] = Counter()
    publishers: Counter[str] = Counter()
    unreadable = []
    for marker in markers:
        try:
            endpoints = json.loads(marker.read_text(encoding='utf-8'))
            subscriptions.update(str(topic) for topic in endpoints['subscriptions'])
            publishers.update(str(topic) for topic in endpoints['publishers'])
        except (OSError, ValueError, KeyError, TypeError):
            unreadable.append(marker.name)
    return ExpectedEndpoints(subscriptions, publishers, tuple(unreadable))


DRAIN_QUIET_S = 0.3
# Below the launcher's SIGINT → SIGTERM grace (10 s): with live publishers (hardware) the
# queue never runs dry, and the drain must end by itself.
DRAIN_LIMIT_S = 3.0


def _drain(executor: SingleThreadedExecutor, nodes: Sequence[Node], stop: StopRequest) -> None:
    """Let nodes with a backlog (the recorder) take what is queued before they close.

    A node opts in with ``activity() -> int``, a counter of the work it did; the executor
    spins until no such counter moves for ``DRAIN_QUIET_S`` (at most ``DRAIN_LIMIT_S``).
    """
    draining = [node for node in nodes if hasattr(node, 'activity')]
    if not draining or not rclpy.ok():
        return
    deadline = time.monotonic() + DRAIN_LIMIT_S
    last = [node.activity() for node in draining]
    quiet_since = time.monotonic()
    signals = len(stop.signals)
    while (time.monotonic() < deadline and time.monotonic() - quiet_since < DRAIN_QUIET_S
           and len(stop.signals) <= max(signals, 1)):
        executor.spin_once(timeout_sec=0.05)
        now = [node.activity() for node in draining]
        if now != last:
            last, quiet_since = now, time.monotonic()


#: A node process whose DDS teardown (destroying its nodes and its participant, after every
#: ``close()`` ran and the closed marker was written) takes longer than this writes every
#: thread's stack and exits with status 1. Normal teardown takes milliseconds. With the Fast DDS
#: 2.14 of the PyPI wheels it can last for good when a discovery callback is running as the
#: participant is destroyed (another participant leaving at the same moment): gdb showed
#: ``set_listener(nullptr)`` busy-waiting on a condition variable with an infinite deadline,
#: which that toolchain's condition variable (system clock) turns into an immediate timeout, so
#: the waiter keeps re-taking the mutex the callback needs to finish (Fast DDS issue 6513;
#: docs/node-graph.md, A node dies). The launcher stops nodes one after another to keep such
#: callbacks away. The hung call holds the GIL, so only faulthandler's own watchdog thread can
#: act. Below the launcher's 10 s SIGINT grace, after the 3 s drain limit.
TEARDOWN_LIMIT_S = 5.0


def spin_nodes(nodes: Sequence[Node], *, end_with: Sequence[Node] = (),
               stop: StopRequest | None = None, teardown_limit_s: float | None = None) -> int:
    """Spin ``nodes`` on one executor until ``end_with`` completes or a stop is requested.

    With ``teardown_limit_s`` (node processes only: it ends the process) a teardown that takes
    longer ends the process with status 1 after writing where it hung (:data:`TEARDOWN_LIMIT_S`).
    """
    stop = stop if stop is not None else StopRequest()
    executor = SingleThreadedExecutor()
    for node in nodes:
        executor.add_node(node)
        mark_ready(node)
    spun_to_the_end = False
    try:
        while rclpy.ok() and not stop:
            executor.spin_once(timeout_sec=0.1)
            if any(getattr(node, 'run_complete', False) for node in end_with):
                break
        spun_to_the_end = True
    except ExternalShutdownException:
        spun_to_the_end = True
    finally:
        _drain(executor, nodes, stop)
        code = next((int(node.exit_code) for node in nodes if getattr(node, 'exit_code', 0)), 0)
        for node in nodes:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
        # Only a clean end: a node that raised or ends with an error code has failed, whatever
        # its teardown does.
        closed_marker = _mark_closed() if spun_to_the_end and code == 0 else None
        if teardown_limit_s is not None:
            print(f'closed; DDS teardown (limit {teardown_limit_s:g} s)', file=sys.stderr,
                  flush=True)
            faulthandler.dump_traceback_later(teardown_limit_s, exit=True, file=sys.stderr)
        try:
            for node in nodes:
                node.destroy_node()
            executor.shutdown()
            rclpy.try_shutdown()
        except BaseException:
            # An error here is a defect of ours, not the known hang: the launcher must count it.
            if closed_marker is not None:
                closed_marker.unlink(missing_ok=True)
            raise
        finally:
            if teardown_limit_s is not None:
                faulthandler.cancel_dump_traceback_later()
    return code


def _mark_closed() -> Path | None:
    """Write the launcher's closed marker (:data:`CLOSED_MARKER_ENV`), if it named one."""
    name = os.environ.get(CLOSED_MARKER_ENV)
    if not name:
        return None
    marker = Path(name)
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.touch()
    return marker


PROFILE_ENV = 'WMDS_PROFILE_DIR'


def _profiled(spin: Callable[[], int], name: str) -> int:
    """Run ``spin`` under cProfile when ``$WMDS_PROFILE_DIR`` is set: ``<dir>/<name>.prof``.

    How the graph's speed was profiled (docs/node-graph.md#speed); py-spy is not available.
    """
    directory = os.environ.get(PROFILE_ENV)
    if not directory:
        return spin()
    import cProfile

    # CPU time, not wall time: on a busy machine wall time mostly measures the other processes.
    profile = cProfile.Profile(time.process_time)
    try:
        return profile.runcall(spin)
    finally:
        Path(directory).mkdir(parents=True, exist_ok=True)
        profile.dump_stats(str(Path(directory) / f'{name}.prof'))


def main_for(node_class: type[Node], default_name: str, args: Sequence[str] | None = None) -> int:
    """The ``main()`` of a node module: init, construct, spin, clean up."""
    stop = process_stop_request()
    rclpy.init(args=list(sys.argv if args is None else args),
               signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = node_class(node_name=default_name)
    except ConfigError as err:
        print(f'ERROR: {default_name}: invalid configuration: {err}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    return _profiled(lambda: spin_nodes([node], end_with=[node], stop=stop,
                                        teardown_limit_s=TEARDOWN_LIMIT_S), node.get_name())
