"""The controller's feedback path as one LTI system equals its per-step core (road response)."""

from __future__ import annotations

import numpy as np
import pytest

from wmds_bringup.system_config import load_system_config
from wmds_control.core.hexapod_controller import (
    FEEDBACK_INPUTS,
    ControllerInputs,
    HexapodControllerError,
    controller_for_plant,
)
from wmds_control.core.lti import DiscreteSOS, TransferFunction, c2d_sos

# Deviations of the size the road induces on acceptable surfaces (TVV ~ 0.015 m/s^2): small
# enough that no limiter, no governor and no gravity-projection term acts.
INPUT_SCALE = np.array([1e-2, 1e-4, 1e-4, 1e-2, 1e-4, 1e-4, 1e-5, 1e-6, 1e-6, 1e-4, 1e-5, 1e-5])


def run_both(name: str, samples: int = 2000) -> tuple[np.ndarray, np.ndarray]:
    config = load_system_config(name)
    controller = controller_for_plant(config['hexapod_controller'], config['plant'])
    model = controller.feedback_model()
    g = controller.config.gravity_mps2
    dt = 1.0 / controller.config.rate_hz
    m = np.random.default_rng(3).standard_normal((samples, len(FEEDBACK_INPUTS))) * INPUT_SCALE
    x = np.zeros(model.a.shape[0])
    linear, stepped = [], []
    for k, mk in enumerate(m):
        linear.append(model.c @ x + model.d @ mk)
        x = model.a @ x + model.b @ mk
        command = controller.step(ControllerInputs(
            stamp_s=k * dt, valid=True, subject_specific_force=[0.0, 0.0, g + mk[0]],
            subject_angular_rate=[mk[1], mk[2], 0.0], base_specific_force=[0.0, 0.0, g + mk[3]],
            base_angular_rate=[mk[4], mk[5], 0.0], tilt=(0.0, 0.0, 0.0, 0.0),
            hexapod_pose=[0.0, 0.0, *mk[6:9], 0.0],
            hexapod_velocity=[0.0, 0.0, *mk[9:12], 0.0]), dt)
        stepped.append(np.asarray(command.pose)[[2, 3, 4]])
    return np.array(linear), np.array(stepped)


@pytest.mark.parametrize('name', ['tyre_sprung_solid_clc', 'suspension_pneumatic_clc',
                                  'suspension_solid_olc', 'tyre_sprung_pneumatic_olc'])
def test_the_feedback_model_reproduces_the_stepped_controller(name):
    linear, stepped = run_both(name)
    assert np.max(np.abs(stepped)) > 0.0
    # Relative 1e-6: the heave channel's g·cos(roll)·cos(pitch) is linearised; with angles of
    # 1e-6 rad its neglected term is g·1e-12 against demands of 1e-4 (1e-7 relative).
    scale = np.max(np.abs(stepped), axis=0)
    assert np.all(np.max(np.abs(linear - stepped), axis=0) <= 1e-6 * scale + 1e-15)


def test_a_passive_controller_has_no_feedback_path():
    linear, stepped = run_both('tyre_sprung_solid_passive', samples=50)
    assert not np.any(linear) and not np.any(stepped)


def test_preview_mode_is_refused_by_the_feedback_model():
    config = load_system_config('tyre_sprung_solid_clc',
                                overrides={'hexapod_controller': {'mode_heave': 'preview'}})
    controller = controller_for_plant(config['hexapod_controller'], config['plant'])
    with pytest.raises(HexapodControllerError, match='preview mode has a road feed-forward'):
        controller.feedback_model()


def test_the_state_space_of_a_second_order_section_cascade_steps_like_the_cascade():
    tf = TransferFunction([1.0, 30.0, 900.0], [1.0, 12.0, 400.0]) * TransferFunction(
        [5.0], [1.0, 5.0])
    cascade = DiscreteSOS(c2d_sos(tf, 1000.0, method='bilinear'))
    a, b, c, d = cascade.state_space()
    u = np.random.default_rng(1).standard_normal(500)
    x = np.zeros(a.shape[0])
    for value in u:
        expected = cascade.step(float(value))
        got = float((c @ x)[0] + d[0, 0] * value)
        x = a @ x + b[:, 0] * value
        # round-off of the same sums in another order
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-13)
