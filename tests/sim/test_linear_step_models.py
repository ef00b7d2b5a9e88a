"""One-step linear maps of the hexapod and the vertical model equal their stepped cores."""

from __future__ import annotations

import numpy as np
import pytest

from wmds_bringup.system_config import load_system_config
from wmds_sim.core.hexapod import Hexapod
from wmds_sim.core.vertical import VerticalInputs, build_vertical_model


def test_the_hexapod_linear_step_model_follows_the_stepped_actuators():
    plant = load_system_config('suspension_pneumatic_clc')['plant']
    hexapod = Hexapod(plant.actuator_hexapod, 1.0 / plant.rate_hz)
    steps = 400
    transition, tick_gamma, sources = hexapod.linear_step_model(steps)
    # smooth set-points of 1e-3 m / rad at 1–3 Hz: far inside every limit (the roll
    # acceleration limit, 1.75 rad/s², is the tightest: 1e-3·(2π·3)² = 0.36 rad/s²)
    t = np.arange(steps)[:, None] / plant.rate_hz
    setpoints = 1e-3 * np.sin(2.0 * np.pi * np.array([1.0, 2.0, 3.0]) * t) ** 2
    x = np.zeros((5, 3))
    for k in range(steps):
        state = hexapod.step(np.array([0.0, 0.0, *setpoints[k], 0.0]), hexapod.step_s)
        applied = np.array([setpoints[s] if s >= 0 else np.zeros(3) for s in sources[k]])
        x = transition @ x + tick_gamma.T @ applied
        # the same linear recursion as Hexapod's horizon matrix, summed in another order
        assert np.allclose(x[0], state.pose[2:5], rtol=1e-10, atol=1e-16)
        assert np.allclose(x[2], state.acceleration[2:5], rtol=1e-9, atol=1e-13)
        assert not np.any(state.saturation)
    assert np.any(state.pose != 0.0)


def test_the_hexapod_command_sources_hold_at_the_interface_rate_and_delay_by_the_dead_time():
    plant = load_system_config('suspension_pneumatic_clc')['plant']
    hexapod = Hexapod(plant.actuator_hexapod, 1.0 / plant.rate_hz)
    _, _, sources = hexapod.linear_step_model(40)
    dead_steps = hexapod.delay_samples // hexapod.substeps           # 15 ms at 1 kHz
    per_sample = round(plant.rate_hz / plant.actuator_hexapod.input_rate_hz)   # 2 steps
    assert np.all(sources[:dead_steps] == -1)                          # rest before the delay
    later = sources[dead_steps:, 0]
    assert np.all(later % per_sample == 0)                             # only sampled steps
    # step 39 tick 0 sees the sample of step 39 − 15 = 24 (even: a sampling step)
    assert np.all(np.diff(later) >= 0) and later[-1] == 40 - 1 - dead_steps


@pytest.mark.parametrize('model', ['tyre_sprung', 'suspension'])
def test_the_vertical_linear_discrete_model_equals_the_stepped_linear_model(model):
    config = load_system_config(f'{model}_solid_passive',
                                overrides={'plant': {'vertical': {'linear': True}}})
    vertical = build_vertical_model(config['vehicle'], config['plant'].vertical)
    phi, gamma, output = vertical.linear_discrete(1e-3)
    rng = np.random.default_rng(2)
    x = np.zeros(phi.shape[0])
    static = np.asarray(vertical.outputs().wheel_load_n)
    for _ in range(200):
        inputs = VerticalInputs(*(1e-4 * rng.standard_normal(w)
                                  for w in (3, 3, 3, 3, 3, 3, 3, 2)))
        u = np.concatenate(inputs)
        stepped = vertical.step(inputs, 1e-3)
        x = phi @ x + gamma @ u
        y = output @ np.concatenate([x, u])
        # the same matrices; only the static offsets differ (gravity, static loads)
        assert np.allclose(y[21:24] + static, stepped.wheel_load_n, rtol=1e-12, atol=1e-9)
        assert np.allclose(y[0:2], stepped.subject_specific_force_mps2[:2], rtol=1e-12,
                           atol=1e-15)
