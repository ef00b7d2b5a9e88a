"""Benchmark of the offline engine and of the sweep's linear road-response model.

``bench_engine()`` measures, on the urban scenario over a stochastic class-A-like floor:

* ``per_configuration``: every one of the 12 sweep configurations through the linear closed
  loop's road response (:mod:`wmds_bringup.road_response`, what ``wmds sweep`` runs per
  configuration: trajectory, road record, closed-loop recursion and ISO 2631 evaluation) over the
  whole 48 min course as a
  real-time factor, with the share of the shared trajectory and road record;
* ``linear_vectorised`` / ``linear_per_step``: the full engine record (every topic of the graph)
  of a linear configuration (tyre-sprung solid tyre linearised at the static load, passive
  hexapod, ideal tracking) on both paths;
* ``nonlinear_per_step``: the recommended system (suspension, pneumatic tyre, CLC, brush-tyre
  platform) per step;
* ``solve_ivp``: the same road response of the linear vertical model integrated by
  ``scipy.integrate.solve_ivp`` (RK45, the road held over each plant step, ``max_step`` one plant
  step so that the solver sees every input step) against our exact discretisation: speed ratio
  and agreement.

Targets (issue #8): linear ≥ 1000×, nonlinear ≥ 100× real time.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from wmds_sim.core.linear import linear_state_space

from .engine import ideal_trajectory, run_offline
from .road_response import closed_loop, road_inputs, road_response
from .sweep import CONFIGURATIONS, LINEAR_REFERENCE_CM3, system_overrides
from .system_config import load_system_config

__all__ = ['LINEAR_OVERRIDES', 'bench_engine']

LINEAR_OVERRIDES: dict[str, Any] = {
    'plant': {'vertical': {'linear': True}, 'platform': {'ideal_tracking': True}},
}
"""Turns ``tyre_sprung_solid_passive`` into a configuration the vectorised path accepts."""

TARGETS = {'linear': 1000.0, 'nonlinear': 100.0}


def _measure(name: str, overrides: dict[str, Any], path: str, duration_s: float,
             repeats: int) -> dict[str, Any]:
    config = load_system_config(name, overrides=overrides)
    best = None
    for _ in range(repeats):
        start = time.perf_counter()
        result = run_offline(config, duration_s=duration_s, path=path)
        wall = time.perf_counter() - start
        if best is None or wall < best[0]:
            best = (wall, result)
    wall, result = best
    return {'config': name, 'requested_path': path, 'path': result.path,
            'fallback_reason': result.fallback_reason, 'simulated_s': result.duration_s,
            'wall_s': wall, 'real_time_factor': result.duration_s / wall}


def _per_configuration(duration_s: float) -> dict[str, Any]:
    """Road-response real-time factor of every sweep configuration (shared parts timed once)."""
    first = load_system_config(CONFIGURATIONS[0],
                               overrides=system_overrides(0.7, 0, LINEAR_REFERENCE_CM3))
    start = time.perf_counter()
    trajectory = ideal_trajectory(first, duration_s)
    trajectory_s = time.perf_counter() - start
    start = time.perf_counter()
    road = road_inputs(first, duration_s, trajectory)
    road_s = time.perf_counter() - start
    rows = {}
    for name in CONFIGURATIONS:
        config = load_system_config(name, overrides=system_overrides(0.7, 0,
                                                                     LINEAR_REFERENCE_CM3))
        start = time.perf_counter()
        response = road_response(config, duration_s, road=road, loop=closed_loop(config))
        wall = time.perf_counter() - start
        rows[name] = {'wall_s': wall, 'real_time_factor': duration_s / wall,
                      'stable': response.stable}
    walls = [row['wall_s'] for row in rows.values()]
    shared = trajectory_s + road_s
    return {'simulated_s': duration_s, 'trajectory_s': trajectory_s, 'road_record_s': road_s,
            'configurations': rows,
            'min_real_time_factor': duration_s / max(walls),
            # one configuration on its own pays the trajectory and the road as well
            'alone_real_time_factor': duration_s / (shared + float(np.mean(walls))),
            # the sweep shares them over 12 configurations
            'sweep_real_time_factor': 12 * duration_s / (shared + sum(walls))}


def _solve_ivp_comparison(duration_s: float) -> dict[str, Any]:
    """Our discretisation of the linear vertical model against ``solve_ivp`` on one record."""
    name = 'tyre_sprung_solid_passive'
    config = load_system_config(name, overrides=system_overrides(0.7, 0, 1e-1))
    road = road_inputs(config, duration_s)
    start = time.perf_counter()
    ours = road_response(config, duration_s, road=road).outputs[:, 2]
    ours_s = time.perf_counter() - start
    vehicle, vertical = config['vehicle'], config['plant'].vertical
    model = linear_state_space(vehicle, vertical, vehicle.static_wheel_load_n)
    rate = config['plant'].rate_hz
    deviation = road[1:] - np.concatenate([road[0, :3], np.zeros(3)])
    columns = [model.input_index(f'road_z_{i}') for i in (1, 2, 3)] + \
        [model.input_index(f'road_rate_{i}') for i in (1, 2, 3)]
    b_road = model.b[:, columns]
    row = model.output_index('subject_force_z')
    steps = deviation.shape[0]

    def derivative(t: float, x: np.ndarray) -> np.ndarray:
        # the plant holds the road at t_(k+1) over the step from t_k (zero-order hold)
        k = min(int(t * rate), steps - 1)
        return model.a @ x + b_road @ deviation[k]

    start = time.perf_counter()
    solution = solve_ivp(derivative, (0.0, steps / rate), np.zeros(model.a.shape[0]),
                         method='RK45', t_eval=np.arange(steps + 1) / rate, rtol=1e-8,
                         atol=1e-12, max_step=1.0 / rate)
    ivp_s = time.perf_counter() - start
    held = np.vstack([np.zeros(6), deviation])
    theirs = model.c[row] @ solution.y + model.d[row, columns] @ held.T
    scale = float(np.max(np.abs(ours)))
    return {'config': name, 'simulated_s': duration_s, 'ours_s': ours_s, 'solve_ivp_s': ivp_s,
            'speed_ratio': ivp_s / ours_s, 'solve_ivp_evaluations': int(solution.nfev),
            'max_abs_difference_mps2': float(np.max(np.abs(ours - theirs))),
            'relative_difference': float(np.max(np.abs(ours - theirs))) / scale}


def bench_engine(duration_s: float = 10.0, repeats: int = 1,
                 road_response_s: float = 2880.0) -> dict[str, Any]:
    """Real-time factors (simulated s per wall s, best of ``repeats``) of the engine paths and
    of the linear road response (module docstring); ``road_response_s`` is its record length."""
    return {
        'per_configuration': _per_configuration(road_response_s),
        'solve_ivp': _solve_ivp_comparison(duration_s),
        'linear_per_step': _measure('tyre_sprung_solid_passive', LINEAR_OVERRIDES, 'per_step',
                                    duration_s, repeats),
        'linear_vectorised': _measure('tyre_sprung_solid_passive', LINEAR_OVERRIDES,
                                      'vectorised', duration_s, repeats),
        'nonlinear_per_step': _measure('suspension_pneumatic_clc', {}, 'per_step', duration_s,
                                       repeats),
        'targets': dict(TARGETS),
    }
