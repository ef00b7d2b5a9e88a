"""Tests of the discrete hexapod controller: discretisation, closed loop, safety, anti-windup."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.signal

from wmds_control.core.hexapod_controller import (
    MODE_CLC,
    MODE_OFF,
    MODE_SAFE,
    ControllerInputs,
    HexapodController,
    HexapodControllerConfig,
    HexapodControllerError,
    HexapodLimits,
    SafetySupervisor,
    load_controller_parameters,
)
from wmds_control.core.lti import DiscreteStateSpace, TransferFunction, c2d_state_space
from wmds_control.core.synthesis import (
    SynthesisConfig,
    actuator_tf,
    design_dof,
    parameters_from_result,
    plant_model,
)
from support.controller_loops import DT, RATE, road, weighted_rms
from wmds_sim.core.params import GRAVITY_MPS2
from wmds_sim.core.schema import ConfigError, from_mapping

G = GRAVITY_MPS2
LIMITS = HexapodLimits(
    stroke=(0.10, math.radians(15.0), math.radians(17.7)),      # digest §1.4 [D] tilt range
    velocity=(0.15, math.radians(30.0), math.radians(30.0)),    # 150 mm/s (§8.8.3)
    acceleration=(5.0, math.radians(170.0), math.radians(170.0)))  # 170 °/s² (§8.8.3)


@pytest.fixture(scope='module')
def suspension_designs(synthesis, solid_designs):
    # Only heave runs in the tests that use this; roll/pitch keep the solid designs (off).
    return {**solid_designs, 'heave': design_dof(replace(synthesis, system='suspension'),
                                                 'heave')}


def _parameters(designs):
    return {dof: parameters_from_result(result) for dof, result in designs.items()}


def _config(**overrides) -> HexapodControllerConfig:
    return replace(HexapodControllerConfig(), **overrides)


def _inputs(stamp: float, *, accel_z: float = 0.0, tilt=(0.0, 0.0, 0.0, 0.0), pose=(0.0,) * 6,
            velocity=(0.0,) * 6, rate=(0.0, 0.0, 0.0), heights=None, valid=True):
    return ControllerInputs(stamp, valid, (0.0, 0.0, G + accel_z), rate, (0.0, 0.0, G),
                            (0.0, 0.0, 0.0), tilt, pose, velocity, heights)


class HeaveLoop:
    """Linear heave plant around the controller: exact dead time, actuator (7.9), DB and MRB."""

    def __init__(self, config: SynthesisConfig, system: str = 'tyre_sprung'):
        plant = plant_model(config, system=system, tyre='solid', dof='heave')
        actuator = actuator_tf(config.hexapod)
        self.delay = [0.0] * round(config.hexapod.dead_time_s * RATE)
        # Set-point → actual position and velocity (ZOH: the set-point is held by the hexapod).
        self.act = c2d_state_space(actuator, RATE, method='zoh')
        self.x_act = np.zeros(self.act[0].shape[0])
        a, _b, c, _d = scipy.signal.tf2ss(actuator.num, actuator.den)
        self.c_pos = self.act[2][0]
        self.c_vel = (c @ a)[0]  # derivative of the output (relative degree 4)
        # Set-point → HTP acceleration through G_A·G_MRB (proper, relative degree 2).
        self.mrb = DiscreteStateSpace(c2d_state_space(actuator * plant.mrb, RATE, method='zoh'),
                                      sample_rate_hz=RATE)
        # Road velocity → HTP acceleration through G_DB/s (biproper; Tustin for smooth input).
        db_over_s = plant.db * TransferFunction([1.0], [1.0, 0.0])
        self.db = DiscreteStateSpace(c2d_state_space(db_over_s, RATE, method='bilinear'),
                                     sample_rate_hz=RATE)
        self.acc = 0.0
        self.position = 0.0
        self.velocity = 0.0

    def step(self, setpoint: float, road_rate: float) -> None:
        self.delay.append(setpoint)
        delayed = self.delay.pop(0)
        a, b, _c, _d = self.act
        self.position = float(self.c_pos @ self.x_act)
        self.velocity = float(self.c_vel @ self.x_act)
        self.x_act = a @ self.x_act + b[:, 0] * delayed
        self.acc = self.mrb.step(delayed) + self.db.step(road_rate)


def _run_heave(controller, loop, road_rate, bias=None, preview=None):
    acc = np.empty(road_rate.size)
    setpoints = np.empty(road_rate.size)
    for k, u in enumerate(road_rate):
        extra = bias[k] if bias is not None else 0.0
        pose = (0.0, 0.0, loop.position, 0.0, 0.0, 0.0)
        velocity = (0.0, 0.0, loop.velocity, 0.0, 0.0, 0.0)
        heights = (preview[k],) * 3 if preview is not None else None
        command = controller.step(_inputs(k * DT, accel_z=loop.acc + extra, pose=pose,
                                          velocity=velocity, heights=heights), DT)
        setpoints[k] = command.pose[2]
        loop.step(command.pose[2], u)
        acc[k] = loop.acc
    return acc, setpoints


@pytest.mark.parametrize('method', ['bilinear', 'zoh'])
@pytest.mark.parametrize('dof', ['heave', 'roll'])
def test_discrete_compensator_matches_its_continuous_design(solid_designs, method, dof):
    controller = HexapodController(_config(discretisation=method), LIMITS,
                                   _parameters(solid_designs))
    compensator = controller._channels[dof].compensator
    continuous = solid_designs[dof].compensator.position_tf()
    f = np.geomspace(0.5, 50.0, 40)
    discrete = compensator.freq_response(f, RATE)
    reference = continuous.freq_response(f)
    # Tustin (prewarped at the pole) warps by (πfT)²/3 < 1 % up to 50 Hz; ZOH adds the
    # half-sample lag πfT (≤ 9° at 50 Hz) and a sinc-like gain error below 1.5 %.
    tolerance_deg = 1.0 if method == 'bilinear' else 10.0
    np.testing.assert_allclose(np.abs(discrete), np.abs(reference), rtol=0.02)
    phase_error = np.degrees(np.angle(discrete / reference))
    assert np.max(np.abs(phase_error)) < tolerance_deg


def test_discrete_prefilter_matches_its_continuous_design(solid_designs):
    controller = HexapodController(_config(), LIMITS, _parameters(solid_designs))
    channel = controller._channels['roll']
    prefilter = solid_designs['roll'].prefilter
    f = np.geomspace(0.1, 20.0, 30)
    u = np.zeros(4096)
    u[0] = 1.0
    impulse = np.array([channel.prefilter_feedback.step(v) for v in u])
    _, discrete = scipy.signal.freqz(impulse, worN=f, fs=RATE)
    # Tustin at 1 kHz prewarped at the MRB pole (the sharp feature): warping elsewhere below
    # 20 Hz < 0.2 %; the 4.1 s impulse response has decayed to round-off: 1 %.
    np.testing.assert_allclose(discrete, prefilter.feedback.freq_response(f), rtol=0.01)


def test_closed_loop_simulation_reproduces_the_synthesis_rho(synthesis, solid_designs):
    config = _config(mode_roll='off', mode_pitch='off')
    controller = HexapodController(config, LIMITS, _parameters(solid_designs))
    # 10 s = one period of the 0.1 Hz grid (≥ 3 lines in the 0.38 Hz half-power band of the
    # 7.8 Hz mode) after 3 s of settling.
    duration, skip = 13.0, 3000
    road_rate = road(duration, amplitude_m=2e-6)
    passive = HeaveLoop(synthesis)
    acc_passive = np.empty(road_rate.size)
    for k, u in enumerate(road_rate):
        passive.step(0.0, u)
        acc_passive[k] = passive.acc
    acc_controlled, _ = _run_heave(controller, HeaveLoop(synthesis), road_rate)
    rho_sim = weighted_rms(acc_controlled, skip, 'Wk') / weighted_rms(acc_passive, skip, 'Wk')
    # Brief: within 10 % of the linear synthesis (exact delay vs Padé, washout, 1 kHz).
    assert rho_sim == pytest.approx(solid_designs['heave'].clc.rho, rel=0.10)


class RollLoop:
    """Linear roll plant (tyre-sprung, solid): set-point → subject roll angle, rate, accel."""

    def __init__(self, config: SynthesisConfig):
        plant = plant_model(config, system='tyre_sprung', tyre='solid', dof='roll')
        actuator = actuator_tf(config.hexapod)
        self.delay = [0.0] * round(config.hexapod.dead_time_s * RATE)
        path = actuator * plant.mrb
        self.blocks = [DiscreteStateSpace(c2d_state_space(
            path * TransferFunction([1.0], [1.0, 0.0] + [0.0] * k), RATE, method='zoh'),
            sample_rate_hz=RATE) for k in range(2)]   # rate, angle
        self.hexapod = DiscreteStateSpace(c2d_state_space(actuator, RATE, method='zoh'),
                                          sample_rate_hz=RATE)
        self.rate = self.angle = self.position = 0.0

    def step(self, setpoint: float) -> None:
        self.delay.append(setpoint)
        delayed = self.delay.pop(0)
        self.position = self.hexapod.step(delayed)
        self.rate, self.angle = (block.step(delayed) for block in self.blocks)


@pytest.mark.parametrize('f_hz', [0.5, 2.0, 5.0])
def test_tilt_command_reaches_the_subject_unattenuated_up_to_5_hz(synthesis, solid_designs, f_hz):
    # Fig. 7-4 merge: the tilt command enters through the pre-filter before the compensator;
    # the subject's roll angle must follow it (§7.4.2.5: 5 Hz for vehicle-dynamics cues).
    controller = HexapodController(_config(mode_heave='off', mode_pitch='off'), LIMITS,
                                   _parameters(solid_designs))
    loop = RollLoop(synthesis)
    amplitude = 0.002 / max(f_hz / 2.0, 1.0) ** 2   # within 30 °/s and 170 °/s²
    n = round(4.0 * RATE)
    t = np.arange(n) * DT
    command = amplitude * np.sin(2 * np.pi * f_hz * t)
    command_rate = amplitude * 2 * np.pi * f_hz * np.cos(2 * np.pi * f_hz * t)
    angle = np.empty(n)
    for k in range(n):
        pose = (0.0, 0.0, 0.0, loop.position, 0.0, 0.0)
        m = _inputs(k * DT, tilt=(command[k], 0.0, command_rate[k], 0.0), pose=pose,
                    rate=(loop.rate, 0.0, 0.0))
        loop.step(controller.step(m, DT).pose[3])
        angle[k] = loop.angle
    last = slice(n - round(2.0 * RATE), n)   # two seconds after two seconds of settling
    phase = 2 * np.pi * f_hz * t[last]
    basis = np.column_stack([np.sin(phase), np.cos(phase)])
    gain = np.hypot(*np.linalg.lstsq(basis, angle[last], rcond=None)[0]) / amplitude
    # ±1 dB, the flatness criterion of the synthesis (command response = LP·G_A·G_DT).
    assert 10 ** (-1 / 20) < gain < 10 ** (1 / 20)


def test_preview_feed_forward_cuts_the_residual_of_clc(synthesis, solid_designs):
    duration, skip = 13.0, 3000
    road_rate = road(duration, amplitude_m=2e-6)
    results = {}
    for mode in ('clc', 'preview'):
        controller = HexapodController(_config(mode_heave=mode, mode_roll='off',
                                               mode_pitch='off'), LIMITS,
                                       _parameters(solid_designs))
        ahead = road(duration, 2e-6, shift_s=controller.preview_lookahead_s, derivative=False)
        acc, _ = _run_heave(controller, HeaveLoop(synthesis), road_rate, preview=ahead)
        results[mode] = weighted_rms(acc, skip, 'Wk')
    # Linear analysis (preview_noise_sweep): ϱ 39 % → ≈ 1 % noise-free; the 0.2 Hz high-pass,
    # exact vs Padé delay and 1 kHz sampling leave more; a factor 4 is a safe margin.
    assert results['preview'] < 0.25 * results['clc']


def test_safety_ramps_to_neutral_within_the_limits_when_inputs_stop(solid_designs):
    controller = HexapodController(_config(mode_roll='off'), LIMITS, _parameters(solid_designs))
    tilt = (0.1, 0.0, 0.0, 0.0)
    for k in range(2000):
        command = controller.step(_inputs(k * DT, tilt=tilt), DT)
    assert command.pose[3] == pytest.approx(0.1, abs=1e-6)
    assert command.mode[1] == MODE_OFF
    last_stamp = 1999 * DT
    roll, rates, accelerations, states = [], [], [], []
    for _ in range(3000):
        command = controller.step(_inputs(last_stamp, tilt=tilt), DT)  # no new input
        roll.append(command.pose[3])
        accelerations.append(command.acceleration[3])
        states.append(command.safety_state)
    roll = np.asarray(roll)
    rates = np.diff(np.concatenate([[0.1], roll])) / DT
    assert states[40] == 'ok' and states[60] == 'stale'   # 50 ms timeout
    assert command.mode == (MODE_SAFE,) * 3
    # Limits hold on every sample (round-off margin 1e-9).
    assert np.max(np.abs(rates)) <= LIMITS.velocity[1] + 1e-9
    assert np.max(np.abs(accelerations)) <= LIMITS.acceleration[1] + 1e-9
    # Time-optimal trapezoid from 0.1 rad: ≈ 0.1/v + v/a = 0.37 s; reached well within 3 s.
    assert roll[-1] == pytest.approx(0.0, abs=1e-9)
    # No overshoot through neutral beyond the 1 kHz braking quantisation (≈ 0.003°).
    assert np.min(roll) >= -5e-5
    assert controller.diagnostics()['state'] == 'stale'


def test_safety_resumes_control_after_the_recovery_time(solid_designs):
    controller = HexapodController(_config(), LIMITS, _parameters(solid_designs))
    for k in range(100):
        controller.step(_inputs(0.0 if k > 10 else k * DT), DT)
    assert controller.supervisor.state == 'stale'
    states = [controller.step(_inputs(1.0 + k * DT), DT).safety_state for k in range(600)]
    assert states[0] == 'recovering'
    assert states[-1] == 'ok'   # 0.5 s recovery time
    assert controller.step(_inputs(2.0), DT).mode == (MODE_CLC,) * 3


def test_nan_inputs_never_produce_nan_outputs(solid_designs):
    controller = HexapodController(_config(mode_pitch='preview'), LIMITS,
                                   _parameters(solid_designs))
    rng = np.random.default_rng(7)
    for k in range(3000):
        values = rng.normal(0.0, 0.05, 30)
        values[rng.random(30) < 0.05] = rng.choice([math.nan, math.inf, -math.inf])
        m = ControllerInputs(k * DT, bool(rng.random() > 0.02), tuple(values[0:3] + [0, 0, G]),
                             tuple(values[3:6]), tuple(values[6:9] + [0, 0, G]),
                             tuple(values[9:12]), tuple(values[12:16]), tuple(values[16:22]),
                             tuple(values[22:28]), tuple(values[27:30]))
        command = controller.step(m, DT)
        assert all(math.isfinite(v) for v in command.pose + command.acceleration)
    assert controller.supervisor.invalid_samples > 0


def test_an_invalid_sample_holds_the_command_and_reports_it(solid_designs):
    controller = HexapodController(_config(), LIMITS, _parameters(solid_designs))
    controller.step(_inputs(0.0), DT)
    command = controller.step(_inputs(DT, accel_z=math.nan), DT)
    assert command.safety_state == 'invalid'
    assert command.mode == (MODE_CLC,) * 3


def test_anti_windup_prevents_an_overshoot_burst_after_a_long_saturation(synthesis,
                                                                          suspension_designs):
    # The suspension heave law has an integrator (one zero at the origin), so a sensor bias
    # that drives the set-point into the stroke limit for 4 s would wind it up.
    flat = np.zeros(8000)
    bias = np.where(np.arange(flat.size) < 4000, -2.0, 0.0)
    results = {}
    for anti_windup in (True, False):
        controller = HexapodController(_config(mode_roll='off', mode_pitch='off',
                                               anti_windup=anti_windup), LIMITS,
                                       _parameters(suspension_designs))
        _, setpoints = _run_heave(controller, HeaveLoop(synthesis, 'suspension'), flat, bias)
        assert np.max(setpoints[:4000]) == pytest.approx(LIMITS.stroke[0], abs=1e-9)
        after = setpoints[4000:]
        results[anti_windup] = {
            'pinned': float(np.mean(after >= LIMITS.stroke[0] - 1e-6)),
            'rise': float(np.max(after) - after[0]),
            'undershoot': float(np.min(after)),
            'still_falling': bool(after[-1] < after[1000]),
        }
    # With anti-windup the set-point leaves the limit and returns toward neutral on the slow
    # washout without a burst (10 % stroke: the loop answers the step in the measurement when
    # the bias vanishes); without,
    # the wound-up integrator keeps it pinned at the stroke end (the test discriminates).
    assert results[True]['pinned'] < 0.05
    assert results[True]['rise'] < 0.1 * LIMITS.stroke[0] and results[True]['undershoot'] > 0.0
    assert results[True]['still_falling']
    assert results[False]['pinned'] > 0.9


def test_preview_with_noise_is_reproducible_with_a_seed(solid_designs):
    config = _config(mode_heave='preview', preview_noise_std_m=1e-4, preview_seed=3)
    runs = []
    for _ in range(2):
        controller = HexapodController(config, LIMITS, _parameters(solid_designs))
        runs.append([controller.step(_inputs(k * DT, heights=(0.0, 0.0, 0.0)), DT).pose[2]
                     for k in range(200)])
    assert runs[0] == runs[1]
    assert max(abs(v) for v in runs[0]) > 0.0   # the noise reaches the feed-forward


def test_limits_must_be_positive():
    with pytest.raises(HexapodControllerError, match=r'limits.velocity must be three finite'):
        HexapodLimits(stroke=(0.1, 0.2, 0.2), velocity=(0.1, 0.0, 0.1),
                      acceleration=(1.0, 1.0, 1.0))


def test_a_derivative_corner_above_nyquist_is_refused():
    with pytest.raises(ConfigError, match=r'rate_derivative_cutoff_hz must be below the Nyquist'):
        HexapodControllerConfig(rate_hz=100.0, rate_derivative_cutoff_hz=60.0)


def test_an_unknown_mode_is_refused():
    with pytest.raises(ConfigError, match=r"hexapod_controller.mode_roll: must be one of off, "
                                          r"clc, olc, preview; got 'auto'"):
        from_mapping(HexapodControllerConfig, {'mode_roll': 'auto'}, where='hexapod_controller')


def test_a_parameter_file_of_another_format_is_refused(tmp_path):
    path = tmp_path / 'params.yaml'
    path.write_text('format: something/2\n', encoding='utf-8')
    with pytest.raises(HexapodControllerError, match=r"format must be "
                                                     r"'wmds_hexapod_controller_parameters/1'"):
        load_controller_parameters(path)


def test_a_non_positive_time_step_is_refused(solid_designs):
    controller = HexapodController(_config(), LIMITS, _parameters(solid_designs))
    with pytest.raises(HexapodControllerError, match=r'dt_s must be finite and > 0 s, got 0.0 s'):
        controller.step(_inputs(0.0), 0.0)


def test_supervisor_reports_stale_after_the_timeout():
    supervisor = SafetySupervisor(stale_timeout_s=0.01, recovery_time_s=0.0)
    assert supervisor.update(0.0, True, DT) == 'ok'
    states = [supervisor.update(0.0, True, DT) for _ in range(20)]
    assert states[5] == 'ok' and states[-1] == 'stale'
    assert supervisor.diagnostics()['reason'] == 'no new input'


def test_olc_compensates_a_slow_base_heave_motion(solid_designs):
    controller = HexapodController(_config(mode_heave='olc', mode_roll='off', mode_pitch='off'),
                                   LIMITS, _parameters(solid_designs))
    # Base accelerates up at 0.1 m/s² for 0.5 s: the HTP set-point goes down by ≈ ½·a·t².
    for k in range(500):
        m = _inputs(k * DT)._replace(base_specific_force=(0.0, 0.0, G + 0.1))
        command = controller.step(m, DT)
    # Washout at ω ≈ 0.45 rad/s changes ½at² = 12.5 mm by < 30 % after 0.5 s.
    assert command.pose[2] == pytest.approx(-0.0125, rel=0.3)


def test_default_construction_runs_the_shipped_design():
    controller = HexapodController(HexapodControllerConfig(), LIMITS)
    command = controller.step(_inputs(0.0, accel_z=0.01), DT)
    assert command.mode == (MODE_CLC,) * 3
    assert all(math.isfinite(v) for v in command.pose)
    # The shipped design (solid, robust) has its compensator pole at the 8.5 Hz MRB zero.
    assert controller._channels['heave'].compensator.order == 2


def test_sustained_tilt_coordination_leaves_the_heave_at_rest(synthesis, suspension_designs):
    # imu/subject is in leveled axes (interface contract): a tilted HTP at rest still measures
    # f_z = g. Forming the heave against the tilted HTP axis instead (f_z − g·cosφ·cosϑ) reads
    # +g(1 − cosφ cosϑ) = 0.108 m/s² at 8.5° on both axes as a vertical acceleration, which the
    # suspension design's loop with the washout (ω² ≈ 0.133 s⁻²) turn into a heave drifting to
    # the stroke limit (0.10 m here, reached within the 60 s).
    controller = HexapodController(_config(mode_roll='off', mode_pitch='off'), LIMITS,
                                   _parameters(suspension_designs))
    loop = HeaveLoop(synthesis, system='suspension')
    tilt = math.radians(8.5)
    heave = np.empty(round(60.0 * RATE))
    for k in range(heave.size):
        pose = (0.0, 0.0, loop.position, tilt, tilt, 0.0)
        velocity = (0.0, 0.0, loop.velocity, 0.0, 0.0, 0.0)
        command = controller.step(_inputs(k * DT, accel_z=loop.acc, tilt=(tilt, tilt, 0.0, 0.0),
                                          pose=pose, velocity=velocity), DT)
        loop.step(command.pose[2], 0.0)
        heave[k] = command.pose[2]
    # With nothing moving vertically the loop has no input at all: the set-point stays at rest
    # to round-off (1 µm is five orders below the 0.10 m stroke the defect ran into).
    assert np.max(np.abs(heave)) < 1e-6
