"""Closed-loop tests of roll and pitch CLC on the linear plant: ϱ, and recovery from saturation.

The loop is the synthesis' own model (``wmds_sim.core.linear`` DB/MRB of the tyre-sprung,
solid-tyre system, actuator (7.9), the 20 ms dead time exact as a delay line) around the
discrete controller core, measured the way the plant's IMU delivers it: the subject angular
rate, which the controller differentiates. ``test_engine.py`` runs the same controller in the
coupled nonlinear plant.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.signal

from wmds_control.core.hexapod_controller import (
    ControllerInputs,
    HexapodController,
    HexapodControllerConfig,
    HexapodLimits,
)
from wmds_control.core.lti import DiscreteStateSpace, TransferFunction, c2d_state_space
from wmds_control.core.synthesis import (
    SynthesisConfig,
    actuator_tf,
    parameters_from_result,
    plant_model,
)
from support.controller_loops import DT, RATE, road, weighted_rms
from wmds_sim.core.hexapod import HexapodConfig, hexapod_limits
from wmds_sim.core.params import GRAVITY_MPS2

G = GRAVITY_MPS2
AXIS = {'roll': 0, 'pitch': 1}
POSE = {'roll': 3, 'pitch': 4}
# The plant's hexapod limits (what the engine and the graph use): roll 100 °/s², pitch
# 170 °/s² (§8.8.3), 25 °/s.
PLANT_LIMITS = hexapod_limits(HexapodConfig())
LIMITS = HexapodLimits(stroke=PLANT_LIMITS.stroke, velocity=PLANT_LIMITS.velocity,
                       acceleration=PLANT_LIMITS.acceleration)


def _controller(solid_designs, dof: str, **overrides) -> HexapodController:
    modes = {f'mode_{d}': ('clc' if d == dof else 'off') for d in ('heave', 'roll', 'pitch')}
    config = replace(HexapodControllerConfig(), **modes, **overrides)
    return HexapodController(config, LIMITS, {d: parameters_from_result(r)
                                              for d, r in solid_designs.items()})


class AngleLoop:
    """Linear roll or pitch plant: set-point → subject rate and angular acceleration, and
    road → the same; the hexapod angle for the washout."""

    def __init__(self, config: SynthesisConfig, dof: str):
        plant = plant_model(config, system='tyre_sprung', tyre='solid', dof=dof)
        actuator = actuator_tf(config.hexapod)
        self.delay = [0.0] * round(config.hexapod.dead_time_s * RATE)
        integrator = TransferFunction([1.0], [1.0, 0.0])

        def block(tf: TransferFunction, method: str) -> DiscreteStateSpace:
            return DiscreteStateSpace(c2d_state_space(tf, RATE, method=method),
                                      sample_rate_hz=RATE)

        # Set-point paths: ZOH (the hexapod holds its set-point). Road paths from the road
        # *rate*: Tustin for the smooth input (as the heave loop of test_hexapod_controller).
        self.set_acc = block(actuator * plant.mrb, 'zoh')
        self.set_rate = block(actuator * plant.mrb * integrator, 'zoh')
        self.road_acc = block(plant.db * integrator, 'bilinear')
        self.road_rate = block(plant.db * integrator * integrator, 'bilinear')
        self.hexapod = block(actuator, 'zoh')
        self.acc = self.rate = self.position = 0.0

    def step(self, setpoint: float, road_rate: float) -> None:
        self.delay.append(setpoint)
        delayed = self.delay.pop(0)
        self.position = self.hexapod.step(delayed)
        self.acc = self.set_acc.step(delayed) + self.road_acc.step(road_rate)
        self.rate = self.set_rate.step(delayed) + self.road_rate.step(road_rate)


def _run(controller: HexapodController | None, loop: AngleLoop, dof: str, road_rate: np.ndarray,
         rate_offset: np.ndarray | None = None) -> dict[str, np.ndarray]:
    n = road_rate.size
    out = {name: np.empty(n) for name in ('acc', 'rate', 'setpoint', 'command_acc', 'gain')}
    for k in range(n):
        setpoint = command_acc = 0.0
        rate = loop.rate + (rate_offset[k] if rate_offset is not None else 0.0)
        if controller is not None:
            pose = [0.0] * 6
            pose[POSE[dof]] = loop.position
            rates = [0.0, 0.0, 0.0]
            rates[AXIS[dof]] = rate
            command = controller.step(ControllerInputs(
                k * DT, True, (0.0, 0.0, G), tuple(rates), (0.0, 0.0, G), (0.0, 0.0, 0.0),
                (0.0, 0.0, 0.0, 0.0), tuple(pose), (0.0,) * 6), DT)
            setpoint = command.pose[POSE[dof]]
            command_acc = command.acceleration[POSE[dof]]
            out['gain'][k] = controller._channels[dof].gain
        loop.step(setpoint, road_rate[k])
        out['acc'][k], out['rate'][k] = loop.acc, rate
        out['setpoint'][k], out['command_acc'][k] = setpoint, command_acc
    return out


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values ** 2)))


@pytest.mark.parametrize('dof', ['roll', 'pitch'])
def test_closed_loop_roll_and_pitch_reproduce_the_synthesis_rho(synthesis, solid_designs, dof):
    # 10 s = one period of the 0.1 Hz road grid after 3 s of settling; 2 µm road: linear
    # regime, far from every limit (the governor keeps the full gain, checked below).
    duration, skip = 13.0, 3000
    road_rate = road(duration, amplitude_m=2e-6)
    passive = _run(None, AngleLoop(synthesis, dof), dof, road_rate)
    controlled = _run(_controller(solid_designs, dof), AngleLoop(synthesis, dof), dof, road_rate)
    assert np.min(controlled['gain']) == 1.0
    rho_sim = (weighted_rms(controlled['acc'], skip, 'We')
               / weighted_rms(passive['acc'], skip, 'We'))
    # Within 10 % of the linear synthesis (exact delay vs 4th-order Padé, washout, the
    # differentiator's 100 Hz corner, 1 kHz sampling), and a real attenuation.
    assert rho_sim == pytest.approx(solid_designs[dof].clc.rho, rel=0.10)
    assert rho_sim < 0.6


def _transient(synthesis, dof: str, peak_ratio: float, n: int) -> np.ndarray:
    """Subject-rate disturbance: the passive response to a road step, scaled so that its
    angular acceleration peaks at ``peak_ratio`` × the hexapod acceleration limit (the coupled
    plant starts with such a transient, docs/control.md §3.4)."""
    plant = plant_model(synthesis, system='tyre_sprung', tyre='solid', dof=dof)
    t = np.arange(n) * DT
    _, rate, _ = scipy.signal.lsim((plant.db.num, np.polymul(plant.db.den, [1.0, 0.0])),
                                   np.ones(n), t)
    peak = np.max(np.abs(np.gradient(rate, DT)))
    return rate * peak_ratio * LIMITS.acceleration[1 + AXIS[dof]] / peak


@pytest.mark.parametrize('dof', ['roll', 'pitch'])
def test_clc_recovers_from_a_disturbance_beyond_the_acceleration_limit(synthesis, solid_designs,
                                                                        dof):
    # Four times the limit: the hexapod cannot follow for ~1 s. The linear design is stable
    # (gain margin 6 dB, stable for every gain down to 0.05); with the acceleration limit in the
    # loop the limiter's lag (up to 180° at 10 Hz) made the same loop limit-cycle at the limits
    # in the coupled plant (engine: roll 1.25 rad/s² r.m.s. vs 0.054 passive).
    n = 3000
    offset = _transient(synthesis, dof, 4.0, n)
    flat = np.zeros(n)
    governed = _run(_controller(solid_designs, dof), AngleLoop(synthesis, dof), dof, flat, offset)
    ungoverned = _run(_controller(solid_designs, dof, governor=False), AngleLoop(synthesis, dof),
                      dof, flat, offset)
    limit = LIMITS.acceleration[1 + AXIS[dof]]
    first, last = slice(0, 300), slice(2000, 3000)
    for run in (governed, ungoverned):
        assert np.all(np.isfinite(run['setpoint']))
        # The limiter keeps the command within the limit (round-off of the second difference).
        assert np.max(np.abs(run['command_acc'])) <= limit * (1 + 1e-9)
    # The transient saturates the hexapod at first ...
    assert np.max(np.abs(governed['command_acc'][first])) == pytest.approx(limit, rel=1e-6)
    # ... and with the governor the loop leaves the limits and returns to its linear gain:
    # after 2 s the command uses < 25 % of the limit, the gain is back above 0.6 (release 0.5 s)
    # and the subject rate has decayed by more than 5× from its first 0.3 s.
    assert np.max(np.abs(governed['command_acc'][last])) < 0.25 * limit
    assert np.min(governed['gain'][last]) > 0.6
    assert _rms(governed['rate'][last]) < 0.2 * _rms(governed['rate'][first])
    # Without the governor the same loop keeps cycling at the acceleration limit (the test
    # discriminates): the limit still acts in the last second.
    assert np.max(np.abs(ungoverned['command_acc'][last])) == pytest.approx(limit, rel=1e-6)


@pytest.mark.parametrize('dof', ['roll', 'pitch'])
def test_the_governor_keeps_full_gain_below_its_share_of_the_limit(synthesis, solid_designs, dof):
    # A transient whose demand stays below governor_margin × limit leaves the loop linear.
    n = 1500
    offset = _transient(synthesis, dof, 0.2, n)
    run = _run(_controller(solid_designs, dof), AngleLoop(synthesis, dof), dof, np.zeros(n),
               offset)
    assert np.min(run['gain']) == 1.0
    assert np.max(np.abs(run['command_acc'])) < HexapodControllerConfig().governor_margin * \
        LIMITS.acceleration[1 + AXIS[dof]]


def test_the_limits_are_the_plants_roll_and_pitch_limits():
    # §8.8.3: roll < 102 °/s² (100 used), pitch 170 °/s².
    assert math.degrees(LIMITS.acceleration[1]) == pytest.approx(100.0)
    assert math.degrees(LIMITS.acceleration[2]) == pytest.approx(170.0)
