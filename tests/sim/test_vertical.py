"""Time-stepping vertical models: equilibrium, free decay, bar test, lift-off, linear agreement."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from wmds_sim.core.linear import (
    body_rotation_centre_height_m,
    disturbance_tf,
    excitation_pattern,
    manipulation_reaction_tf,
    modes,
)
from wmds_sim.core.params import GRAVITY_MPS2, VehicleParams, load_vehicle_parameters
from wmds_sim.core.suspension import optimal_support_angle_emc_rad
from wmds_sim.core.vertical import (
    VerticalInputs,
    VerticalModelConfig,
    VerticalModelError,
    VerticalOutputs,
    build_vertical_model,
    zero_inputs,
)

DT = 1e-3
ALL_CONFIGS = [VerticalModelConfig(model=model, tyre=tyre, linear=linear, hexapod=hexapod)
               for model in ('tyre_sprung', 'suspension') for tyre in ('solid', 'pneumatic')
               for linear in (False, True) for hexapod in ('split', 'rigid')]


def _id(config: VerticalModelConfig) -> str:
    return (f'{config.model}-{config.tyre}-{"lin" if config.linear else "nl"}-'
            f'{config.hexapod}')


@pytest.fixture(scope='module')
def vehicle() -> VehicleParams:
    return load_vehicle_parameters('morpheus')


@pytest.fixture(scope='module')
def prototype(vehicle) -> VehicleParams:
    """The §4.1 measurement prototype: 1052 kg, 3440 N per wheel."""
    scale = 1052.0 / vehicle.mass_total_kg
    return dataclasses.replace(vehicle, mass_hbp_kg=vehicle.mass_hbp_kg * scale,
                               mass_htp_kg=vehicle.mass_htp_kg * scale)


def record(n: int, **fields: np.ndarray) -> VerticalInputs:
    """Whole-record inputs: zeros except the given fields."""
    widths = dict(zip(VerticalInputs._fields, (3, 3, 3, 3, 3, 3, 3, 2), strict=True))
    return VerticalInputs(*(fields.get(name, np.zeros((n, width)))
                            for name, width in widths.items()))


def bar_profile(n: int, speed_mps: float, height_m: float, length_m: float = 0.05,
                start_s: float = 0.1, wheel: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Road height and rate under each wheel for a raised-cosine bar crossed by one wheel."""
    t = np.arange(n) * DT
    x = speed_mps * (t - start_s)
    inside = (x > 0.0) & (x < length_m)
    phase = 2.0 * np.pi * x / length_m
    height = np.zeros((n, 3))
    rate = np.zeros((n, 3))
    height[:, wheel] = np.where(inside, 0.5 * height_m * (1.0 - np.cos(phase)), 0.0)
    rate[:, wheel] = np.where(inside, 0.5 * height_m * np.sin(phase) * 2 * np.pi / length_m
                              * speed_mps, 0.0)
    return height, rate


def zero_crossing_frequency(signal: np.ndarray) -> float:
    """Mean frequency from linearly interpolated zero crossings (Hz)."""
    crossings = np.flatnonzero(np.sign(signal[:-1]) * np.sign(signal[1:]) < 0)
    times = (crossings + signal[crossings] / (signal[crossings] - signal[crossings + 1])) * DT
    return 1.0 / (2.0 * np.mean(np.diff(times)))


def peak_envelope_damping(signal: np.ndarray, frequency_hz: float) -> float:
    """Damping ratio from a log-linear fit to the positive peaks of a decaying oscillation."""
    peaks = [k for k in range(1, signal.size - 1)
             if signal[k] > signal[k - 1] and signal[k] >= signal[k + 1] and signal[k] > 0]
    times = np.array(peaks) * DT
    slope = np.polyfit(times, np.log(signal[peaks]), 1)[0]     # −ζ ω_n
    omega_d = 2.0 * np.pi * frequency_hz
    # ζ ω_n = −slope and ω_d = ω_n sqrt(1 − ζ²)
    sigma = -slope
    return sigma / math.hypot(sigma, omega_d)


# --- static equilibrium ------------------------------------------------------------------------
@pytest.mark.parametrize('config', ALL_CONFIGS, ids=_id)
def test_the_model_rests_in_static_equilibrium_on_a_flat_road_for_10_s(vehicle, config):
    model = build_vertical_model(vehicle, config)
    out = model.simulate(record(10_000), DT)
    # deviations are built as 0 at rest: anything above round-off (1e-12) would be a drift
    assert np.max(np.abs(out.body_pose)) < 1e-12
    assert np.allclose(out.subject_specific_force_mps2[-1], [0.0, 0.0, GRAVITY_MPS2],
                       rtol=0.0, atol=1e-10)
    assert np.allclose(out.hbp_specific_force_mps2[-1], [0.0, 0.0, GRAVITY_MPS2],
                       rtol=0.0, atol=1e-10)
    # the three tyres carry the whole weight equally
    assert np.allclose(out.wheel_load_n[-1], vehicle.mass_total_kg * GRAVITY_MPS2 / 3.0,
                       rtol=1e-12)
    assert np.allclose(out.suspension_stroke_m[-1], 0.0, atol=1e-12)
    assert np.all(out.tyre_deflection_m[-1] > 0.0)


@pytest.mark.parametrize('config', ALL_CONFIGS, ids=_id)
def test_reset_on_road_heights_starts_in_the_static_equilibrium_on_that_road(vehicle, config):
    heights = np.array([0.004, -0.003, 0.0015])   # front, rear-left, rear-right (m)
    model = build_vertical_model(vehicle, config)
    model.reset(road_height_m=heights)
    start = model.outputs()
    # Three contact points span a plane; the equilibrium is the model lying on it (digest
    # wheel layout: front (l/sqrt3, 0), rear-left (-l/(2 sqrt3), l/2), rear-right (..., -l/2)).
    # Heave at the CG (the triangle's centroid) is the mean height; roll (left side up) is the
    # left-right height difference over l; pitch (nose down) is minus the front-rear difference
    # over the triangle's height l·sqrt(3)/2.
    edge = vehicle.wheel_distance_m
    plane = [heights.mean(), (heights[1] - heights[2]) / edge,
             -(heights[0] - 0.5 * (heights[1] + heights[2])) / (edge * math.sqrt(3.0) / 2.0)]
    # linear solve of a well-conditioned stiffness matrix: round-off well below 1e-12 m / rad
    np.testing.assert_allclose(start.body_pose, plane, rtol=0.0, atol=1e-12)
    # A rigid displacement: every element keeps its static load and deflection (1e-9 relative
    # of ~3.9 kN and ~7-20 mm: round-off of the affine output map).
    np.testing.assert_allclose(start.wheel_load_n, vehicle.static_wheel_load_n, rtol=1e-9)
    np.testing.assert_allclose(start.suspension_stroke_m, 0.0, atol=1e-12)
    np.testing.assert_allclose(start.tyre_deflection_m, start.tyre_deflection_m[0], rtol=1e-9)
    np.testing.assert_allclose(start.subject_specific_force_mps2, [0.0, 0.0, GRAVITY_MPS2],
                               rtol=0.0, atol=1e-12)
    # ... and it stays there for 2 s on that road: nothing moves beyond round-off (the flat-road
    # equilibrium test above allows 1e-12; the stiff belt and hop modes add 1e-13 m/s^2).
    out = model.simulate(record(2000, road_height_m=np.tile(heights, (2000, 1))), DT)
    np.testing.assert_allclose(out.body_pose, np.tile(start.body_pose, (2000, 1)), rtol=0.0,
                               atol=1e-12)
    np.testing.assert_allclose(out.subject_specific_force_mps2[:, 2], GRAVITY_MPS2, rtol=0.0,
                               atol=1e-12)
    np.testing.assert_allclose(out.subject_angular_acceleration_radps2, 0.0, atol=1e-11)


def test_reset_without_road_heights_is_the_flat_road_equilibrium(vehicle):
    model = build_vertical_model(vehicle, VerticalModelConfig())
    model.reset(road_height_m=[0.01, 0.02, 0.03])
    model.reset()
    np.testing.assert_array_equal(model.state, 0.0)
    np.testing.assert_array_equal(model.outputs().body_pose, 0.0)


@pytest.mark.parametrize('heights', [[0.0, 0.0], [0.0, math.nan, 0.0], 'flat'])
def test_reset_rejects_road_heights_that_are_not_three_finite_numbers(vehicle, heights):
    model = build_vertical_model(vehicle, VerticalModelConfig())
    with pytest.raises(VerticalModelError, match='road_height_m must be 3 finite heights in m'):
        model.reset(road_height_m=heights)


def test_the_step_returns_one_value_per_output_and_the_yaw_components_are_zero(vehicle):
    out = build_vertical_model(vehicle, VerticalModelConfig()).step(zero_inputs(), DT)
    assert isinstance(out, VerticalOutputs)
    assert all(np.shape(field) == (3,) for field in out)
    assert out.subject_angular_rate_radps[2] == 0.0
    assert out.hbp_angular_acceleration_radps2[2] == 0.0


# --- free decay and bar test -------------------------------------------------------------------
def test_a_6_mm_bar_under_the_front_wheel_makes_the_prototype_ring_at_8_hz(prototype):
    model = build_vertical_model(prototype, VerticalModelConfig(hexapod='rigid'))
    n = 3000
    height, rate = bar_profile(n, speed_mps=1.0, height_m=0.006)
    out = model.simulate(record(n, road_height_m=height, road_rate_mps=rate), DT)
    heave_acc = out.hbp_specific_force_mps2[:, 2] - GRAVITY_MPS2
    ring = heave_acc[400:2400]        # from 0.25 s after the bar, 2 s of free ringing
    # §4.1.2.2 measures 8 Hz on the rolling prototype (spectral peak, ±0.1 Hz read-off);
    # the decay is still slightly amplitude-dependent (nonlinear tyre): allow ±0.15 Hz
    assert zero_crossing_frequency(ring) == pytest.approx(8.0, abs=0.15)
    # the CG heave is excited but pitch dominates the angular channel: both ring
    assert np.max(np.abs(out.hbp_angular_acceleration_radps2[:, 1])) > 0.0


@pytest.mark.parametrize('tyre', ['solid', 'pneumatic'])
def test_the_free_decay_follows_the_damping_of_the_linear_model(vehicle, tyre):
    config = VerticalModelConfig(tyre=tyre)
    model = build_vertical_model(vehicle, config)
    n = 6000
    # a 0.2 mm heave step (all wheels): small against the static deflection, so near-linear
    height = np.zeros((n, 3))
    height[100:] = 2e-4
    out = model.simulate(record(n, road_height_m=height), DT)
    heave_acc = out.hbp_specific_force_mps2[:, 2] - GRAVITY_MPS2
    linear_mode = next(m for m in modes(vehicle, config, vehicle.static_wheel_load_n)
                       if m.name == 'body heave')
    window = heave_acc[300:300 + int(12.0 / (linear_mode.frequency_hz * DT))]   # 12 periods
    frequency = zero_crossing_frequency(window)
    # exact discretisation: the frequency is right to the zero-crossing resolution (0.3 %)
    assert frequency == pytest.approx(linear_mode.frequency_hz * math.sqrt(
        1 - linear_mode.damping_ratio ** 2), rel=3e-3)
    # envelope fit over 12 periods of a sampled peak train: ζ within 5 %
    assert peak_envelope_damping(window, frequency) == pytest.approx(
        linear_mode.damping_ratio, rel=0.05)


# --- lift-off ----------------------------------------------------------------------------------
@pytest.mark.parametrize('model_name', ['tyre_sprung', 'suspension'])
@pytest.mark.parametrize('tyre', ['solid', 'pneumatic'])
def test_a_tyre_that_lifts_off_never_pulls_on_the_road(vehicle, model_name, tyre):
    config = VerticalModelConfig(model=model_name, tyre=tyre)
    model = build_vertical_model(vehicle, config)
    n = 5000 if model_name == 'tyre_sprung' else 12_000    # long enough to settle again
    # a bump that throws the front wheel off the road: 20 mm at 1 m/s for the stiff solid tyre
    # (40 mm at 2 m/s makes the whole solid-tyred platform hop for seconds), 40 mm at 2 m/s
    # for the soft pneumatic tyre
    if tyre == 'solid':
        height, rate = bar_profile(n, speed_mps=1.0, height_m=0.02, length_m=0.05)
    else:
        height, rate = bar_profile(n, speed_mps=2.0, height_m=0.04, length_m=0.1)
    out = model.simulate(record(n, road_height_m=height, road_rate_mps=rate), DT)
    loads = out.wheel_load_n
    assert np.min(loads) == 0.0                # the wheel did lift off ...
    assert np.all(loads >= 0.0)                # ... and never pulled the road
    gap = out.tyre_deflection_m[:, 0] <= 0.0
    assert np.any(gap)                          # the tyre left the road (negative = gap) ...
    assert np.all(loads[gap, 0] == 0.0)         # ... and carried nothing while airborne
    # back on the road the tyres carry the weight again: the mean of the last 2 s (7+ periods of
    # the slowest lightly damped mode still ringing) equals m g within 2 %
    assert np.sum(loads[-2000:].mean(axis=0)) == pytest.approx(
        vehicle.mass_total_kg * GRAVITY_MPS2, rel=0.02)


# --- nonlinear vs linear, per-step vs whole-record ----------------------------------------------
def _random_road(n: int, rms_m: float, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    # band-limited (≈ 0.5–60 Hz) noise; the rate is the exact derivative of the same signal
    spectrum = rng.standard_normal((n // 2 + 1, 3)) + 1j * rng.standard_normal((n // 2 + 1, 3))
    freqs = np.fft.rfftfreq(n, DT)
    spectrum[(freqs < 0.5) | (freqs > 60.0)] = 0.0
    height = np.fft.irfft(spectrum, n, axis=0)
    rate = np.fft.irfft(spectrum * (2j * np.pi * freqs)[:, None], n, axis=0)
    scale = rms_m / np.std(height)
    return height * scale, rate * scale


@pytest.mark.parametrize('model_name', ['tyre_sprung', 'suspension'])
@pytest.mark.parametrize('tyre', ['solid', 'pneumatic'])
def test_the_nonlinear_model_matches_the_linear_one_at_small_amplitude(vehicle, model_name, tyre):
    n = 2000
    height, rate = _random_road(n, rms_m=2e-6)     # 2 µm rms, the scale of 0.04 mm³ surfaces
    inputs = record(n, road_height_m=height, road_rate_mps=rate)
    base = VerticalModelConfig(model=model_name, tyre=tyre)
    nonlinear = build_vertical_model(vehicle, base).simulate(inputs, DT)
    linear = build_vertical_model(vehicle, dataclasses.replace(base, linear=True)).simulate(
        inputs, DT)
    for name in ('subject_specific_force_mps2', 'wheel_load_n', 'body_pose'):
        a, b = getattr(nonlinear, name), getattr(linear, name)
        scale = np.max(np.abs(b - b.mean(axis=0)))
        # tangent-stiffness change at 2 µm is ~1e-3 relative: 1 % of the signal range
        assert np.max(np.abs(a - b)) < 0.01 * scale, name


@pytest.mark.parametrize('model_name', ['tyre_sprung', 'suspension'])
@pytest.mark.parametrize('tyre', ['solid', 'pneumatic'])
def test_the_whole_record_path_agrees_with_the_per_step_path(vehicle, model_name, tyre):
    config = VerticalModelConfig(model=model_name, tyre=tyre, linear=True)
    n = 1500
    height, rate = _random_road(n, rms_m=1e-4)
    rng = np.random.default_rng(3)
    hexapod = rng.standard_normal((n, 3)) * 1e-3
    forces = rng.standard_normal((n, 3)) * 100.0
    inputs = record(n, road_height_m=height, road_rate_mps=rate, hexapod_pose=hexapod,
                    hexapod_velocity=hexapod * 10, hexapod_acceleration=hexapod * 100,
                    tyre_force_x_n=forces, tyre_force_y_n=forces[:, ::-1],
                    platform_acceleration_mps2=rng.standard_normal((n, 2)) * 0.5)
    whole = build_vertical_model(vehicle, config).simulate(inputs, DT)
    stepper = build_vertical_model(vehicle, config)
    steps = [stepper.step(VerticalInputs(*(field[k] for field in inputs)), DT) for k in range(n)]
    for index, name in enumerate(VerticalOutputs._fields):
        per_step = np.array([s[index] for s in steps])
        scale = max(np.max(np.abs(per_step)), 1e-30)
        # brief: agreement to 1e-9 (relative to the channel's range)
        assert np.max(np.abs(whole[index] - per_step)) <= 1e-9 * scale, name


# --- hexapod ----------------------------------------------------------------------------------
def test_hexapod_motion_reaches_the_htp_with_the_mrb_amplitude(vehicle):
    config = VerticalModelConfig(linear=True)
    n = 6000
    frequency = 12.0
    t = np.arange(n) * DT
    omega = 2 * np.pi * frequency
    amplitude = 1e-3
    pose = np.zeros((n, 3))
    velocity = np.zeros((n, 3))
    acceleration = np.zeros((n, 3))
    pose[:, 0] = amplitude * np.sin(omega * t)
    velocity[:, 0] = amplitude * omega * np.cos(omega * t)
    acceleration[:, 0] = -amplitude * omega ** 2 * np.sin(omega * t)
    out = build_vertical_model(vehicle, config).simulate(
        record(n, hexapod_pose=pose, hexapod_velocity=velocity, hexapod_acceleration=acceleration),
        DT)
    steady = out.subject_specific_force_mps2[3000:, 2] - GRAVITY_MPS2   # transient decayed
    basis = np.column_stack([np.sin(omega * t[3000:]), np.cos(omega * t[3000:])])
    measured = np.hypot(*np.linalg.lstsq(basis, steady, rcond=None)[0])
    mrb = manipulation_reaction_tf(vehicle, config, 'heave', vehicle.static_wheel_load_n)
    expected = abs(mrb.freq_response([frequency])[0])
    # zero-order hold of the inputs at 1 kHz changes the 12 Hz amplitude by < 0.5 %
    assert measured / amplitude == pytest.approx(expected, rel=0.01)
    # the base reacts on the HTP inertia: the HBP moves against the hexapod
    hbp = out.hbp_specific_force_mps2[3000:, 2] - GRAVITY_MPS2
    assert np.corrcoef(hbp, steady)[0, 1] < 0.0


def test_a_rigid_hexapod_ignores_the_hexapod_inputs(vehicle):
    n = 500
    motion = np.full((n, 3), 0.01)
    out = build_vertical_model(vehicle, VerticalModelConfig(hexapod='rigid')).simulate(
        record(n, hexapod_pose=motion, hexapod_velocity=motion, hexapod_acceleration=motion), DT)
    assert np.allclose(out.subject_specific_force_mps2[:, 2], GRAVITY_MPS2, atol=1e-12)
    assert np.allclose(out.body_pose, 0.0, atol=1e-15)


def _kinematic_rotation_centre_m(vehicle: VehicleParams, config: VerticalModelConfig,
                                 dof: str) -> float:
    """Rotation centre height from the wheel kinematics, independent of the model's formula.

    A unit roll or pitch of the body strokes wheel i by w_i = −(its body-point rise); with
    kinematic support the body then moves by −tan ε0 · w_i along the wheel's radial unit vector
    (the virtual-work kinematics of 8.39), and the tyres, equally stiff, take the mean. A centre
    at height h moves the road plane by +h per unit pitch (x) and −h per unit roll (y).
    """
    if not (config.model == 'suspension' and config.kinematic_support):
        return 0.0
    tan_eps = math.tan(vehicle.suspension.support_angle_rad)
    motion = np.zeros(2)
    for x, y in vehicle.wheel_positions_m():
        rise = -x if dof == 'pitch' else y
        motion += -tan_eps * (-rise) * np.array([x, y]) / math.hypot(x, y)
    mean = motion / 3.0
    return float(-mean[0]) if dof == 'pitch' else float(mean[1])


@pytest.mark.parametrize('config', [
    VerticalModelConfig(model='tyre_sprung', linear=True),
    VerticalModelConfig(model='tyre_sprung'),
    VerticalModelConfig(model='suspension', linear=True),
    VerticalModelConfig(model='suspension'),
    VerticalModelConfig(model='suspension', kinematic_support=False),
], ids=['tyre_sprung-lin', 'tyre_sprung-nl', 'suspension-lin', 'suspension-nl',
        'suspension-prismatic-nl'])
@pytest.mark.parametrize('dof', ['pitch', 'roll'])
def test_a_body_rotation_accelerates_the_head_by_its_lever_to_the_rotation_centre(
        vehicle, config, dof):
    # road pattern at 2 Hz: the body turns with G_DB (analytic), the head 1.40 m above the road
    # moves horizontally by (h_head − h_centre)·its angular acceleration, +x for pitch, −y for roll
    frequency, amplitude = 2.0, 1e-4
    n = 14000
    t = np.arange(n) * DT
    omega = 2 * np.pi * frequency
    pattern = excitation_pattern(dof)
    height = amplitude * np.sin(omega * t)[:, None] * pattern
    rate = amplitude * omega * np.cos(omega * t)[:, None] * pattern
    out = build_vertical_model(vehicle, config).simulate(
        record(n, road_height_m=height, road_rate_mps=rate), DT)
    steady = slice(10000, None)        # slowest mode 1.2 Hz, ζ ≈ 0.1: decayed to < 1e-3 by 10 s
    basis = np.column_stack([np.sin(omega * t[steady]), np.cos(omega * t[steady])])

    def phasor(signal: np.ndarray) -> complex:
        sine, cosine = np.linalg.lstsq(basis, signal[steady], rcond=None)[0]
        return complex(sine, cosine)

    axis = 1 if dof == 'pitch' else 0
    sign = 1.0 if dof == 'pitch' else -1.0
    lever = vehicle.subject_height_m - _kinematic_rotation_centre_m(vehicle, config, dof)
    body = disturbance_tf(vehicle, config, dof, vehicle.static_wheel_load_n)
    expected = sign * lever * abs(body.freq_response([frequency])[0]) * amplitude
    head = phasor(out.subject_specific_force_mps2[:, 1 - axis])
    turn = phasor(out.subject_angular_acceleration_radps2[:, axis])
    # ZOH of road height and rate at 1 kHz: < 1 % at 2 Hz; the nonlinear tyre at 0.1 mm: ~1e-3
    assert abs(head) == pytest.approx(abs(expected), rel=0.01)
    assert head == pytest.approx(sign * lever * turn, rel=1e-6)


def test_a_steady_hexapod_tilt_acceleration_moves_the_head_by_its_height_above_the_pivot(
        vehicle):
    # a constant hexapod pitch acceleration presses a constant moment on the base, which settles
    # at a static tilt: the head then feels only the hexapod's own rotation,
    # (h_head − h_pivot)·ϑ̈_Hex
    alpha = 0.02
    n = 12000
    t = np.arange(1, n + 1) * DT
    pose = np.zeros((n, 3))
    velocity = np.zeros((n, 3))
    acceleration = np.zeros((n, 3))
    pose[:, 2] = 0.5 * alpha * t ** 2
    velocity[:, 2] = alpha * t
    acceleration[:, 2] = alpha
    for config in (VerticalModelConfig(model='suspension'),
                   VerticalModelConfig(model='suspension', linear=True)):
        out = build_vertical_model(vehicle, config).simulate(
            record(n, hexapod_pose=pose, hexapod_velocity=velocity,
                   hexapod_acceleration=acceleration), DT)
        # the base's pitch mode (1.2 Hz, ζ ≈ 0.1) has decayed to < 1e-4 of its start by 12 s
        assert out.hbp_angular_acceleration_radps2[-1, 1] == pytest.approx(0.0, abs=1e-5 * alpha)
        assert out.subject_specific_force_mps2[-1, 0] == pytest.approx(
            (vehicle.subject_height_m - vehicle.hexapod_pivot_height_m) * alpha, rel=1e-4)


def test_the_hexapod_turns_the_head_about_its_pivot(vehicle):
    # the identity of the output map at every sample of a random road and hexapod motion:
    # ẍ = L_B ϑ̈_B + L_Hex ϑ̈_Hex, ÿ = −L_B φ̈_B − L_Hex φ̈_Hex (small angles, no platform
    # acceleration), L_Hex the head's height above the hexapod pivot
    config = VerticalModelConfig(model='suspension', linear=True)
    n = 800
    rng = np.random.default_rng(7)
    height, rate = _random_road(n, rms_m=1e-4)
    hexapod = rng.normal(0.0, 0.05, (n, 3))
    model = build_vertical_model(vehicle, config)
    out = model.simulate(record(n, road_height_m=height, road_rate_mps=rate,
                                hexapod_acceleration=hexapod), DT)
    body_lever = vehicle.subject_height_m - _kinematic_rotation_centre_m(vehicle, config, 'pitch')
    hexapod_lever = vehicle.subject_height_m - vehicle.hexapod_pivot_height_m
    body = out.hbp_angular_acceleration_radps2
    assert np.allclose(out.subject_specific_force_mps2[:, 0],
                       body_lever * body[:, 1] + hexapod_lever * hexapod[:, 2], atol=1e-12)
    assert np.allclose(out.subject_specific_force_mps2[:, 1],
                       -body_lever * body[:, 0] - hexapod_lever * hexapod[:, 1], atol=1e-12)
    # the HTP's own rotation is the sum, so the two levers do differ at the head
    assert np.allclose(out.subject_angular_acceleration_radps2[:, :2],
                       body[:, :2] + hexapod[:, 1:], atol=1e-12)


def test_the_kinematic_rotation_centre_is_the_body_cg_at_the_ideal_support_angle(vehicle):
    # ε_opt (8.52) makes the support cancel the inertial pitch moment: the body then pitches
    # about its own CG, as a 100 % anti-dive axle does
    ideal = dataclasses.replace(vehicle, suspension=dataclasses.replace(
        vehicle.suspension, support_angle_rad=optimal_support_angle_emc_rad(vehicle)))
    centre = body_rotation_centre_height_m(ideal, VerticalModelConfig(model='suspension'))
    assert centre == pytest.approx(vehicle.cg_height_body_m, rel=1e-12)


def test_the_road_response_follows_the_disturbance_tf_in_the_time_domain(vehicle):
    config = VerticalModelConfig(model='suspension', tyre='pneumatic', linear=True)
    n = 8000
    frequency = 5.0
    t = np.arange(n) * DT
    omega = 2 * np.pi * frequency
    pattern = excitation_pattern('roll')
    height = 1e-4 * np.sin(omega * t)[:, None] * pattern
    rate = 1e-4 * omega * np.cos(omega * t)[:, None] * pattern
    out = build_vertical_model(vehicle, config).simulate(
        record(n, road_height_m=height, road_rate_mps=rate), DT)
    steady = out.subject_angular_acceleration_radps2[4000:, 0]
    basis = np.column_stack([np.sin(omega * t[4000:]), np.cos(omega * t[4000:])])
    measured = np.hypot(*np.linalg.lstsq(basis, steady, rcond=None)[0]) / 1e-4
    expected = abs(disturbance_tf(vehicle, config, 'roll',
                                  vehicle.static_wheel_load_n).freq_response([frequency])[0])
    # ZOH of road height and rate at 1 kHz: < 1 % at 5 Hz
    assert measured == pytest.approx(expected, rel=0.01)


# --- input validation --------------------------------------------------------------------------
def test_a_non_positive_time_step_is_rejected(vehicle):
    model = build_vertical_model(vehicle, VerticalModelConfig())
    with pytest.raises(VerticalModelError, match=r'dt_s must be a finite number > 0 s, got 0\.0'):
        model.step(zero_inputs(), 0.0)


def test_inputs_of_the_wrong_size_are_rejected(vehicle):
    model = build_vertical_model(vehicle, VerticalModelConfig())
    short = zero_inputs()._replace(platform_acceleration_mps2=np.zeros(1))
    with pytest.raises(VerticalModelError, match=r'inputs must hold 23 values'):
        model.step(short, DT)


def test_records_with_mismatched_lengths_are_rejected(vehicle):
    model = build_vertical_model(vehicle, VerticalModelConfig(linear=True))
    inputs = record(10)._replace(road_rate_mps=np.zeros((9, 3)))
    with pytest.raises(VerticalModelError, match=r'road_rate_mps has 9 samples, expected 10'):
        model.simulate(inputs, DT)


def test_records_with_nan_are_rejected(vehicle):
    model = build_vertical_model(vehicle, VerticalModelConfig(linear=True))
    height = np.zeros((10, 3))
    height[4, 1] = np.nan
    with pytest.raises(VerticalModelError, match='inputs must be finite'):
        model.simulate(record(10, road_height_m=height), DT)


def test_a_wrong_parameter_object_is_rejected(vehicle):
    with pytest.raises(VerticalModelError, match='config must be a VerticalModelConfig, got dict'):
        build_vertical_model(vehicle, {'model': 'suspension'})
    with pytest.raises(VerticalModelError, match='vehicle must be a VehicleParams, got str'):
        build_vertical_model('morpheus', VerticalModelConfig())


def test_reset_returns_to_the_static_equilibrium(vehicle):
    model = build_vertical_model(vehicle, VerticalModelConfig(model='suspension'))
    bump = zero_inputs()._replace(road_height_m=np.array([0.01, 0.0, 0.0]))
    for _ in range(50):
        model.step(bump, DT)
    assert np.max(np.abs(model.state)) > 0.0
    model.reset()
    assert np.all(model.state == 0.0)
    assert len(model.state_names) == model.state.size


# --- integration accuracy ----------------------------------------------------------------------
@pytest.mark.parametrize('model_name', ['tyre_sprung', 'suspension'])
def test_the_integration_converges_at_second_order_through_lift_off(vehicle, model_name):
    n = 1500
    height, rate = bar_profile(n, speed_mps=1.0, height_m=0.006)   # 6 mm bar: brief lift-off
    inputs = record(n, road_height_m=height, road_rate_mps=rate)

    def run(substeps: int) -> np.ndarray:
        config = VerticalModelConfig(model=model_name, substeps=substeps)
        return build_vertical_model(vehicle, config).simulate(inputs, DT).wheel_load_n

    reference = run(16)
    assert np.min(reference) == 0.0        # the case includes loss of contact
    error_1 = np.max(np.abs(run(1) - reference)) / np.max(reference)
    error_2 = np.max(np.abs(run(2) - reference)) / np.max(reference)
    # exponential Heun on the residual forces: < 0.2 % of the peak load at 1 kHz, and halving
    # the step cuts the error by ≈ 4 (≥ 3 allowed for the non-smooth contact events)
    assert error_1 < 2e-3
    assert error_2 < error_1 / 3.0
