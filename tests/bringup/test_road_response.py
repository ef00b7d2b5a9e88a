"""The linear closed loop's road response (wmds_bringup/road_response.py) against the engine."""

from __future__ import annotations

import numpy as np
import pytest

from wmds_bringup.engine import EngineError, run_offline
from wmds_bringup.road_response import (
    OUTPUTS,
    closed_loop,
    road_inputs,
    road_response,
    simulate_closed_loop,
)
from wmds_bringup.sweep import LINEAR_REFERENCE_CM3, linear_evaluation, verify_linear
from wmds_bringup.system_config import load_system_config

# The urban course starts from rest: the platform covers its first centimetres after ~2.5 s, so
# 4 s give a road-induced response of 1e-4–1e-3 m/s^2.
DURATION_S = 4.0
LINEAR_IDEAL = {'plant': {'vertical': {'linear': True}, 'platform': {'ideal_tracking': True}}}


def config_at(name: str, phi_cm3: float, extra: dict | None = None):
    overrides = {**LINEAR_IDEAL, **(extra or {}),
                 'road': {'kind': 'stochastic_2d', 'roughness_cm3': phi_cm3,
                          'iso8608_class': None}}
    return load_system_config(name, overrides=overrides)


def engine_difference(name: str) -> dict[str, np.ndarray]:
    """Road-induced part of a per-step engine run: run(Φ) − run(0), same seeds."""
    rough = run_offline(config_at(name, 1e-3), duration_s=DURATION_S, path='per_step').record
    flat = run_offline(config_at(name, 0.0), duration_s=DURATION_S, path='per_step').record
    return {
        'force': rough.subject_true_specific_force_mps2 - flat.subject_true_specific_force_mps2,
        'rate': rough.subject_angular_rate_radps[:, :2] - flat.subject_angular_rate_radps[:, :2],
        'hexapod': rough.hexapod_pose[:, 2:5] - flat.hexapod_pose[:, 2:5],
        'loads': rough.wheel_load_n - flat.wheel_load_n}


@pytest.mark.slow
@pytest.mark.parametrize(('name', 'tolerance'), [
    # passive: the same matrices in another order of summation (round-off only)
    ('tyre_sprung_solid_passive', {'force': 1e-9, 'rate': 1e-9, 'loads': 1e-9}),
    # CLC: the engine's heave channel subtracts g·cos(roll)·cos(pitch) of the tilted hexapod
    # (tilt coordination: up to a few degrees), which the feedback model linearises at the
    # neutral pose — a fraction of a per cent of the heave response; the rest is round-off
    ('suspension_pneumatic_clc', {'force': 1e-2, 'rate': 1e-6, 'hexapod': 1e-2,
                                  'loads': 1e-2}),
])
def test_the_linear_closed_loop_reproduces_the_engines_road_induced_response(name, tolerance):
    engine = engine_difference(name)
    linear = road_response(config_at(name, 1e-3), DURATION_S).outputs
    columns = {'force': slice(0, 3), 'rate': slice(3, 5), 'hexapod': slice(5, 8),
               'loads': slice(14, 17)}
    assert linear.shape == (engine['force'].shape[0], len(OUTPUTS))
    for key, relative in tolerance.items():
        scale = np.max(np.abs(engine[key]))
        assert scale > 1e-9, key                 # the road does excite within the window
        error = np.max(np.abs(linear[:, columns[key]] - engine[key]))
        assert error <= relative * scale, (key, error, scale)


def test_the_tyre_sprung_olc_loop_is_unstable_and_its_clc_loop_stable():
    # digest §0 / diss. §7.6: OLC on the tyre-sprung system is unstable, CLC is not
    assert closed_loop(load_system_config('tyre_sprung_solid_olc')).spectral_radius() > 1.0
    assert closed_loop(load_system_config('tyre_sprung_solid_clc')).spectral_radius() < 1.0
    assert closed_loop(load_system_config('suspension_solid_olc')).spectral_radius() < 1.0


def test_an_unstable_loop_gives_an_infinite_tvv_and_no_acceptable_roughness():
    response = road_response(config_at('tyre_sprung_solid_olc', 1e-3), 1.0)
    assert not response.stable
    assert np.all(np.isinf(response.total_vibration_value_mps2))
    entry = linear_evaluation('tyre_sprung_solid_olc', 0.7, 0, 1e-3, 1.0, (0.0,))
    assert entry['stable'] is False and entry['order_statistics_mps2']['road_induced']['0'] \
        == float('inf')


def test_the_road_record_and_the_response_scale_with_the_square_root_of_the_roughness():
    low = road_inputs(config_at('suspension_solid_passive', 1e-3), 3.0)
    high = road_inputs(config_at('suspension_solid_passive', 4e-3), 3.0)
    # the surface's amplitudes are sqrt(Phi·dOmega) times seeded phases: exactly linear
    assert np.array_equal(high, 2.0 * low)
    reference = linear_evaluation('suspension_solid_passive', 0.7, 0, LINEAR_REFERENCE_CM3,
                                  5.0, (0.0, 0.5))
    quadruple = linear_evaluation('suspension_solid_passive', 0.7, 0, 4 * LINEAR_REFERENCE_CM3,
                                  5.0, (0.0, 0.5))
    for share in ('0', '0.5'):
        assert quadruple['order_statistics_mps2']['road_induced'][share] == pytest.approx(
            2.0 * reference['order_statistics_mps2']['road_induced'][share], rel=1e-12)


def test_a_record_of_the_wrong_shape_or_with_nan_is_rejected():
    loop = closed_loop(load_system_config('tyre_sprung_solid_passive'))
    with pytest.raises(EngineError, match=r'road: expected shape \(N\+1, 6\)'):
        simulate_closed_loop(loop, np.zeros((10, 3)))
    bad = np.zeros((10, 6))
    bad[4, 2] = np.nan
    with pytest.raises(EngineError, match='road: heights and rates must be finite'):
        simulate_closed_loop(loop, bad)


@pytest.mark.slow
def test_the_engine_verification_reports_both_tvvs_and_their_ratio():
    result = verify_linear('tyre_sprung_solid_passive', 0.7, 0, 1e-4, DURATION_S)
    assert result['linear_max_tvv_mps2'] > 0.0 and result['engine_max_tvv_mps2'] > 0.0
    # the nonlinear solid tyre and the brush-tyre platform move the TVV by a few per cent at
    # this tiny roughness (0.1 mm^3); a factor outside 0.8–1.25 would mean a modelling error
    assert 0.8 < result['ratio_engine_to_linear'] < 1.25


def test_the_states_the_road_cannot_reach_are_dropped_without_changing_the_response():
    loop = closed_loop(load_system_config('tyre_sprung_solid_passive'))
    reduced = loop.reachable()
    # passive: no feedback path, so only the vertical model and the held road remain
    assert all(name.startswith(('vertical_', 'road_')) for name in reduced.state_names)
    assert len(reduced.state_names) < len(loop.state_names)
    road = 1e-3 * np.random.default_rng(4).standard_normal((400, 6))
    full = loop
    x_full, x_reduced = np.zeros(len(full.state_names)), np.zeros(len(reduced.state_names))
    for k in range(road.shape[0] - 1):
        x_full = full.transitions[k % full.period] @ x_full + full.road_input @ road[k + 1]
        x_reduced = (reduced.transitions[k % reduced.period] @ x_reduced
                     + reduced.road_input @ road[k + 1])
    # the same sums without the zero terms
    assert np.allclose(full.output @ x_full, reduced.output @ x_reduced, rtol=1e-12,
                       atol=1e-15)
