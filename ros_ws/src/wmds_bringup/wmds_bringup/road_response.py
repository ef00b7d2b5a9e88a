"""Road-induced response of a configuration's linear closed loop over a whole record.

The acceptable roughness (``wmds sweep``, docs/sweep.md) is a property of the vibration the
*road* adds (digest §0 step 5; Table 3-1 evaluates the sources separately). For the linear model
of a configuration — vertical model linearised at the static load (``VerticalModel.
linear_discrete``), hexapod actuators in their linear mode (``Hexapod.linear_step_model``), the
controller's feedback path (``HexapodController.feedback_model``) and the lockstep data flow of
the node graph (set-point transport ``plant.command_latency_s``, the IMU sample of the same
stamp) — that vibration is a linear function of the road heights and rates under the three
wheels, so

* it scales with √Φ exactly (the surface's amplitudes are √(Φ ΔΩ), docs/road.md): one run at a
  reference Φ gives q_p(Φ) = √(Φ/Φ_ref) q_p(Φ_ref) for every Φ;
* it is computed from the very matrices the cores step, as one linear recursion over the
  record, instead of stepping every core in Python.

**The recursion.** One plant step maps the closed-loop state

    X_k = [x_v (vertical model), r_k (road heights, rates at t_k), x_h (hexapod actuators,
           5 × heave/roll/pitch), s_(k−1) … s_(k−B) (past set-points), x_c (controller)]

and the road at t_(k+1) to X_(k+1), in the order of :meth:`Plant.step` and of the engine's
per-step loop (docs/engine.md): the controller reads the outputs at t_k and sets s_k; the
actuators see s at the step the hexapod's own sample-and-hold and dead time select, shifted by
the transport latency; the vertical model takes the road at t_(k+1) and the hexapod state after
the step. The interface samples at ``input_rate_hz`` (500 Hz), so the map is periodic with P
plant steps; it is lifted to blocks of L = P·q steps, X_(b+1) = Ā X_b + B̄ W_b, and the
outputs of a whole block are Ĉ X_b + D̂ W_b — a few dense matrix products per block, computed
for all blocks at once.

**What it leaves out** (all second order in the road-induced motion, or independent of the
road): the brush-tyre platform's reaction to wheel-load variations (the trajectory is the ideal
tracking one — the contact paths differ by the tracking error, millimetres), the tilt-dependent
gravity projection in the heave channel (linearised at the neutral pose), the nonlinear tyre
law and lift-off, and every limit of the hexapod and the controller. Whether a limit would act
is reported (``hexapod_share_of_limit`` ≥ 1); the sweep verifies the linear result with the
full engine on a window (docs/sweep.md §2.4).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from wmds_control.core.hexapod_controller import (
    FEEDBACK_INPUTS,
    FeedbackModel,
    controller_for_plant,
)
from wmds_eval.core.vibration import evaluate_record
from wmds_sim.core.hexapod import Hexapod, hexapod_limits
from wmds_sim.core.plant import Plant
from wmds_sim.core.vertical import build_vertical_model

from .engine import EngineError, _setup, _ideal_trajectory, component_seed
from .system_config import SystemConfig

__all__ = [
    'OUTPUTS',
    'ClosedLoop',
    'RoadResponse',
    'closed_loop',
    'road_inputs',
    'road_response',
    'simulate_closed_loop',
]

_N_ROAD = 6                            # heights (3), rates (3) under wheels 1–3
# rows of VerticalOutputs (three per field) used here
_SUBJECT_FORCE, _SUBJECT_RATE, _HBP_FORCE, _HBP_RATE, _WHEEL_LOAD = (
    slice(0, 3), slice(3, 6), slice(9, 12), slice(12, 15), slice(21, 24))
OUTPUTS = ('subject_force_x', 'subject_force_y', 'subject_force_z', 'subject_rate_roll',
           'subject_rate_pitch', 'hexapod_pose_heave', 'hexapod_pose_roll', 'hexapod_pose_pitch',
           'hexapod_velocity_heave', 'hexapod_velocity_roll', 'hexapod_velocity_pitch',
           'hexapod_acceleration_heave', 'hexapod_acceleration_roll',
           'hexapod_acceleration_pitch', 'wheel_load_1', 'wheel_load_2', 'wheel_load_3')
"""Outputs of :class:`ClosedLoop` (deviations from rest, SI units)."""


@dataclasses.dataclass(frozen=True)
class ClosedLoop:
    """The periodic one-step maps of the linear closed loop (see the module docstring)."""

    transitions: tuple[np.ndarray, ...]
    """A_j for the phases j = 0 … P−1 (step k uses A_(k mod P))"""
    road_input: np.ndarray
    """B: how the road at t_(k+1) enters X_(k+1)"""
    output: np.ndarray
    """C: the :data:`OUTPUTS` at t_k from X_k"""
    state_names: tuple[str, ...]

    @property
    def period(self) -> int:
        return len(self.transitions)

    def reachable(self) -> ClosedLoop:
        """The states the road can reach (structurally), the rest dropped.

        A passive configuration's set-point history and actuator states are never excited
        (no feedback path), so its loop shrinks to the vertical model and the held road.
        """
        pattern = np.zeros(self.output.shape[1], dtype=bool)
        frontier = np.any(self.road_input != 0.0, axis=1)
        coupling = np.any([transition != 0.0 for transition in self.transitions], axis=0)
        while np.any(frontier & ~pattern):
            pattern |= frontier
            frontier = np.any(coupling[:, pattern], axis=1)
        keep = np.flatnonzero(pattern)
        return ClosedLoop(tuple(t[np.ix_(keep, keep)] for t in self.transitions),
                          self.road_input[keep], self.output[:, keep],
                          tuple(self.state_names[i] for i in keep))

    def spectral_radius(self) -> float:
        """Largest |eigenvalue| of the map over one period (≥ 1: the loop is unstable)."""
        product = np.eye(self.output.shape[1])
        for transition in self.transitions:
            product = transition @ product
        return float(np.max(np.abs(np.linalg.eigvals(product)))) ** (1.0 / self.period)


def closed_loop(config: SystemConfig) -> ClosedLoop:
    """Assemble the linear closed loop of ``config`` from its cores' own matrices."""
    plant_config = config['plant']
    if plant_config.vertical.substeps != 1:
        msg = 'plant.vertical.substeps must be 1 for the road-response model'
        raise EngineError(msg)
    step_s = 1.0 / plant_config.rate_hz                 # as Plant builds its parts
    vertical_model = build_vertical_model(config['vehicle'], plant_config.vertical)
    hexapod = Hexapod(plant_config.actuator_hexapod, step_s)
    controller = controller_for_plant(config['hexapod_controller'], plant_config)
    if abs(controller.config.rate_hz - plant_config.rate_hz) > 1e-9 * plant_config.rate_hz:
        msg = ('hexapod_controller.rate_hz must equal plant.rate_hz for the road-response model '
               '(one controller step per plant step)')
        raise EngineError(msg)
    feedback: FeedbackModel = controller.feedback_model()
    phi, gamma, output_map = vertical_model.linear_discrete(step_s)
    n_v = phi.shape[0]
    latency = round(plant_config.command_latency_s * plant_config.rate_hz)
    # the interface's sampling repeats after P plant steps (P·step·input rate is whole)
    per_step = hexapod.config.input_rate_hz / plant_config.rate_hz
    period = next((p for p in range(1, 1001) if abs(p * per_step - round(p * per_step)) < 1e-9),
                  None)
    if period is None:
        msg = (f'plant.hexapod.input_rate_hz ({hexapod.config.input_rate_hz!r} Hz): its sampling '
               f'does not repeat within 1000 plant steps')
        raise EngineError(msg)
    horizon = period + hexapod.delay_samples // hexapod.substeps + 2
    tick_transition, tick_gamma, sources = hexapod.linear_step_model(2 * horizon + period)
    # lags (in plant steps, latency included) of the set-points each tick of a phase sees
    base = 2 * horizon                                 # a step far from the rest-pose start
    lags = [[base + j - int(sources[base + j, t]) + latency
             for t in range(hexapod.substeps)] for j in range(period)]
    depth = max(1, max(max(row) for row in lags))
    n_x = 5
    n_c = feedback.a.shape[0]
    names = ([f'vertical_{i}' for i in range(n_v)] + [f'road_{i}' for i in range(_N_ROAD)]
             + [f'hexapod_{dof}_{i}' for dof in ('heave', 'roll', 'pitch') for i in range(n_x)]
             + [f'setpoint_lag{lag}_{dof}' for lag in range(1, depth + 1)
                for dof in ('heave', 'roll', 'pitch')]
             + [f'controller_{i}' for i in range(n_c)])
    n = len(names)
    i_v, i_r = slice(0, n_v), slice(n_v, n_v + _N_ROAD)
    h0 = n_v + _N_ROAD
    s0 = h0 + 3 * n_x
    c0 = s0 + 3 * depth

    def hexapod_rows(signal: int) -> np.ndarray:
        """(3, n): hexapod pose/velocity/acceleration (signal 0/1/2) of heave, roll, pitch."""
        rows = np.zeros((3, n))
        for dof in range(3):
            rows[dof, h0 + dof * n_x + signal] = 1.0
        return rows

    pose_rows, velocity_rows, acceleration_rows = (hexapod_rows(i) for i in range(3))
    # vertical outputs at t_k: output_map @ [x_v; u_(k−1)], u = road (6), hexapod (9), 0 (8)
    vertical_out = np.zeros((output_map.shape[0], n))
    vertical_out[:, i_v] = output_map[:, :n_v]
    vertical_out[:, i_r] = output_map[:, n_v:n_v + _N_ROAD]
    hexapod_inputs = np.vstack([pose_rows, velocity_rows, acceleration_rows])
    vertical_out += output_map[:, n_v + _N_ROAD:n_v + _N_ROAD + 9] @ hexapod_inputs
    # controller inputs m_k (FEEDBACK_INPUTS) from X_k
    measurement = np.zeros((len(FEEDBACK_INPUTS), n))
    rows = {name: i for i, name in enumerate(FEEDBACK_INPUTS)}
    measurement[rows['subject_specific_force_z']] = vertical_out[_SUBJECT_FORCE][2]
    measurement[rows['subject_angular_rate_roll']] = vertical_out[_SUBJECT_RATE][0]
    measurement[rows['subject_angular_rate_pitch']] = vertical_out[_SUBJECT_RATE][1]
    measurement[rows['base_specific_force_z']] = vertical_out[_HBP_FORCE][2]
    measurement[rows['base_angular_rate_roll']] = vertical_out[_HBP_RATE][0]
    measurement[rows['base_angular_rate_pitch']] = vertical_out[_HBP_RATE][1]
    for i, dof in enumerate(('heave', 'roll', 'pitch')):
        measurement[rows[f'pose_{dof}']] = pose_rows[i]
        measurement[rows[f'velocity_{dof}']] = velocity_rows[i]
    setpoint = feedback.c @ np.eye(n_c, n, c0) + feedback.d @ measurement      # s_k, (3, n)
    transitions = []
    for phase in range(period):
        a = np.zeros((n, n))
        # controller and set-point history
        a[c0:, :] = feedback.b @ measurement
        a[c0:, c0:] += feedback.a
        a[s0:s0 + 3] = setpoint
        a[s0 + 3:c0, s0:c0 - 3] = np.eye(3 * (depth - 1))
        # hexapod: x_h' = F x_h + sum_t g_t · s_(k − lag_t)   (s_(k−lag) sits in slot lag − 1)
        for dof in range(3):
            block = slice(h0 + dof * n_x, h0 + (dof + 1) * n_x)
            a[block, block] = tick_transition
            for t, lag in enumerate(lags[phase]):
                if lag == 0:                           # no latency, dead time < one step
                    a[block] += np.outer(tick_gamma[t], setpoint[dof])
                else:
                    a[block, s0 + 3 * (lag - 1) + dof] += tick_gamma[t]
        hexapod_next = a[h0:s0]                          # rows of x_h(k+1) in X_k terms
        # vertical: x_v' = phi x_v + gamma [r_(k+1); hexapod(k+1); 0]
        a[i_v, i_v] = phi
        for signal in range(3):
            columns = slice(_N_ROAD + 3 * signal, _N_ROAD + 3 * signal + 3)
            selected = np.vstack([hexapod_next[dof * n_x + signal] for dof in range(3)])
            a[i_v] += gamma[:, columns] @ selected
        transitions.append(a)
    b = np.zeros((n, _N_ROAD))
    b[i_v] = gamma[:, :_N_ROAD]
    b[i_r] = np.eye(_N_ROAD)
    c = np.vstack([vertical_out[_SUBJECT_FORCE], vertical_out[_SUBJECT_RATE][:2], pose_rows,
                   velocity_rows, acceleration_rows, vertical_out[_WHEEL_LOAD]])
    return ClosedLoop(tuple(transitions), b, c, tuple(names))


def simulate_closed_loop(loop: ClosedLoop, road: np.ndarray, *,
                         block_periods: int = 20) -> np.ndarray:
    """The :data:`OUTPUTS` at t_0 … t_N for the road at t_0 … t_N (shape (N+1, 6)).

    Starts at rest on the road at t_0 (the plant's static equilibrium: the deviations start
    from the road's first row, which the vertical state holds as a rigid-body offset; this
    function subtracts it, the response to a constant road offset is a rigid-body shift that no
    evaluated output sees).
    """
    road = np.asarray(road, dtype=float)
    if road.ndim != 2 or road.shape[1] != _N_ROAD or road.shape[0] < 1:
        msg = f'road: expected shape (N+1, {_N_ROAD}), got {road.shape!r}'
        raise EngineError(msg)
    if not np.all(np.isfinite(road)):
        msg = 'road: heights and rates must be finite'
        raise EngineError(msg)
    deviation = road - np.concatenate([road[0, :3], np.zeros(3)])
    loop = loop.reachable()
    n = loop.output.shape[1]
    p_out = loop.output.shape[0]
    length = loop.period * block_periods
    steps = road.shape[0] - 1
    blocks = -(-(steps + 1) // length)              # outputs at t_0 … t_N
    inputs = np.zeros((blocks * length, _N_ROAD))
    inputs[:steps] = deviation[1:]                     # step k takes the road at t_(k+1)
    # lifted matrices: state after j steps of a block = M_j X_b + N_j w_block
    m = np.eye(n)
    nn = np.zeros((n, _N_ROAD * length))
    c_hat = np.zeros((length * p_out, n))
    d_hat = np.zeros((length * p_out, _N_ROAD * length))
    for j in range(length):
        c_hat[j * p_out:(j + 1) * p_out] = loop.output @ m
        d_hat[j * p_out:(j + 1) * p_out] = loop.output @ nn
        a = loop.transitions[j % loop.period]
        m = a @ m
        nn = a @ nn
        nn[:, j * _N_ROAD:(j + 1) * _N_ROAD] += loop.road_input
    w = inputs.reshape(blocks, length * _N_ROAD)
    drive = w @ nn.T                                   # (blocks, n)
    states = np.empty((blocks, n))
    x = np.zeros(n)
    m_t = m.T.copy()
    for block in range(blocks):
        states[block] = x
        x = x @ m_t + drive[block]
    outputs = (states @ c_hat.T + w @ d_hat.T).reshape(blocks * length, p_out)
    return outputs[:steps + 1]


@dataclasses.dataclass(frozen=True)
class RoadResponse:
    """The road-induced response of one configuration at one roughness."""

    name: str
    roughness_cm3: float
    duration_s: float
    rate_hz: float
    outputs: np.ndarray
    """(N+1, len(OUTPUTS)) at t_0 … t_N"""
    spectral_radius: float
    total_vibration_value_mps2: np.ndarray
    """running TVV (eq. 2.2, τ = 1 s) of the road-induced subject disturbance, per sample"""
    hexapod: dict[str, dict[str, float]]
    """peak |pose|, |velocity|, |acceleration| of heave, roll, pitch against the limits"""
    wheel_load_std_n: tuple[float, float, float]

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0

    def factor(self, roughness_cm3: float) -> float:
        """How every output, the TVV and the hexapod peaks scale at another roughness:
        √(Φ/Φ_ref) (the road's amplitudes are √(Φ ΔΩ), the loop is linear)."""
        if not (math.isfinite(roughness_cm3) and roughness_cm3 >= 0.0):
            msg = f'roughness_cm3: expected a finite Φ >= 0 cm^3, got {roughness_cm3!r}'
            raise EngineError(msg)
        return math.sqrt(roughness_cm3 / self.roughness_cm3)

    def summary(self) -> dict[str, Any]:
        tvv = self.total_vibration_value_mps2
        return {'name': self.name, 'roughness_cm3': self.roughness_cm3,
                'duration_s': self.duration_s, 'spectral_radius': self.spectral_radius,
                'stable': self.stable, 'max_tvv_mps2': float(np.max(tvv)),
                'hexapod': self.hexapod, 'wheel_load_std_n': list(self.wheel_load_std_n)}


def road_inputs(config: SystemConfig, duration_s: float | None = None,
                trajectory: Any = None) -> np.ndarray:
    """Road heights (3) and rates (3) under the wheels at t_0 … t_N along the ideal path."""
    setup = _setup(config, duration_s)
    if trajectory is None:
        trajectory = _ideal_trajectory(setup)
    plant = Plant(config['plant'], config['vehicle'], config['road'],
                  component_seed(config.seed, 'plant'))
    contact_x, contact_y, cv_x, cv_y = trajectory.contact_points(
        config['vehicle'].wheel_distance_m)
    rest = plant.outputs.wheels
    sample = plant.surface.sample(contact_x, contact_y)
    road = np.empty((contact_x.shape[0] + 1, _N_ROAD))
    road[0, :3] = rest.road_height_m
    road[0, 3:] = 0.0
    road[1:, :3] = np.asarray(sample.height_m, dtype=float)
    road[1:, 3:] = (np.asarray(sample.slope_x, dtype=float) * cv_x
                    + np.asarray(sample.slope_y, dtype=float) * cv_y)
    return road


def road_response(config: SystemConfig, duration_s: float | None = None, *,
                  trajectory: Any = None, road: np.ndarray | None = None,
                  loop: ClosedLoop | None = None) -> RoadResponse:
    """The road-induced response of ``config``'s linear closed loop (module docstring).

    ``trajectory`` (:func:`~wmds_bringup.engine.ideal_trajectory`) or ``road``
    (:func:`road_inputs`) may be passed when several configurations share them.
    """
    plant_config = config['plant']
    if road is None:
        road = road_inputs(config, duration_s, trajectory)
    loop = closed_loop(config) if loop is None else loop
    radius = loop.spectral_radius()
    if radius < 1.0:
        outputs = simulate_closed_loop(loop, road)
    else:                                       # unstable: the response grows without bound
        outputs = np.full((road.shape[0], len(OUTPUTS)), np.inf)
    evaluation = dataclasses.replace(config['evaluation'], sample_rate_hz=plant_config.rate_hz,
                                     angular_input='rate')
    finite = bool(np.all(np.isfinite(outputs)))
    if finite and radius < 1.0:
        tvv = evaluate_record(outputs[:, 0:3], outputs[:, 3:5],
                              evaluation).running.total_vibration_value_mps2
    else:
        tvv = np.full(outputs.shape[0], np.inf)
    limits = hexapod_limits(plant_config.hexapod)
    # one pass over the nine hexapod columns (pose, velocity, acceleration × heave, roll, pitch)
    peaks = (np.max(np.abs(outputs[:, 5:14]), axis=0) if finite else np.full(9, np.inf)).tolist()
    hexapod = {}
    for g, (group, limit_name) in enumerate((('pose', 'stroke'), ('velocity', 'velocity'),
                                             ('acceleration', 'acceleration'))):
        limit = getattr(limits, limit_name)
        for i, dof in enumerate(('heave', 'roll', 'pitch')):
            peak = peaks[3 * g + i]
            hexapod[f'{dof}_{group}'] = {'peak': peak, 'limit': float(limit[i]),
                                         'share_of_limit': peak / float(limit[i])}
    loads = outputs[:, 14:17]
    return RoadResponse(
        name=config.name, roughness_cm3=float(config['road'].roughness_coefficient_cm3),
        duration_s=(road.shape[0] - 1) / plant_config.rate_hz, rate_hz=plant_config.rate_hz,
        outputs=outputs, spectral_radius=radius, total_vibration_value_mps2=tvv,
        hexapod=hexapod,
        wheel_load_std_n=tuple(float(v) for v in (loads.std(axis=0) if finite
                                                  else np.full(3, np.inf))))
