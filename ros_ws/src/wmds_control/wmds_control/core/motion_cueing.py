"""Classical washout motion cueing for the WMDS: scaling, tilt coordination, translation, washout.

The dissertation uses Betz's MCA (2014) but prints none of its parameters (digest §6, §10 item 8).
This module implements a classical washout of the same structure (§2.3.1) with the parameters
derived in ``docs/motion.md``:

1. **Scaling.** The vehicle's horizontal acceleration (vehicle frame, x forward, y left) is
   multiplied by the constant ``scaling`` (0.5 / 0.7 / 1, §2.3.1); this scaled specific force is
   the *cue target* the washout approximates (``ref_force``; the cue error is measured from it).
2. **Tilt coordination.** A 2nd-order low-pass of the scaled specific force gives the target tilt
   ``pitch* = -asin(f_x/g)``, ``roll* = asin(f_y·/g)`` (ISO 8855: pitch positive nose down, roll
   positive right side down; a forward acceleration tilts nose up). A second-order limiter keeps
   the tilt rate and acceleration of each axis within the rotational perception thresholds,
   6 °/s and 6 °/s² (Betz, §2.4.3).
3. **Translation.** The part of the intended specific force that the (limited) tilt does not
   deliver goes through a 2nd- or 3rd-order high-pass and becomes the platform acceleration.
4. **Yaw.** The platform yaws with ``yaw_scaling`` × the vehicle yaw rate (a WMDS can rotate
   without limit); the translational demand is rotated into the floor frame with this yaw.
5. **Position washout** (floor frame): a position/velocity feedback towards the centre whose
   acceleration is saturated below the translational perception threshold (0.2 m/s², §2.4.3),
   plus a **hard boundary guard**: the outward acceleration is limited to the constant
   deceleration that stops the platform exactly at the boundary minus a margin, ``v_n²/(2 d)``.
   A constant deceleration keeps this quantity invariant, so the guard is continuous in the
   state (no jumps) and, within the platform's acceleration capability, never lets the platform
   leave the area. Before the guard, a **direction-rate limit** (the trajectory method against
   singular wheel states, §8.8.4.2, docs/motion.md §2.6; off by default) caps the sideways
   part of the demand so that no wheel's velocity turns faster than
   ``direction_rate_limit_radps``: a washout
   reversal then passes through zero velocity along each wheel's line instead of sweeping the
   wheels round their standstill at the steering-rate limit. Online (the ``motion_cueing``
   node) the washout, the limit and the guard act on the *measured* platform state
   (``step(..., platform=PlatformState)`` from the odometry); offline
   the cueing integrates its own ideal platform, and feeding those states back reproduces it.
6. **Commanded specific force** (``cue_force``): the horizontal specific force the commanded
   platform acceleration and tilt produce at the subject, in the subject frame,
   ``f = R^T(roll, pitch)·(a_x, a_y, g)`` with ``R = R_y(pitch)·R_x(roll)``: what a perfect plant
   delivers. It is ``a_ref`` of the online Weber ratio (eq. 3.5,
   ``motion/reference_specific_force``): the Weber ratio judges the plant's *disturbances* of
   the commanded cue (road, wheel loads, unintended tilt, §3.4.2/§3.4.3), not the washout's
   deliberate deviation from the target (docs/motion.md §2.5).

All linear parts are discretised exactly (zero-order hold via the matrix exponential). The
streaming :class:`MotionCueing` and the whole-record :func:`motion_cueing` give the same results:
the latter vectorises scaling, tilt targets and frame rotations and runs the recursions (the
ZOH filters, the tilt limiter, the washout with its guard) as tight loops over plain floats that
share their code with the streaming step, so both agree to the last bit.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from scipy import linalg

from wmds_sim.core.params import GRAVITY_MPS2
from wmds_sim.core.schema import ConfigError, param

__all__ = [
    'CueingRecord',
    'CueingSample',
    'MotionCueing',
    'MotionCueingConfig',
    'MotionCueingError',
    'PlatformState',
    'VehicleSample',
    'motion_cueing',
]



class MotionCueingError(ValueError):
    """Invalid input to the motion cueing (time step, array shapes)."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class MotionCueingConfig:
    """YAML section ``motion_cueing``; defaults derived in docs/motion.md."""

    scaling: float = param(0.7, gt=0.0, le=1.0,
                           doc='constant scaling of the vehicle accelerations',
                           source='dissertation §2.3.1, §3.3 (0.5 / 0.7 reference / 1)')
    yaw_scaling: float = param(1.0, ge=0.0, le=1.0, doc='scaling of the vehicle yaw rate',
                               source='docs/motion.md (WMDS yaw is unlimited)')
    highpass_order: int = param(2, ge=2, le=3, doc='order of the translational high-pass',
                                source='docs/motion.md')
    highpass_cutoff_radps: float = param(0.3, unit='rad/s', gt=0.0,
                                         doc='natural frequency of the 2nd-order high-pass',
                                         source='docs/motion.md (simulator speeds 1–3 m/s)')
    highpass_damping: float = param(1.0, gt=0.0, doc='damping ratio of the high-pass',
                                    source='docs/motion.md')
    highpass_first_order_radps: float = param(0.1, unit='rad/s', gt=0.0,
                                              doc='corner of the extra 1st-order high-pass '
                                                  '(order 3 only)',
                                              source='docs/motion.md')
    tilt_lowpass_cutoff_radps: float = param(2.0, unit='rad/s', gt=0.0,
                                             doc='natural frequency of the tilt low-pass',
                                             source='docs/motion.md')
    tilt_lowpass_damping: float = param(1.0, gt=0.0, doc='damping ratio of the tilt low-pass',
                                        source='docs/motion.md')
    tilt_max_deg: float = param(10.0, unit='deg', gt=0.0, le=25.0,
                                doc='largest tilt angle per axis used for tilt coordination',
                                source='digest §6 (TC range ≈ 15–18°), docs/motion.md')
    tilt_rate_limit_degps: float = param(6.0, unit='deg/s', gt=0.0,
                                         doc='tilt rate limit per axis',
                                         source='digest §7.3 (Betz threshold 6 °/s)')
    tilt_accel_limit_degps2: float = param(6.0, unit='deg/s^2', gt=0.0,
                                           doc='tilt acceleration limit per axis',
                                           source='digest §7.3 (Betz threshold 6 °/s²)')
    tilt_linear_zone_s: float = param(0.5, unit='s', gt=0.0,
                                      doc='time constant of the limiter near its target',
                                      source='docs/motion.md')
    area_shape: str = param('circle', choices=('circle', 'rectangle'),
                            doc='shape of the driving area around the centre',
                            source='docs/motion.md')
    area_radius_m: float = param(15.0, unit='m', gt=0.0, doc='radius of a circular area',
                                 source='docs/motion.md (tens of metres)')
    area_half_length_x_m: float = param(20.0, unit='m', gt=0.0,
                                        doc='half length of a rectangular area (floor x)',
                                        source='docs/motion.md')
    area_half_length_y_m: float = param(15.0, unit='m', gt=0.0,
                                        doc='half width of a rectangular area (floor y)',
                                        source='docs/motion.md')
    area_margin_m: float = param(0.5, unit='m', ge=0.0,
                                 doc='distance kept from the boundary by the guard',
                                 source='docs/motion.md')
    washout_position_gain_per_s2: float = param(0.04, unit='1/s^2', ge=0.0,
                                                doc='position feedback towards the centre',
                                                source='docs/motion.md')
    washout_velocity_gain_per_s: float = param(0.4, unit='1/s', ge=0.0,
                                               doc='velocity feedback of the washout',
                                               source='docs/motion.md')
    washout_accel_limit_mps2: float = param(0.15, unit='m/s^2', ge=0.0, le=0.2,
                                            doc='saturation of the washout acceleration',
                                            source='digest §7.3 (threshold 0.2 m/s²)')
    direction_rate_limit_radps: float = param(
        0.0, unit='rad/s', ge=0.0,
        doc='largest steering rate the planned motion asks of a wheel (0: not limited)',
        source='docs/motion.md §2.6 (off: diverges in the 48-min closed loop; 2 rad/s, 2/3 '
               'of the steering-rate limit, is the tested setting)')
    direction_brake_speed_mps: float = param(
        0.2, unit='m/s', gt=0.0,
        doc='wheel speed below which a braking demand may not turn the wheel',
        source='docs/motion.md §2.6')
    guard_engage_accel_mps2: float = param(0.1, unit='m/s^2', ge=0.0,
                                           doc='stopping deceleration at which the guard '
                                               'starts to brake',
                                           source='docs/motion.md')
    guard_accel_limit_mps2: float = param(8.0, unit='m/s^2', gt=0.0,
                                          doc='largest braking the boundary guard may demand',
                                          source='digest §1.1 (max. horizontal 8 m/s²)')

    def __post_init__(self) -> None:
        if self.area_shape == 'circle':
            smallest = self.area_radius_m
        else:
            smallest = min(self.area_half_length_x_m, self.area_half_length_y_m)
        if self.area_margin_m >= smallest:
            msg = (f'area_margin_m ({self.area_margin_m!r} m) must be smaller than the '
                   f'area ({smallest!r} m)')
            raise ConfigError(msg)


class VehicleSample(NamedTuple):
    """One sample of the virtual vehicle (vehicle frame)."""

    accel_x_mps2: float
    accel_y_mps2: float
    yaw_rate_radps: float
    yaw_accel_radps2: float


class PlatformState(NamedTuple):
    """Measured horizontal platform state (odometry) at the start of a step.

    Position and yaw in the floor frame, velocity in the platform frame (as ``nav_msgs/Odometry``
    carries pose in ``odom`` and twist in ``base_link``).
    """

    position_x_m: float
    position_y_m: float
    yaw_rad: float
    velocity_x_mps: float
    velocity_y_mps: float


class CueingSample(NamedTuple):
    """Output of one :meth:`MotionCueing.step` (platform frame unless *floor* is said)."""

    accel_x_mps2: float        # demanded platform acceleration, platform frame
    accel_y_mps2: float
    yaw_accel_radps2: float
    yaw_rate_radps: float
    yaw_rad: float             # platform yaw in the floor frame
    velocity_x_mps: float      # platform velocity, platform frame (motion-control input)
    velocity_y_mps: float
    position_x_m: float        # platform position, floor frame (before this step's motion)
    position_y_m: float
    roll_rad: float            # tilt command (ISO 8855)
    pitch_rad: float
    roll_rate_radps: float
    pitch_rate_radps: float
    roll_accel_radps2: float
    pitch_accel_radps2: float
    ref_force_x_mps2: float    # cue target: scaled vehicle specific force, platform frame
    ref_force_y_mps2: float
    cue_force_x_mps2: float    # commanded specific force at the subject, subject frame: the
    cue_force_y_mps2: float    # horizontal part of R^T(roll, pitch)·(a_x, a_y, g); Weber a_ref
    guard_active: bool         # the boundary guard changed the demand in this step
    direction_governed: bool   # the direction-rate limit cut the sideways demand in this step


class CueingRecord(NamedTuple):
    """Whole-record output of :func:`motion_cueing`; one array per :class:`CueingSample` field."""

    accel_x_mps2: np.ndarray
    accel_y_mps2: np.ndarray
    yaw_accel_radps2: np.ndarray
    yaw_rate_radps: np.ndarray
    yaw_rad: np.ndarray
    velocity_x_mps: np.ndarray
    velocity_y_mps: np.ndarray
    position_x_m: np.ndarray
    position_y_m: np.ndarray
    roll_rad: np.ndarray
    pitch_rad: np.ndarray
    roll_rate_radps: np.ndarray
    pitch_rate_radps: np.ndarray
    roll_accel_radps2: np.ndarray
    pitch_accel_radps2: np.ndarray
    ref_force_x_mps2: np.ndarray
    ref_force_y_mps2: np.ndarray
    cue_force_x_mps2: np.ndarray
    cue_force_y_mps2: np.ndarray
    guard_active: np.ndarray
    direction_governed: np.ndarray

    @property
    def speed_mps(self) -> np.ndarray:
        """Horizontal simulator speed over the floor."""
        return np.hypot(self.velocity_x_mps, self.velocity_y_mps)

    @property
    def accel_abs_mps2(self) -> np.ndarray:
        """Magnitude of the demanded horizontal platform acceleration."""
        return np.hypot(self.accel_x_mps2, self.accel_y_mps2)


# ----------------------------------------------------------------------------------------------
# Linear filters (ZOH)
# ----------------------------------------------------------------------------------------------


def _highpass_tf(config: MotionCueingConfig) -> tuple[np.ndarray, np.ndarray]:
    omega, zeta = config.highpass_cutoff_radps, config.highpass_damping
    num = np.array([1.0, 0.0, 0.0])
    den = np.array([1.0, 2.0 * zeta * omega, omega * omega])
    if config.highpass_order == 3:
        num = np.polymul(num, [1.0, 0.0])
        den = np.polymul(den, [1.0, config.highpass_first_order_radps])
    return num, den


def _lowpass_tf(config: MotionCueingConfig) -> tuple[np.ndarray, np.ndarray]:
    omega, zeta = config.tilt_lowpass_cutoff_radps, config.tilt_lowpass_damping
    return np.array([omega * omega]), np.array([1.0, 2.0 * zeta * omega, omega * omega])


def _state_space(tf: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, ...]:
    """Controllable canonical form of ``num/den``, the realisation ``scipy.signal.tf2ss`` builds.

    Written out (same operations, hence the same numbers) so that the nodes need not import
    ``scipy.signal``, whose import takes about a second.
    """
    num, den = np.asarray(tf[0], dtype=float), np.asarray(tf[1], dtype=float)
    num, den = num / den[0], den / den[0]
    order = den.shape[0] - 1
    num = np.concatenate((np.zeros(order + 1 - num.shape[0]), num))
    a = np.vstack((-den[None, 1:], np.eye(order - 1, order)))
    b = np.eye(order, 1)
    c = num[None, 1:] - np.outer(num[:1], den[1:])
    d = np.array([[num[0]]])
    return a, b, c, d


def _zoh(system: tuple[np.ndarray, ...], dt_s: float) -> tuple[np.ndarray, ...]:
    """Zero-order-hold discretisation by the matrix exponential of ``[[A, B], [0, 0]]·dt``."""
    a, b, c, d = system
    order, inputs = a.shape[0], b.shape[1]
    augmented = np.vstack((np.hstack((a, b)), np.zeros((inputs, order + inputs))))
    exponential = linalg.expm(dt_s * augmented)[:order, :]
    return exponential[:, :order], exponential[:, order:], c, d


class _ZohFilter:
    """SISO state-space filter discretised by zero-order hold; the state survives a dt change."""

    def __init__(self, tf: tuple[np.ndarray, np.ndarray]) -> None:
        self._continuous = _state_space(tf)
        self.order = self._continuous[0].shape[0]
        if self.order not in (2, 3):
            msg = f'filter order must be 2 or 3, got {self.order!r}'
            raise MotionCueingError(msg)
        self._dt = -1.0
        self.state = [0.0] * self.order

    def discretise(self, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if dt_s != self._dt:
            a, b, c, d = _zoh(self._continuous, dt_s)
            self._a = a.tolist()
            self._b = b[:, 0].tolist()
            self._c = c[0].tolist()
            self._d = float(d[0, 0])
            self._dt = dt_s
            self._matrices = (a, b, c, d)
        return self._matrices

    def step(self, value: float, dt_s: float) -> float:
        if dt_s != self._dt:
            self.discretise(dt_s)
        return self._advance(value)

    def _advance(self, value: float) -> float:
        # Unrolled for orders 2 and 3; the record path calls the very same code, so the
        # streaming and whole-record results agree to the last bit.
        x = self.state
        a, b, c = self._a, self._b, self._c
        if self.order == 2:
            x0, x1 = x
            out = self._d * value + c[0] * x0 + c[1] * x1
            self.state = [a[0][0] * x0 + a[0][1] * x1 + b[0] * value,
                          a[1][0] * x0 + a[1][1] * x1 + b[1] * value]
            return out
        x0, x1, x2 = x
        out = self._d * value + c[0] * x0 + c[1] * x1 + c[2] * x2
        self.state = [a[0][0] * x0 + a[0][1] * x1 + a[0][2] * x2 + b[0] * value,
                      a[1][0] * x0 + a[1][1] * x1 + a[1][2] * x2 + b[1] * value,
                      a[2][0] * x0 + a[2][1] * x1 + a[2][2] * x2 + b[2] * value]
        return out

    def run(self, values: np.ndarray, dt_s: float) -> np.ndarray:
        """Whole record from the current state with the same recursion as :meth:`step`."""
        self.discretise(dt_s)
        advance = self._advance
        return np.array([advance(value) for value in values.tolist()])


# ----------------------------------------------------------------------------------------------
# Nonlinear kernels shared by the streaming and the whole-record paths
# ----------------------------------------------------------------------------------------------


def _tilt_limiter_step(target: float, angle: float, rate: float, dt_s: float,
                       rate_max: float, accel_max: float, tau_s: float) -> tuple[float, float]:
    """Acceleration of a rate/acceleration-limited tracker; returns (accel, next rate).

    The desired rate follows the time-optimal braking curve sqrt(2·α_max·|e|), capped at the
    rate limit, and becomes e/τ inside the zone |e| < 2·α_max·τ² where both are equal, so the
    tilt settles on its target without bang-bang chatter.
    """
    error = target - angle
    size = abs(error)
    if size < 2.0 * accel_max * tau_s * tau_s:
        desired = error / tau_s
    else:
        desired = math.copysign(min(rate_max, math.sqrt(2.0 * accel_max * size)), error)
    if desired > rate_max:
        desired = rate_max
    elif desired < -rate_max:
        desired = -rate_max
    accel = (desired - rate) / dt_s
    if accel > accel_max:
        accel = accel_max
    elif accel < -accel_max:
        accel = -accel_max
    return accel, rate + accel * dt_s


_CENTRIPETAL_BAND_M = 2.0

#: A float (streaming step) or an array (whole record).
_Value = float | np.ndarray


class _Area:
    """Driving area with the boundary guard (floor frame)."""

    def __init__(self, config: MotionCueingConfig) -> None:
        self.circle = config.area_shape == 'circle'
        self.radius = config.area_radius_m - config.area_margin_m
        self.half_x = config.area_half_length_x_m - config.area_margin_m
        self.half_y = config.area_half_length_y_m - config.area_margin_m
        self.cap = config.guard_accel_limit_mps2
        self.engage = config.guard_engage_accel_mps2

    def _braking(self, speed: float, room: float, extra: float = 0.0) -> float:
        """Braking demanded towards the edge (>= 0): 2·(v²/(2·room) − a_engage), capped."""
        if room <= 1e-9:
            return self.cap
        needed = speed * speed / (2.0 * room) + extra
        return min(max(0.0, 2.0 * (needed - self.engage)), self.cap)

    def _axis(self, accel: float, pos: float, vel: float, half: float) -> tuple[float, bool]:
        if vel > 0.0:
            bound = -self._braking(vel, half - pos)
            if bound < 0.0 and accel > bound:
                return bound, True
        elif vel < 0.0:
            bound = self._braking(vel, pos + half)
            if bound > 0.0 and accel < bound:
                return bound, True
        return accel, False

    def guard(self, ax: float, ay: float, px: float, py: float, vx: float,
              vy: float) -> tuple[float, float, bool]:
        if not self.circle:
            ax, hit_x = self._axis(ax, px, vx, self.half_x)
            ay, hit_y = self._axis(ay, py, vy, self.half_y)
            return ax, ay, hit_x or hit_y
        r = math.hypot(px, py)
        if r < 1e-9:
            return ax, ay, False
        ux, uy = px / r, py / r
        v_r = vx * ux + vy * uy
        if v_r <= 0.0:
            return ax, ay, False
        v_t2 = vx * vx + vy * vy - v_r * v_r
        room = self.radius - r
        # r'' = a_r + v_t²/r must not exceed the constant deceleration that stops at the edge.
        # The centripetal term matters only at the edge (near the centre it is the geometry of
        # passing by, not a danger); it is faded in over the last _CENTRIPETAL_BAND_M.
        fade = min(1.0, max(0.0, 1.0 - room / _CENTRIPETAL_BAND_M))
        bound = -self._braking(v_r, room, fade * v_t2 / r)
        a_r = ax * ux + ay * uy
        if bound == 0.0 or a_r <= bound:
            return ax, ay, False
        return ax + (bound - a_r) * ux, ay + (bound - a_r) * uy, True


_Points = tuple[tuple[float, float], ...] | np.ndarray
_CENTRE = ((0.0, 0.0),)


def _checked_points(points: _Points) -> tuple[tuple[float, float], ...]:
    array = np.asarray(points, dtype=float)
    if array.ndim != 2 or array.shape[1] != 2 or not np.all(np.isfinite(array)):
        msg = f'wheel_positions_m must be finite (x, y) pairs in m, got {points!r}'
        raise MotionCueingError(msg)
    return tuple((float(x), float(y)) for x, y in array.tolist())


def _govern_direction(ax: float, ay: float, vx: float, vy: float, cos_y: float, sin_y: float,
                      yaw_rate: float, yaw_acc: float, points: tuple[tuple[float, float], ...],
                      rate_limit: float, brake_speed: float) -> tuple[float, float, bool]:
    """The demand closest to ``a`` that steers no wheel faster than ``rate_limit`` (floor frame).

    A wheel at ``r_i`` (platform frame) moves with ``v_i = v + ψ̇ × R r_i`` and must be steered
    at the turn rate of ``v_i`` relative to the platform, ``(v_i × v̇_i)/|v_i|² − ψ̇`` with
    ``v̇_i = a + ψ̈ × R r_i − ψ̇² R r_i``. Near a wheel's standstill any sideways demand makes
    this rate unbounded (the singular wheel states of §8.8.4.2). The limit is linear in ``a``:
    the part of ``a`` across ``v_i`` must lie in a band of half-width ``ω·|v_i|`` round the
    value that does not turn the wheel. The demand is replaced by the point of the intersection
    of all bands nearest to it (a two-variable least-squares problem solved exactly: the demand
    itself, its projections on the band edges or their corners), so the part along the wheels
    is kept: a wheel slows down and reverses along its line through zero velocity (which it
    follows by reversing its rolling direction) and turns only as fast as it can be steered. A
    braking demand at low wheel speed narrows the band further (see below). At a wheel's exact
    standstill its direction is free. The result is continuous in the demand and the state.
    """
    if rate_limit <= 0.0:
        return ax, ay, False
    brake2 = brake_speed * brake_speed
    size = math.hypot(ax, ay)
    bands = []                      # (n_x, n_y, low, high): low <= n·a <= high
    for px, py in points:
        rx, ry = cos_y * px - sin_y * py, sin_y * px + cos_y * py
        wx, wy = vx - yaw_rate * ry, vy + yaw_rate * rx
        speed2 = wx * wx + wy * wy
        if speed2 <= 0.0:
            continue
        speed = math.sqrt(speed2)
        ux, uy = wx / speed, wy / speed
        bx = -yaw_acc * ry - yaw_rate * yaw_rate * rx
        by = yaw_acc * rx - yaw_rate * yaw_rate * ry
        centre = yaw_rate * speed - (ux * by - uy * bx)
        # While the demand brakes the wheel, the band narrows to no turn at all as the demand
        # becomes opposite to v_i (braking share b = cosine of that angle): the wheel then
        # stops on its line and reverses along it instead of sweeping round its standstill.
        along = ax * ux + ay * uy
        braking = -along / size if along < 0.0 else 0.0
        braking *= brake2 / (brake2 + speed2)   # a low-speed matter: at speed the wheel rolls on
        width = rate_limit * speed * (1.0 - braking)
        bands.append((-uy, ux, centre - width, centre + width))
    if _violation(ax, ay, bands) <= 0.0:
        return ax, ay, False
    lines = [(nx, ny, bound) for nx, ny, low, high in bands for bound in (low, high)]
    candidates = []
    for nx, ny, bound in lines:
        shift = bound - (nx * ax + ny * ay)
        candidates.append((ax + shift * nx, ay + shift * ny))
    for i, (nx_i, ny_i, b_i) in enumerate(lines):
        for nx_j, ny_j, b_j in lines[i + 1:]:
            det = nx_i * ny_j - ny_i * nx_j
            if abs(det) > 1e-9:
                candidates.append(((b_i * ny_j - ny_i * b_j) / det,
                                   (nx_i * b_j - b_i * nx_j) / det))
    # The limit only trims the demand: a point farther from it than the demand's size plus the
    # largest no-turn acceleration is not a trim (near-parallel bands of almost stopped wheels
    # under a yaw acceleration meet far away).
    reach = size + max(abs(0.5 * (low + high)) for _, _, low, high in bands)
    feasible = [point for point in candidates if _violation(point[0], point[1], bands) <= 0.0
                and math.hypot(point[0] - ax, point[1] - ay) <= reach]
    if not feasible:
        # No trim meets every band: the edge projection that violates them least (it moves
        # the demand by no more than its own excess).
        feasible = sorted(candidates[:len(lines)],
                          key=lambda point: _violation(point[0], point[1], bands))[:1]
    best = min(feasible, key=lambda point: math.hypot(point[0] - ax, point[1] - ay))
    return best[0], best[1], True


def _violation(ax: float, ay: float, bands: list[tuple[float, float, float, float]]) -> float:
    """Largest excess of ``n·a`` over its band (0 inside all; 1e-12 m/s² for rounding)."""
    worst = 0.0
    for nx, ny, low, high in bands:
        across = nx * ax + ny * ay
        excess = max(low - across, across - high) - 1e-12
        if excess > worst:
            worst = excess
    return worst


def _washout_accel(px: float, py: float, vx: float, vy: float, kp: float, kv: float,
                   limit: float) -> tuple[float, float]:
    wx = -kp * px - kv * vx
    wy = -kp * py - kv * vy
    size = math.hypot(wx, wy)
    if size > limit:
        scale = limit / size
        return wx * scale, wy * scale
    return wx, wy


# ----------------------------------------------------------------------------------------------
# Streaming
# ----------------------------------------------------------------------------------------------


class MotionCueing:
    """Streaming classical washout; one :meth:`step` per vehicle sample.

    Parameters
    ----------
    config
        The ``motion_cueing`` section.
    wheel_positions_m
        Wheel contact points (platform frame, m) whose steering rate the direction-rate limit
        keeps bounded; the default, the centre alone, bounds the turn of the platform velocity.
        The engine and the node pass the vehicle's wheels.
    """

    def __init__(self, config: MotionCueingConfig, *,
                 wheel_positions_m: _Points = _CENTRE) -> None:
        self.config = config
        self._area = _Area(config)
        self._points = _checked_points(wheel_positions_m)
        self.reset()

    def reset(self) -> None:
        """Platform at rest in the centre, level, yaw 0."""
        cfg = self.config
        self._lp = [_ZohFilter(_lowpass_tf(cfg)) for _ in range(2)]
        self._hp = [_ZohFilter(_highpass_tf(cfg)) for _ in range(2)]
        self._pitch = self._roll = 0.0
        self._pitch_rate = self._roll_rate = 0.0
        self._yaw = 0.0
        self._px = self._py = self._vx = self._vy = 0.0

    def step(self, vehicle: VehicleSample, dt_s: float, *,
             platform: PlatformState | None = None) -> CueingSample:
        """Advance by ``dt_s`` (s) with the vehicle sample at the start of the step.

        Parameters
        ----------
        vehicle
            Demand of the virtual vehicle at the start of the step (vehicle frame).
        dt_s
            Step (s).
        platform
            Measured platform state (odometry) at the start of the step. The position washout,
            the boundary guard and the floor/platform rotation then act on the *measured*
            position, velocity and yaw instead of the internally integrated ones, so tracking
            errors of the real platform are washed out too. Without it (offline, ideal platform)
            the cueing integrates its own platform model; feeding that model's own states back
            gives the same result.
        """
        if not dt_s > 0.0 or not math.isfinite(dt_s):
            msg = f'dt_s must be a positive finite time step in s, got {dt_s!r}'
            raise MotionCueingError(msg)
        if platform is not None:
            self._measured(platform)
        cfg = self.config
        g = GRAVITY_MPS2
        fx = cfg.scaling * vehicle.accel_x_mps2
        fy = cfg.scaling * vehicle.accel_y_mps2
        tilt_max = math.radians(cfg.tilt_max_deg)
        rate_max = math.radians(cfg.tilt_rate_limit_degps)
        accel_max = math.radians(cfg.tilt_accel_limit_degps2)
        pitch_target = _tilt_target(-self._lp[0].step(fx, dt_s), tilt_max)
        roll_target = _tilt_target(self._lp[1].step(fy, dt_s), tilt_max)
        pitch, roll = self._pitch, self._roll
        pitch_rate, roll_rate = self._pitch_rate, self._roll_rate
        pitch_acc, self._pitch_rate = _tilt_limiter_step(
            pitch_target, pitch, pitch_rate, dt_s, rate_max, accel_max, cfg.tilt_linear_zone_s)
        roll_acc, self._roll_rate = _tilt_limiter_step(
            roll_target, roll, roll_rate, dt_s, rate_max, accel_max, cfg.tilt_linear_zone_s)
        half_dt2 = 0.5 * dt_s * dt_s
        self._pitch = pitch + pitch_rate * dt_s + pitch_acc * half_dt2
        self._roll = roll + roll_rate * dt_s + roll_acc * half_dt2
        tilt_x = -g * math.sin(pitch)
        tilt_y = g * math.sin(roll) * math.cos(pitch)
        hx = self._hp[0].step(fx - tilt_x, dt_s)
        hy = self._hp[1].step(fy - tilt_y, dt_s)
        yaw = self._yaw
        yaw_rate = cfg.yaw_scaling * vehicle.yaw_rate_radps
        yaw_acc = cfg.yaw_scaling * vehicle.yaw_accel_radps2
        cos_y, sin_y = math.cos(yaw), math.sin(yaw)
        px, py, vx, vy = self._px, self._py, self._vx, self._vy
        wx, wy = _washout_accel(px, py, vx, vy, cfg.washout_position_gain_per_s2,
                                cfg.washout_velocity_gain_per_s, cfg.washout_accel_limit_mps2)
        ax = cos_y * hx - sin_y * hy + wx
        ay = sin_y * hx + cos_y * hy + wy
        ax, ay, governed = _govern_direction(ax, ay, vx, vy, cos_y, sin_y, yaw_rate, yaw_acc,
                                             self._points, cfg.direction_rate_limit_radps,
                                             cfg.direction_brake_speed_mps)
        ax, ay, hit = self._area.guard(ax, ay, px, py, vx, vy)
        self._px = px + vx * dt_s + ax * half_dt2
        self._py = py + vy * dt_s + ay * half_dt2
        self._vx = vx + ax * dt_s
        self._vy = vy + ay * dt_s
        self._yaw = yaw + (yaw_rate * dt_s + 0.5 * yaw_acc * dt_s * dt_s)
        apx = cos_y * ax + sin_y * ay
        apy = -sin_y * ax + cos_y * ay
        cue_x, cue_y = _commanded_force(apx, apy, roll, pitch)
        return CueingSample(
            accel_x_mps2=apx, accel_y_mps2=apy, yaw_accel_radps2=yaw_acc,
            yaw_rate_radps=yaw_rate, yaw_rad=yaw,
            velocity_x_mps=cos_y * vx + sin_y * vy, velocity_y_mps=-sin_y * vx + cos_y * vy,
            position_x_m=px, position_y_m=py, roll_rad=roll, pitch_rad=pitch,
            roll_rate_radps=roll_rate, pitch_rate_radps=pitch_rate,
            roll_accel_radps2=roll_acc, pitch_accel_radps2=pitch_acc,
            ref_force_x_mps2=fx, ref_force_y_mps2=fy,
            cue_force_x_mps2=cue_x, cue_force_y_mps2=cue_y, guard_active=hit,
            direction_governed=governed,
        )


    def _measured(self, platform: PlatformState) -> None:
        values = tuple(float(value) for value in platform)
        if not all(math.isfinite(value) for value in values):
            msg = f'platform state must be finite, got {platform!r}'
            raise MotionCueingError(msg)
        px, py, yaw, vpx, vpy = values
        cos_y, sin_y = math.cos(yaw), math.sin(yaw)
        self._px, self._py, self._yaw = px, py, yaw
        self._vx = cos_y * vpx - sin_y * vpy
        self._vy = sin_y * vpx + cos_y * vpy


def _commanded_force(ax: _Value, ay: _Value, roll: _Value,
                     pitch: _Value) -> tuple[_Value, _Value]:
    """Horizontal part of R^T(roll, pitch)·(ax, ay, g), R = R_y(pitch)·R_x(roll), subject frame.

    The same operations as ``wmds_eval.core.weber.specific_force_in_subject_frame``, so the
    published reference equals the evaluation's reconstruction from demand and tilt. The small
    tilt-acceleration and yaw terms at the subject's lever arm are not included (≤ 0.1 rad/s²
    tilt acceleration; the subject sits on the yaw axis).
    """
    if isinstance(roll, float):
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    else:
        cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    upward = sp * ax + cp * GRAVITY_MPS2
    return cp * ax - sp * GRAVITY_MPS2, cr * ay + sr * upward


def _tilt_target(force_mps2: float, tilt_max_rad: float) -> float:
    ratio = max(-1.0, min(1.0, force_mps2 / GRAVITY_MPS2))
    return max(-tilt_max_rad, min(tilt_max_rad, math.asin(ratio)))


def _tilt_targets(force_mps2: np.ndarray, tilt_max_rad: float) -> np.ndarray:
    """:func:`_tilt_target` of every sample. Through ``math.asin`` like the step: numpy's
    vectorised ``arcsin`` (SIMD) may differ from libm by an ulp, and the tilt commands of the
    node and of the record are equal to the last bit."""
    return np.fromiter((_tilt_target(force, tilt_max_rad) for force in force_mps2.tolist()),
                       dtype=float, count=force_mps2.size)


# ----------------------------------------------------------------------------------------------
# Whole record
# ----------------------------------------------------------------------------------------------


def _as_record(name: str, values: object, count: int | None) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.ndim != 1 or (count is not None and array.shape[0] != count):
        expected = 'a 1-D array' if count is None else f'a 1-D array of {count} samples'
        msg = f'{name} must be {expected}, got shape {array.shape!r}'
        raise MotionCueingError(msg)
    if not np.all(np.isfinite(array)):
        msg = f'{name} must be finite; first bad sample {int(np.argmin(np.isfinite(array)))}'
        raise MotionCueingError(msg)
    return array


def motion_cueing(config: MotionCueingConfig, accel_x_mps2: np.ndarray,
                  accel_y_mps2: np.ndarray, yaw_rate_radps: np.ndarray,
                  yaw_accel_radps2: np.ndarray, dt_s: float, *,
                  wheel_positions_m: _Points = _CENTRE) -> CueingRecord:
    """Whole-record MCA; identical (to rounding) to :class:`MotionCueing` stepped sample by sample.

    Parameters
    ----------
    config
        The ``motion_cueing`` section.
    accel_x_mps2, accel_y_mps2, yaw_rate_radps, yaw_accel_radps2
        Vehicle-frame demand of the virtual vehicle, N samples each (e.g. from a ``Scenario``).
    dt_s
        Sample interval (s).
    wheel_positions_m
        As for :class:`MotionCueing`.
    """
    if not dt_s > 0.0 or not math.isfinite(dt_s):
        msg = f'dt_s must be a positive finite time step in s, got {dt_s!r}'
        raise MotionCueingError(msg)
    points = _checked_points(wheel_positions_m)
    ax_v = _as_record('accel_x_mps2', accel_x_mps2, None)
    count = ax_v.shape[0]
    ay_v = _as_record('accel_y_mps2', accel_y_mps2, count)
    yaw_rate = config.yaw_scaling * _as_record('yaw_rate_radps', yaw_rate_radps, count)
    yaw_acc = config.yaw_scaling * _as_record('yaw_accel_radps2', yaw_accel_radps2, count)
    g = GRAVITY_MPS2
    fx = config.scaling * ax_v
    fy = config.scaling * ay_v
    tilt_max = math.radians(config.tilt_max_deg)
    lowpass_x, lowpass_y = _ZohFilter(_lowpass_tf(config)), _ZohFilter(_lowpass_tf(config))
    pitch_target = _tilt_targets(-lowpass_x.run(fx, dt_s), tilt_max)
    roll_target = _tilt_targets(lowpass_y.run(fy, dt_s), tilt_max)
    pitch, pitch_rate, pitch_acc = _tilt_record(pitch_target, dt_s, config)
    roll, roll_rate, roll_acc = _tilt_record(roll_target, dt_s, config)
    tilt_x = -g * np.sin(pitch)
    tilt_y = g * np.sin(roll) * np.cos(pitch)
    hx = _ZohFilter(_highpass_tf(config)).run(fx - tilt_x, dt_s)
    hy = _ZohFilter(_highpass_tf(config)).run(fy - tilt_y, dt_s)
    yaw_step = yaw_rate * dt_s + 0.5 * yaw_acc * dt_s * dt_s
    yaw = np.concatenate(([0.0], np.cumsum(yaw_step[:-1])))
    cos_y, sin_y = np.cos(yaw), np.sin(yaw)
    wx_in = cos_y * hx - sin_y * hy
    wy_in = sin_y * hx + cos_y * hy
    ax, ay, px, py, vx, vy, hit, governed = _washout_record(
        wx_in, wy_in, cos_y, sin_y, yaw_rate, yaw_acc, points, dt_s, config)
    apx = cos_y * ax + sin_y * ay
    apy = -sin_y * ax + cos_y * ay
    cue_x, cue_y = _commanded_force(apx, apy, roll, pitch)
    return CueingRecord(
        accel_x_mps2=apx, accel_y_mps2=apy, yaw_accel_radps2=yaw_acc, yaw_rate_radps=yaw_rate,
        yaw_rad=yaw, velocity_x_mps=cos_y * vx + sin_y * vy,
        velocity_y_mps=-sin_y * vx + cos_y * vy, position_x_m=px, position_y_m=py,
        roll_rad=roll, pitch_rad=pitch, roll_rate_radps=roll_rate, pitch_rate_radps=pitch_rate,
        roll_accel_radps2=roll_acc, pitch_accel_radps2=pitch_acc, ref_force_x_mps2=fx,
        ref_force_y_mps2=fy, cue_force_x_mps2=cue_x, cue_force_y_mps2=cue_y,
        guard_active=hit, direction_governed=governed,
    )


def _tilt_record(target: np.ndarray, dt_s: float,
                 config: MotionCueingConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rate_max = math.radians(config.tilt_rate_limit_degps)
    accel_max = math.radians(config.tilt_accel_limit_degps2)
    tau = config.tilt_linear_zone_s
    count = target.shape[0]
    angles, rates, accels = [0.0] * count, [0.0] * count, [0.0] * count
    angle = rate = 0.0
    half_dt2 = 0.5 * dt_s * dt_s
    for k, goal in enumerate(target.tolist()):
        accel, next_rate = _tilt_limiter_step(goal, angle, rate, dt_s, rate_max, accel_max, tau)
        angles[k], rates[k], accels[k] = angle, rate, accel
        angle = angle + rate * dt_s + accel * half_dt2
        rate = next_rate
    return np.array(angles), np.array(rates), np.array(accels)


def _washout_record(ax_in: np.ndarray, ay_in: np.ndarray, cos_y: np.ndarray, sin_y: np.ndarray,
                    yaw_rate: np.ndarray, yaw_acc: np.ndarray,
                    points: tuple[tuple[float, float], ...], dt_s: float,
                    config: MotionCueingConfig) -> tuple[np.ndarray, ...]:
    area = _Area(config)
    kp, kv = config.washout_position_gain_per_s2, config.washout_velocity_gain_per_s
    limit = config.washout_accel_limit_mps2
    count = ax_in.shape[0]
    out_ax, out_ay = [0.0] * count, [0.0] * count
    out_px, out_py, out_vx, out_vy = [0.0] * count, [0.0] * count, [0.0] * count, [0.0] * count
    hits = [False] * count
    governed = [False] * count
    rate_limit = config.direction_rate_limit_radps
    brake_speed = config.direction_brake_speed_mps
    cos_l, sin_l = cos_y.tolist(), sin_y.tolist()
    yaw_rate_l, yaw_acc_l = yaw_rate.tolist(), yaw_acc.tolist()
    px = py = vx = vy = 0.0
    half_dt2 = 0.5 * dt_s * dt_s
    for k, (hx, hy) in enumerate(zip(ax_in.tolist(), ay_in.tolist(), strict=True)):
        wx, wy = _washout_accel(px, py, vx, vy, kp, kv, limit)
        ax, ay, governed[k] = _govern_direction(hx + wx, hy + wy, vx, vy, cos_l[k], sin_l[k],
                                                yaw_rate_l[k], yaw_acc_l[k], points, rate_limit,
                                                brake_speed)
        ax, ay, hit = area.guard(ax, ay, px, py, vx, vy)
        out_ax[k], out_ay[k], hits[k] = ax, ay, hit
        out_px[k], out_py[k], out_vx[k], out_vy[k] = px, py, vx, vy
        px = px + vx * dt_s + ax * half_dt2
        py = py + vy * dt_s + ay * half_dt2
        vx = vx + ax * dt_s
        vy = vy + ay * dt_s
    return (np.array(out_ax), np.array(out_ay), np.array(out_px), np.array(out_py),
            np.array(out_vx), np.array(out_vy), np.array(hits), np.array(governed))
