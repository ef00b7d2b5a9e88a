"""The ``wmds`` command line: one dispatcher, commands contributed by each package.

A package adds commands with a module exposing ``register(subparsers)``; every sub-parser sets
``func`` to a callable ``(args) -> int``. Modules import their heavy dependencies inside the
command functions, so ``wmds --help`` and quick commands start fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

__all__ = ['COMMAND_MODULES', 'build_parser', 'main']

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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='wmds',
        description='Simulate, control and evaluate the vertical dynamics of a wheeled mobile '
                    'driving simulator (ROS 2 Jazzy).',
        epilog="'./wmds test [pytest args]' runs the test suite.",
    )
    subparsers = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for module_name in COMMAND_MODULES:
        try:
            module = importlib.import_module(module_name)
        except ImportError as err:
            # A broken install must not take `wmds doctor` down with it: say what is missing.
            print(f'wmds: the commands of {module_name} are unavailable: {err}', file=sys.stderr)
            continue
        module.register(subparsers)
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
