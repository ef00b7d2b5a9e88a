"""Start a node set from a YAML description, supervise it, shut it down cleanly.

There is no ``ros2 launch`` on PyPI, so wmds launches its graphs itself. A node set file names
the nodes (package, executable, the configuration sections that become their parameters) and
the nodes whose end ends the run. By default every node runs in its own OS process; with
``single_process`` all of them are composed in one process on one executor.

Supervision rules:

- Each node's stdout and stderr go to ``<run_dir>/logs/<node>.log``.
- Nodes listed in ``start_last`` (the plant, the time master) start once every other node has
  written its ready marker ``<run_dir>/ready/<node>`` (all its subscriptions exist).
- A node that dies while the others run is reported at once (``node <name> died (SIGKILL)``,
  ``node <name> died (exit status 3)``); the others keep running (they detect the stale input
  themselves and go to their safe states). So does a node outside ``end_with`` that ends with
  status 0 before the run is over (``node <name> ended before the run did``): every such node
  runs until it is shut down, so the run is incomplete.
- When a node listed in ``end_with`` exits with status 0, or on SIGINT/SIGTERM, the remaining
  nodes are stopped one after another, in the node set's order and those listed in
  ``stop_last`` (the recorder) at the end: SIGINT, then SIGTERM after ``shutdown_timeout_s``,
  then SIGKILL, and the next node once this one has ended. One at a time because Fast DDS can
  hang in a participant's teardown while another participant leaves (``TEARDOWN_LIMIT_S`` in
  ``wmds_sim.ros_adapter.runner``).
- A node process that closed its outputs (it wrote its closed marker ``<run_dir>/closed/<node>``)
  and then exited with status 1, its DDS teardown cut short by that limit, did its work: the
  summary names it, but it is not a failure.
- When a node listed in ``end_with`` dies (the plant: the run can never reach its end), the
  others keep running for ``end_node_failure_grace_s`` so they report the stale input and the
  hexapod controller ramps to neutral, then they are shut down as above.
- A SIGINT or SIGTERM before the run's end is an interruption: the launcher writes the signal's
  name to ``<run_dir>/interrupted`` (the recorder adds it to the bag's run manifest), the
  summary says ``interrupted by SIGINT before the run's end`` and
  :attr:`LaunchResult.interrupted_by` names the signal. It does not change the exit status:
  stopping a node set with Ctrl-C is how a hardware run ends (``wmds run`` makes it 130).
- Exit status: 0 if every node ended cleanly when it was meant to; otherwise ``10 + index`` (in
  the node set's order) of the node that failed first in time (a node that died while the graph
  ran comes before one that failed during the shutdown it caused), and the summary names it:
  ``node plant died (SIGKILL); ...``, ``node crasher failed (crasher: exit status 3); ...`` or
  ``node quitter ended before the run did (quitter: exit status 0); ...``.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from wmds_sim.core.resources import package_path
from wmds_sim.core.run import CLOSED_MARKER_ENV
from wmds_sim.core.schema import ConfigError, load_yaml

from wmds_bringup.recording import INTERRUPTED_MARKER

__all__ = [
    'DDS_PROFILES_ENV',
    'FAILED_NODE_EXIT_BASE',
    'LaunchResult',
    'NodeSet',
    'NodeSpec',
    'launch',
    'dds_profiles_path',
    'load_nodeset',
    'node_environment',
    'node_parameters',
    'nodeset_path',
]

FAILED_NODE_EXIT_BASE = 10
#: Fast DDS 2.x reads its default profiles from the file this variable names.
DDS_PROFILES_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'
#: Wall time the survivors of a dead ``end_with`` node keep running before the shutdown: enough
#: for two 1-Hz diagnostics reports after the 1 s input staleness of the nodes and for the
#: hexapod controller's lockstep ramp to neutral (it starts 2 x plant.lockstep_timeout_s after
#: the last sample; see docs/node-graph.md#faults-and-bad-input).
END_NODE_FAILURE_GRACE_S = 5.0
#: Wall time between one node's exit and the next node's SIGINT in a shutdown: the remaining
#: participants handle the leaver's discovery messages (milliseconds) before the next one leaves.
SHUTDOWN_SETTLE_S = 0.1
#: The exit status of a node process whose DDS teardown ran into its time limit
#: (``faulthandler.dump_traceback_later(exit=True)`` ends the process with ``_exit(1)``).
TEARDOWN_CUT_SHORT_STATUS = 1
_NODESET_KEYS = {'schema_version', 'description', 'nodes', 'end_with', 'start_last',
                 'stop_last'}
_NODE_KEYS = {'package', 'executable', 'sections', 'parameters'}


@dataclasses.dataclass(frozen=True)
class NodeSpec:
    name: str
    package: str
    executable: str
    sections: tuple[str, ...]
    parameters: Mapping[str, Any]

    @property
    def module(self) -> str:
        return f'{self.package}.nodes.{self.executable}'


@dataclasses.dataclass(frozen=True)
class NodeSet:
    name: str
    description: str
    nodes: tuple[NodeSpec, ...]
    end_with: tuple[str, ...]
    start_last: tuple[str, ...] = ()
    stop_last: tuple[str, ...] = ()


@dataclasses.dataclass(frozen=True)
class LaunchResult:
    exit_code: int
    statuses: Mapping[str, int | None]
    failed: tuple[str, ...]
    summary: str
    #: The signal (``SIGINT``, ``SIGTERM``) that stopped the run before its end, else None.
    interrupted_by: str | None = None


def nodeset_path(name_or_path: str) -> Path:
    """A shipped node set by name (``sim``, ``hw``, ...) or a path to a node set file."""
    candidate = Path(name_or_path)
    if candidate.suffix in ('.yaml', '.yml') or candidate.exists():
        return candidate
    folder = package_path('wmds_bringup', 'nodesets')
    path = folder / f'{name_or_path}.yaml'
    if path.exists():
        return path
    shipped = sorted(item.stem for item in folder.glob('*.yaml'))
    msg = f'no node set {name_or_path!r}; shipped node sets: {", ".join(shipped)}'
    raise ConfigError(msg)


def load_nodeset(name_or_path: str) -> NodeSet:
    """Read and check a node set file; errors name the file and key."""
    path = nodeset_path(name_or_path)
    document = load_yaml(path)
    unknown = sorted(set(document) - _NODESET_KEYS)
    if unknown:
        msg = f'{path}: {unknown[0]}: unknown key; allowed: {", ".join(sorted(_NODESET_KEYS))}'
        raise ConfigError(msg)
    if document.get('schema_version') != 1:
        msg = f'{path}: schema_version: expected 1, got {document.get("schema_version")!r}'
        raise ConfigError(msg)
    nodes_doc = document.get('nodes')
    if not isinstance(nodes_doc, dict) or not nodes_doc:
        msg = f'{path}: nodes: expected a mapping of node names to node descriptions'
        raise ConfigError(msg)
    nodes = []
    for name, spec in nodes_doc.items():
        where = f'{path}: nodes.{name}'
        if not isinstance(spec, dict):
            msg = f'{where}: expected a mapping'
            raise ConfigError(msg)
        unknown = sorted(set(spec) - _NODE_KEYS)
        if unknown:
            msg = f'{where}.{unknown[0]}: unknown key; allowed: {", ".join(sorted(_NODE_KEYS))}'
            raise ConfigError(msg)
        for key in ('package', 'executable'):
            if not isinstance(spec.get(key), str):
                msg = f'{where}.{key}: missing or not a string'
                raise ConfigError(msg)
        nodes.append(NodeSpec(name=name, package=spec['package'], executable=spec['executable'],
                              sections=tuple(spec.get('sections', ())),
                              parameters=dict(spec.get('parameters', {}))))
    groups = {key: tuple(document.get(key, ())) for key in ('end_with', 'start_last',
                                                            'stop_last')}
    for key, names in groups.items():
        for name in names:
            if name not in nodes_doc:
                msg = f'{path}: {key}: {name!r} is not a node of this node set'
                raise ConfigError(msg)
    return NodeSet(name=path.stem, description=document.get('description', ''),
                   nodes=tuple(nodes), **groups)


def _flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    if isinstance(value, Mapping):
        for key, item in value.items():
            _flatten(f'{prefix}{key}.', item, out)
        return
    name = prefix.rstrip('.')
    if isinstance(value, (list, tuple)):
        if not value:
            return  # ROS cannot type an empty list; the node's declared default applies.
        value = list(value)
    if value is None:
        return
    out[name] = value


def node_parameters(node: NodeSpec, resolved_config: Mapping[str, Any],
                    common: Mapping[str, Any]) -> dict[str, Any]:
    """The flat ROS parameters of one node: its configuration sections, the common run values
    and the node set's explicit parameters (which win)."""
    flat: dict[str, Any] = {}
    for section in node.sections:
        if section not in resolved_config:
            msg = f'node {node.name}: configuration has no section {section!r}'
            raise ConfigError(msg)
        _flatten(f'{section}.', resolved_config[section], flat)
    _flatten('', dict(common), flat)
    _flatten('', dict(node.parameters), flat)
    return flat


def write_parameter_files(nodeset: NodeSet, resolved_config: Mapping[str, Any],
                          common: Mapping[str, Any], run_dir: Path) -> dict[str, Path]:
    """One ``--params-file`` per node under ``run_dir/params`` (kept: it documents the run)."""
    folder = run_dir / 'params'
    folder.mkdir(parents=True, exist_ok=True)
    files = {}
    for node in nodeset.nodes:
        document = {f'/{node.name}': {'ros__parameters': node_parameters(node, resolved_config,
                                                                          common)}}
        path = folder / f'{node.name}.yaml'
        path.write_text(yaml.safe_dump(document, sort_keys=True), encoding='utf-8')
        files[node.name] = path
    return files


def _node_command(node: NodeSpec, params_file: Path) -> list[str]:
    return [sys.executable, '-m', node.module, '--ros-args', '-r', f'__node:={node.name}',
            '--params-file', str(params_file)]


def _compose_command(nodeset: NodeSet, params_files: Mapping[str, Path]) -> list[str]:
    command = [sys.executable, '-m', 'wmds_bringup.compose']
    for node in nodeset.nodes:
        command += ['--node', f'{node.name}={node.module}']
    for name in nodeset.end_with:
        command += ['--end-with', name]
    command.append('--ros-args')
    for node in nodeset.nodes:
        command += ['--params-file', str(params_files[node.name])]
    return command


def _describe_status(status: int | None) -> str:
    if status is None:
        return 'still running'
    if status < 0:
        return f'killed by {signal.Signals(-status).name}'
    return f'exit status {status}'


def _death_cause(status: int) -> str:
    """``SIGKILL`` for a signal, ``exit status 3`` otherwise."""
    return signal.Signals(-status).name if status < 0 else f'exit status {status}'


def node_environment(base: Mapping[str, str]) -> dict[str, str]:
    """The environment of node processes: ``base`` plus unbuffered output and wmds's Fast DDS
    profile (:data:`DDS_PROFILES_ENV`), unless ``base`` already names a profile file."""
    environment = dict(base)
    environment['PYTHONUNBUFFERED'] = '1'
    environment.setdefault(DDS_PROFILES_ENV, str(dds_profiles_path()))
    return environment


def dds_profiles_path() -> Path:
    """The shipped Fast DDS profile: a 20 ms heartbeat for reliable writers (see the file)."""
    return package_path('wmds_bringup', 'config', 'fastdds_profiles.xml')


def _start(name: str, command: list[str], processes: dict[str, subprocess.Popen[bytes]],
           log_files: dict[str, Any], run_dir: Path, environment: Mapping[str, str],
           report: Callable[[str], None]) -> None:
    log_files[name] = (run_dir / 'logs' / f'{name}.log').open('wb')
    process_environment = {**environment, CLOSED_MARKER_ENV: str(_closed_marker(run_dir, name))}
    processes[name] = subprocess.Popen(command, stdout=log_files[name], stderr=subprocess.STDOUT,
                                       env=process_environment, start_new_session=True)
    report(f'started {name} (pid {processes[name].pid})')


def _closed_marker(run_dir: Path, name: str) -> Path:
    return run_dir / 'closed' / name


def _teardown_cut_short(status: int | None, run_dir: Path, name: str) -> bool:
    """The process closed its outputs, then the teardown limit ended it (not a failure)."""
    return status == TEARDOWN_CUT_SHORT_STATUS and _closed_marker(run_dir, name).exists()


def _wait_until_ready(names: list[str], run_dir: Path,
                      processes: Mapping[str, subprocess.Popen[bytes]], timeout_s: float,
                      report: Callable[[str], None]) -> None:
    """Wait for the ready markers of ``names`` (written once a node is constructed)."""
    deadline = time.monotonic() + timeout_s
    pending = list(names)
    while pending and time.monotonic() < deadline:
        pending = [name for name in pending if not (run_dir / 'ready' / name).exists()
                   and processes[name].poll() is None]
        time.sleep(0.05)
    if pending:
        report(f'{", ".join(pending)} not ready after {timeout_s:.0f} s; starting anyway')


def launch(nodeset: NodeSet, params_files: Mapping[str, Path], run_dir: Path, *,
           single_process: bool = False, shutdown_timeout_s: float = 10.0,
           ready_timeout_s: float = 60.0,
           end_node_failure_grace_s: float = END_NODE_FAILURE_GRACE_S,
           on_event: Callable[[str], None] | None = None,
           poll: Callable[[], None] | None = None,
           env: Mapping[str, str] | None = None) -> LaunchResult:
    """Run the node set until an ``end_with`` node finishes or a signal arrives.

    ``poll`` is called about every 100 ms while the graph runs (progress display); ``on_event``
    receives one line per event (start, death, shutdown).
    """
    report = on_event or (lambda line: print(line, file=sys.stderr, flush=True))
    logs = run_dir / 'logs'
    logs.mkdir(parents=True, exist_ok=True)
    # A marker left by an earlier run in this directory would excuse a failure of this one, or
    # call this one interrupted.
    shutil.rmtree(run_dir / 'closed', ignore_errors=True)
    (run_dir / INTERRUPTED_MARKER).unlink(missing_ok=True)
    environment = node_environment(os.environ if env is None else env)
    if single_process:
        units = {'composed': _compose_command(nodeset, params_files)}
    else:
        units = {node.name: _node_command(node, params_files[node.name])
                 for node in nodeset.nodes}
    processes: dict[str, subprocess.Popen[bytes]] = {}
    log_files = {}
    stop_requested = []
    died_while_running: list[str] = []

    def request_stop(signum: int, _frame: object) -> None:
        stop_requested.append(signum)

    previous = {sig: signal.signal(sig, request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    later = set(nodeset.start_last) if not single_process else set()
    try:
        for name, command in units.items():
            if name in later:
                continue
            _start(name, command, processes, log_files, run_dir, environment, report)
        if later:
            _wait_until_ready([name for name in units if name not in later], run_dir,
                              processes, ready_timeout_s, report)
        for name in later:
            _start(name, units[name], processes, log_files, run_dir, environment, report)
        reported_dead: set[str] = set()
        end_units = set(nodeset.end_with) if not single_process else {'composed'}
        end_failed_at: float | None = None

        def ended_cleanly(name: str) -> bool:
            status = processes[name].poll()
            return status == 0 or _teardown_cut_short(status, run_dir, name)

        while not stop_requested:
            for name, process in processes.items():
                status = process.poll()
                if status is not None and name not in reported_dead:
                    reported_dead.add(name)
                    if ended_cleanly(name) and name in end_units:
                        report(f'{name} ended: {_describe_status(status)}')
                    elif ended_cleanly(name):
                        # Every other node runs until it is shut down: one that ends by itself
                        # (a stray SIGTERM) leaves the run incomplete, and in lockstep the
                        # plant then steps once per lockstep timeout.
                        died_while_running.append(name)
                        report(f'node {name} ended before the run did')
                    else:
                        died_while_running.append(name)
                        report(f'node {name} died ({_death_cause(status)})')
                        if name in end_units and end_failed_at is None:
                            end_failed_at = time.monotonic()
                            report(f'{name} ends the run: shutting down the others in '
                                   f'{end_node_failure_grace_s:g} s')
            if any(ended_cleanly(name) for name in end_units if name in processes):
                break
            if len(reported_dead) == len(processes):
                break
            if end_failed_at is not None and \
                    time.monotonic() - end_failed_at >= end_node_failure_grace_s:
                break
            if poll is not None:
                poll()
            time.sleep(0.1)
        interrupted_by = signal.Signals(stop_requested[0]).name if stop_requested else None
        if interrupted_by is not None:
            # Before the shutdown: the recorder, stopped last, reads it when it closes the bag.
            (run_dir / INTERRUPTED_MARKER).write_text(interrupted_by, encoding='utf-8')
            report(f'received {interrupted_by}: shutting down')
        # The recorder (stop_last) must hear the others' last messages before it closes its bag.
        last = [name for name in nodeset.stop_last if name in processes]
        _shutdown([(name, processes[name]) for name in units
                   if name in processes and name not in last]
                  + [(name, processes[name]) for name in last], shutdown_timeout_s, report)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for handle in log_files.values():
            handle.close()
    statuses = {name: process.returncode for name, process in processes.items()}
    order = list(units)
    cut_short = tuple(name for name in order
                      if _teardown_cut_short(statuses[name], run_dir, name))
    for name in cut_short:
        report(f'{name} closed its outputs, then its DDS teardown was cut short at its time '
               f'limit (stacks in {logs / f"{name}.log"})')
    failed = tuple(died_while_running) + tuple(
        name for name in order if statuses[name] != 0 and name not in cut_short
        and name not in died_while_running)
    note = f'; DDS teardown cut short after close: {", ".join(cut_short)}' if cut_short else ''
    stopped = (f"interrupted by {interrupted_by} before the run's end; "
               if interrupted_by is not None else '')
    if not failed:
        where = f' (logs in {logs})' if cut_short else ''
        return LaunchResult(0, statuses, (), f'{stopped}all nodes ended cleanly{note}{where}',
                            interrupted_by)
    first = failed[0]
    index = order.index(first)
    summary = '; '.join(f'{name}: {_describe_status(statuses[name])}' for name in failed)
    if statuses[first] is not None and statuses[first] < 0:
        head = f'node {first} died ({_death_cause(statuses[first])})'
    elif statuses[first] == 0 or first in cut_short:
        head = f'node {first} ended before the run did'
    else:
        head = f'node {first} failed'
    return LaunchResult(FAILED_NODE_EXIT_BASE + index, statuses, failed,
                        f'{stopped}{head} ({summary}){note}; logs in {logs}', interrupted_by)


def _shutdown(processes: Sequence[tuple[str, subprocess.Popen[bytes]]], timeout_s: float,
              report: Callable[[str], None]) -> None:
    """Stop each process still running in turn: SIGINT, then SIGTERM, then SIGKILL."""
    for name, process in processes:
        if process.poll() is not None:
            continue
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            try:
                process.send_signal(sig)
            except ProcessLookupError:
                pass
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline and process.poll() is None:
                time.sleep(0.02)
            if process.poll() is not None:
                break
            if sig is not signal.SIGKILL:
                report(f'{name} did not stop on {sig.name}')
        time.sleep(SHUTDOWN_SETTLE_S)
