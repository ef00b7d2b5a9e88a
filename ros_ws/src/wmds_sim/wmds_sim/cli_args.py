"""Command-line values checked like configuration keys, before a command starts anything.

Every ``wmds`` command declares its numbers and output paths with these argparse ``type=``
functions. A bad value stops the command while its arguments are parsed — no node, engine run or
directory has been started or created — with one line that names the option, the value and the
unit, worded as ``wmds_sim.core.schema`` words a bad configuration key::

    ERROR: --duration: must be > 0 s, got -5.0 s
    ERROR: --out: /data/run: cannot create files in /data (Permission denied)

The dispatcher (``wmds_bringup.cli``) prints argparse's errors in that form and exits with
:data:`USAGE_EXIT_CODE`; argparse's own errors (an unknown option, a missing argument) take the
same form and status.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

__all__ = ['USAGE_EXIT_CODE', 'integer', 'new_run_directory', 'number', 'numbers',
           'output_directory', 'output_file', 'output_file_with_parents']

#: Exit status of a command whose command line is wrong (argparse's convention): nothing ran.
USAGE_EXIT_CODE = 2

_BOUNDS = (('gt', '>', lambda value, bound: value > bound),
           ('ge', '>=', lambda value, bound: value >= bound),
           ('lt', '<', lambda value, bound: value < bound),
           ('le', '<=', lambda value, bound: value <= bound))


def _unit(unit: str) -> str:
    return f' {unit}' if unit else ''


def _check_bounds(value: float, unit: str, bounds: dict[str, float | None]) -> None:
    for name, symbol, holds in _BOUNDS:
        bound = bounds[name]
        if bound is not None and not holds(value, bound):
            msg = f'must be {symbol} {bound:g}{_unit(unit)}, got {value!r}{_unit(unit)}'
            raise argparse.ArgumentTypeError(msg)


def _parse_number(text: str, unit: str, bounds: dict[str, float | None]) -> float:
    try:
        value = float(text)
    except ValueError:
        msg = f'expected a number{" in " + unit if unit else ""}, got {text!r}'
        raise argparse.ArgumentTypeError(msg) from None
    if not math.isfinite(value):
        msg = f'expected a finite number{" in " + unit if unit else ""}, got {text!r}'
        raise argparse.ArgumentTypeError(msg)
    _check_bounds(value, unit, bounds)
    return value


def number(unit: str = '', *, gt: float | None = None, ge: float | None = None,
           lt: float | None = None, le: float | None = None) -> Callable[[str], float]:
    """A finite float in ``unit`` within the given bounds (``number('s', gt=0.0)``)."""
    bounds = {'gt': gt, 'ge': ge, 'lt': lt, 'le': le}

    def parse(text: str) -> float:
        return _parse_number(text, unit, bounds)

    return parse


def numbers(unit: str = '', *, gt: float | None = None, ge: float | None = None,
            lt: float | None = None, le: float | None = None) -> Callable[[str], list[float]]:
    """A comma-separated, non-empty list of :func:`number` values (``0.5,0.7,1``)."""
    bounds = {'gt': gt, 'ge': ge, 'lt': lt, 'le': le}

    def parse(text: str) -> list[float]:
        items = [item.strip() for item in text.split(',') if item.strip()]
        if not items:
            msg = f'expected comma-separated numbers{" in " + unit if unit else ""}, got {text!r}'
            raise argparse.ArgumentTypeError(msg)
        return [_parse_number(item, unit, bounds) for item in items]

    return parse


def integer(*, ge: int | None = None, le: int | None = None) -> Callable[[str], int]:
    """An integer within the given bounds (``integer(ge=1)`` for a count)."""
    bounds = {'gt': None, 'ge': ge, 'lt': None, 'le': le}

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            msg = f'expected an integer, got {text!r}'
            raise argparse.ArgumentTypeError(msg) from None
        _check_bounds(value, '', bounds)
        return value

    return parse


def _existing_ancestor(path: Path) -> Path:
    ancestor = path.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    return ancestor


def _check_creatable(path: Path) -> None:
    """``path`` (not there yet, or there) can be written: its nearest existing ancestor is a
    directory in which a file can be created. The probe file is removed at once, and nothing
    else is created."""
    ancestor = path.absolute() if path.is_dir() else _existing_ancestor(path)
    if not ancestor.is_dir():
        msg = f'{path}: {ancestor} is not a directory'
        raise argparse.ArgumentTypeError(msg)
    try:
        # Only a real file shows what the file system allows (os.access ignores read-only
        # mounts, and root passes every permission check).
        with tempfile.TemporaryFile(dir=ancestor):
            pass
    except OSError as err:
        msg = f'{path}: cannot create files in {ancestor} ({err.strerror})'
        raise argparse.ArgumentTypeError(msg) from None


def output_file_with_parents(text: str) -> Path:
    """A file the command will write, creating its missing parent directories: not a
    directory, below a directory where files can be created."""
    path = Path(text)
    if path.is_dir():
        msg = f'{path}: is a directory, expected a file'
        raise argparse.ArgumentTypeError(msg)
    if path.exists() and not os.access(path, os.W_OK):
        msg = f'{path}: the file is not writable'
        raise argparse.ArgumentTypeError(msg)
    _check_creatable(path)
    return path


def output_file(text: str) -> Path:
    """A file the command will write into an existing directory: :func:`output_file_with_parents`
    whose parent directory is there."""
    path = output_file_with_parents(text)
    parent = path.absolute().parent
    if not parent.is_dir():
        msg = f'{path}: no directory {parent}'
        raise argparse.ArgumentTypeError(msg)
    return path


def output_directory(text: str) -> Path:
    """A directory the command will create (with its missing parents) or write into."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        msg = f'{path}: exists and is not a directory'
        raise argparse.ArgumentTypeError(msg)
    _check_creatable(path)
    return path


def new_run_directory(text: str) -> Path:
    """A run directory: :func:`output_directory` that is missing or empty (a run never mixes
    its files with another run's)."""
    path = output_directory(text)
    if path.is_dir() and any(path.iterdir()):
        msg = f'{path}: the run directory exists and is not empty'
        raise argparse.ArgumentTypeError(msg)
    return path
