"""``wmds weighting``: magnitude and phase of an ISO 2631 weighting, analog and digital."""

from __future__ import annotations

import argparse
import json
import warnings

__all__ = ['register']


def _run(args: argparse.Namespace) -> int:
    import numpy as np

    from .core.weighting import (WeightingError, WeightingWarning, analog_response,
                                 digital_response, digital_sos)

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always', WeightingWarning)
            digital_sos(args.filter, args.fs, method=args.method)
        analog = analog_response(args.filter, args.freqs)
        digital = digital_response(args.filter, args.fs, args.freqs, method=args.method)
    except WeightingError as err:
        print(f'ERROR: {err}')
        return 1
    rows = []
    for f, a, d in zip(args.freqs, analog, digital, strict=True):
        rows.append({
            'frequency_hz': f,
            'analog_magnitude': float(abs(a)),
            'analog_phase_deg': float(np.degrees(np.angle(a))),
            'digital_magnitude': float(abs(d)) if np.isfinite(d) else None,
            'digital_phase_deg': float(np.degrees(np.angle(d))) if np.isfinite(d) else None,
            'ratio': float(abs(d) / abs(a)) if np.isfinite(d) else None,
        })
    warning_texts = [str(w.message) for w in caught]
    if args.json:
        print(json.dumps({'filter': args.filter, 'sample_rate_hz': args.fs,
                          'method': args.method, 'rows': rows, 'warnings': warning_texts},
                         indent=2))
        return 0
    for text in warning_texts:
        print(f'WARNING: {text}')
    print(f'{args.filter} at {args.fs:g} Hz (bilinear second-order sections, {args.method} '
          f'pre-warping)')
    print(f"{'f [Hz]':>9} {'|H| analog':>11} {'phase [deg]':>12} {'|H| digital':>12} "
          f"{'phase [deg]':>12} {'ratio':>8}")
    for row in rows:
        digital_mag = ('n/a' if row['digital_magnitude'] is None
                       else f"{row['digital_magnitude']:.5f}")
        digital_phase = ('n/a' if row['digital_phase_deg'] is None
                         else f"{row['digital_phase_deg']:.2f}")
        ratio = 'n/a' if row['ratio'] is None else f"{row['ratio']:.5f}"
        print(f"{row['frequency_hz']:>9g} {row['analog_magnitude']:>11.5f} "
              f"{row['analog_phase_deg']:>12.2f} {digital_mag:>12} {digital_phase:>12} "
              f"{ratio:>8}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``wmds weighting``."""
    from wmds_sim.cli_args import number, numbers

    parser = subparsers.add_parser(
        'weighting', help='magnitude and phase of an ISO 2631 frequency weighting',
        description='Analog (ISO 2631-1 Annex A) and digital (bilinear second-order sections) '
                    'response of a frequency weighting at the given frequencies.')
    parser.add_argument('--filter', default='Wk',
                        help='weighting: Wk, Wd, We, Wc, Wj, Wf, Wm, Wb (default Wk)')
    parser.add_argument('--fs', type=number('Hz', gt=0.0), default=1000.0,
                        help='sample rate, Hz (default 1000)')
    parser.add_argument('--freqs', type=numbers('Hz', ge=0.0),
                        default=[0.5, 1, 2, 4, 8, 16, 31.5, 63],
                        help='comma-separated frequencies, Hz')
    parser.add_argument('--method', choices=('optimised', 'prewarp'), default='optimised',
                        help='discretisation (docs/evaluation.md; default optimised)')
    parser.add_argument('--json', action='store_true', help='print JSON')
    parser.set_defaults(func=_run)
