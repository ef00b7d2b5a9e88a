"""``wmds model``: natural frequencies and damping ratios of the linearised vertical model.

    wmds model modes --config FILE [--wheel-load N] [--json]
    wmds model modes [--parameters NAME|PATH] [--model M] [--tyre T] [--tyre-condition C]
                     [--hexapod H] [--wheel-load N] [--json]

FILE is a YAML document with a ``vehicle`` section (a parameter-set name or path, or an inline
mapping) and a ``plant`` section whose ``vertical`` mapping is the VerticalModelConfig.
Command-line model options override the file.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
from typing import Any

from wmds_sim.cli_args import number
from wmds_sim.core.linear import modes
from wmds_sim.core.params import (
    VehicleParams,
    load_vehicle_parameters,
    vehicle_from_mapping,
)
from wmds_sim.core.schema import ConfigError, from_mapping, load_yaml
from wmds_sim.core.vertical_config import VerticalModelConfig, VerticalModelError

__all__ = ['register']

_OVERRIDES = ('model', 'tyre', 'tyre_condition', 'hexapod')


def register(subparsers: Any) -> None:
    """Add ``model modes`` to an argparse sub-parser collection."""
    model = subparsers.add_parser('model', help='linearised vertical vibration model')
    model.set_defaults(func=lambda args: _usage(model))
    commands = model.add_subparsers(dest='model_command')
    modes_parser = commands.add_parser(
        'modes', help='natural frequencies and damping ratios (heave, pitch, roll, wheel hop, '
                      'belt) of the linearised model')
    modes_parser.add_argument('--config', type=Path, metavar='FILE',
                              help='YAML with vehicle: and plant: sections')
    modes_parser.add_argument('--parameters', metavar='NAME|PATH',
                              help="vehicle parameter set (default 'morpheus', or the file's)")
    modes_parser.add_argument('--model', choices=('tyre_sprung', 'suspension'))
    modes_parser.add_argument('--tyre', choices=('solid', 'pneumatic'))
    modes_parser.add_argument('--tyre-condition', dest='tyre_condition', choices=('new', 'worn'))
    modes_parser.add_argument('--hexapod', choices=('rigid', 'split'))
    modes_parser.add_argument('--wheel-load', dest='wheel_load', type=number('N', ge=0.0),
                              metavar='N',
                              help='tyre linearisation load per wheel in N (default: the '
                                   'static load m_tot g/3)')
    modes_parser.add_argument('--json', action='store_true', help='print machine-readable JSON')
    modes_parser.set_defaults(func=_modes)


def _usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 1


def _vehicle(value: Any, where: str) -> VehicleParams:
    if isinstance(value, dict):
        return vehicle_from_mapping(value, where=where)
    if isinstance(value, str):
        return load_vehicle_parameters(value)
    msg = f'{where}: expected a parameter-set name, a path or a mapping, got {value!r}'
    raise ConfigError(msg)


def _load(args: argparse.Namespace) -> tuple[VehicleParams, VerticalModelConfig]:
    vehicle_value: Any = 'morpheus'
    vertical: dict[str, Any] = {}
    if args.config is not None:
        document = load_yaml(args.config)
        vehicle_value = document.get('vehicle', vehicle_value)
        if isinstance(vehicle_value, str) and not Path(vehicle_value).is_absolute() and (
                '/' in vehicle_value or vehicle_value.endswith(('.yaml', '.yml'))):
            vehicle_value = str(args.config.parent / vehicle_value)
        plant = document.get('plant') or {}
        if not isinstance(plant, dict):
            msg = f'{args.config}: plant: expected a mapping, got {plant!r}'
            raise ConfigError(msg)
        vertical = dict(plant.get('vertical') or {})
    if args.parameters is not None:
        vehicle_value = args.parameters
    for name in _OVERRIDES:
        value = getattr(args, name)
        if value is not None:
            vertical[name] = value
    config = from_mapping(VerticalModelConfig, vertical, where='plant.vertical')
    return _vehicle(vehicle_value, 'vehicle'), config


def _modes(args: argparse.Namespace) -> int:
    try:
        vehicle, config = _load(args)
        load = vehicle.static_wheel_load_n if args.wheel_load is None else args.wheel_load
        found = modes(vehicle, config, wheel_load_n=load)
    except (ConfigError, VerticalModelError) as err:
        print(f'ERROR: {err}')
        return 1
    if args.json:
        print(json.dumps({
            'vehicle': vehicle.name,
            'config': dataclasses.asdict(config),
            'wheel_load_n': load,
            'modes': [{'name': m.name, 'frequency_hz': float(m.frequency_hz),
                       'damping_ratio': float(m.damping_ratio)} for m in found],
        }, indent=2))
        return 0
    print(f'{vehicle.name}: {config.model}, {config.tyre} tyre'
          f'{" (" + config.tyre_condition + ")" if config.tyre == "solid" else ""}, '
          f'hexapod {config.hexapod}; tyres linearised at {load:.0f} N per wheel')
    print(f'{"mode":<18} {"f0 [Hz]":>9} {"damping":>9}')
    for mode in found:
        print(f'{mode.name:<18} {mode.frequency_hz:9.3f} {mode.damping_ratio:9.4f}')
    return 0
