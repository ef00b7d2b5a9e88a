"""``wmds road``: statistics of the generated driving surface and roughness/depth-gauge conversion.

    wmds road stats --roughness CM3 [--seed N] [--convention C] [--resolution M] [--json]
    wmds road convert (--roughness CM3 | --depth-gauge MM) [--json]
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

from wmds_sim.cli_args import integer, number
from wmds_sim.core.road import (
    K_RHO_PHI_MM_PER_SQRT_CM3,
    RoadConfig,
    RoadError,
    depth_gauge_from_roughness_mm,
    roughness_from_depth_gauge_cm3,
)
from wmds_sim.core.road_stats import measure_surface
from wmds_sim.core.schema import ConfigError, from_mapping

__all__ = ['register']


def register(subparsers: Any) -> None:
    """Add ``road stats`` and ``road convert`` to an argparse sub-parser collection."""
    road = subparsers.add_parser('road', help='driving-surface statistics and conversions')
    road.set_defaults(func=lambda args: _usage(road))
    commands = road.add_subparsers(dest='road_command')

    stats = commands.add_parser(
        'stats', help='generate a stochastic surface and measure PSD, waviness, coherence and '
                      'the 4 m depth gauge')
    level = stats.add_mutually_exclusive_group(required=True)
    level.add_argument('--roughness', type=number('cm^3', ge=0.0), metavar='CM3',
                       help='roughness coefficient Phi(1 rad/m) in cm^3')
    level.add_argument('--class', dest='iso_class', choices=('A', 'B', 'C', 'D', 'E'),
                       help='ISO 8608 class (class mean of Table 2-2)')
    stats.add_argument('--seed', type=integer(ge=0), default=0, help='run seed (default 0)')
    stats.add_argument('--kind', choices=('stochastic_2d', 'stochastic_1d'),
                       default='stochastic_2d', help='surface model (default stochastic_2d)')
    stats.add_argument('--convention', choices=('dissertation', 'iso8608_one_sided'),
                       default='dissertation', help='amplitude convention (default dissertation)')
    stats.add_argument('--resolution', type=number('m', gt=0.0), metavar='M',
                       help='grid spacing in m (default: the road default, 0.01 m; 0.02 m is '
                            'about 3x faster)')
    stats.add_argument('--json', action='store_true', help='print machine-readable JSON')
    stats.set_defaults(func=_stats)

    convert = commands.add_parser(
        'convert', help='roughness coefficient <-> mean 4 m depth gauge (eq. 3.4, k = 2.17)')
    given = convert.add_mutually_exclusive_group(required=True)
    given.add_argument('--roughness', type=number('cm^3', ge=0.0), metavar='CM3',
                       help='roughness coefficient Phi(1 rad/m) in cm^3')
    given.add_argument('--depth-gauge', type=number('mm', ge=0.0), metavar='MM',
                       help='mean depth gauge over 4 m in mm')
    convert.add_argument('--json', action='store_true', help='print machine-readable JSON')
    convert.set_defaults(func=_convert)


def _usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 1


def _stats(args: argparse.Namespace) -> int:
    mapping: dict[str, Any] = {'kind': args.kind, 'convention': args.convention}
    if args.roughness is not None:
        mapping['roughness_cm3'] = args.roughness
    else:
        mapping['iso8608_class'] = args.iso_class
    if args.resolution is not None:
        mapping['resolution_m'] = args.resolution
    try:
        config = from_mapping(RoadConfig, mapping, where='road')
        started = time.perf_counter()
        stats = measure_surface(config, args.seed)
    except (ConfigError, RoadError) as err:
        print(f'ERROR: {err}')
        return 1
    elapsed = time.perf_counter() - started
    if args.json:
        document = {'kind': config.kind, 'seed': args.seed, **stats.as_dict(),
                    'k_rho_phi_dissertation': K_RHO_PHI_MM_PER_SQRT_CM3,
                    'elapsed_s': elapsed}
        print(json.dumps(document, indent=2, sort_keys=True))
        return 0
    expected = stats.expected_psd_at_1_m3
    share = 'Phi0/2' if config.convention == 'dissertation' else 'Phi0'

    def number(value: float | None, spec: str) -> str:
        return 'n/a (flat across)' if value is None else format(value, spec)

    def level(value: float | None) -> str:
        return number(value, '.3e') + ('' if value is None else f' ({value / expected:.3f}x)')

    lines = [
        f'road stats: {config.kind}, Phi0 = {stats.roughness_cm3:g} cm^3, '
        f'{config.convention} convention (ISO one-sided PSD = {share}), seed {args.seed}, '
        f'resolution {config.resolution_m:g} m ({elapsed:.1f} s)',
        f'  PSD at 1 rad/m (one-sided, m^3): expected {expected:.3e}; '
        f'along x {level(stats.psd_at_1_x_m3)}, along y {level(stats.psd_at_1_y_m3)}',
        f'  PSD / model over 0.5-20 rad/m: x {stats.band_ratio_x:.3f}, '
        f'y {number(stats.band_ratio_y, ".3f")}',
        f'  waviness w over 0.5-20 rad/m: x {stats.waviness_x:.3f}, '
        f'y {number(stats.waviness_y, ".3f")} (model 2)',
        f'  depth gauge over 4 m: {stats.depth_gauge_mm:.4g} mm ({stats.windows} windows), '
        f'k_rho_Phi = {stats.k_rho_phi:.3f} mm/sqrt(cm^3) '
        f'(dissertation {K_RHO_PHI_MM_PER_SQRT_CM3})',
        '  lane coherence gamma^2, measured / isotropic model:',
    ]
    for distance, by_omega in stats.coherence.items():
        values = ', '.join(f'{omega:g} rad/m {measured:.2f}/{model:.2f}'
                           for omega, (measured, model) in by_omega.items())
        lines.append(f'    d = {distance:g} m: {values}')
    print('\n'.join(lines))
    return 0


def _convert(args: argparse.Namespace) -> int:
    try:
        if args.roughness is not None:
            phi_cm3 = float(args.roughness)
            rho_mm = depth_gauge_from_roughness_mm(phi_cm3)
        else:
            rho_mm = float(args.depth_gauge)
            phi_cm3 = roughness_from_depth_gauge_cm3(rho_mm)
    except RoadError as err:
        print(f'ERROR: {err}')
        return 1
    document = {
        'roughness_cm3': phi_cm3,
        'roughness_mm3': phi_cm3 * 1e3,
        'depth_gauge_mm': rho_mm,
        'k_rho_phi': K_RHO_PHI_MM_PER_SQRT_CM3,
        'iso8608_one_sided_psd_cm3': phi_cm3 / 2.0,
    }
    if args.json:
        print(json.dumps(document, indent=2, sort_keys=True))
        return 0
    print(f'Phi0 = {phi_cm3:.4g} cm^3 ({phi_cm3 * 1e3:.4g} mm^3) <-> mean 4 m depth gauge '
          f'{rho_mm:.4g} mm (k_rho_Phi = {K_RHO_PHI_MM_PER_SQRT_CM3} mm/sqrt(cm^3), eq. 3.4, '
          f'dissertation convention; its ISO 8608 one-sided PSD at 1 rad/m is '
          f'{phi_cm3 / 2.0:.4g} cm^3)')
    return 0
