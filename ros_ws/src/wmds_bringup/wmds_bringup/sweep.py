"""Acceptable driving-surface quality per configuration (``wmds sweep``; docs/sweep.md).

For a system configuration, a motion-cueing scaling, a road seed and an allowed exceedance p of
the TVV threshold (0.015 m/s², VDI 2057), the *acceptable roughness* is the largest roughness
coefficient Φ (``road.roughness_cm3``, dissertation amplitude convention, docs/road.md) whose run
keeps the share of samples with TVV above the threshold at or below p (digest §0 step 5, §8).

The search needs one number per run and share: the order statistic

    q_p(Φ) = the (⌊p N⌋ + 1)-th largest of the N running-TVV samples,

for which ``share(Φ) ≤ p  ⇔  q_p(Φ) ≤ threshold`` holds exactly, and which, unlike the share
itself, is continuous in Φ. One TVV time series per (configuration, scaling, seed, Φ) gives q_p for
every p at once. For a linear model the road part of the disturbance scales with √Φ; with the
flat-road (motion- and noise-induced) part q_0 the first guess is

    Φ ≈ Φ_ref (thr² − q_0²) / (q_ref² − q_0²),

exact for a linear model whose flat-road part is uniform in time (a noise floor); where it peaks
elsewhere than the road part (start-up manoeuvres), quantiles do not add and the guess is only a
start (docs/sweep.md §2). The search then
brackets and bisects in log Φ (each trial point a false-position step in log Φ vs log(q² − q_0²),
safeguarded by plain bisection), verifying every candidate with an engine run. The result is
always a Φ whose run was checked to be acceptable.

ROS-free: the engine is :func:`wmds_bringup.engine.run_offline`;
:func:`search_acceptable_roughness` takes any ``Φ → {p: q_p}`` function, so it can be tested
without the engine.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import fnmatch
import json
import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wmds_sim.core.road import depth_gauge_from_roughness_mm
from wmds_sim.core.schema import ConfigError, param

__all__ = [
    'CONFIGURATIONS',
    'DEFAULT_VERIFY_DURATION_S',
    'DISSERTATION_RANGES',
    'DISSERTATION_TABLE_9_1',
    'QUICK_DURATION_S',
    'STANDARD_SHARES',
    'SearchResult',
    'SearchSettings',
    'SweepCache',
    'SweepError',
    'SweepTask',
    'TaskResult',
    'aggregate',
    'cache_key',
    'code_fingerprint',
    'controller_tables',
    'engine_evaluation',
    'LINEAR_REFERENCE_CM3',
    'MODELS',
    'linear_evaluation',
    'linear_weber',
    'make_tasks',
    'order_statistic',
    'run_verification',
    'verification_points',
    'verify_linear',
    'reproduction_report',
    'run_sweep',
    'run_task',
    'search_acceptable_roughness',
    'TVV_SOURCES',
    'road_induced_tvv',
    'select_configurations',
    'system_overrides',
]

CM3_TO_MM3 = 1000.0
QUICK_DURATION_S = 8.0
"""``--quick``: 8 s of the urban course (1 s running-r.m.s. ramp + 7 s; docs/sweep.md §4)."""
WEBER_WINDOW_S = 20.0
"""Window of the Weber-ratio analysis on the acceptable surface (:func:`linear_weber`)."""
DEFAULT_VERIFY_DURATION_S = 30.0
"""Engine verification window of the linear model (docs/sweep.md §2.4): two engine runs per
configuration at ≈ 2–3× real time, about half a minute of wall time each."""

CONFIGURATIONS: tuple[str, ...] = tuple(
    f'{system}_{tyre}_{control}'
    for system in ('tyre_sprung', 'suspension')
    for control in ('passive', 'clc', 'olc')
    for tyre in ('solid', 'pneumatic'))
"""The 12 shipped configurations {tyre-sprung, suspension} × {passive, CLC, OLC} × {ST, PT}."""

STANDARD_SHARES: tuple[float, ...] = (0.0, 0.001, 0.01, 0.05, 0.1, 0.2, 0.5)
"""Exceedance shares whose order statistic every cached run stores (besides the requested)."""

DISSERTATION_TABLE_9_1: dict[str, tuple[float, float]] = {
    # configuration: (Φ mm³, ρ_4m mm) at scaling 0.7, 0 % exceedance (digest §9.1)
    'tyre_sprung_solid_passive': (0.036, 0.013),
    'tyre_sprung_pneumatic_passive': (0.047, 0.015),
    'tyre_sprung_solid_clc': (0.348, 0.041),
    'tyre_sprung_pneumatic_clc': (0.931, 0.066),
    'suspension_solid_passive': (11.8, 0.236),
    'suspension_pneumatic_passive': (12.0, 0.238),
    'suspension_solid_clc': (147.4, 0.833),
    'suspension_pneumatic_clc': (127.6, 0.775),
}
DISSERTATION_RANGES: dict[str, tuple[tuple[float, float], tuple[float, float], str]] = {
    # configuration: ((ρ low, ρ high) mm, (Φ low, Φ high) mm³, section); digest §9.2, Φ
    # back-computed there from ρ with k_ρΦ = 2.17 mm/√cm³
    'tyre_sprung_solid_passive': ((0.008, 0.087), (0.014, 1.6), '§4.4.1'),
    'tyre_sprung_pneumatic_passive': ((0.011, 0.070), (0.026, 1.04), '§6.2.1'),
    'tyre_sprung_solid_clc': ((0.026, 0.20), (0.14, 8.5), '§7.6.1'),
    'tyre_sprung_pneumatic_clc': ((0.048, 0.388), (0.49, 32.0), '§7.6.1'),
    'suspension_solid_clc': ((0.672, 4.043), (96.0, 3470.0), '§8.8.1'),
    'suspension_pneumatic_clc': ((0.545, 3.492), (63.0, 2590.0), '§8.8.1'),
}


class SweepError(ValueError):
    """A sweep argument or cache file is invalid (the message names it)."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class SearchSettings:
    """How the acceptable roughness is searched (docs/sweep.md §2)."""

    reference_roughness_cm3: float = param(
        1e-3, unit='cm^3', gt=0.0,
        doc='roughness of the first run (1 mm^3, inside every range of digest §9.2 but the '
            'suspension ones; the sqrt(Phi) law takes the search from there)',
        source='docs/sweep.md §2')
    tvv_tolerance: float = param(
        0.02, gt=0.0, lt=0.5,
        doc='converged when a verified acceptable run has q_p >= (1 - tol) threshold, or the '
            'bracket is narrower than (1 + tol)^2 in Phi (2 % in TVV = 4 % in Phi = 2 % in the '
            'depth gauge)',
        source='docs/sweep.md §2')
    max_evaluations: int = param(
        14, ge=2, doc='engine runs per (configuration, scaling, seed) at most, all shares')
    min_roughness_cm3: float = param(
        1e-9, unit='cm^3', gt=0.0, doc='lower end of the searched range (1e-6 mm^3)')
    max_roughness_cm3: float = param(
        100.0, unit='cm^3', gt=0.0, doc='upper end of the searched range (class D and more)')
    flat_road: bool = param(
        True, doc='run the flat road (Phi = 0) first: motion- and noise-induced TVV part')

    def __post_init__(self) -> None:
        if not self.min_roughness_cm3 < self.reference_roughness_cm3 < self.max_roughness_cm3:
            msg = (f'reference_roughness_cm3 ({self.reference_roughness_cm3!r} cm^3) must lie '
                   f'between min_roughness_cm3 ({self.min_roughness_cm3!r}) and '
                   f'max_roughness_cm3 ({self.max_roughness_cm3!r})')
            raise ConfigError(msg)


# ----------------------------------------------------------------------------------------------
# The search
# ----------------------------------------------------------------------------------------------


def order_statistic(tvv: np.ndarray, share: float) -> float:
    """The (⌊share·N⌋ + 1)-th largest sample: ``mean(tvv > x) ≤ share ⇔ order_statistic ≤ x``."""
    values = np.asarray(tvv, dtype=float).ravel()
    if values.size == 0:
        msg = 'tvv: expected at least one sample, got an empty series'
        raise SweepError(msg)
    if not (math.isfinite(share) and 0.0 <= share < 1.0):
        msg = f'share: expected an exceedance share in [0, 1), got {share!r}'
        raise SweepError(msg)
    k = math.floor(share * values.size)          # samples allowed above the threshold
    index = values.size - 1 - k
    return float(np.partition(values, index)[index])


@dataclasses.dataclass(frozen=True)
class SearchResult:
    """Acceptable roughness for one exceedance share (one configuration, scaling, seed)."""

    share: float
    status: str
    """``converged``; ``unstable`` (the linear closed loop diverges: no Φ > 0 is acceptable);
    ``flat_road_exceeds`` (no Φ > 0 is acceptable: the motion alone exceeds);
    ``above_range`` (still acceptable at ``max_roughness_cm3``); ``below_range``;
    ``not_converged`` (evaluation budget spent; ``phi_cm3`` is the best verified one)"""
    phi_cm3: float
    """the largest roughness verified acceptable by a run (0 if none)"""
    phi_upper_cm3: float | None
    """the smallest roughness verified not acceptable (None if none was run)"""
    order_statistic_mps2: float
    """q_p of the run at ``phi_cm3``"""
    flat_road_order_statistic_mps2: float | None
    evaluations: int
    """runs the search of this share asked for (cached ones included)"""

    @property
    def depth_gauge_mm(self) -> float:
        return depth_gauge_from_roughness_mm(self.phi_cm3)

    def to_dict(self) -> dict[str, Any]:
        return {'share': self.share, 'status': self.status, 'phi_cm3': self.phi_cm3,
                'phi_mm3': self.phi_cm3 * CM3_TO_MM3, 'depth_gauge_mm': self.depth_gauge_mm,
                'phi_upper_cm3': self.phi_upper_cm3,
                'order_statistic_mps2': self.order_statistic_mps2,
                'flat_road_order_statistic_mps2': self.flat_road_order_statistic_mps2,
                'evaluations': self.evaluations}


Evaluate = Callable[[float], Mapping[float, float]]


def search_acceptable_roughness(
        evaluate: Evaluate, shares: Sequence[float], *, threshold_mps2: float,
        settings: SearchSettings | None = None,
        known: dict[float, Mapping[float, float]] | None = None) -> dict[float, SearchResult]:
    """Largest Φ (cm³) with exceedance share ≤ p, for every p of ``shares``.

    Parameters
    ----------
    evaluate
        Φ (cm³) → {p: q_p (m/s²)} for at least every p of ``shares`` (an engine run; Φ = 0 is the
        flat road). Called once per new Φ; the evaluations are shared between the shares.
    shares
        Allowed exceedance shares p in [0, 1).
    threshold_mps2
        TVV threshold (0.015 m/s²).
    known
        Evaluations already made (Φ → {p: q_p}); updated in place.
    """
    settings = settings or SearchSettings()
    if not (math.isfinite(threshold_mps2) and threshold_mps2 > 0.0):
        msg = f'threshold_mps2: expected a finite TVV > 0 m/s^2, got {threshold_mps2!r}'
        raise SweepError(msg)
    for share in shares:
        if not (isinstance(share, (int, float)) and math.isfinite(share) and 0 <= share < 1):
            msg = f'shares: expected exceedance shares in [0, 1), got {share!r}'
            raise SweepError(msg)
    known = {} if known is None else known
    budget = [0]

    def run(phi: float) -> Mapping[float, float]:
        if phi not in known:
            budget[0] += 1
            known[phi] = evaluate(phi)
        return known[phi]

    if settings.flat_road:
        run(0.0)
    results = {}
    for share in sorted(set(float(s) for s in shares)):
        results[share] = _search_one(run, share, threshold_mps2, settings, known, budget)
    return {float(s): results[float(s)] for s in shares}


def _search_one(run: Callable[[float], Mapping[float, float]], share: float, threshold: float,
                settings: SearchSettings, known: dict[float, Mapping[float, float]],
                budget: list[int]) -> SearchResult:
    tol = settings.tvv_tolerance
    q_flat = known[0.0][share] if 0.0 in known else None
    start = budget[0]

    def result(status: str, phi: float, upper: float | None) -> SearchResult:
        q = known[phi][share] if phi in known else math.nan
        return SearchResult(share=share, status=status, phi_cm3=phi, phi_upper_cm3=upper,
                            order_statistic_mps2=q, flat_road_order_statistic_mps2=q_flat,
                            evaluations=budget[0] - start)

    if q_flat is not None and q_flat > threshold:
        return result('flat_road_exceeds', 0.0, 0.0)
    flat2 = 0.0 if q_flat is None else q_flat * q_flat
    # Aim slightly below the threshold so that the trial tends to land on the acceptable side
    # within the tolerance (converging in one verified run for linear models).
    target2 = (threshold * (1.0 - 0.5 * tol)) ** 2 - flat2
    last_sides: list[bool] = []
    if not any(phi > 0.0 for phi in known):
        run(settings.reference_roughness_cm3)
    while True:
        points = sorted((phi, values[share]) for phi, values in known.items() if phi > 0.0)
        acceptable = [(phi, q) for phi, q in points if q <= threshold]
        failing = [(phi, q) for phi, q in points if q > threshold]
        upper = failing[0] if failing else None
        # the largest acceptable Φ below the smallest failing one (robust to noise in q)
        below = [p for p in acceptable if upper is None or p[0] < upper[0]]
        lower = below[-1] if below else None
        if lower is not None and lower[1] >= threshold * (1.0 - tol):
            return result('converged', lower[0], upper[0] if upper else None)
        if lower is not None and upper is not None and upper[0] <= lower[0] * (1.0 + tol) ** 2:
            return result('converged', lower[0], upper[0])
        if upper is None and lower is not None and lower[0] >= settings.max_roughness_cm3:
            return result('above_range', lower[0], None)
        if lower is None and upper is not None and upper[0] <= settings.min_roughness_cm3:
            return result('below_range', 0.0, upper[0])
        if budget[0] >= settings.max_evaluations:
            return result('not_converged', lower[0] if lower else 0.0,
                          upper[0] if upper else None)
        proposal = _propose(lower, upper, points, target2, flat2, last_sides, settings)
        if proposal in known:                    # numerical coincidence: bisect instead
            if lower is None or upper is None:
                return result('not_converged', lower[0] if lower else 0.0,
                              upper[0] if upper else None)
            proposal = math.sqrt(lower[0] * upper[0])
        last_sides.append(run(proposal)[share] <= threshold)


def _road_part(q: float, flat2: float) -> float:
    """q² − q_0² (the road-induced mean square), kept positive for the logarithm."""
    return max(q * q - flat2, 1e-30)


def _propose(lower: tuple[float, float] | None, upper: tuple[float, float] | None,
             points: list[tuple[float, float]], target2: float, flat2: float,
             last_sides: list[bool], settings: SearchSettings) -> float:
    """Next Φ: false position in log Φ vs log(q² − q_0²), safeguarded by bisection."""
    log_target = math.log(max(target2, 1e-30))
    if lower is not None and upper is not None:
        u_lo, u_hi = math.log(lower[0]), math.log(upper[0])
        y_lo, y_hi = math.log(_road_part(lower[1], flat2)), math.log(_road_part(upper[1], flat2))
        # Two trials in a row on the same side: the interpolation stalls, bisect (Illinois-like).
        stalled = len(last_sides) >= 2 and last_sides[-1] == last_sides[-2]
        if y_hi > y_lo and not stalled:
            u = u_lo + (log_target - y_lo) * (u_hi - u_lo) / (y_hi - y_lo)
            width = u_hi - u_lo
            u = min(max(u, u_lo + 0.05 * width), u_hi - 0.05 * width)
        else:
            u = 0.5 * (u_lo + u_hi)
        return math.exp(u)
    # No bracket yet: extrapolate from the nearest point with the local log-log slope of the
    # road part (1 for a linear model), doubling the step while the side does not change.
    anchor = lower if lower is not None else upper
    assert anchor is not None
    slope = 1.0
    if len(points) >= 2:                         # all points lie on the anchor's side
        neighbour = points[-2] if lower is not None else points[1]
        du = math.log(anchor[0]) - math.log(neighbour[0])
        dy = (math.log(_road_part(anchor[1], flat2))
              - math.log(_road_part(neighbour[1], flat2)))
        if du != 0.0 and dy / du > 0.0:
            slope = min(max(dy / du, 0.25), 4.0)
    step = (log_target - math.log(_road_part(anchor[1], flat2))) / slope
    repeats = 0
    for side in reversed(last_sides):
        if side != (lower is not None):
            break
        repeats += 1
    # a step that did not cross the threshold is enlarged (×1.5 per repeat) and at least 5 %
    step = math.copysign(max(abs(step), 0.05) * 1.5 ** max(repeats - 1, 0), step)
    if lower is not None and step <= 0.0:
        step = 0.05
    if upper is not None and lower is None and step >= 0.0:
        step = -0.05
    phi = anchor[0] * math.exp(step)
    return min(max(phi, settings.min_roughness_cm3), settings.max_roughness_cm3)


# ----------------------------------------------------------------------------------------------
# Engine runs and the cache
# ----------------------------------------------------------------------------------------------


def system_overrides(scaling: float, seed: int, phi_cm3: float) -> dict[str, Any]:
    """Overrides of a system configuration for one sweep run.

    The road seed is ``road.seed_offset`` (the second entropy word of the surface): the scenario
    and the IMU noise keep the configuration's master seed, only the surface changes.
    """
    return {'motion_cueing': {'scaling': float(scaling)},
            'road': {'kind': 'stochastic_2d', 'roughness_cm3': float(phi_cm3),
                     'iso8608_class': None, 'seed_offset': int(seed)}}


def cache_key(config_hash: str, scaling: float, seed: int, phi_cm3: float,
              duration_s: float, code: str = '', model: str = 'engine') -> str:
    """Cache key: configuration hash (before the sweep's overrides) + scaling + seed + Φ + T,
    the fingerprint of the numerical code (:func:`code_fingerprint`) when given, and the model
    (``engine`` keys carry no model suffix)."""
    key = (f'{config_hash}|scaling={float(scaling):.6g}|seed={int(seed)}'
           f'|phi_cm3={float(phi_cm3):.12g}|duration_s={float(duration_s):.9g}')
    if code:
        key = f'{key}|code={code}'
    return key if model == 'engine' else f'{key}|model={model}'


_CODE_MODULES = (('wmds_sim', 'core'), ('wmds_control', 'core'), ('wmds_eval', 'core'),
                 ('wmds_bringup', 'engine.py'), ('wmds_bringup', 'road_response.py'),
                 ('wmds_bringup', 'system_config.py'))


def code_fingerprint() -> str:
    """SHA-256 (16 hex digits) of the sources an engine run depends on: the ``core`` packages
    of wmds_sim, wmds_control, wmds_eval and the engine; a change of the cores (a controller
    fix, a new plant reset) invalidates the cached runs instead of mixing code versions."""
    import hashlib
    import importlib

    digest = hashlib.sha256()
    for package, part in _CODE_MODULES:
        root = Path(importlib.import_module(package).__file__).parent / part
        files = sorted(root.rglob('*.py')) if root.is_dir() else [root]
        for path in files:
            digest.update(str(path.relative_to(root.parent)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


TVV_SOURCES = ('road_induced', 'total')
"""``road_induced``: TVV of the disturbance the road adds, run(Φ) − run(Φ = 0) with the same
seeds (the dissertation's direct criterion, Table 3-1: road-excited vibration, the sources
evaluated separately); ``total``: TVV of everything the subject IMU reports (motion-induced
vibration and IMU noise included), as ``wmds analyze``."""

_FLAT_RECORD: dict[tuple[str, float, int, float], tuple[np.ndarray, np.ndarray]] = {}
"""The last flat-road record of this process: (name, scaling, seed, T) → (force, rates)."""


def _flat_record(name: str, scaling: float, seed: int, duration_s: float,
                 ) -> tuple[np.ndarray, np.ndarray]:
    key = (name, float(scaling), int(seed), float(duration_s))
    if key not in _FLAT_RECORD:
        from .engine import run_offline
        from .system_config import load_system_config

        config = load_system_config(name, overrides=system_overrides(scaling, seed, 0.0))
        record = run_offline(config, duration_s=duration_s).record
        _FLAT_RECORD.clear()                     # one at a time: a 48 min record is ~0.3 GB
        _FLAT_RECORD[key] = (record.subject_specific_force_mps2,
                             record.subject_angular_rate_radps)
    return _FLAT_RECORD[key]


def road_induced_tvv(result: Any, flat: tuple[np.ndarray, np.ndarray],
                     evaluation: Any) -> np.ndarray:
    """Running TVV of the road-induced disturbance: subject IMU of the run minus the flat run.

    The disturbance inputs of the analysis (``disturbance_inputs``: leveled specific force minus
    demanded acceleration and gravity, rates minus tilt rates) are affine in the IMU signals with
    road-independent offsets, so their difference is the difference of the IMU records; the IMU
    bias and noise (same seeds) cancel exactly. Evaluated as ``analyze`` does it (IMU rate,
    angular rates as input).
    """
    from wmds_eval.core.vibration import evaluate_record

    record = result.record
    force = record.subject_specific_force_mps2 - flat[0]
    rates = record.subject_angular_rate_radps[:, :2] - flat[1][:, :2]
    stamps = record.plant_stamp_ns
    rate_hz = 1e9 / float(np.median(np.diff(stamps))) if stamps.size > 1 else \
        evaluation.sample_rate_hz
    config = dataclasses.replace(evaluation, sample_rate_hz=rate_hz, angular_input='rate')
    return evaluate_record(force, rates, config).running.total_vibration_value_mps2


def engine_evaluation(name: str, scaling: float, seed: int, phi_cm3: float, duration_s: float,
                      shares: Iterable[float]) -> dict[str, Any]:
    """One engine run (``tyre_analysis=True``) reduced to what the sweep keeps (JSON-ready).

    Both TVV sources are kept (``order_statistics_mps2[source][p]``); the road-induced one
    needs the flat-road record of the same configuration, scaling, seed and duration (run once
    per process and kept).
    """
    from .engine import run_offline
    from .system_config import load_system_config

    config = load_system_config(name, overrides=system_overrides(scaling, seed, phi_cm3))
    result = run_offline(config, duration_s=duration_s, tyre_analysis=True)
    total = result.total_vibration_value_mps2
    if phi_cm3 == 0.0:
        _FLAT_RECORD.clear()
        _FLAT_RECORD[(name, float(scaling), int(seed), float(duration_s))] = (
            result.record.subject_specific_force_mps2, result.record.subject_angular_rate_radps)
        road = np.zeros_like(total)
    else:
        road = road_induced_tvv(result, _flat_record(name, scaling, seed, duration_s),
                                config['evaluation'])
    threshold = float(config['evaluation'].threshold_mps2)
    levels = sorted(set(STANDARD_SHARES) | {float(s) for s in shares})
    summary = result.summary()
    return {
        'phi_cm3': float(phi_cm3),
        'order_statistics_mps2': {
            source: {f'{p:.6g}': order_statistic(tvv, p) for p in levels}
            for source, tvv in (('road_induced', road), ('total', total))},
        'threshold_mps2': threshold,
        'exceedance_share': {'road_induced': float(np.mean(road > threshold)),
                             'total': float(np.mean(total > threshold))},
        'max_tvv_mps2': {'road_induced': float(road.max()), 'total': float(total.max())},
        'samples': int(total.size),
        'path': result.path,
        'wall_time_s': result.wall_time_s,
        'hexapod': {key: {k: entry[k] for k in ('peak', 'limit', 'unit', 'share_of_limit')
                          if k in entry}
                    for key, entry in (summary['hexapod']['requirements'] or {}).items()},
        'hexapod_saturation_steps': dict(summary['hexapod']['saturation_steps']),
        'weber': _weber(summary.get('tyre')),
        'wheel_lift_off_share': summary['wheel_loads_n']['lift_off_share'],
        'speed_mps': {'max': summary['simulator']['speed_mps']['max'],
                      'mean': summary['simulator']['speed_mps']['mean']},
    }


def _weber(tyre: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """Weber ratios κ of the wheel-load variations (isolated tyre, per a_ref): max and 90 %."""
    if not tyre:
        return None
    levels = list(tyre['quantile_levels'])
    platform = np.asarray(tyre['platform_quantiles'], dtype=float)
    saturated = [bool(s) for s in np.asarray(tyre['saturated']).reshape(len(platform), -1)
                 .any(axis=1)]
    kappa_max = platform[:, levels.index(1.0)] if 1.0 in levels else platform[:, -1]
    kappa_90 = platform[:, levels.index(0.9)] if 0.9 in levels else None
    usable = [k for k, sat in zip(kappa_max, saturated, strict=True) if not sat]
    return {'a_ref_mps2': list(tyre['a_ref_mps2']), 'kappa_max': kappa_max.tolist(),
            'kappa_q90': None if kappa_90 is None else kappa_90.tolist(),
            'saturated': saturated,
            'kappa_max_unsaturated': max(usable) if usable else None}


MODELS = ('linear', 'engine')
"""``linear`` (default of ``wmds sweep``): the road-induced response of the configuration's linear
closed loop over the whole record (:mod:`wmds_bringup.road_response`), exact in √Φ, verified
against the engine on a window (:func:`verify_linear`); ``engine``: every Φ an engine run
(:func:`engine_evaluation`), nonlinear tyre, limits and brush-tyre platform included."""

_LINEAR: dict[str, Any] = {}
"""This process's last trajectory, road record and reference responses (keys in
:func:`_linear_reference`): tasks are ordered by (scaling, seed, configuration) so that a worker
reuses the trajectory across seeds and the road across configurations."""
LINEAR_REFERENCE_CM3 = 1e-3
"""Roughness of the one linear run per (configuration, scaling, seed); any Φ follows by √Φ."""


def _linear_reference(name: str, scaling: float, seed: int, duration_s: float) -> Any:
    from .engine import ideal_trajectory
    from .road_response import closed_loop, road_inputs, road_response
    from .system_config import load_system_config

    key = (name, float(scaling), int(seed), float(duration_s))
    if _LINEAR.get('response_key') == key:
        return _LINEAR['response']
    config = load_system_config(name, overrides=system_overrides(scaling, seed,
                                                                 LINEAR_REFERENCE_CM3))
    # what the trajectory and the road depend on (the configurations share them)
    trajectory_key = (repr(config['motion_cueing']), repr(config['scenario']), config.seed,
                      repr(config['plant'].rate_hz), float(duration_s))
    if _LINEAR.get('trajectory_key') != trajectory_key:
        _LINEAR.clear()
        _LINEAR['trajectory_key'] = trajectory_key
        _LINEAR['trajectory'] = ideal_trajectory(config, duration_s)
        _LINEAR['speeds'] = _speeds(_LINEAR['trajectory'])
    road_key = (trajectory_key, repr(config['road']), config['vehicle'].wheel_distance_m)
    if _LINEAR.get('road_key') != road_key:
        _LINEAR['road_key'] = road_key
        _LINEAR['road'] = road_inputs(config, duration_s, _LINEAR['trajectory'])
    response = road_response(config, duration_s, road=_LINEAR['road'], loop=closed_loop(config))
    _LINEAR['response_key'], _LINEAR['response'] = key, response
    return response


def linear_evaluation(name: str, scaling: float, seed: int, phi_cm3: float, duration_s: float,
                      shares: Iterable[float]) -> dict[str, Any]:
    """The road-induced TVV of the linear closed loop at Φ (JSON-ready, as
    :func:`engine_evaluation`; only the ``road_induced`` source)."""
    started = time.perf_counter()
    reference = _linear_reference(name, scaling, seed, duration_s)
    factor = reference.factor(phi_cm3)
    tvv = factor * reference.total_vibration_value_mps2
    threshold = float(_threshold(name))
    levels = sorted(set(STANDARD_SHARES) | {float(s) for s in shares})
    stable = reference.stable
    return {
        'phi_cm3': float(phi_cm3),
        'order_statistics_mps2': {'road_induced': {
            f'{p:.6g}': (order_statistic(tvv, p) if stable else math.inf) for p in levels}},
        'threshold_mps2': threshold,
        'exceedance_share': {'road_induced': float(np.mean(tvv > threshold))},
        'max_tvv_mps2': {'road_induced': float(np.max(tvv)) if stable else math.inf},
        'samples': int(tvv.size),
        'path': 'linear_road_response',
        'stable': stable,
        'spectral_radius': reference.spectral_radius,
        'wall_time_s': time.perf_counter() - started,
        'hexapod': {key: {'peak': factor * entry['peak'], 'limit': entry['limit'],
                          'unit': _HEXAPOD_UNITS[tuple(key.split('_'))],
                          'share_of_limit': factor * entry['share_of_limit']}
                    for key, entry in reference.hexapod.items()},
        'hexapod_saturation_steps': {},
        'weber': None,
        'wheel_load_std_n': [factor * value for value in reference.wheel_load_std_n],
        'wheel_lift_off_share': None,
        'speed_mps': _LINEAR['speeds'],
    }


_HEXAPOD_UNITS = {(dof, group): unit
                  for dof, base in (('heave', 'm'), ('roll', 'rad'), ('pitch', 'rad'))
                  for group, unit in (('pose', base), ('velocity', f'{base}/s'),
                                      ('acceleration', f'{base}/s^2'))}


def _speeds(trajectory: Any) -> dict[str, float]:
    """Platform speed over the course: how much of it excites the road at all."""
    speed = np.hypot(trajectory.velocity[:, 0], trajectory.velocity[:, 1])
    return {'max': float(speed.max()), 'mean': float(speed.mean()),
            'share_below_1mps': float(np.mean(speed < 1.0))}


def linear_weber(name: str, scaling: float, seed: int, phi_cm3: float,
                 duration_s: float) -> dict[str, Any] | None:
    """Weber ratios κ of the road-induced wheel-load variations at Φ (Fig. 4-12 style).

    The linear model's wheel loads (static + √Φ-scaled deviation), taken every 10 ms as the
    graph's ``wheels/states``, drive the isolated horizontal tyre model of ``wmds analyze``
    (``evaluate_wheel_loads``: nonlinear in the load, hence run at the final Φ only, and a
    per-sample simulation at ≈ 0.015× real time, hence over the :data:`WEBER_WINDOW_S` around
    the largest wheel-load deviation of the course — the maximum κ, which the report shows,
    lies there).
    """
    from wmds_eval.core.tyre_horizontal import evaluate_wheel_loads

    from .system_config import load_system_config

    if phi_cm3 <= 0.0:
        return None
    reference = _linear_reference(name, scaling, seed, duration_s)
    if not reference.stable:
        return None
    config = load_system_config(name)
    evaluation = config['evaluation']
    static = config['vehicle'].static_wheel_load_n
    every = round(reference.rate_hz / 100.0)
    factor = reference.factor(phi_cm3)
    deviation = reference.outputs[::every, 14:17]
    half = round(0.5 * WEBER_WINDOW_S * reference.rate_hz / every)
    peak = int(np.argmax(np.max(np.abs(deviation), axis=1)))
    start = min(max(peak - half, 0), max(deviation.shape[0] - 2 * half, 0))
    loads = static + factor * deviation[start:start + 2 * half]
    result = evaluate_wheel_loads(loads, reference.rate_hz / every, evaluation.tyre,
                                  evaluation.weber, tyre=config['plant'].vertical.tyre,
                                  static_loads_n=np.full(3, static))
    return _weber(result.to_dict())


def verify_linear(name: str, scaling: float, seed: int, phi_cm3: float,
                  duration_s: float) -> dict[str, Any]:
    """The linear model against the engine at Φ over the first ``duration_s`` of the course.

    Both give the road-induced running TVV (the engine: run(Φ) − run(0) with the full plant —
    nonlinear tyre and lift-off, hexapod and controller limits, brush-tyre platform — as
    :func:`engine_evaluation`); the ratio of their maxima says how far the linear search's Φ is
    from the nonlinear system's (Φ scales with the inverse square of the TVV ratio).
    """
    from .engine import run_offline
    from .road_response import road_response
    from .system_config import load_system_config

    started = time.perf_counter()
    config = load_system_config(name, overrides=system_overrides(scaling, seed, phi_cm3))
    flat_config = load_system_config(name, overrides=system_overrides(scaling, seed, 0.0))
    rough = run_offline(config, duration_s=duration_s)
    flat = run_offline(flat_config, duration_s=duration_s).record
    engine_tvv = road_induced_tvv(rough, (flat.subject_specific_force_mps2,
                                          flat.subject_angular_rate_radps),
                                  config['evaluation'])
    linear_tvv = road_response(config, duration_s).total_vibration_value_mps2
    engine_max, linear_max = float(engine_tvv.max()), float(linear_tvv.max())
    return {'name': name, 'scaling': float(scaling), 'seed': int(seed),
            'phi_cm3': float(phi_cm3), 'duration_s': float(duration_s),
            'engine_max_tvv_mps2': engine_max, 'linear_max_tvv_mps2': linear_max,
            'ratio_engine_to_linear': engine_max / linear_max if linear_max > 0 else math.nan,
            'engine_rms_tvv_mps2': float(np.sqrt(np.mean(engine_tvv**2))),
            'linear_rms_tvv_mps2': float(np.sqrt(np.mean(linear_tvv**2))),
            'engine_path': rough.path, 'engine_notes': list(rough.notes),
            'engine_saturation_steps': dict(rough.hexapod_saturation_steps),
            'wall_time_s': time.perf_counter() - started}


def verification_points(task_results: Sequence[TaskResult],
                        scaling: float = 0.7) -> list[tuple[str, float, int, float]]:
    """One (configuration, scaling, seed, Φ) per configuration to verify: the acceptable Φ at
    0 % exceedance of the first seed, at ``scaling`` where the sweep has it."""
    chosen: dict[str, tuple[str, float, int, float]] = {}
    for item in task_results:
        task = item.task
        result = item.results.get(0.0) or item.results[min(item.results)]
        if result.phi_cm3 <= 0.0 or result.status == 'unstable':
            continue
        current = chosen.get(task.name)
        better = current is None or (abs(task.scaling - scaling), task.seed) < (
            abs(current[1] - scaling), current[2])
        if better:
            chosen[task.name] = (task.name, task.scaling, task.seed, result.phi_cm3)
    return list(chosen.values())


def run_verification(points: Sequence[tuple[str, float, int, float]], duration_s: float, *,
                     jobs: int = 1) -> list[dict[str, Any]]:
    """:func:`verify_linear` for every point, ``jobs`` in parallel, in the order given."""
    if jobs == 1 or len(points) <= 1:
        return [verify_linear(*point, duration_s) for point in points]
    with concurrent.futures.ProcessPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(verify_linear, *zip(*points), [duration_s] * len(points)))


def _threshold(name: str) -> float:
    from .system_config import load_system_config

    return float(load_system_config(name)['evaluation'].threshold_mps2)


class SweepCache:
    """Engine evaluations in a JSON-lines file: one ``{"key": ..., "entry": ...}`` per line.

    Appending one line per run (flushed and synced) makes the sweep resumable after any
    interruption and lets parallel workers add runs without a lock on a shared document; a
    truncated last line (a killed process) is ignored on loading.
    """

    def __init__(self, path: str | Path | None) -> None:
        self.path = None if path is None else Path(path)
        self.entries: dict[str, dict[str, Any]] = {}
        if self.path is not None and self.path.exists():
            self._load()

    def _load(self) -> None:
        assert self.path is not None
        lines = self.path.read_text(encoding='utf-8').splitlines()
        for number, line in enumerate(lines, 1):
            if not line.strip():
                continue
            try:
                item = json.loads(line)
                key, entry = item['key'], item['entry']
            except (json.JSONDecodeError, KeyError, TypeError):
                if number == len(lines):         # interrupted while writing: drop it
                    continue
                msg = (f'{self.path}:{number}: not a sweep cache line (expected JSON with '
                       f'"key" and "entry"); delete the file or pass another --cache')
                raise SweepError(msg) from None
            self.entries[key] = entry

    def get(self, key: str) -> dict[str, Any] | None:
        return self.entries.get(key)

    def put(self, key: str, entry: dict[str, Any]) -> None:
        self.entries[key] = entry
        if self.path is None:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        line = json.dumps({'key': key, 'entry': entry}, allow_nan=True) + '\n'
        with self.path.open('a', encoding='utf-8') as handle:
            handle.write(line)
            handle.flush()
            os.fsync(handle.fileno())


# ----------------------------------------------------------------------------------------------
# Tasks: one (configuration, scaling, seed), all shares
# ----------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class SweepTask:
    name: str
    config_hash: str
    scaling: float
    seed: int
    duration_s: float
    shares: tuple[float, ...]
    threshold_mps2: float
    tvv_source: str = 'road_induced'
    code: str = ''
    """fingerprint of the numerical code (:func:`code_fingerprint`), part of the cache key"""
    model: str = 'engine'
    """one of :data:`MODELS`"""


@dataclasses.dataclass(frozen=True)
class TaskResult:
    task: SweepTask
    results: dict[float, SearchResult]
    evaluations: dict[float, dict[str, Any]]
    """Φ → cache entry of every run the search used"""
    engine_runs: int
    """runs computed now (not from the cache)"""
    wall_time_s: float


Evaluator = Callable[[str, float, int, float, float, Iterable[float]], dict[str, Any]]


def run_task(task: SweepTask, cache_path: str | Path | None,
             settings: SearchSettings | None = None,
             evaluator: Evaluator | None = None) -> TaskResult:
    """Search one (configuration, scaling, seed) for all shares; runs go through the cache.

    ``evaluator`` defaults to the task's model (:data:`MODELS`). A linear closed loop that is
    unstable has no acceptable roughness: every share gets the status ``unstable``.
    """
    start = time.perf_counter()
    if evaluator is None:
        evaluator = linear_evaluation if task.model == 'linear' else engine_evaluation
    cache = SweepCache(cache_path)
    entries: dict[float, dict[str, Any]] = {}
    computed = [0]
    wanted = [f'{p:.6g}' for p in task.shares]

    def evaluate(phi: float) -> dict[float, float]:
        key = cache_key(task.config_hash, task.scaling, task.seed, phi, task.duration_s,
                        task.code, task.model)
        entry = cache.get(key)
        stats = None if entry is None else entry['order_statistics_mps2'].get(task.tvv_source)
        if stats is None or any(w not in stats for w in wanted):
            entry = evaluator(task.name, task.scaling, task.seed, phi, task.duration_s,
                              task.shares)
            computed[0] += 1
            cache.put(key, entry)
            stats = entry['order_statistics_mps2'][task.tvv_source]
        entries[phi] = entry
        return {p: float(stats[w]) for p, w in zip(task.shares, wanted, strict=True)}

    settings = settings or SearchSettings()
    if task.model == 'linear':
        evaluate(settings.reference_roughness_cm3)
    if any(entry.get('stable') is False for entry in entries.values()):
        evaluations = len(entries)
        results = {share: SearchResult(
            share=share, status='unstable', phi_cm3=0.0, phi_upper_cm3=None,
            order_statistic_mps2=math.inf, flat_road_order_statistic_mps2=None,
            evaluations=evaluations) for share in task.shares}
    else:
        results = search_acceptable_roughness(evaluate, task.shares,
                                              threshold_mps2=task.threshold_mps2,
                                              settings=settings)
        if task.model == 'linear':
            # κ on the strictest share's surface (the Table 9-1 column); the search itself
            # needs none
            strictest = results[min(results)]
            entry = entries.get(strictest.phi_cm3)
            if entry is not None and strictest.phi_cm3 > 0.0 and entry.get('weber') is None:
                entry['weber'] = linear_weber(task.name, task.scaling, task.seed,
                                              strictest.phi_cm3, task.duration_s)
    return TaskResult(task=task, results=results, evaluations=entries, engine_runs=computed[0],
                      wall_time_s=time.perf_counter() - start)


def select_configurations(pattern: str | None) -> list[str]:
    """The configurations of the sweep matching a comma-separated list of glob patterns."""
    if not pattern:
        return list(CONFIGURATIONS)
    patterns = [p.strip() for p in pattern.split(',') if p.strip()]
    chosen = [name for name in CONFIGURATIONS
              if any(fnmatch.fnmatchcase(name, p) for p in patterns)]
    if not chosen:
        msg = (f'--configs: no configuration matches {pattern!r}; the sweep covers '
               f'{", ".join(CONFIGURATIONS)}')
        raise SweepError(msg)
    return chosen


def make_tasks(names: Sequence[str], scalings: Sequence[float], seeds: int,
               shares: Sequence[float], duration_s: float | None,
               tvv_source: str = 'road_induced', model: str = 'engine') -> list[SweepTask]:
    """One task per (configuration, scaling, seed); ``duration_s`` None: the scenario length.

    Linear tasks come ordered by (scaling, seed, configuration): a worker then reuses the
    trajectory and the road record of the previous task (:func:`linear_evaluation`).
    """
    from .system_config import load_system_config

    if tvv_source not in TVV_SOURCES:
        msg = f'tvv_source: expected one of {", ".join(TVV_SOURCES)}, got {tvv_source!r}'
        raise SweepError(msg)
    if model not in MODELS:
        msg = f'model: expected one of {", ".join(MODELS)}, got {model!r}'
        raise SweepError(msg)
    if model == 'linear' and tvv_source != 'road_induced':
        msg = ('tvv_source: the linear model computes the road-induced response only; use '
               '--model engine for the total TVV')
        raise SweepError(msg)
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        msg = f'seeds: expected a number of road seeds >= 1, got {seeds!r}'
        raise SweepError(msg)
    for scaling in scalings:
        if not (math.isfinite(scaling) and 0.0 < scaling <= 1.0):
            msg = f'scalings: expected motion-cueing scaling factors in (0, 1], got {scaling!r}'
            raise SweepError(msg)
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0.0):
        msg = f'duration_s: expected a finite time > 0 s, got {duration_s!r}'
        raise SweepError(msg)
    tasks = []
    code = code_fingerprint()
    for name in names:
        config = load_system_config(name)
        duration = float(config['scenario'].duration_s) if duration_s is None else duration_s
        for scaling in scalings:
            for seed in range(seeds):
                tasks.append(SweepTask(
                    name=name, config_hash=config.hash, scaling=float(scaling), seed=seed,
                    duration_s=float(duration), shares=tuple(float(s) for s in shares),
                    threshold_mps2=float(config['evaluation'].threshold_mps2),
                    tvv_source=tvv_source, code=code, model=model))
    if model == 'linear':
        tasks.sort(key=lambda task: (task.scaling, task.seed, names.index(task.name)))
    return tasks


Progress = Callable[[int, int, TaskResult], None]


def run_sweep(tasks: Sequence[SweepTask], *, cache_path: str | Path | None, jobs: int = 1,
              settings: SearchSettings | None = None, progress: Progress | None = None,
              evaluator: Evaluator | None = None) -> list[TaskResult]:
    """Run the tasks, ``jobs`` in parallel (``ProcessPoolExecutor``), in task order."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        msg = f'jobs: expected a number of worker processes >= 1, got {jobs!r}'
        raise SweepError(msg)
    results: list[TaskResult | None] = [None] * len(tasks)
    done = 0
    if jobs == 1 or len(tasks) <= 1:
        for index, task in enumerate(tasks):
            results[index] = run_task(task, cache_path, settings, evaluator)
            done += 1
            if progress:
                progress(done, len(tasks), results[index])
        return [r for r in results if r is not None]
    with concurrent.futures.ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = {pool.submit(run_task, task, cache_path, settings, evaluator): index
                   for index, task in enumerate(tasks)}
        for future in concurrent.futures.as_completed(futures):
            index = futures[future]
            results[index] = future.result()
            done += 1
            if progress:
                progress(done, len(tasks), results[index])
    return [r for r in results if r is not None]


# ----------------------------------------------------------------------------------------------
# Aggregation and the report
# ----------------------------------------------------------------------------------------------


def _spread(values: Sequence[float]) -> dict[str, float | None]:
    """Geometric mean, min and max over seeds (geometric: Φ spans orders of magnitude)."""
    values = [float(v) for v in values]
    if not values:
        return {'geometric_mean': None, 'min': None, 'max': None}
    positive = all(v > 0.0 for v in values)
    mean = math.exp(sum(math.log(v) for v in values) / len(values)) if positive else 0.0
    return {'geometric_mean': mean, 'min': min(values), 'max': max(values)}


def aggregate(task_results: Sequence[TaskResult], *, settings: SearchSettings | None = None,
              wall_time_s: float | None = None,
              verification: Sequence[Mapping[str, Any]] = ()) -> dict[str, Any]:
    """Everything the sweep found, as one JSON-ready document (docs/sweep.md §3)."""
    settings = settings or SearchSettings()
    configurations: dict[str, Any] = {}
    for item in task_results:
        task = item.task
        config = configurations.setdefault(task.name, {
            'config_hash': task.config_hash, 'code': task.code, 'duration_s': task.duration_s,
            'threshold_mps2': task.threshold_mps2, 'tvv_source': task.tvv_source,
            'model': task.model, 'scalings': {}})
        scaling = config['scalings'].setdefault(f'{task.scaling:g}', {
            'seeds': [], 'exceedances': {}, 'requirements_over_phi': []})
        scaling['seeds'].append(task.seed)
        for phi, entry in sorted(item.evaluations.items()):
            scaling['requirements_over_phi'].append({
                'seed': task.seed, 'phi_cm3': phi, 'phi_mm3': phi * CM3_TO_MM3,
                'exceedance_share': entry['exceedance_share'],
                'max_tvv_mps2': entry['max_tvv_mps2'],
                'order_statistics_mps2': entry['order_statistics_mps2'],
                'hexapod_share_of_limit': {k: v['share_of_limit']
                                           for k, v in entry['hexapod'].items()},
                'hexapod_peak': {k: v['peak'] for k, v in entry['hexapod'].items()},
                'kappa_max_unsaturated': (entry['weber'] or {}).get('kappa_max_unsaturated'),
                'speed_mps': entry.get('speed_mps'),
                'path': entry['path']})
        for share, result in item.results.items():
            block = scaling['exceedances'].setdefault(f'{100 * share:g}', {'per_seed': []})
            # the flat road (Φ = 0, no acceptable roughness) is no acceptable surface
            entry = item.evaluations.get(result.phi_cm3) if result.phi_cm3 > 0.0 else None
            row = result.to_dict()
            row['seed'] = task.seed
            row['on_acceptable_surface'] = None if entry is None else {
                'hexapod': entry['hexapod'], 'weber': entry['weber'],
                'wheel_lift_off_share': entry['wheel_lift_off_share'],
                'hexapod_saturation_steps': entry['hexapod_saturation_steps']}
            block['per_seed'].append(row)
    for config in configurations.values():
        for scaling in config['scalings'].values():
            scaling['requirements_over_phi'].sort(key=lambda r: (r['phi_cm3'], r['seed']))
            for block in scaling['exceedances'].values():
                rows = block['per_seed']
                phi = _spread([r['phi_cm3'] * CM3_TO_MM3 for r in rows])
                block['phi_mm3'] = phi
                block['depth_gauge_mm'] = {
                    k: None if v is None else depth_gauge_from_roughness_mm(v / CM3_TO_MM3)
                    for k, v in phi.items()}
                block['statuses'] = sorted({r['status'] for r in rows})
                block['worst_on_acceptable_surface'] = _worst(rows)
    return {'format': 'wmds_sweep/1',
            'convention': 'roughness in the dissertation amplitude convention (docs/road.md '
                          '§1.2): the ISO 8608 one-sided PSD of the same surface is Phi/2',
            'settings': dataclasses.asdict(settings),
            'tasks': len(task_results),
            'engine_runs': sum(r.engine_runs for r in task_results),
            'evaluations': sum(len(r.evaluations) for r in task_results),
            'wall_time_s': wall_time_s,
            'verification': [dict(v) for v in verification],
            'configurations': configurations}


def _worst(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Largest κ and hexapod share of limit over the seeds' acceptable surfaces."""
    kappas, shares = [], {}
    for row in rows:
        surface = row.get('on_acceptable_surface')
        if not surface:
            continue
        weber = surface.get('weber') or {}
        if weber.get('kappa_max_unsaturated') is not None:
            kappas.append(weber['kappa_max_unsaturated'])
        for key, value in surface['hexapod'].items():
            shares[key] = max(shares.get(key, 0.0), value['share_of_limit'])
    return {'kappa_max_unsaturated': max(kappas) if kappas else None,
            'hexapod_share_of_limit': shares}


def controller_tables() -> dict[str, list[dict[str, Any]]]:
    """Our ϱ for Tables 7-1/8-1 (``wmds_control.core.synthesis.dissertation_tables``), ≈ 5 s."""
    from wmds_control.core.synthesis import SynthesisConfig, dissertation_tables
    from wmds_sim.core.resources import package_path
    from wmds_sim.core.schema import from_mapping, load_yaml

    path = package_path('wmds_control', 'config', 'hexapod_controller_synthesis.yaml')
    config = from_mapping(SynthesisConfig, load_yaml(path)['synthesis'], where='synthesis')
    return dissertation_tables(config)


def _ratio(ours: float | None, theirs: float | None) -> float | None:
    if ours is None or theirs is None or theirs == 0.0:
        return None
    return ours / theirs


def _fmt(value: float | None, spec: str = '{:.3g}') -> str:
    if value is None:
        return '—'
    if isinstance(value, float) and math.isnan(value):
        return 'nan'
    return spec.format(value)


def _far(ratio: float | None, factor: float = 2.0) -> bool:
    return ratio is not None and (ratio > factor or ratio < 1.0 / factor)


TABLE_9_1_EXPLAINED_BEYOND = 1.5
"""Table 9-1 cells whose Φ ratio is beyond this factor get their causes listed (issue 17)."""


def _causes(name: str, block: Mapping[str, Any], config: Mapping[str, Any],
            scenario_duration_s: float, ours_higher: bool) -> list[str]:
    """Candidate causes of a difference > factor 2, each derived from the sweep's numbers."""
    causes = []
    if 'unstable' in block['statuses']:
        causes.append('the closed loop is unstable (spectral radius of its one-step map > 1): '
                      'no roughness is acceptable')
    if 'flat_road_exceeds' in block['statuses']:
        causes.append('the TVV exceeds the threshold on the flat road (no roughness is '
                      'acceptable): motion- or controller-induced vibration; for CLC the '
                      'roll/pitch limit cycle of docs/engine.md §6')
    flats = [r['flat_road_order_statistic_mps2'] for r in block['per_seed']
             if r['flat_road_order_statistic_mps2'] is not None]
    threshold = config['threshold_mps2']
    if flats and max(flats) > 0.3 * threshold:
        causes.append(f'the flat-road TVV is {max(flats) / threshold:.0%} of the threshold: the '
                      'motion-induced part takes a large share of the budget')
    if config['duration_s'] < scenario_duration_s:
        speeds = [r['speed_mps']['mean'] for s in config['scalings'].values()
                  for r in s['requirements_over_phi'] if r.get('speed_mps')]
        speed = (f' (mean platform speed {min(speeds):.2f}–{max(speeds):.2f} m/s)'
                 if speeds else ' (the urban course starts slowly: ≈ 0 m/s for 2 s, '
                 '0.2–0.4 m/s at 4–8 s, docs/sweep.md §5)')
        causes.append(f"short run ({config['duration_s']:g} s of {scenario_duration_s:g} s): "
                      'the start of the course, slower and with fewer, milder manoeuvres than '
                      f'the 48 min course{speed}, so the road excites much less'
                      + (' (ours higher, as expected)' if ours_higher else ''))
    slow = [r['speed_mps']['share_below_1mps'] for s in config['scalings'].values()
            for r in s['requirements_over_phi']
            if (r.get('speed_mps') or {}).get('share_below_1mps') is not None]
    shares = {r['share'] for r in block['per_seed']}
    if slow and ours_higher and max(shares) > 0.0:
        causes.append(f'on the substitute course the platform (after motion cueing) moves '
                      f'slower than 1 m/s for {min(slow):.0%}–{max(slow):.0%} of the time, '
                      'where the road excites almost nothing: with an allowed exceedance of '
                      f'{100 * max(shares):g} % that slow time counts as not exceeding, so the '
                      'surfaces allowed are far rougher than where the platform moves more '
                      'evenly')
    worst = block['worst_on_acceptable_surface']['hexapod_share_of_limit']
    if worst and max(worst.values()) >= 1.0:
        key = max(worst, key=worst.get)
        causes.append(f'a hexapod limit is reached on the acceptable surface ({key} at '
                      f'{worst[key]:.0%} of the limit)')
    if name.startswith('suspension'):
        causes.append('head geometry: the dissertation searched the suspension cells with '
                      'prismatic joints (§8.8.1: vertical wheel travel, the body turning about '
                      'the road plane, 1.40 m below the head); the configured kinematic support '
                      'turns the body about its instant centre 0.43 m above the road, 0.97 m '
                      'below the head (docs/vehicle-model.md §2.7). Searched the dissertation\'s '
                      'way (plant.vertical.kinematic_support: false; 3 seeds) the passive cells '
                      'come to 1.24–1.26× and the CLC cells to 0.57–0.58×; there the head keeps '
                      'the body rotation times the difference of its levers to the rotation '
                      'centre and to the hexapod pivot (0.47 m), two derived heights: the pivot '
                      '0.1 m lower gives 0.78×')
    if 'pneumatic' in name:
        causes.append('pneumatic tyre: the SWIFT parameters are not in the text (digest §10.1); '
                      'our tyre-sprung pneumatic CLC attenuates 2× less than Table 7-1 '
                      '(docs/control.md §5)')
    if 'solid' in name and 'tyre_sprung' in name:
        causes.append('solid tyre: nonlinear law with identified, not printed, coefficients; '
                      'the validation uncertainty of §4.4.1 alone spans a factor 1.7 in ρ')
    causes.append('substitute urban scenario and CarMaker-free motion chain (digest §10.11): '
                  'different speed and acceleration distribution')
    return causes


def _table_cell(configurations: Mapping[str, Any], name: str) -> tuple[float | None, str]:
    """Geometric-mean Φ (mm³) and statuses at scaling 0.7, 0 % (the Table 9-1 cell)."""
    block = configurations.get(name, {}).get('scalings', {}).get('0.7', {}) \
        .get('exceedances', {}).get('0')
    if block is None:
        return None, 'not run'
    return block['phi_mm3']['geometric_mean'], ', '.join(block['statuses'])


FINDINGS = (
    # (finding, numerator, denominator, holds if ratio within [low, high])
    ('suspension over tyre-sprung, solid tyre, passive', 'suspension_solid_passive',
     'tyre_sprung_solid_passive', 100.0, math.inf),
    ('suspension over tyre-sprung, pneumatic tyre, passive', 'suspension_pneumatic_passive',
     'tyre_sprung_pneumatic_passive', 100.0, math.inf),
    ('CLC over passive, tyre-sprung, solid', 'tyre_sprung_solid_clc', 'tyre_sprung_solid_passive',
     3.0, math.inf),
    ('CLC over passive, tyre-sprung, pneumatic', 'tyre_sprung_pneumatic_clc',
     'tyre_sprung_pneumatic_passive', 3.0, math.inf),
    ('CLC over passive, suspension, solid', 'suspension_solid_clc', 'suspension_solid_passive',
     3.0, math.inf),
    ('CLC over passive, suspension, pneumatic', 'suspension_pneumatic_clc',
     'suspension_pneumatic_passive', 3.0, math.inf),
    ('pneumatic over solid, tyre-sprung, passive', 'tyre_sprung_pneumatic_passive',
     'tyre_sprung_solid_passive', 1.0 / 3.0, 3.0),
    ('pneumatic over solid, suspension, passive', 'suspension_pneumatic_passive',
     'suspension_solid_passive', 1.0 / 3.0, 3.0),
    ('pneumatic over solid, suspension, CLC', 'suspension_pneumatic_clc', 'suspension_solid_clc',
     1.0 / 3.0, 3.0),
)
"""The dissertation's qualitative findings as Φ ratios of Table 9-1 cells: the suspension gains
about three orders of magnitude (≥ 100×), CLC about one more (≥ 3×), pneumatic and solid tyres
differ little (within a factor 3)."""


def _findings(configurations: Mapping[str, Any]) -> list[str]:
    lines = ['## Qualitative findings (Table 9-1 cells: scaling 0.7, 0 % exceedance)', '',
             '| finding | Φ ratio ours | Φ ratio diss. | holds |', '|---|---|---|---|']
    for label, top, bottom, low, high in FINDINGS:
        ours_top, _ = _table_cell(configurations, top)
        ours_bottom, _ = _table_cell(configurations, bottom)
        ratio = _ratio(ours_top, ours_bottom) if ours_bottom else None
        theirs = DISSERTATION_TABLE_9_1[top][0] / DISSERTATION_TABLE_9_1[bottom][0]
        holds = '—' if ratio is None else ('yes' if low <= ratio <= high else '**no**')
        bound = f'≥ {low:g}' if math.isinf(high) else f'{low:.2g}–{high:g}'
        lines.append(f'| {label} ({bound}) | {_fmt(ratio, "{:.3g}")} | {theirs:.3g} | {holds} |')
    for name in ('tyre_sprung_solid_olc', 'tyre_sprung_pneumatic_olc'):
        _, status = _table_cell(configurations, name)
        holds = 'yes' if status == 'unstable' else ('—' if status == 'not run' else '**no**')
        lines.append(f'| OLC on the tyre-sprung system is unstable ({name}) | {status} | '
                     f'unstable | {holds} |')
    return lines + ['']


def _hexapod_requirements(configurations: Mapping[str, Any]) -> list[str]:
    """Hexapod requirements over Φ (Figs. 7-25, 8-36): the share of each limit on the acceptable
    surface and the roughness at which the first limit would be reached.

    The linear model's requirements grow with √Φ, so a share s at Φ reaches the limit at Φ/s².
    """
    lines = ['## Hexapod requirements over Φ (Figs. 7-25, 8-36; scaling 0.7, seed mean)', '',
             'Peak hexapod stroke, velocity and acceleration of the road-induced compensation as '
             'a share of the limits on the 0 % surface, and the roughness at which the first '
             'limit is reached (linear model: the requirements grow with √Φ).', '',
             '| configuration | Φ (0 %) [mm³] | largest share of a limit | first limit reached at '
             'Φ [mm³] | ρ_4m there [mm] |', '|---|---|---|---|---|']
    for name, config in configurations.items():
        if name.endswith('_passive'):
            continue
        block = config['scalings'].get('0.7', {}).get('exceedances', {}).get('0')
        if block is None:
            continue
        shares: dict[str, list[float]] = {}
        limits_at: list[tuple[float, str]] = []
        for row in block['per_seed']:
            surface = row.get('on_acceptable_surface')
            if not surface or row['phi_cm3'] <= 0.0:
                continue
            reached = []                       # (Φ at which this limit is reached, limit)
            for key, entry in surface['hexapod'].items():
                share = entry['share_of_limit']
                shares.setdefault(key, []).append(share)
                if share > 0.0:
                    reached.append((row['phi_cm3'] * CM3_TO_MM3 / share**2, key))
            if reached:
                limits_at.append(min(reached))
        if not shares:
            lines.append(f'| {name} | {", ".join(block["statuses"])} | — | — | — |')
            continue
        mean = {key: sum(v) / len(v) for key, v in shares.items()}
        top = max(mean, key=mean.get)
        phi_limit = math.exp(sum(math.log(v) for v, _ in limits_at) / len(limits_at)) \
            if limits_at else None
        first = min(limits_at)[1] if limits_at else '—'
        lines.append(f"| {name} | {_fmt(block['phi_mm3']['geometric_mean'])} | {top} "
                     f"{mean[top]:.1%} | {_fmt(phi_limit)} ({first}) | "
                     f"{_fmt(None if phi_limit is None else depth_gauge_from_roughness_mm(phi_limit / CM3_TO_MM3))} |")
    return lines + ['']


def _verification_table(verification: Sequence[Mapping[str, Any]]) -> list[str]:
    if not verification:
        return []
    lines = ['## Verification of the linear model with the engine', '',
             'Per configuration one acceptable surface (0 % exceedance), the first '
             f'{verification[0]["duration_s"]:g} s of the course run twice by the engine (Φ and '
             'the flat road, nonlinear tyre and lift-off, limits, brush-tyre platform) and once '
             'by the linear model. A TVV ratio r moves the acceptable Φ by 1/r².', '',
             '| configuration | scaling | Φ [mm³] | max TVV engine [m/s²] | linear | ratio | '
             'r.m.s. ratio | engine notes |', '|---|---|---|---|---|---|---|---|']
    for v in verification:
        rms = _ratio(v['engine_rms_tvv_mps2'], v['linear_rms_tvv_mps2'])
        notes = '; '.join(v['engine_notes'] + [f'{k}: {n} steps' for k, n in
                                               v['engine_saturation_steps'].items()]) or '—'
        lines.append(f"| {v['name']} | {v['scaling']:g} | {v['phi_cm3'] * CM3_TO_MM3:.3g} | "
                     f"{v['engine_max_tvv_mps2']:.4g} | {v['linear_max_tvv_mps2']:.4g} | "
                     f"{_fmt(v['ratio_engine_to_linear'], '{:.3f}')} | {_fmt(rms, '{:.3f}')} | "
                     f'{notes} |')
    return lines + ['']


def reproduction_report(sweep: Mapping[str, Any], *, tables: Mapping[str, Any] | None = None,
                        scenario_duration_s: float = 2880.0, command: str = 'wmds sweep',
                        ) -> str:
    """``docs/reproduction.md``: our numbers beside the dissertation's, with ratios."""
    configurations = sweep['configurations']
    durations = sorted({c['duration_s'] for c in configurations.values()})
    quick = any(d < scenario_duration_s for d in durations)
    lines = ['# Reproduction of the dissertation\'s headline numbers', '',
             f'Generated by `{command}` (wmds_bringup/sweep.py, docs/sweep.md); do not edit by '
             'hand.', '']
    if quick:
        lines += [f'> **Quick numbers**: runs of {", ".join(f"{d:g}" for d in durations)} s '
                  f'instead of the {scenario_duration_s:g} s urban course. They show the tool '
                  'and the order of magnitude, not the reproduction.', '']
    if sweep.get('wall_time_s'):
        lines += [f"Wall time of the sweep: {sweep['wall_time_s'] / 60:.1f} min "
                  f"({sweep['tasks']} tasks, {sweep['evaluations']} evaluations).", '']
    seeds = sorted({len(s['seeds']) for c in configurations.values()
                    for s in c['scalings'].values()})
    lines += [f'Road seeds per point: {", ".join(map(str, seeds))} (ours: geometric mean over '
              'seeds, [min–max]). Roughness Φ in the dissertation amplitude convention '
              '(docs/road.md §1.2): **the ISO 8608 one-sided PSD of the same surface is Φ/2** '
              '(factor 2). Depth gauge ρ_4m = 2.17 mm/√cm³ · √Φ (eq. 3.4). Ratio = ours / '
              'dissertation.', '']
    lines += ['Quantity: every table below uses the **road-induced vibration** — the TVV of what '
              'the floor adds, "for pure vertical excitations without horizontal forces" (Table '
              '9-1, §8.8.1/§8.8.3) — the same quantity `wmds run`, `wmds analyze` and `wmds '
              'simulate` report as "road-induced" (docs/evaluation.md §0). The motion-rendering '
              'disturbance (§8.8.4.2) and the superposition the driver feels are judged apart '
              '(docs/motion.md) and enter none of these numbers; the hexapod requirements are '
              'those of the road-induced compensation.', '']
    models = sorted({c.get('model', 'engine') for c in configurations.values()})
    if 'linear' in models:
        lines += ['Model: the **linear closed loop** of each configuration driven by the road '
                  'under its wheels over the whole run (`wmds_bringup/road_response.py`: the '
                  'vertical model linearised at the static load, the hexapod actuators, the '
                  "controller's feedback path and the graph's data flow, exact in √Φ), as the "
                  "dissertation's Φ iteration uses its linear models; the engine verifies one "
                  'acceptable surface per configuration with the nonlinear plant (below).', '']
    explanations: list[str] = []
    lines += _findings(configurations)
    lines += _verification_table(sweep.get('verification') or [])
    if 'linear' in models:
        lines += _hexapod_requirements(configurations)

    # Table 9-1
    lines += ['## Table 9-1: acceptable roughness, scaling 0.7, 0 % exceedance', '',
              '| configuration | Φ ours [mm³] | Φ diss. [mm³] | ratio | ρ ours [mm] | '
              'ρ diss. [mm] | ratio | status |', '|---|---|---|---|---|---|---|---|']
    for name, (phi_d, rho_d) in DISSERTATION_TABLE_9_1.items():
        block = configurations.get(name, {}).get('scalings', {}).get('0.7', {}) \
            .get('exceedances', {}).get('0')
        if block is None:
            lines.append(f'| {name} | not run | {phi_d:g} | — | — | {rho_d:g} | — | — |')
            continue
        phi, rho = block['phi_mm3'], block['depth_gauge_mm']
        r_phi, r_rho = _ratio(phi['geometric_mean'], phi_d), _ratio(rho['geometric_mean'], rho_d)
        lines.append(
            f"| {name} | {_fmt(phi['geometric_mean'])} [{_fmt(phi['min'])}–{_fmt(phi['max'])}] "
            f"| {phi_d:g} | {_fmt(r_phi, '{:.2f}')} | {_fmt(rho['geometric_mean'])} | {rho_d:g} "
            f"| {_fmt(r_rho, '{:.2f}')} | {', '.join(block['statuses'])} |")
        if _far(r_phi, TABLE_9_1_EXPLAINED_BEYOND):
            causes = _causes(name, block, configurations[name], scenario_duration_s,
                             bool(r_phi and r_phi > 1.0))
            explanations.append(f'- **Table 9-1, {name}** (Φ ratio {_fmt(r_phi, "{:.2f}")}): '
                                + '; '.join(causes) + '.')
    # Ranges (§9.2)
    lines += ['', '## Ranges over scaling {0.5, 0.7, 1} × exceedance {0, 10, 50 %} (digest §9.2)',
              '', '| configuration | ρ ours [mm] | ρ diss. [mm] | ratio low / high | Φ ours [mm³] '
              '| Φ diss. [mm³] | §', '|---|---|---|---|---|---|---|']
    for name, ((rho_lo, rho_hi), (phi_lo, phi_hi), section) in DISSERTATION_RANGES.items():
        config = configurations.get(name)
        points = [] if config is None else [
            block for scaling in config['scalings'].values()
            for block in scaling['exceedances'].values()]
        values = [b['phi_mm3']['geometric_mean'] for b in points
                  if b['phi_mm3']['geometric_mean']]   # 0: no roughness acceptable, left out
        if not values:
            state = 'not run' if not points else 'none acceptable'
            lines.append(f'| {name} | {state} | {rho_lo:g}–{rho_hi:g} | — | — | '
                         f'{phi_lo:g}–{phi_hi:g} | {section} |')
            if points:
                causes = _causes(name, points[0], config, scenario_duration_s, False)
                explanations.append(f'- **Range, {name}**: no acceptable roughness at any '
                                    'point; ' + '; '.join(causes) + '.')
            continue
        ours_lo, ours_hi = min(values), max(values)
        g_lo = depth_gauge_from_roughness_mm(ours_lo / CM3_TO_MM3)
        g_hi = depth_gauge_from_roughness_mm(ours_hi / CM3_TO_MM3)
        r_lo, r_hi = _ratio(g_lo, rho_lo), _ratio(g_hi, rho_hi)
        lines.append(f'| {name} | {_fmt(g_lo)}–{_fmt(g_hi)} | {rho_lo:g}–{rho_hi:g} | '
                     f'{_fmt(r_lo, "{:.2f}")} / {_fmt(r_hi, "{:.2f}")} | {_fmt(ours_lo)}–'
                     f'{_fmt(ours_hi)} | {phi_lo:g}–{phi_hi:g} | {section} |')
        if _far(r_lo) or _far(r_hi):
            worst = max(points, key=lambda b: abs(math.log(max(
                b['phi_mm3']['geometric_mean'] or 1e-30, 1e-30))))
            causes = _causes(name, worst, config, scenario_duration_s, bool(r_hi and r_hi > 1))
            explanations.append(f'- **Range, {name}** (ρ ratios {_fmt(r_lo, "{:.2f}")} / '
                                f'{_fmt(r_hi, "{:.2f}")}): ' + '; '.join(causes) + '.')
    # Per point: all scalings and exceedances (figures 4-11, 6-2, 7-23, 8-34)
    lines += ['', '## All points (figures 4-11, 6-2, 7-23, 8-34)', '',
              '| configuration | scaling | exceedance [%] | Φ [mm³] | ρ_4m [mm] | κ max | '
              'largest hexapod share of limit | status |', '|---|---|---|---|---|---|---|---|']
    for name, config in configurations.items():
        for scaling, entry in config['scalings'].items():
            for share, block in entry['exceedances'].items():
                worst = block['worst_on_acceptable_surface']
                shares = worst['hexapod_share_of_limit']
                top = max(shares, key=shares.get) if shares else None
                hexapod = f'{top} {shares[top]:.0%}' if top else '—'
                lines.append(
                    f"| {name} | {scaling} | {share} | {_fmt(block['phi_mm3']['geometric_mean'])}"
                    f" | {_fmt(block['depth_gauge_mm']['geometric_mean'])} | "
                    f"{_fmt(worst['kappa_max_unsaturated'], '{:.3g}')} | {hexapod} | "
                    f"{', '.join(block['statuses'])} |")
    # The flat-road part (what the total TVV holds besides the road)
    sources = ', '.join(sorted({c.get('tvv_source', '?') for c in configurations.values()}))
    lines += ['', '## Flat-road TVV: motion-induced vibration and IMU noise (Φ = 0)', '',
              f'The sweep searches on the TVV selected by `--tvv-source` (here: {sources}). '
              'The total TVV of the flat-road run shows how much of the 0.015 m/s² budget '
              'the motion (tilt coordination, horizontal dynamics, controller) and the IMU noise '
              'take before any road roughness (docs/sweep.md §2.2).', '',
              '| configuration | scaling | total TVV max [m/s²] | 90 % | 50 % | max / threshold |',
              '|---|---|---|---|---|---|']
    for name, config in configurations.items():
        for scaling, entry in config['scalings'].items():
            flats = [r for r in entry['requirements_over_phi']
                     if r['phi_cm3'] == 0.0 and 'total' in r.get('order_statistics_mps2', {})]
            if not flats:
                continue
            stats = flats[0]['order_statistics_mps2']['total']
            lines.append(f"| {name} | {scaling} | {stats['0']:.4f} | {stats['0.1']:.4f} | "
                         f"{stats['0.5']:.4f} | {stats['0'] / config['threshold_mps2']:.2f} |")
    # Tables 7-1 / 8-1
    if tables:
        for key, title in (('table_7_1', 'Table 7-1: ϱ, tyre-sprung (linear design)'),
                           ('table_8_1', 'Table 8-1: ϱ, suspension (linear design)')):
            lines += ['', f'## {title}', '', '| row | DoF | tyre | ours | diss. | ratio |',
                      '|---|---|---|---|---|---|']
            for row in tables.get(key, []):
                ours, theirs = row['ours'], row['dissertation']
                ratio = _ratio(ours, theirs)
                lines.append(f"| {row['row']} | {row['dof']} | {row['tyre']} | "
                             f"{_fmt(ours, '{:.0%}') if ours is not None else 'unstable'} | "
                             f"{_fmt(theirs, '{:.0%}') if theirs is not None else 'unstable'} |"
                             f" {_fmt(ratio, '{:.2f}')} |")
                if _far(ratio):
                    explanations.append(
                        f"- **{title.split(':')[0]}, {row['row']} {row['dof']} {row['tyre']}** "
                        f"(ratio {ratio:.2f}): "
                        + ('the SWIFT tyre parameters are not in the text (digest §10.1); our '
                           'linearised pneumatic body mode is lightly damped, and the 6 dB gain '
                           'margin limits the gain (docs/control.md §5)'
                           if row['tyre'] == 'pneumatic' else
                           'see docs/control.md §5') + '.')
    lines += ['', '## Differences beyond a factor of two (Table 9-1 cells: of 1.5)', '']
    lines += explanations or ['None.']
    lines += ['', 'The causes are derived from the sweep\'s own numbers (flat-road TVV, run '
              'length, hexapod limits on the acceptable surface) and from the documented model '
              'gaps (digest §10); docs/sweep.md §5 discusses them.', '']
    return '\n'.join(lines)
