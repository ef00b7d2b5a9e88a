"""Tests of wmds_eval.core.tyre_horizontal: the isolated horizontal tyre analysis (§4.4.2)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from wmds_eval.core import tyre_horizontal as th
from wmds_sim.core.params import GRAVITY_MPS2
from wmds_sim.core.schema import ConfigError, from_mapping

FS = 1000.0
G = GRAVITY_MPS2


def _loads(amplitude_n: float = 150.0, frequency_hz: float = 8.0, duration_s: float = 3.0,
           static_n: float = 3440.0) -> np.ndarray:
    t = np.arange(int(duration_s * FS)) / FS
    return static_n + amplitude_n * np.sin(2 * np.pi * frequency_hz * t)[:, None]


@pytest.mark.parametrize('tyre', [th.SOLID_SOFTY, th.PNEUMATIC_205_60_R15])
def test_magic_formula_has_zero_force_at_zero_slip_and_the_slip_stiffness_as_slope(
        tyre: th.TyreParameters) -> None:
    force, slope = th.magic_formula_fx(0.0, tyre.nominal_load_n, tyre)
    assert float(force) == 0.0
    # dF/dk at k = 0 is B C D = K = F_z0 p_Kx1 at the nominal load (MF 5.2).
    assert float(slope) == pytest.approx(tyre.nominal_load_n * tyre.p_kx1, rel=1e-12)


@pytest.mark.parametrize('tyre', [th.SOLID_SOFTY, th.PNEUMATIC_205_60_R15])
def test_force_peak_is_the_load_dependent_friction(tyre: th.TyreParameters) -> None:
    for load in (0.7 * tyre.nominal_load_n, tyre.nominal_load_n):
        k_peak = th.peak_slip(load, tyre)
        force, _ = th.magic_formula_fx(k_peak, load, tyre)
        dfz = (load - tyre.nominal_load_n) / tyre.nominal_load_n
        # D = (p_Dx1 + p_Dx2 df_z) F_z, found by a 60-step bisection: 1e-9 relative.
        assert float(force) == pytest.approx((tyre.p_dx1 + tyre.p_dx2 * dfz) * load, rel=1e-9)
    # The solid tyre reaches mu_max = 0.8 at its nominal (static) load (§2.6.1.1).
    assert th.SOLID_SOFTY.p_dx1 == 0.8


def test_a_lifted_wheel_transmits_no_force() -> None:
    force, slope = th.magic_formula_fx([0.1, 0.1], [0.0, -10.0], th.SOLID_SOFTY)
    np.testing.assert_array_equal(force, [0.0, 0.0])
    np.testing.assert_array_equal(slope, [0.0, 0.0])


def test_constant_wheel_load_gives_exactly_the_reference_acceleration() -> None:
    loads = np.full((2000, 3), 3440.0)
    result = th.evaluate_wheel_loads(loads, FS, th.TyreHorizontalConfig(a_ref_mps2=(1.0, 4.0,
                                                                                    7.0)),
                                     tyre='solid')
    # The start is the steady state of the constant moment: only integration rounding, far
    # below any perceptible deviation (kappa 1e-9 <-> 2e-10 m/s^2).
    assert np.max(result.wheel_quantiles) < 1e-9
    assert not result.saturated.any()


def test_demand_above_the_friction_peak_is_flagged() -> None:
    loads = np.full((500, 1), 3440.0)
    solid = th.evaluate_wheel_loads(loads, FS, tyre='solid')
    pneumatic = th.evaluate_wheel_loads(loads, FS, tyre='pneumatic')
    assert (solid.tyre, pneumatic.tyre) == ('solid', 'pneumatic')
    # mu_max = 0.8: 8 m/s^2 needs 0.816 g; the pneumatic tyre's mu is 1.05 at 3440 N.
    np.testing.assert_array_equal(solid.saturated[:, 0], solid.a_ref_mps2 > 0.8 * G)
    assert not pneumatic.saturated.any()


def test_acceptable_road_load_variation_stays_an_order_below_perception() -> None:
    # On the acceptable road the TVV just reaches 0.015 m/s^2; at 8 Hz (W_k = 1.036) that is a
    # vertical acceleration amplitude of 0.015 sqrt(2) / 1.036 m/s^2, i.e. a wheel-load
    # amplitude of m/3 times that = 7.2 N. §4.4.2: the resulting Weber ratios stay one order
    # of magnitude below the perception threshold.
    amplitude_n = 3440.0 / G * 0.015 * np.sqrt(2.0) / 1.036
    result = th.evaluate_wheel_loads(_loads(amplitude_n), FS, th.TyreHorizontalConfig(
        a_ref_mps2=(1.0, 2.0, 4.0, 7.0)), tyre='solid')
    top = result.platform_quantiles[:, -1]
    assert np.all(top > 1e-5)  # a real, non-zero deviation
    assert np.all(top < 0.1)


def test_deviation_grows_linearly_with_small_load_variations() -> None:
    config = th.TyreHorizontalConfig(a_ref_mps2=(3.0,))
    small = th.evaluate_wheel_loads(_loads(50.0), FS, config,
                                    tyre='solid').platform_quantiles[0, -1]
    double = th.evaluate_wheel_loads(_loads(100.0), FS, config,
                                     tyre='solid').platform_quantiles[0, -1]
    # Linear regime: doubling the load amplitude doubles the deviation; 10 % leaves room for
    # the Magic Formula curvature.
    assert double / small == pytest.approx(2.0, rel=0.1)


def test_slow_load_changes_are_followed_quasi_statically() -> None:
    config = th.TyreHorizontalConfig(a_ref_mps2=(3.0,))
    slow = th.evaluate_wheel_loads(_loads(150.0, frequency_hz=0.2, duration_s=6.0), FS, config,
                                   tyre='solid')
    fast = th.evaluate_wheel_loads(_loads(150.0, frequency_hz=8.0), FS, config, tyre='solid')
    # With a fixed moment the force returns to T / R_e whenever the wheel can follow: a
    # 0.2 Hz change is 40 times slower than 8 Hz and its deviation an order of magnitude lower.
    assert slow.platform_quantiles[0, -1] < 0.1 * fast.platform_quantiles[0, -1]


def test_higher_slip_stiffness_reduces_the_deviation() -> None:
    # §6.2.2: "the lower the slip stiffness, the more time is needed to adapt to the reduced
    # force and therefore the deviation between desired and acting force is increased".
    loads = _loads(150.0)
    stiff = dataclasses.replace(th.SOLID_SOFTY, p_kx1=3 * th.SOLID_SOFTY.p_kx1,
                                carcass_stiffness_n_per_m=3 * 1.0e6)
    mass = 3440.0 / G

    def worst_deviation(tyre: th.TyreParameters) -> float:
        forces, _ = th.simulate_constant_moment(loads, FS, [3.0], tyre, speed_mps=5.0)
        return float(np.max(np.abs(forces[:, 0, 0] / mass - 3.0)))

    assert worst_deviation(stiff) < worst_deviation(th.SOLID_SOFTY)


def test_integration_converges_with_the_step() -> None:
    loads = _loads(150.0, duration_s=1.0)
    one = th.evaluate_wheel_loads(loads, FS, th.TyreHorizontalConfig(a_ref_mps2=(4.0,)),
                                  tyre='solid')
    four = th.evaluate_wheel_loads(loads, FS, th.TyreHorizontalConfig(a_ref_mps2=(4.0,),
                                                                      max_step_s=0.25e-3),
                                   tyre='solid')
    # Linearly implicit Euler at 1 kHz against 4 kHz: first order, 8-Hz forcing and slip time
    # constants of several ms: 10 % on the worst deviation.
    assert one.platform_quantiles[0, -1] == pytest.approx(four.platform_quantiles[0, -1],
                                                          rel=0.1)


def test_loads_at_the_contract_rate_of_100_hz_are_integrated_finely() -> None:
    fine = _loads(30.0, frequency_hz=4.0)
    coarse = fine[::10]  # wheels/states runs at 100 Hz in the interface contract
    config = th.TyreHorizontalConfig(a_ref_mps2=(3.0,))
    reference = th.evaluate_wheel_loads(fine, FS, config, tyre='solid').platform_quantiles[0, -1]
    from_100_hz = th.evaluate_wheel_loads(coarse, 100.0, config,
                                          tyre='solid').platform_quantiles[0, -1]
    # Linear interpolation of a 4-Hz load sampled at 100 Hz: amplitude error
    # 1 - sinc^2(f/fs) ~ 0.5 %; 5 % covers the interpolation's phase effect on the slip.
    assert from_100_hz == pytest.approx(reference, rel=0.05)


def test_result_is_serialisable_and_per_wheel() -> None:
    loads = np.concatenate([_loads(100.0), _loads(0.0), _loads(50.0)], axis=1)
    result = th.evaluate_wheel_loads(loads, FS, th.TyreHorizontalConfig(a_ref_mps2=(2.0,)),
                                     tyre='pneumatic')
    assert result.wheel_quantiles.shape == (1, 3, 4)
    assert result.wheel_quantiles[0, 1, -1] < 1e-9 < result.wheel_quantiles[0, 0, -1]
    document = result.to_dict()
    assert document['a_ref_mps2'] == [2.0] and len(document['wheel_quantiles'][0]) == 3
    assert document['tyre'] == 'pneumatic'


def test_tyre_inputs_are_checked() -> None:
    with pytest.raises(th.TyreError, match=r'wheel_loads_n must be finite with shape '
                                           r'\(samples >= 2, wheels\)'):
        th.simulate_constant_moment([1.0], FS, [1.0], th.SOLID_SOFTY, speed_mps=5.0)
    with pytest.raises(th.TyreError, match=r'sample_rate_hz must be > 0 Hz, got 0.0'):
        th.simulate_constant_moment(_loads(), 0.0, [1.0], th.SOLID_SOFTY, speed_mps=5.0)
    with pytest.raises(th.TyreError, match=r'static_loads_n must be > 0 N, one per wheel'):
        th.simulate_constant_moment(_loads(), FS, [1.0], th.SOLID_SOFTY, speed_mps=5.0,
                                    static_loads_n=[0.0])
    with pytest.raises(ConfigError, match=r'tyre: a_ref_mps2: give at least one'):
        from_mapping(th.TyreHorizontalConfig, {'a_ref_mps2': []}, where='tyre')
    with pytest.raises(th.TyreError, match=r"tyre: expected one of solid, pneumatic, "
                                           r"got 'steel'"):
        th.evaluate_wheel_loads(_loads(), FS, tyre='steel')
    # The tyre is the plant's (plant.vertical.tyre), not an evaluation setting.
    with pytest.raises(ConfigError, match=r'tyre.tyre: unknown key'):
        from_mapping(th.TyreHorizontalConfig, {'tyre': 'solid'}, where='tyre')


def test_the_tyre_names_are_those_of_the_plant_and_a_parameter_set_passes_through() -> None:
    from wmds_sim.core.vertical_config import VerticalModelConfig

    choices = dataclasses.fields(VerticalModelConfig)
    tyre_field = next(field for field in choices if field.name == 'tyre')
    assert set(tyre_field.metadata['choices']) == set(th.TYRES)
    assert th.tyre_parameters('pneumatic') is th.PNEUMATIC_205_60_R15
    assert th.tyre_parameters(th.SOLID_SOFTY) is th.SOLID_SOFTY
