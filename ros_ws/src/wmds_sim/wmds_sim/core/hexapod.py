"""Hexapod actuator model of the Mevea 1200E (dissertation §7.3.1, digest §1.4 and §4.2).

Signal chain per degree of freedom (DoF), following Fig. 7-6 with the kinematics collapsed by
(7.10) (set/actual pose difference ≤ 25 mm ⇒ kinematic coupling ≤ 0.01, §7.3.1.2):

    set-point → stroke clip → sample-and-hold (input rate) → dead time (ring buffer)
              → saturated cascade (position P → speed PI + pre-filter → current loop) → pose

The cascade in its structural form (normalised to DoF units, so the PI output is an acceleration
command and J_red/(η k_T) cancels)::

    v_ref  = V_Pos (l_set - l)                       position P controller   [velocity limit]
    T_n v_f' = v_ref - v_f                            pre-filter (7.8), T_n = 2 T_P ζ²
    a_cmd  = K (x_I + T_n (v_f - v)),  x_I' = v_f - v speed PI (7.6), K = 1/(4 T_P² ζ³)
                                                                                [accel. limit]
    2 T_P a' = a_cmd - a                              current loop (7.5)
    v' = a,  l' = v

Without saturation its transfer function l/l_set is exactly (7.9)
``V_Pos / (8T_P³ζ³s⁴ + 4T_P²ζ³s³ + 2T_Pζ²s² + s + V_Pos)`` (the pre-filter cancels the PI zero).

Discretisation is exact: every operating mode (linear; velocity reference saturated;
acceleration command saturated, with the PI integrator frozen — conditional integration, so
nothing winds up; both) is a linear system whose zero-order-hold discretisation at the internal
rate is precomputed with the matrix exponential. While no limit is touched the response is the
ZOH of (7.9) to machine precision. The mode is chosen at the start of every internal step; on top
of that the velocity, acceleration and stroke of the state are projected onto their limits (a
hard end stop), so the limits hold at every internal sample. Each limit that acts is reported
per DoF as ``LIMIT_*`` bits (the ``HexapodState.msg`` convention) and counted.

Pod lengths are computed from the actual pose by inverse kinematics of an *illustrative*
geometry (``HexapodGeometryConfig``): plausible radii and joint angles, not Mevea's CAD.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from scipy.linalg import expm

from .schema import ConfigError, param

__all__ = [
    'DOF_NAMES',
    'LIMIT_ACCELERATION',
    'LIMIT_NONE',
    'LIMIT_STROKE',
    'LIMIT_VELOCITY',
    'HeaveRollPitchLimits',
    'Hexapod',
    'HexapodConfig',
    'HexapodError',
    'HexapodGeometryConfig',
    'HexapodState',
    'actuator_transfer_function',
    'hexapod_limits',
    'pod_lengths',
    'quaternion_from_rpy',
    'rpy_from_quaternion',
]

DOF_NAMES = ('surge', 'sway', 'heave', 'roll', 'pitch', 'yaw')
"""Order of the six DoFs in every array of this module (m for the first three, then rad)."""

LIMIT_NONE = 0
LIMIT_STROKE = 1
LIMIT_VELOCITY = 2
LIMIT_ACCELERATION = 4

_DEG = math.pi / 180.0
_LIMIT_BITS = np.array([[LIMIT_STROKE], [LIMIT_VELOCITY], [LIMIT_ACCELERATION]], dtype=np.uint8)
_N_STATES = 5  # l, v, a, x_I, v_f
_L, _V, _A, _XI, _VF = range(_N_STATES)


class HexapodError(ValueError):
    """An argument of the hexapod model is invalid; the message names it."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class HexapodGeometryConfig:
    """Joint layout for the inverse kinematics (illustrative, not the Mevea 1200E drawing)."""

    base_radius_m: float = param(
        0.75, unit='m', gt=0.0, doc='radius of the bottom-plate joint circle',
        source='docs/hexapod-and-platform.md#kinematics (illustrative)')
    top_radius_m: float = param(
        0.55, unit='m', gt=0.0, doc='radius of the top-plate joint circle',
        source='docs/hexapod-and-platform.md#kinematics (illustrative)')
    base_half_angle_rad: float = param(
        15.0 * _DEG, unit='rad', ge=0.0, lt=math.pi / 3,
        doc='half angle between the two base joints of a pair (pairs at 0, 120, 240 deg)',
        source='docs/hexapod-and-platform.md#kinematics (illustrative)')
    top_half_angle_rad: float = param(
        15.0 * _DEG, unit='rad', ge=0.0, lt=math.pi / 3,
        doc='half angle between the two top joints of a pair (pairs at 60, 180, 300 deg)',
        source='docs/hexapod-and-platform.md#kinematics (illustrative)')
    neutral_height_m: float = param(
        0.60, unit='m', gt=0.0, doc='height of the top joint plane above the base joint plane',
        source='docs/hexapod-and-platform.md#kinematics (illustrative)')


@dataclasses.dataclass(frozen=True, kw_only=True)
class HexapodConfig:
    """Configuration section ``plant.hexapod``. Arrays are ordered as :data:`DOF_NAMES`."""

    time_constant_p_s: float = param(
        0.45e-3, unit='s', gt=0.0, doc='summed small time constant T_P of the current loop',
        source='dissertation §7.3.1.1 (from the 1.1e3 rad/s current-loop limit)')
    zeta: float = param(
        2.0, gt=1.0, doc='symmetric-optimum time-constant factor of the speed loop',
        source='dissertation §7.3.1.1, (7.6)')
    position_gain_per_s: float = param(
        116.0, unit='1/s', gt=0.0, doc='position controller gain V_Pos',
        source='dissertation §7.3.1.1')
    dead_time_s: float = param(
        0.020, unit='s', ge=0.0, le=1.0, doc='true dead time between set-point and actuators',
        source='dissertation §7.3.1.3 (design value; manufacturers quote about 10 ms)')
    input_rate_hz: float = param(
        500.0, unit='Hz', gt=0.0, doc='sample-and-hold rate of the pose set-point interface',
        source='docs/hexapod-and-platform.md#sample-rates (n.g. in the dissertation)')
    internal_rate_hz: float = param(
        10000.0, unit='Hz', gt=0.0,
        doc='internal rate of the exact discretisation, limit checks and dead time',
        source='docs/hexapod-and-platform.md#sample-rates')
    stroke_limit: tuple[float, float, float, float, float, float] = param(
        (0.25, 0.25, 0.15, 15.0 * _DEG, 17.7 * _DEG, 20.0 * _DEG), unit='m | rad', gt=0.0,
        doc='symmetric stroke limit per DoF',
        source='digest §1.4 (tilt [D]); others docs/hexapod-and-platform.md#limits')
    velocity_limit: tuple[float, float, float, float, float, float] = param(
        (0.30, 0.30, 0.150, 25.0 * _DEG, 25.0 * _DEG, 25.0 * _DEG), unit='m/s | rad/s', gt=0.0,
        doc='symmetric velocity limit per DoF',
        source='dissertation §8.8.3 (heave 150 mm/s); others docs/hexapod-and-platform.md#limits')
    acceleration_limit: tuple[float, float, float, float, float, float] = param(
        (7.0, 7.0, 7.0, 100.0 * _DEG, 170.0 * _DEG, 170.0 * _DEG), unit='m/s^2 | rad/s^2',
        gt=0.0, doc='symmetric acceleration limit per DoF',
        source='dissertation §8.8.3 (pitch 170 deg/s^2), §7.6.3/§8.8.3 (roll < 102 deg/s^2 [D]);'
        ' others docs/hexapod-and-platform.md#limits')
    geometry: HexapodGeometryConfig = param(
        HexapodGeometryConfig, doc='joint layout for the pod lengths (illustrative)',
        source='docs/hexapod-and-platform.md#kinematics')

    def __post_init__(self) -> None:
        if self.input_rate_hz > self.internal_rate_hz:
            msg = (f'input_rate_hz: must be <= internal_rate_hz ({self.internal_rate_hz!r} Hz),'
                   f' got {self.input_rate_hz!r} Hz')
            raise ConfigError(msg)
        fastest_pole_per_s = 1.0 / (2.0 * self.time_constant_p_s)
        if self.internal_rate_hz * 2.0 * math.pi < fastest_pole_per_s:
            minimum_hz = fastest_pole_per_s / (2 * math.pi)
            msg = (f'internal_rate_hz: must resolve the current loop (>= {minimum_hz:.0f} Hz for '
                   f'time_constant_p_s={self.time_constant_p_s!r} s), '
                   f'got {self.internal_rate_hz!r} Hz')
            raise ConfigError(msg)



class HeaveRollPitchLimits(NamedTuple):
    """Symmetric (±) limits of heave (m), roll and pitch (rad), in that order, of one hexapod.

    The three DoFs the vertical-dynamics controller acts on and the evaluation checks; built by
    :func:`hexapod_limits` from the limits the plant enforces, so there is one set of numbers.
    """

    stroke: tuple[float, float, float]
    """m, rad, rad"""
    velocity: tuple[float, float, float]
    """m/s, rad/s, rad/s"""
    acceleration: tuple[float, float, float]
    """m/s², rad/s², rad/s²"""


def hexapod_limits(config: HexapodConfig) -> HeaveRollPitchLimits:
    """Heave, roll and pitch entries of ``config``'s stroke, velocity and acceleration limits."""
    def heave_roll_pitch(values: tuple[float, ...]) -> tuple[float, float, float]:
        return float(values[2]), float(values[3]), float(values[4])

    return HeaveRollPitchLimits(stroke=heave_roll_pitch(config.stroke_limit),
                                velocity=heave_roll_pitch(config.velocity_limit),
                                acceleration=heave_roll_pitch(config.acceleration_limit))

@dataclasses.dataclass(frozen=True)
class HexapodState:
    """Actual hexapod state after one step; arrays ordered as :data:`DOF_NAMES`.

    Angles are the roll/pitch/yaw (ISO 8855 z-y-x) angles of the top plate relative to the bottom
    plate; their rates are angle rates (the decoupled-DoF model of §7.3.1.2).
    """

    pose: np.ndarray
    """actual relative pose, m and rad"""
    velocity: np.ndarray
    """actual relative velocity, m/s and rad/s"""
    acceleration: np.ndarray
    """actual relative acceleration, m/s² and rad/s²"""
    pod_lengths_m: np.ndarray
    """actuator (joint-to-joint) lengths of the illustrative geometry, m"""
    saturation: np.ndarray
    """``LIMIT_*`` bits per DoF that acted during this step (uint8)"""
    setpoint_held: np.ndarray
    """set-point after stroke clip and sample-and-hold, before the dead time, m and rad"""


def actuator_transfer_function(config: HexapodConfig) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator (descending powers of s) of the actuator dynamics (7.9)."""
    tp, zeta, gain = config.time_constant_p_s, config.zeta, config.position_gain_per_s
    den = np.array([8 * tp**3 * zeta**3, 4 * tp**2 * zeta**3, 2 * tp * zeta**2, 1.0, gain])
    return np.array([gain]), den


def _joint_positions(geometry: HexapodGeometryConfig) -> tuple[np.ndarray, np.ndarray]:
    """Base and top joint positions (3, 6): base in the base frame, top in the top-plate frame.

    Leg k joins base joint k to top joint k; both frames have their origin on the axis, the top
    frame in the top joint plane (the pivot of the rotations).
    """
    base_angles, top_angles = [], []
    for pair in range(3):
        centre = pair * 2.0 * math.pi / 3.0
        base_angles += [centre + geometry.base_half_angle_rad,
                        centre + 2.0 * math.pi / 3.0 - geometry.base_half_angle_rad]
        top_angles += [centre + math.pi / 3.0 - geometry.top_half_angle_rad,
                       centre + math.pi / 3.0 + geometry.top_half_angle_rad]
    base_angles_arr, top_angles_arr = np.array(base_angles), np.array(top_angles)
    base = np.vstack([geometry.base_radius_m * np.cos(base_angles_arr),
                      geometry.base_radius_m * np.sin(base_angles_arr),
                      np.zeros(6)])
    top = np.vstack([geometry.top_radius_m * np.cos(top_angles_arr),
                     geometry.top_radius_m * np.sin(top_angles_arr),
                     np.zeros(6)])
    return base, top


def _rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation matrix R = Rz(yaw) Ry(pitch) Rx(roll) (ISO 8855 / REP 103 z-y-x angles)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def quaternion_from_rpy(roll: float, pitch: float,
                        yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of the z-y-x angles, R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def rpy_from_quaternion(x: float, y: float, z: float, w: float, *,
                        tolerance: float = 1e-3) -> tuple[float, float, float]:
    """The z-y-x angles (roll, pitch, yaw) of a unit quaternion (x, y, z, w).

    Raises
    ------
    HexapodError
        If the quaternion's norm deviates from 1 by more than ``tolerance`` (not a rotation; a
        zero quaternion is a common symptom of an unset message field).
    """
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not abs(norm - 1.0) <= tolerance:
        msg = f'orientation: expected a unit quaternion, got norm {norm!r}'
        raise HexapodError(msg)
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def pod_lengths(pose: np.ndarray, geometry: HexapodGeometryConfig) -> np.ndarray:
    """Inverse kinematics: the six joint-to-joint lengths (m) for a pose relative to neutral.

    Parameters
    ----------
    pose
        (surge, sway, heave) in m and (roll, pitch, yaw) in rad of the top plate relative to its
        neutral pose, the rotation about the centre of the top joint plane.
    geometry
        Joint layout.
    """
    base, top = _joint_positions(geometry)
    return _pod_lengths(np.asarray(pose, dtype=float), base, top, geometry.neutral_height_m)


def _pod_lengths(pose: np.ndarray, base: np.ndarray, top: np.ndarray,
                 neutral_height_m: float) -> np.ndarray:
    rotation = _rotation(pose[3], pose[4], pose[5])
    centre = np.array([pose[0], pose[1], pose[2] + neutral_height_m])
    legs = rotation @ top + centre[:, None] - base
    return np.sqrt(np.einsum('ij,ij->j', legs, legs))


def _zoh(a_matrix: np.ndarray, b_matrix: np.ndarray,
         step_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation via the augmented matrix exponential."""
    n, m = b_matrix.shape
    augmented = np.zeros((n + m, n + m))
    augmented[:n, :n] = a_matrix * step_s
    augmented[:n, n:] = b_matrix * step_s
    exponential = expm(augmented)
    return exponential[:n, :n], exponential[:n, n:]


def _mode_matrices(config: HexapodConfig, step_s: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH transition and input matrices of the four modes, stacked: (4, 5, 5) and (4, 5, 3).

    Mode bit 0: velocity reference saturated; bit 1: acceleration command saturated.
    Inputs: (l_set, saturated velocity reference, saturated acceleration command).
    """
    tp, zeta, gain = config.time_constant_p_s, config.zeta, config.position_gain_per_s
    t_n = 2.0 * tp * zeta**2
    k_speed = 1.0 / (4.0 * tp**2 * zeta**3)
    phis, gammas = [], []
    for mode in range(4):
        velocity_saturated, acceleration_saturated = bool(mode & 1), bool(mode & 2)
        a_m = np.zeros((_N_STATES, _N_STATES))
        b_m = np.zeros((_N_STATES, 3))
        a_m[_L, _V] = 1.0
        a_m[_V, _A] = 1.0
        if acceleration_saturated:
            a_m[_A, _A] = -1.0 / (2 * tp)
            b_m[_A, 2] = 1.0 / (2 * tp)
        else:
            a_m[_A, _XI] = k_speed / (2 * tp)
            a_m[_A, _VF] = k_speed * t_n / (2 * tp)
            a_m[_A, _V] = -k_speed * t_n / (2 * tp)
            a_m[_A, _A] = -1.0 / (2 * tp)
            a_m[_XI, _VF] = 1.0
            a_m[_XI, _V] = -1.0
        a_m[_VF, _VF] = -1.0 / t_n
        if velocity_saturated:
            b_m[_VF, 1] = 1.0 / t_n
        else:
            a_m[_VF, _L] = -gain / t_n
            b_m[_VF, 0] = gain / t_n
        phi, gamma = _zoh(a_m, b_m, step_s)
        phis.append(phi)
        gammas.append(gamma)
    return np.array(phis), np.array(gammas)


class Hexapod:
    """Six decoupled, saturated actuator DoFs with sample-and-hold and a true dead time.

    Parameters
    ----------
    config
        The ``plant.hexapod`` section.
    step_s
        Fixed step of :meth:`step` (the plant step), s. It must be an integer multiple of the
        internal step ``1 / config.internal_rate_hz``.
    """

    def __init__(self, config: HexapodConfig, step_s: float) -> None:
        if not (math.isfinite(step_s) and step_s > 0.0):
            msg = f'step_s: must be a finite time > 0 s, got {step_s!r} s'
            raise HexapodError(msg)
        substeps = round(step_s * config.internal_rate_hz)
        if substeps < 1 or abs(substeps / config.internal_rate_hz - step_s) > 1e-9 * step_s:
            msg = (f'step_s: must be an integer multiple of 1/internal_rate_hz '
                   f'({1.0 / config.internal_rate_hz!r} s), got {step_s!r} s')
            raise HexapodError(msg)
        self.config = config
        self.step_s = float(step_s)
        self.substeps = substeps
        self.internal_step_s = step_s / substeps
        self.delay_samples = round(config.dead_time_s / self.internal_step_s)
        self.effective_dead_time_s = self.delay_samples * self.internal_step_s
        """dead time actually applied: the configured one rounded to the internal step, s"""
        self._stroke = np.array(config.stroke_limit)
        self._vmax = np.array(config.velocity_limit)
        self._amax = np.array(config.acceleration_limit)
        self._gain = config.position_gain_per_s
        self._t_n = 2.0 * config.time_constant_p_s * config.zeta**2
        self._k_speed = 1.0 / (4.0 * config.time_constant_p_s**2 * config.zeta**3)
        self._phi_modes, self._gamma_modes = _mode_matrices(config, self.internal_step_s)
        self._transition_lists = np.concatenate(
            [self._phi_modes, self._gamma_modes], axis=2).tolist()
        self._build_linear_horizon()
        self._base_joints, self._top_joints = _joint_positions(config.geometry)
        self._buffer_length = self.delay_samples + substeps
        self._ticks_per_step = np.arange(substeps)
        self.reset()

    def _build_linear_horizon(self) -> None:
        """Precompute the linear-mode trajectory of one plant step as one matrix.

        With ``z = [x_0; u_0 .. u_{N-1}]`` (5 + N rows, one column per DoF), the states at every
        internal sample are ``X_i = P^i x_0 + sum_{j<i} P^(i-1-j) G u_j``. ``self._horizon``
        maps ``z`` to the signals the limits apply to (velocity reference and acceleration
        command at the start of every internal step; velocity, acceleration and position at its
        end) followed by the final state, so a step that touches no limit costs one small
        matrix product and one comparison.
        """
        n = self.substeps
        phi, gamma = self._phi_modes[0], self._gamma_modes[0][:, 0]
        powers = np.empty((n + 1, _N_STATES, _N_STATES))
        powers[0] = np.eye(_N_STATES)
        for i in range(1, n + 1):
            powers[i] = phi @ powers[i - 1]
        convolution = np.zeros((n + 1, _N_STATES, n))
        for i in range(1, n + 1):
            for j in range(i):
                convolution[i, :, j] = powers[i - 1 - j] @ gamma
        states = np.concatenate([powers, convolution], axis=2)  # (N+1, 5, 5+N)
        selector_u = np.zeros((n, _N_STATES + n))
        selector_u[:, _N_STATES:] = np.eye(n)
        starts = states[:-1]
        velocity_reference = self._gain * (selector_u - starts[:, _L])
        acceleration_command = self._k_speed * (
            starts[:, _XI] + self._t_n * (starts[:, _VF] - starts[:, _V]))
        ends = states[1:]
        self._horizon = np.vstack([velocity_reference, acceleration_command, ends[:, _V],
                                   ends[:, _A], ends[:, _L], states[-1]])
        self._horizon_limits = np.vstack([np.tile(self._vmax, (n, 1)), np.tile(self._amax, (n, 1)),
                                          np.tile(self._vmax, (n, 1)), np.tile(self._amax, (n, 1)),
                                          np.tile(self._stroke, (n, 1))])
        self._signal_rows = 5 * n
        self._stacked = np.zeros((_N_STATES + n, 6))

    def reset(self, pose: np.ndarray | None = None) -> None:
        """Rest at ``pose`` (default neutral) with the set-point history equal to it."""
        start = np.zeros(6) if pose is None else self._checked_pose(pose, 'pose')
        start = np.clip(start, -self._stroke, self._stroke)
        self._x = np.zeros((_N_STATES, 6))
        self._x[_L] = start
        # In equilibrium v_f = 0 and a_cmd = 0, so x_I = 0 as well.
        self._held = start.copy()
        self._buffer = np.tile(start, (self._buffer_length, 1))
        self._tick = 0
        self._next_sample = 0
        self.saturation_counts = np.zeros((3, 6), dtype=np.int64)
        """plant steps with the stroke, velocity, acceleration limit active (rows) per DoF"""
        self.state = HexapodState(
            pose=start.copy(), velocity=np.zeros(6), acceleration=np.zeros(6),
            pod_lengths_m=_pod_lengths(start, self._base_joints, self._top_joints,
                                       self.config.geometry.neutral_height_m),
            saturation=np.zeros(6, dtype=np.uint8), setpoint_held=start.copy())

    @staticmethod
    def _checked_pose(pose: np.ndarray, name: str) -> np.ndarray:
        values = np.asarray(pose, dtype=float)
        if values.shape != (6,):
            msg = (f'{name}: expected 6 values (surge, sway, heave, roll, pitch, yaw), '
                   f'got shape {values.shape!r}')
            raise HexapodError(msg)
        if not np.all(np.isfinite(values)):
            msg = f'{name}: must be finite, got {values.tolist()!r} (m, rad)'
            raise HexapodError(msg)
        return values

    def step(self, setpoint: np.ndarray, dt_s: float) -> HexapodState:
        """Advance by one plant step with the pose set-point ``setpoint`` (m, rad).

        The set-point is the value present at the hexapod interface during ``[t, t + dt_s)``; it
        is clipped to the stroke (reported as ``LIMIT_STROKE``), sampled at the input rate,
        delayed by the dead time and fed to the actuators.
        """
        if dt_s != self.step_s and abs(dt_s - self.step_s) > 1e-9 * self.step_s:
            msg = f'dt_s: this hexapod was built for steps of {self.step_s!r} s, got {dt_s!r} s'
            raise HexapodError(msg)
        command = self._checked_pose(setpoint, 'setpoint')
        flags = np.zeros(6, dtype=np.uint8)
        clipped = np.clip(command, -self._stroke, self._stroke)
        flags[clipped != command] |= LIMIT_STROKE
        inputs = self._sample_hold_and_delay(clipped)
        stacked = self._stacked
        stacked[:_N_STATES] = self._x
        stacked[_N_STATES:] = inputs
        trajectory = self._horizon @ stacked
        signals = trajectory[:self._signal_rows]
        if np.less_equal(np.abs(signals), self._horizon_limits).all():
            self._x = trajectory[self._signal_rows:].copy()
        else:
            self._step_saturated(inputs, flags)
        x = self._x
        self.saturation_counts += (flags[None, :] & _LIMIT_BITS) != 0
        pose = x[_L].copy()
        self.state = HexapodState(
            pose=pose, velocity=x[_V].copy(), acceleration=x[_A].copy(),
            pod_lengths_m=_pod_lengths(pose, self._base_joints, self._top_joints,
                                       self.config.geometry.neutral_height_m),
            saturation=flags, setpoint_held=self._held.copy())
        return self.state

    def linear_step_model(self, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One DoF's linear-mode plant step as matrices, and which command each tick sees.

        Returns ``(transition, tick_gamma, sources)``: the state (l, v, a, x_I, v_f) after a plant
        step is ``transition @ x + sum_j tick_gamma[j] * c[sources[k, j]]`` while no limit acts,
        where ``c[i]`` is the set-point passed to :meth:`step` number ``i`` and ``sources[k, j]``
        (shape ``(steps, substeps)``) is the step whose set-point internal tick ``j`` of step
        ``k`` applies after the interface's sample-and-hold and the dead time (``-1``: the rest
        pose before the first sample). The sources come from running this hexapod's own
        sample-and-hold on a copy, so they follow it exactly; rows of the state: pose 0,
        velocity 1, acceleration 2.
        """
        n = self.substeps
        phi, gamma = self._phi_modes[0], self._gamma_modes[0][:, 0]
        powers = [np.eye(_N_STATES)]
        for _ in range(n):
            powers.append(phi @ powers[-1])
        tick_gamma = np.array([powers[n - 1 - j] @ gamma for j in range(n)])
        probe = Hexapod(self.config, self.step_s)
        sources = np.empty((steps, n), dtype=np.int64)
        for k in range(steps):
            # encode the step index (the rest pose reads 0, hence the offset of one)
            sources[k] = probe._sample_hold_and_delay(np.full(6, k + 1.0))[:, 0].astype(
                np.int64) - 1
        return powers[n], tick_gamma, sources

    def _sample_hold_and_delay(self, command: np.ndarray) -> np.ndarray:
        """Held set-points of this step's internal ticks, written to and read from the ring buffer.

        The interface samples at t = m / input_rate_hz; a sample is taken at the first internal
        tick at or after that instant (jitter < one internal step), holding the command present
        during this plant step.
        """
        n = self.substeps
        first_tick, end_tick = self._tick, self._tick + n
        rate_per_tick = self.config.input_rate_hz * self.internal_step_s
        rows = np.empty((n, 6))
        sample_tick = math.ceil(self._next_sample / rate_per_tick - 1e-9)
        if sample_tick < end_tick:
            split = sample_tick - first_tick
            rows[:split] = self._held
            rows[split:] = command
            self._held = command.copy()
            # Next sampling instant after the end of this step.
            self._next_sample = math.floor(end_tick * rate_per_tick - 1e-9) + 1
        else:
            rows[:] = self._held
        length = self._buffer_length
        write = (first_tick + self._ticks_per_step) % length
        self._buffer[write] = rows
        read = (first_tick + self._ticks_per_step - self.delay_samples) % length
        self._tick = end_tick
        return self._buffer[read]

    def _step_saturated(self, inputs: np.ndarray, flags: np.ndarray) -> None:
        """Internal-step loop with mode selection and state projection; updates ``flags``.

        Only the DoFs whose linear trajectory touched a limit are stepped here (plain floats:
        one DoF has five states, too few for numpy to pay off); the others keep the exact
        linear result.
        """
        stacked = self._stacked
        trajectory = self._horizon @ stacked
        signals = trajectory[:self._signal_rows]
        linear_ok = np.less_equal(np.abs(signals), self._horizon_limits).all(axis=0)
        final = trajectory[self._signal_rows:].copy()
        for dof in np.flatnonzero(~linear_ok).tolist():
            state, bits = self._step_dof(dof, stacked[:_N_STATES, dof].tolist(),
                                         inputs[:, dof].tolist())
            final[:, dof] = state
            flags[dof] |= bits
        self._x = final

    def _step_dof(self, dof: int, x: list[float], inputs: list[float]) -> tuple[list[float], int]:
        """Saturated internal steps of one DoF; returns the final state and the limit bits."""
        gain, k_speed, t_n = self._gain, self._k_speed, self._t_n
        stroke = float(self._stroke[dof])
        vmax = float(self._vmax[dof])
        amax = float(self._amax[dof])
        transitions = self._transition_lists
        bits = 0
        for u in inputs:
            velocity_reference = gain * (u - x[_L])
            acceleration_command = k_speed * (x[_XI] + t_n * (x[_VF] - x[_V]))
            mode = 0
            if abs(velocity_reference) > vmax:
                mode |= 1
                bits |= LIMIT_VELOCITY
            if abs(acceleration_command) > amax:
                mode |= 2
                bits |= LIMIT_ACCELERATION
            x0, x1, x2, x3, x4 = x
            cv = math.copysign(vmax, velocity_reference)
            ca = math.copysign(amax, acceleration_command)
            x = [r[0] * x0 + r[1] * x1 + r[2] * x2 + r[3] * x3 + r[4] * x4
                 + r[5] * u + r[6] * cv + r[7] * ca for r in transitions[mode]]
            # Hard limits on the state: end stop, motor speed limit, torque limit.
            if abs(x[_L]) > stroke:
                # The end stop takes the drive force: motion towards it vanishes and the speed
                # integrator is reset to the value that commands no acceleration (clamping
                # anti-wind-up), so the drive does not keep pushing into the stop.
                bits |= LIMIT_STROKE
                x[_L] = math.copysign(stroke, x[_L])
                if x[_V] * x[_L] > 0.0:
                    x[_V] = 0.0
                if x[_A] * x[_L] >= 0.0:
                    x[_A] = 0.0
                    x[_XI] = -t_n * (x[_VF] - x[_V])
            if abs(x[_V]) > vmax:
                bits |= LIMIT_VELOCITY
                if x[_A] * x[_V] > 0.0:
                    x[_A] = 0.0
                x[_V] = math.copysign(vmax, x[_V])
            if abs(x[_A]) > amax:
                bits |= LIMIT_ACCELERATION
                x[_A] = math.copysign(amax, x[_A])
        return x, bits
