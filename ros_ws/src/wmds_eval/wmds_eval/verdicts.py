"""Which criteria a run failed, and the exit status that says so.

An evaluation summary (``wmds analyze``, ``wmds run``, ``wmds simulate``) lists its verdicts under
``'criteria'``: one mapping per criterion with ``name``, ``quantity``, ``value``, ``criterion``,
``source`` (the dissertation section) and ``passed``. A failed verdict is a result, not an error:
the commands exit 0 for it unless asked with ``--fail-on-criteria`` to exit
:data:`CRITERIA_FAILED_EXIT_CODE`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ['CRITERIA_FAILED_EXIT_CODE', 'criteria_failed', 'exit_code_for_criteria']

#: Exit status of a run that worked but failed a criterion, with ``--fail-on-criteria``.
CRITERIA_FAILED_EXIT_CODE = 3


def criteria_failed(summary: Mapping[str, Any]) -> list[str]:
    """Names of the criteria of ``summary`` whose verdict is not passed, in their order."""
    return [entry['name'] for entry in summary.get('criteria', []) if not entry['passed']]


def exit_code_for_criteria(summary: Mapping[str, Any], *, fail_on_criteria: bool) -> int:
    """0, or :data:`CRITERIA_FAILED_EXIT_CODE` if asked to fail on a failed criterion."""
    if fail_on_criteria and criteria_failed(summary):
        return CRITERIA_FAILED_EXIT_CODE
    return 0
