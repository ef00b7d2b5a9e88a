"""The road-induced vibration of one run: the dissertation's floor criterion, for that run.

Table 9-1 and §8.8.1/§8.8.3 judge a floor by the vibration the *road* adds, "for pure vertical
excitations without horizontal forces"; the motion-rendering disturbances are judged apart
(§8.8.4.2, Table 3-1). A run's measured subject motion holds both, so the road-induced part is
computed here the way ``wmds sweep`` computes it — the configuration's linear closed loop
(:func:`wmds_bringup.road_response.road_response`, the same function) — driven by the road under
*this run's* wheels:

* the contact points the run reports in ``wheels/states`` (100 Hz, float64) are interpolated
  onto the plant grid with a cubic spline per coordinate (the platform's motion is smooth:
  jerk-limited demand, 1 kHz integration; the interpolation error is below a micrometre, far
  below the surface's shortest wavelengths), their velocities are the spline's derivative;
* the heights and slopes come from the run's own seeded surface (``road`` section and master
  seed of the run's resolved configuration, as :class:`wmds_sim.core.plant.Plant` builds it).

So ``wmds simulate`` (the engine's record), ``wmds analyze`` of the graph's bag and the sweep's
model give the same numbers for the same run: they feed the same contact points through the same
loop. A flat-floor twin run cannot be used instead: its trajectory and the tracking errors are
not the same (the wheels see other points of the floor).

The loop is linear in the road, so the response at this floor's Φ gives the acceptable Φ for
any allowed exceedance p exactly: Φ_acc(p) = Φ (thr / q_p)², q_p the order statistic of
:func:`wmds_bringup.sweep.order_statistic` (what the sweep brackets). This is the acceptable Φ
*for this run's trajectory and surface realisation*; ``wmds sweep`` gives it over the whole
course and five seeds.

Hardware bags: there is no surface model of the real floor, so the road-induced part cannot be
separated from the measurement (the summary says so); the superposition is what was measured.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline

from wmds_eval.core.analysis import RoadInducedSignals, Series
from wmds_sim.core.road import depth_gauge_from_roughness_mm, surface_from_config

from .engine import EngineError, component_seed
from .road_response import RoadResponse, closed_loop, road_response
from .sweep import order_statistic
from .system_config import SystemConfig

__all__ = ['FLOOR_SHARES', 'RoadInduced', 'floor_verdict', 'for_bag', 'road_induced',
           'road_induced_or_reason', 'road_under_wheels']

_NS = 1_000_000_000
FLOOR_SHARES = (0.0, 0.1, 0.5)
"""Allowed exceedance shares of the floor verdict (digest §0 step 5, Table 9-1: 0 %)."""


@dataclasses.dataclass(frozen=True)
class RoadInduced:
    """The road-induced response of a run and its floor verdict."""

    response: RoadResponse
    summary: dict[str, Any]
    signals: RoadInducedSignals


def road_under_wheels(config: SystemConfig, stamp_ns: np.ndarray,
                      contact_xy: np.ndarray) -> np.ndarray:
    """Road heights (3) and rates (3) under the wheels on the plant grid t_0 … t_N.

    Parameters
    ----------
    config
        The run's resolved system configuration (its ``road``, seed and plant rate).
    stamp_ns
        (M,) stamps of the reported contact points, ns, starting at 0 (the run's t_0).
    contact_xy
        (M, 3, 2) contact points x, y of wheels 1–3 in odom, m.
    """
    stamps = np.asarray(stamp_ns, dtype=np.int64)
    points = np.asarray(contact_xy, dtype=float)
    if stamps.ndim != 1 or stamps.size < 4 or points.shape != (stamps.size, 3, 2):
        msg = (f'contact points: expected at least 4 samples of shape (3, 2) with one stamp '
               f'each, got stamps {stamps.shape!r} and points {points.shape!r}')
        raise EngineError(msg)
    if stamps[0] != 0 or np.any(np.diff(stamps) <= 0):
        msg = 'contact points: stamps must start at 0 ns (the run start) and increase strictly'
        raise EngineError(msg)
    if not np.all(np.isfinite(points)):
        msg = 'contact points: every coordinate must be finite'
        raise EngineError(msg)
    step_ns = round(_NS / config['plant'].rate_hz)
    steps = int(stamps[-1] // step_ns)
    grid_s = np.arange(steps + 1) * (step_ns / _NS)
    spline = CubicSpline(stamps / _NS, points.reshape(stamps.size, 6), axis=0)
    position = spline(grid_s).reshape(-1, 3, 2)
    velocity = spline(grid_s, 1).reshape(-1, 3, 2)
    surface = surface_from_config(config['road'], component_seed(config.seed, 'plant'))
    sample = surface.sample(position[:, :, 0], position[:, :, 1])
    road = np.empty((steps + 1, 6))
    road[:, :3] = np.asarray(sample.height_m, dtype=float)
    road[:, 3:] = (np.asarray(sample.slope_x, dtype=float) * velocity[:, :, 0]
                   + np.asarray(sample.slope_y, dtype=float) * velocity[:, :, 1])
    road[0, 3:] = 0.0                              # the run starts at rest
    return road


def _contact_points(wheels: Series) -> tuple[np.ndarray, np.ndarray]:
    if 'contact_point_m' not in wheels.fields:
        msg = 'wheels/states: the contact points are needed for the road-induced part'
        raise EngineError(msg)
    points = np.asarray(wheels.fields['contact_point_m'], dtype=float)[:, :, :2]
    return wheels.stamp_ns.astype(np.int64), points


def floor_verdict(tvv: np.ndarray, *, roughness_cm3: float, threshold_mps2: float,
                  quantiles: tuple[float, ...], stable: bool = True) -> dict[str, Any]:
    """The floor verdict of a road-induced running TVV at roughness Φ: max, quantiles, share
    above the threshold, and per allowed exceedance p of :data:`FLOOR_SHARES` the order
    statistic q_p (what the sweep brackets), pass/fail and Φ_acc = Φ (thr/q_p)²."""
    summary: dict[str, Any] = {
        'roughness_cm3': roughness_cm3,
        'depth_gauge_mm': depth_gauge_from_roughness_mm(roughness_cm3),
        'stable': stable,
        'threshold_mps2': threshold_mps2,
        'max_tvv_mps2': float(np.max(tvv)) if stable else math.inf,
        'tvv_quantiles': {f'{q:g}': (float(np.quantile(tvv, q)) if stable else math.inf)
                          for q in quantiles},
        'exceedance_share': float(np.mean(tvv > threshold_mps2)) if stable else 1.0,
        'shares': {},
    }
    for share in FLOOR_SHARES:
        q = order_statistic(tvv, share) if stable else math.inf
        if not stable:
            acceptable = 0.0
        elif q > 0.0:
            acceptable = roughness_cm3 * (threshold_mps2 / q) ** 2
        else:
            acceptable = math.inf                  # a floor without relief: any Φ of it
        summary['shares'][f'{share:g}'] = {
            'order_statistic_mps2': q,
            'passed': bool(q <= threshold_mps2),
            'acceptable_roughness_cm3': acceptable,
            'acceptable_depth_gauge_mm': (depth_gauge_from_roughness_mm(acceptable)
                                          if math.isfinite(acceptable) else math.inf),
            'floor_to_acceptable': (roughness_cm3 / acceptable if acceptable > 0.0
                                    else math.inf),
        }
    return summary


def road_induced(config: SystemConfig, wheels: Series) -> RoadInduced:
    """The run's road-induced response and its floor verdict (module docstring)."""
    stamps, points = _contact_points(wheels)
    road = road_under_wheels(config, stamps, points)
    response = road_response(config, road=road, loop=closed_loop(config))
    tvv = response.total_vibration_value_mps2
    summary = {
        'method': ('linear closed loop of the configuration (the sweep\'s road_response) driven '
                   'by the road under this run\'s wheels: its reported contact points on its '
                   'seeded surface'),
        **floor_verdict(tvv, roughness_cm3=float(config['road'].roughness_coefficient_cm3),
                        threshold_mps2=float(config['evaluation'].threshold_mps2),
                        quantiles=config['evaluation'].quantiles, stable=response.stable),
        'spectral_radius': response.spectral_radius,
        'hexapod': response.hexapod,
    }
    outputs = response.outputs
    signals = RoadInducedSignals(
        step_ns=np.arange(outputs.shape[0], dtype=np.int64) * round(
            _NS / config['plant'].rate_hz),
        specific_force_mps2=outputs[:, 0:3], angular_rate_radps=outputs[:, 3:5],
        total_vibration_value_mps2=tvv, summary=summary)
    return RoadInduced(response=response, summary=summary, signals=signals)


def road_induced_or_reason(config: SystemConfig | None, series: Mapping[str, Series], *,
                           simulated: bool) -> tuple[RoadInducedSignals | None, str]:
    """The road-induced signals of a simulated run, or why they cannot be separated."""
    if not simulated:
        return None, ('not a lockstep run of the simulated plant (a hardware or realtime '
                      'recording): a real floor has no surface model, so the road-induced part '
                      'cannot be separated from the measurement, only their superposition is '
                      'known (a profiled floor, road.kind profile_csv or grid_csv, driven by a '
                      'simulated twin would give it)')
    if config is None:
        return None, ('no resolved system configuration in the input (pass --config): the '
                      'road under the wheels is unknown')
    wheels = series.get('wheels')
    if wheels is None or len(wheels) < 4 or 'contact_point_m' not in wheels.fields:
        return None, ('no wheel contact points (wheels/states) in the input: the road under '
                      'the wheels is unknown')
    return road_induced(config, wheels).signals, ''


def for_bag(series: Mapping[str, Series], manifest: Mapping[str, str],
            config_file: Any = None) -> tuple[RoadInducedSignals | None, str]:
    """:func:`road_induced_or_reason` for a recorded bag.

    The run's resolved configuration is ``config_file`` if given, else the bag's run manifest
    (``config_yaml``). A lockstep bag comes from the simulated plant (only it owns simulated
    time); a realtime bag may come from hardware, whose floor has no surface model.
    """
    import yaml

    from wmds_sim.core.schema import ConfigError

    from .system_config import load_system_config, resolve_system_config

    simulated = manifest.get('time_mode') == 'lockstep'
    if not simulated:
        return road_induced_or_reason(None, series, simulated=False)
    try:
        config = None
        if config_file is not None:
            config = load_system_config(config_file)
        elif manifest.get('config_yaml'):
            config = resolve_system_config(yaml.safe_load(manifest['config_yaml']))
        return road_induced_or_reason(config, series, simulated=simulated)
    except (ConfigError, EngineError, yaml.YAMLError) as err:
        # The rest of the analysis stands without it; the summary says why it is missing.
        return None, f'the road-induced part could not be computed: {err}'
