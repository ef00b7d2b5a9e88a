"""What every node of a run knows about the run (the launcher's common parameters ``run.*``)."""

from __future__ import annotations

import dataclasses

from wmds_sim.core.schema import param

__all__ = ['CLOSED_MARKER_ENV', 'RunConfig']

#: The file a node process of a launched run writes once every ``close()`` of its nodes has run
#: (bag, summaries and counts complete), before its DDS teardown; the launcher sets it per
#: process and uses it to tell a teardown cut short by its time limit from a failed node.
CLOSED_MARKER_ENV = 'WMDS_CLOSED_MARKER'


@dataclasses.dataclass(frozen=True, kw_only=True)
class RunConfig:
    name: str = param('unnamed', doc='name of the system configuration')
    seed: int = param(0, ge=0, doc='master seed every random element is derived from')
    config_hash: str = param('', doc='SHA-256 of the resolved system configuration')
    time_mode: str = param('lockstep', choices=('lockstep', 'realtime'),
                           doc='lockstep simulated time, or wall-clock pacing for hardware')
    duration_s: float = param(0.0, unit='s', ge=0.0,
                              doc='simulated duration of the run; 0 means the scenario length')
    directory: str = param('', doc='run directory (logs, parameters, bag); empty: none')
