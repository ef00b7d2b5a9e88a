"""Time-stepping vertical vibration models of the WMDS (tyre-sprung / suspension, ST / PT).

One class covers every configuration of :class:`VerticalModelConfig`. The plant is split into

* a linear part — the element-assembled state space of :mod:`wmds_sim.core.linear`, linearised at
  the model's own static wheel load — discretised exactly (matrix exponential, zero-order hold
  of the inputs over each (sub)step), and
* nonlinear residual forces: the solid tyre law k_Ro (c_T2 Δz² + c_T1 Δz) (4.1) or the cubic
  SWIFT residual spring (6.4), both with lift-off (force ≥ 0), minus their linearisation; and,
  with a suspension, the stroke dependence of the support angle (8.64). The residuals are
  evaluated at the start of each substep and held over it (exponential Euler).

At small amplitude the residuals vanish and the model is the exact discretisation of the linear
plant; stiff modes (belt ≈ 80 Hz, wheel hop ≈ 20 Hz) are integrated exactly at any step.
The state is the deviation from the static equilibrium on a flat road, so ``reset()`` is exact;
``reset(road_height_m)`` starts in the static equilibrium on given road heights under the wheels.

Outputs follow the conventions of ``docs/vehicle-model.md`` §5: specific forces as a leveled IMU
sees them (z ≈ +9.81 m/s² at rest), the platform's horizontal acceleration included; the yaw
components of rates and angular accelerations are 0 (yaw belongs to the horizontal motion).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.linalg import expm
from scipy.signal import lfilter

from wmds_sim.core import linear as _lin
from wmds_sim.core.params import GRAVITY_MPS2, VehicleParams
from wmds_sim.core.vertical_config import VerticalModelConfig, VerticalModelError

__all__ = [
    'VerticalInputs',
    'VerticalModel',
    'VerticalModelConfig',
    'VerticalModelError',
    'VerticalOutputs',
    'build_vertical_model',
    'zero_inputs',
]


class VerticalInputs(NamedTuple):
    """Inputs of one step (each a sequence of floats); arrays of shape (N, k) for simulate()."""

    road_height_m: np.ndarray            # (3,) road height under wheels 1–3
    road_rate_mps: np.ndarray            # (3,) dz/dt of the road under each wheel
    hexapod_pose: np.ndarray             # (3,) heave m, roll rad, pitch rad (HTP rel. HBP)
    hexapod_velocity: np.ndarray         # (3,)
    hexapod_acceleration: np.ndarray     # (3,)
    tyre_force_x_n: np.ndarray           # (3,) horizontal tyre force, platform frame
    tyre_force_y_n: np.ndarray           # (3,)
    platform_acceleration_mps2: np.ndarray  # (2,) horizontal ax, ay of the platform


class VerticalOutputs(NamedTuple):
    """Outputs of one step (arrays of shape (k,), or (N, k) from simulate())."""

    subject_specific_force_mps2: np.ndarray        # (3,) leveled frame, gravity included
    subject_angular_rate_radps: np.ndarray          # (3,) roll, pitch, yaw(=0)
    subject_angular_acceleration_radps2: np.ndarray  # (3,)
    hbp_specific_force_mps2: np.ndarray             # (3,) at the CG of the HBP
    hbp_angular_rate_radps: np.ndarray              # (3,)
    hbp_angular_acceleration_radps2: np.ndarray     # (3,)
    body_pose: np.ndarray                           # (3,) HBP heave m, roll rad, pitch rad
    wheel_load_n: np.ndarray                        # (3,) tyre contact forces, ≥ 0
    suspension_stroke_m: np.ndarray                 # (3,) + compression (0 without suspension)
    tyre_deflection_m: np.ndarray                   # (3,) total rim-to-road compression


_N_INPUTS = len(_lin.INPUT_NAMES)
_INPUT_WIDTHS = (3, 3, 3, 3, 3, 3, 3, 2)


def zero_inputs() -> VerticalInputs:
    """Inputs of a vehicle standing on a flat road with the hexapod at rest."""
    return VerticalInputs(*(np.zeros(width) for width in _INPUT_WIDTHS))


def _pack(inputs: VerticalInputs) -> np.ndarray:
    try:
        u = np.concatenate(inputs, dtype=float)
    except (TypeError, ValueError) as err:
        msg = f'inputs must be a VerticalInputs of numeric sequences: {err}'
        raise VerticalModelError(msg) from None
    if u.shape != (_N_INPUTS,):
        msg = (f'inputs must hold {_N_INPUTS} values (widths {_INPUT_WIDTHS}), '
               f'got {u.size}')
        raise VerticalModelError(msg)
    return u


def _pack_record(inputs: VerticalInputs) -> np.ndarray:
    columns = []
    length = None
    for name, field, width in zip(VerticalInputs._fields, inputs, _INPUT_WIDTHS, strict=True):
        array = np.asarray(field, dtype=float)
        if array.ndim != 2 or array.shape[1] != width:
            msg = f'{name} must have shape (N, {width}), got {array.shape}'
            raise VerticalModelError(msg)
        if length is None:
            length = array.shape[0]
        elif array.shape[0] != length:
            msg = f'{name} has {array.shape[0]} samples, expected {length}'
            raise VerticalModelError(msg)
        columns.append(array)
    u = np.hstack(columns)
    if not np.all(np.isfinite(u)):
        msg = 'inputs must be finite (NaN or Inf found)'
        raise VerticalModelError(msg)
    return u


def _check_dt(dt_s: float) -> float:
    if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s) and dt_s > 0.0):
        msg = f'dt_s must be a finite number > 0 s, got {dt_s!r}'
        raise VerticalModelError(msg)
    return float(dt_s)


_KINEMATIC_ROWS = (
    ('subject_force_x', 'subject_force_y', 'subject_force_z'),
    ('subject_rate_roll', 'subject_rate_pitch', None),
    ('subject_acc_roll', 'subject_acc_pitch', None),
    ('hbp_force_x', 'hbp_force_y', 'hbp_force_z'),
    ('hbp_rate_roll', 'hbp_rate_pitch', None),
    ('hbp_acc_roll', 'hbp_acc_pitch', None),
    ('body_z', 'body_roll', 'body_pitch'),
)
_N_OUT = 30
_LOADS = slice(21, 24)


class VerticalModel:
    """Vertical dynamics of the configured WMDS; see the module docstring.

    Build with :func:`build_vertical_model`. A step costs a handful of small matrix products on
    one preallocated vector [x; u].
    """

    def __init__(self, vehicle: VehicleParams, config: VerticalModelConfig) -> None:
        if not isinstance(vehicle, VehicleParams):
            msg = f'vehicle must be a VehicleParams, got {type(vehicle).__name__}'
            raise VerticalModelError(msg)
        if not isinstance(config, VerticalModelConfig):
            msg = f'config must be a VerticalModelConfig, got {type(config).__name__}'
            raise VerticalModelError(msg)
        self.vehicle = vehicle
        self.config = config
        self.static_load_n = vehicle.static_wheel_load_n
        asm = _lin._assemble(vehicle, config, self.static_load_n)
        self._asm = asm
        a, b, inv_mass = _lin._state_matrices(asm)
        n_q = asm.mass.shape[0]
        n_x = 2 * n_q
        self._n_x = n_x
        # residual generalised forces: contact forces (3) and support forces (3)
        b_res = np.zeros((n_x, 6))
        b_res[n_q:] = inv_mass @ np.hstack([asm.tyre_generalised, asm.support_generalised])
        self._a = a
        self._b_ext = np.hstack([b, b_res])
        c_ext, d_ext = _lin._output_matrices(vehicle, config, asm, a, self._b_ext)
        lin = asm.lin
        self._deflection0 = lin.static_deflection_m
        # --- affine output map  y = CY [x; u] + DR r + y0 (rows in VerticalOutputs order) ---
        cy = np.zeros((_N_OUT, n_x + _N_INPUTS))
        dr = np.zeros((_N_OUT, 6))
        y0 = np.zeros(_N_OUT)
        row = 0
        for group in _KINEMATIC_ROWS:
            for name in group:
                if name is not None:
                    index = _lin.OUTPUT_NAMES.index(name)
                    cy[row, :n_x] = c_ext[index]
                    cy[row, n_x:] = d_ext[index, :_N_INPUTS]
                    dr[row] = d_ext[index, _N_INPUTS:]
                row += 1
        y0[2] = y0[11] = GRAVITY_MPS2
        for i in range(3):
            for offset, name, static in ((21, 'wheel_load', self.static_load_n),
                                         (24, 'stroke', 0.0),
                                         (27, 'tyre_deflection',
                                          lin.static_deflection_m + lin.sidewall_deflection_m)):
                index = _lin.OUTPUT_NAMES.index(f'{name}_{i + 1}')
                cy[offset + i, :n_x] = c_ext[index]
                cy[offset + i, n_x:] = d_ext[index, :_N_INPUTS]
                y0[offset + i] = static
            dr[21 + i, i] = 1.0          # wheel load = linear load + contact residual
        self._cy, self._dr, self._y0 = cy, dr, y0
        # --- nonlinear element map: [deflection dev (3); damping force (3); linear force
        #     deviation (3); stroke (3)] = NL [x; u] ---
        stiffness, damping = lin.stiffness_n_per_m, lin.damping_n_s_per_m
        deflection = np.hstack(asm.tyre_deflection)
        rate = np.hstack(asm.tyre_deflection_rate)
        self._nl = np.ascontiguousarray(np.vstack([
            deflection, damping * rate, stiffness * deflection + damping * rate,
            np.hstack(asm.stroke), np.hstack([np.zeros((3, n_x)), asm.radial_force])]))
        self._nonlinear = not config.linear
        self._support = (config.model == 'suspension' and config.kinematic_support
                         and not config.linear)
        if config.tyre == 'solid':
            tyre = vehicle.solid_tyre.condition(config.tyre_condition)
            self._c1 = tyre.roll_factor * tyre.linear_stiffness_n_per_m
            self._c2 = tyre.roll_factor * tyre.quadratic_stiffness_n_per_m2
            self._c3 = 0.0
        else:
            self._c1, self._c2, self._c3 = vehicle.pneumatic_tyre.residual_coefficients()
        susp = vehicle.suspension
        self._eps0 = susp.support_angle_rad
        self._tan_eps0 = math.tan(susp.support_angle_rad)
        self._deps = susp.support_angle_gradient_rad_per_m
        self._cache: dict[tuple[float, int], tuple[np.ndarray, ...]] = {}
        self._xu = np.zeros(n_x + _N_INPUTS)
        self._substeps = config.substeps
        self._dr_residual = np.ascontiguousarray(dr if self._support else dr[:, 0:3])
        self._last_dt: float | None = None

    # --- discretisation --------------------------------------------------------------------------
    def _discrete(self, dt_s: float) -> tuple[np.ndarray, ...]:
        key = (dt_s, self.config.substeps)
        cached = self._cache.get(key)
        if cached is not None:
            return cached
        h = dt_s / self.config.substeps
        n_x, n_in = self._n_x, self._b_ext.shape[1]
        block = np.zeros((n_x + n_in, n_x + n_in))
        block[:n_x, :n_x] = self._a * h
        block[:n_x, n_x:] = self._b_ext * h
        exp = expm(block)
        transition = np.ascontiguousarray(exp[:n_x, :n_x + _N_INPUTS])   # [Φ Γ]
        gamma_residual = np.ascontiguousarray(exp[:n_x, n_x + _N_INPUTS:])   # contact, support
        if not self._support:
            gamma_residual = np.ascontiguousarray(gamma_residual[:, 0:3])
        if len(self._cache) > 8:
            self._cache.clear()
        self._cache[key] = (transition, gamma_residual)
        return self._cache[key]

    # --- nonlinear residual forces ---------------------------------------------------------------
    def _residuals(self, xu: np.ndarray) -> tuple[list[float], list[float]]:
        """Residual forces (contact 3 [+ support 3]) and the contact forces (3) at [x; u].

        Plain floats: for three wheels this is several times cheaper than numpy calls.
        """
        v = (self._nl @ xu).tolist()
        c1, c2, c3, d0 = self._c1, self._c2, self._c3, self._deflection0
        static = self.static_load_n
        totals = [0.0, 0.0, 0.0]
        residual = [0.0] * (6 if self._support else 3)
        for i in range(3):
            deflection = v[i] + d0
            force = 0.0
            if deflection > 0.0:
                force = deflection * (c1 + deflection * (c2 + deflection * c3)) + v[3 + i]
                if force < 0.0:
                    force = 0.0
            totals[i] = force
            residual[i] = force - v[6 + i] - static
        if self._support:
            eps0, deps, tan0 = self._eps0, self._deps, self._tan_eps0
            for i in range(3):
                residual[3 + i] = (tan0 - math.tan(eps0 + deps * v[9 + i])) * v[12 + i]
        return residual, totals

    # --- public API ------------------------------------------------------------------------------
    def reset(self, road_height_m: object = None) -> None:
        """Static equilibrium, at rest; on a flat road (default) all deviations are zero.

        Parameters
        ----------
        road_height_m
            Road heights (3,) under wheels 1–3 (m) to start on, e.g. those under the contact
            points at ``t_0``: the state becomes the static equilibrium on them, K q = F_h h
            with q̇ = 0 (hexapod at rest, no horizontal forces), and the held inputs the road
            heights. Three contact points span a plane, so this equilibrium is a rigid-body
            displacement of the whole model: every element keeps its static deflection and
            the nonlinear residuals stay zero — it is the equilibrium of the nonlinear model
            too. Without it, a road that is not flat under the wheels at ``t_0`` starts every
            run with a transient of the sprung masses.
        """
        self._xu = np.zeros(self._n_x + _N_INPUTS)
        if road_height_m is None:
            return
        msg = f'road_height_m must be 3 finite heights in m, got {road_height_m!r}'
        try:
            heights = np.asarray(road_height_m, dtype=float)
        except (TypeError, ValueError):
            raise VerticalModelError(msg) from None
        if heights.shape != (3,) or not np.all(np.isfinite(heights)):
            raise VerticalModelError(msg)
        n_q = self._n_x // 2
        asm = self._asm
        self._xu[:n_q] = np.linalg.solve(asm.stiffness, asm.force_input[:, :3] @ heights)
        self._xu[self._n_x:self._n_x + 3] = heights

    def outputs(self) -> VerticalOutputs:
        """Outputs of the current state with the inputs held last (no time advance).

        After :meth:`reset` these are the outputs at ``t_0``, the same map :meth:`step` applies
        at the end of a step.
        """
        y = self._output(self._xu.copy())
        return VerticalOutputs(y[0:3], y[3:6], y[6:9], y[9:12], y[12:15], y[15:18], y[18:21],
                               y[21:24], y[24:27], y[27:30])

    @property
    def state(self) -> np.ndarray:
        """Copy of the state [q; q̇] (deviations from the static equilibrium)."""
        return self._xu[:self._n_x].copy()

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the state entries."""
        names = self._asm.coord_names
        return names + tuple(f'{name}_rate' for name in names)

    def step(self, inputs: VerticalInputs, dt_s: float) -> VerticalOutputs:
        """Advance by ``dt_s`` with the inputs held over the step; outputs at the step's end."""
        if dt_s != self._last_dt:
            self._set_dt(dt_s)
        try:
            u = np.concatenate(inputs)
        except (TypeError, ValueError):
            u = _pack(inputs)     # raises the descriptive error
        if u.shape != (_N_INPUTS,):
            u = _pack(inputs)
        y = self._advance(u)
        return VerticalOutputs(y[0:3], y[3:6], y[6:9], y[9:12], y[12:15], y[15:18], y[18:21],
                               y[21:24], y[24:27], y[27:30])

    def _advance(self, u: np.ndarray) -> np.ndarray:
        """One step with the packed inputs ``u``; returns the 30 outputs."""
        xu = self._xu
        n_x = self._n_x
        xu[n_x:] = u
        transition = self._transition
        if self._nonlinear:
            gamma = self._gamma_residual
            for _ in range(self._substeps):
                # exponential Heun: predict with the residual held, correct with the mean of
                # the residuals at both ends (second order in the substep)
                start, _ = self._residuals(xu)
                free = transition @ xu
                xu[:n_x] = free + gamma @ start
                end, _ = self._residuals(xu)
                mean = np.add(start, end)
                mean *= 0.5
                free += gamma @ mean
                xu[:n_x] = free
            return self._output(xu)
        for _ in range(self._substeps):
            xu[:n_x] = transition @ xu
        return self._output(xu)

    def _output(self, xu: np.ndarray) -> np.ndarray:
        """The 30 outputs of [x; u]."""
        if self._nonlinear:
            residual, totals = self._residuals(xu)
            y = self._cy @ xu
            y += self._dr_residual @ residual
            y += self._y0
            y[21:24] = totals       # exact contact forces (the affine map adds round-off)
            return y
        y = self._cy @ xu
        y += self._y0
        loads = y[21:24]
        np.maximum(loads, 0.0, out=loads)
        return y

    def linear_discrete(self, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The linear model of one step: ``(phi, gamma, output)``.

        ``x' = phi x + gamma u`` with the inputs ``u`` (packed in :class:`VerticalInputs` order)
        held over the step, and the deviations of the 30 outputs (:class:`VerticalOutputs`
        order, three rows a field) from their static values ``output @ [x'; u]``. For a
        nonlinear configuration this is its linearisation at the static load (the residual
        forces vanish to first order there); wheel loads are not clipped at zero.
        """
        transition, _ = self._discrete(_check_dt(dt_s))
        n_x = self._n_x
        return (transition[:, :n_x].copy(), transition[:, n_x:].copy(), self._cy.copy())

    def _set_dt(self, dt_s: float) -> None:
        self._transition, self._gamma_residual = self._discrete(_check_dt(dt_s))
        self._last_dt = dt_s

    def simulate(self, inputs: VerticalInputs, dt_s: float) -> VerticalOutputs:
        """Run a whole record from the current state; fields of ``inputs`` have shape (N, k).

        Linear configurations (``linear: true``, one substep) use the exact discretisation as a
        modal recursion filtered with :func:`scipy.signal.lfilter`, which agrees with repeated
        :meth:`step` to round-off; the others loop over :meth:`step`. The model state advances to
        the end of the record.
        """
        u = _pack_record(inputs)
        dt_s = _check_dt(dt_s)
        if self._nonlinear or self.config.substeps != 1:
            return self._simulate_loop(u, dt_s)
        return self._simulate_linear(u, dt_s)

    def _simulate_loop(self, u: np.ndarray, dt_s: float) -> VerticalOutputs:
        if dt_s != self._last_dt:
            self._set_dt(dt_s)
        y = np.empty((u.shape[0], _N_OUT))
        advance = self._advance
        for k in range(u.shape[0]):
            y[k] = advance(u[k])
        return _split_record(y)

    def _simulate_linear(self, u: np.ndarray, dt_s: float) -> VerticalOutputs:
        transition, _ = self._discrete(dt_s)
        n_x = self._n_x
        n_samples = u.shape[0]
        phi, gamma = transition[:, :n_x], transition[:, n_x:]
        eigenvalues, vectors = np.linalg.eig(phi)
        inverse = np.linalg.inv(vectors)
        drive = (u @ gamma.T) @ inverse.T                  # modal inputs g[n], (N, n_x)
        modal = np.empty_like(drive)
        for k, value in enumerate(eigenvalues):
            # z[n] = λ z[n−1] + g[n−1]: modal state before step n (zero initial state)
            modal[:, k] = lfilter([0.0, 1.0], [1.0, -value], drive[:, k])
        z0 = inverse @ self._xu[:n_x]
        if np.any(z0):
            modal += eigenvalues[np.newaxis, :] ** np.arange(n_samples)[:, np.newaxis] * z0
        states = np.real((modal * eigenvalues + drive) @ vectors.T)   # state after step n
        y = np.hstack([states, u]) @ self._cy.T + self._y0
        np.maximum(y[:, _LOADS], 0.0, out=y[:, _LOADS])
        if n_samples:
            self._xu[:n_x] = states[-1]
            self._xu[n_x:] = u[-1]
        return _split_record(y)


def _split_record(y: np.ndarray) -> VerticalOutputs:
    return VerticalOutputs(*(y[:, k:k + 3] for k in range(0, _N_OUT, 3)))


def build_vertical_model(vehicle: VehicleParams, config: VerticalModelConfig) -> VerticalModel:
    """Build the vertical model of ``config`` for ``vehicle``, at static equilibrium."""
    return VerticalModel(vehicle, config)
