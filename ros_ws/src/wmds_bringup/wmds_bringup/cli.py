"""The ``wmds`` command line: one dispatcher, commands contributed by each package.

A package adds commands with a module exposing ``register(subparsers)``; every sub-parser sets
``func`` to a callable ``(args) -> int``. Modules import their heavy dependencies inside the
command functions, so ``wmds --help`` and quick commands start fast. Options are checked while
they are parsed (``wmds_sim.cli_args``): a bad command line prints one ``ERROR:`` line and exits
with status 2 before anything starts.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import NoReturn

__all__ = ['COMMAND_MODULES', 'CommandLineParser', 'build_parser', 'main']

COMMAND_MODULES = (
    'wmds_bringup.cli_doctor',
    'wmds_bringup.cli_launch',
    'wmds_sim.cli_road',
    'wmds_sim.cli_model',
    'wmds_control.cli_scenario',
    'wmds_control.cli_control',
    'wmds_eval.cli_weighting',
    'wmds_eval.cli_analyze',
    'wmds_bringup.cli_run',
    'wmds_bringup.cli_bench',
    'wmds_bringup.cli_contract',
    'wmds_bringup.cli_engine',
    'wmds_bringup.cli_sweep',
    'wmds_bringup.cli_soak',
)


class CommandLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one ``ERROR: --option: reason`` line (exit status
    :data:`~wmds_sim.cli_args.USAGE_EXIT_CODE`). Sub-parsers are of the same class."""

    def error(self, message: str) -> NoReturn:
        # Imported here: `wmds doctor` must start where the workspace (wmds_sim) is not built.
        from wmds_sim.cli_args import USAGE_EXIT_CODE

        # argparse words a bad value as "argument --duration: ..."; the option name suffices.
        print(f'ERROR: {message.removeprefix("argument ")}', file=sys.stderr)
        sys.exit(USAGE_EXIT_CODE)


def build_parser() -> argparse.ArgumentParser:
    parser = CommandLineParser(
        prog='wmds',
        description='Simulate, control and evaluate the vertical dynamics of a wheeled mobile '
                    'driving simulator (ROS 2 Jazzy).',
        epilog="'./wmds test [pytest args]' runs the test suite.",
    )
    subparsers = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for module_name in COMMAND_MODULES:
        try:
            # register() imports the option types (wmds_sim.cli_args) of its commands
            importlib.import_module(module_name).register(subparsers)
        except ImportError as err:
            # A broken install must not take `wmds doctor` down with it: say what is missing.
            print(f'wmds: the commands of {module_name} are unavailable: {err}', file=sys.stderr)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print('interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
