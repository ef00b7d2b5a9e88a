"""Horizontal motion of the platform on three steerable, driven wheels (§2.6.2, §3.4.2, §6.2.2).

Wheel order and positions follow the digest header and ``WheelCommand.msg``: wheel 0 front at
(ℓ/√3, 0), wheel 1 rear-left at (−ℓ/(2√3), ℓ/2), wheel 2 rear-right at (−ℓ/(2√3), −ℓ/2) in the
platform frame ``base_link`` (origin at the centre of gravity, x forward, y left).

Two modes:

``ideal_tracking``
    The platform follows a demanded horizontal acceleration (platform frame) and yaw acceleration
    exactly; the tyre forces are the equal-distribution (EMC) split of m·a plus equal tangential
    yaw forces (digest §6 (a)).
tyre model (default)
    Each wheel has a spin degree of freedom driven by its drive torque
    (``J_w ω̇ = T − r F_x``) and a combined-slip **brush tyre** with parabolic pressure
    distribution: with longitudinal slip κ = (ω r − v_x)/max(|v_x|, v_low) and lateral slip
    tan α = v_y / max(|v_x|, v_low) (wheel frame), the linear force ``F_lin = (C_κ κ, −C_α tan α)``
    uses slip stiffnesses proportional to the wheel load (C = c·F_z), and the force is
    ``F = F_lin·h(q)`` with ``q = |F_lin|/(μ F_z)`` and ``h = 1 − q/3 + q²/27`` for q < 3,
    ``1/q`` beyond (full sliding: |F| = μ F_z). Hence a load change at fixed slip changes the
    force in proportion, the wheel then re-accelerates until torque and force balance again —
    the mechanism of the indirect disturbance in §3.4.2/§6.2.2 ("the lower the slip stiffness, the
    more time is needed to adapt").

Integration at the plant step: the stiff wheel-spin mode (time constant J v_low/(C_κ r²), well
below 1 ms) is advanced by a linearly implicit Euler step with the exact tangent stiffness; the
platform (mass and yaw inertia, modes of about 10 ms) by semi-implicit Euler.
Steering actuators are ideal: the actual steering angle is the commanded one (the steering axis
passes through the contact point, zero scrub radius, §8.1).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .params import GRAVITY_MPS2
from .schema import param

__all__ = [
    'DemandedMotion',
    'Platform',
    'PlatformConfig',
    'PlatformError',
    'PlatformState',
    'TYRE_PRESETS',
    'WheelCommands',
    'wheel_positions',
]

TYRE_PRESETS: dict[str, dict[str, float]] = {
    # Solid Gumasol "Softy" band: r = 150 mm, mu_max = 0.8 (§2.6.1.1). "Low cornering stiffness,
    # needs high slip and slip angles": C_alpha = 17 kN/rad at the static load 3921 N (the value
    # the motion control assumes, docs/motion.md) -> 4.34 / rad; C_kappa / Fz = 8 [choice,
    # docs/hexapod-and-platform.md#tyre].
    'solid': {'friction_coefficient': 0.8, 'wheel_radius_m': 0.150,
              'longitudinal_stiffness_per_load': 8.0, 'cornering_stiffness_per_load': 4.34},
    # 205/60R15 at 2.2 bar (§6.1): r0 = 0.313 m (vehicle parameters), mu = 0.9-1.1 (§5.2.2.1),
    # C_kappa / Fz and C_alpha / Fz typical for this size (Pacejka 2012, ch. 4) [choice].
    'pneumatic': {'friction_coefficient': 1.0, 'wheel_radius_m': 0.313,
                  'longitudinal_stiffness_per_load': 17.0, 'cornering_stiffness_per_load': 16.0},
}
"""Horizontal tyre parameters per tyre kind, used where a ``PlatformConfig`` field is None."""


class PlatformError(ValueError):
    """An argument of the platform model is invalid; the message names it."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class PlatformConfig:
    """Configuration section ``plant.platform``. ``None`` values take the tyre preset."""

    ideal_tracking: bool = param(
        False, doc='follow the demanded acceleration exactly instead of simulating the tyres',
        source='docs/hexapod-and-platform.md#platform')
    tyre: str = param(
        'solid', choices=('solid', 'pneumatic'), doc='preset of the horizontal tyre parameters',
        source='dissertation §2.6.1.1 (solid), §6.1 (pneumatic)')
    friction_coefficient: float | None = param(
        None, gt=0.0, le=2.0, doc='friction coefficient mu (solid 0.8, pneumatic 1.0)',
        source='dissertation §2.6.1.1; §5.2.2.1')
    wheel_radius_m: float | None = param(
        None, unit='m', gt=0.0, doc='rolling radius (solid 0.150, pneumatic 0.313)',
        source='dissertation §2.6.1.1; 205/60R15 nominal')
    longitudinal_stiffness_per_load: float | None = param(
        None, gt=0.0, doc='longitudinal slip stiffness divided by the wheel load (per unit slip)',
        source='docs/hexapod-and-platform.md#tyre (solid 8, pneumatic 17)')
    cornering_stiffness_per_load: float | None = param(
        None, unit='1/rad', gt=0.0, doc='cornering stiffness divided by the wheel load',
        source='docs/hexapod-and-platform.md#tyre (solid 4.34, pneumatic 16)')
    wheel_inertia_kg_m2: float = param(
        0.30, unit='kg m^2', gt=0.0, doc='spin inertia of wheel and drive reduced to the axle',
        source='docs/hexapod-and-platform.md#tyre (n.g.)')
    low_speed_m_per_s: float = param(
        0.5, unit='m/s', gt=0.0, doc='speed below which the slips are regularised',
        source='docs/hexapod-and-platform.md#tyre')

    def resolved(self, name: str) -> float:
        """The value of a tyre field, from the preset where the field is ``None``."""
        value = getattr(self, name)
        return TYRE_PRESETS[self.tyre][name] if value is None else float(value)


@dataclasses.dataclass(frozen=True)
class WheelCommands:
    """Commands of the three wheel units (``WheelCommand.msg``), wheel order 0, 1, 2."""

    steering_angle_rad: np.ndarray
    """steering angle about z from the base_link x axis, rad"""
    steering_rate_radps: np.ndarray
    """steering rate demanded with the angle, rad/s (ideal steering: informative)"""
    drive_torque_nm: np.ndarray
    """torque about the axle, positive drives the wheel forward, N m"""


@dataclasses.dataclass(frozen=True)
class DemandedMotion:
    """Demanded horizontal motion for ``ideal_tracking``."""

    acceleration_mps2: np.ndarray
    """horizontal acceleration of the centre of gravity in the platform frame (x, y), m/s²"""
    yaw_acceleration_radps2: float
    """yaw acceleration, rad/s²"""


@dataclasses.dataclass(frozen=True)
class PlatformState:
    """Platform motion after one step. Odom frame: x, y horizontal; platform frame: base_link."""

    pose: np.ndarray
    """x, y (m), yaw (rad) in odom"""
    velocity: np.ndarray
    """vx, vy (m/s), yaw rate (rad/s) in odom"""
    acceleration: np.ndarray
    """ax, ay (m/s²), yaw acceleration (rad/s²) in odom"""
    velocity_body: np.ndarray
    """vx, vy of the centre of gravity in the platform frame, m/s"""
    acceleration_body: np.ndarray
    """ax, ay of the centre of gravity in the platform frame, m/s²"""
    contact_points: np.ndarray
    """(3, 2) contact points x, y in odom, m"""
    contact_velocities: np.ndarray
    """(3, 2) contact-point velocities in odom, m/s"""
    tyre_force_body: np.ndarray
    """(3, 2) horizontal tyre force on the platform per wheel, platform frame, N"""
    longitudinal_force_n: np.ndarray
    """(3,) tyre force along the wheel heading, N"""
    lateral_force_n: np.ndarray
    """(3,) tyre force across the wheel heading, positive left, N"""
    steering_angle_rad: np.ndarray
    """(3,) actual steering angle, rad"""
    wheel_speed_radps: np.ndarray
    """(3,) wheel spin rate, rad/s (NaN in ideal tracking)"""
    longitudinal_slip: np.ndarray
    """(3,) longitudinal slip κ (NaN in ideal tracking)"""
    slip_angle_rad: np.ndarray
    """(3,) slip angle α (NaN in ideal tracking)"""


def wheel_positions(wheel_distance_m: float) -> np.ndarray:
    """(3, 2) wheel positions in the platform frame for a triangle of edge ``wheel_distance_m``."""
    edge = wheel_distance_m
    return np.array([
        [edge / math.sqrt(3.0), 0.0],
        [-edge / (2.0 * math.sqrt(3.0)), edge / 2.0],
        [-edge / (2.0 * math.sqrt(3.0)), -edge / 2.0],
    ])


def _brush_factor(q: float) -> tuple[float, float]:
    """h(q) = F/F_lin of the parabolic brush model and its derivative dh/dq."""
    if q < 3.0:
        return 1.0 - q / 3.0 + q * q / 27.0, -1.0 / 3.0 + 2.0 * q / 27.0
    return 1.0 / q, -1.0 / (q * q)


class Platform:
    """Horizontal platform dynamics on three wheels.

    Parameters
    ----------
    config
        The ``plant.platform`` section.
    step_s
        Plant step, s.
    mass_kg
        Total mass moved horizontally, kg.
    yaw_inertia_kg_m2
        Yaw moment of inertia about the centre of gravity, kg m².
    wheel_distance_m
        Edge ℓ of the wheel triangle, m.
    """

    def __init__(self, config: PlatformConfig, step_s: float, *, mass_kg: float,
                 yaw_inertia_kg_m2: float, wheel_distance_m: float) -> None:
        for name, value in (('step_s', step_s), ('mass_kg', mass_kg),
                            ('yaw_inertia_kg_m2', yaw_inertia_kg_m2),
                            ('wheel_distance_m', wheel_distance_m)):
            if not (math.isfinite(value) and value > 0.0):
                msg = f'{name}: must be finite and > 0, got {value!r}'
                raise PlatformError(msg)
        self.config = config
        self.step_s = float(step_s)
        self.mass_kg = float(mass_kg)
        self.yaw_inertia_kg_m2 = float(yaw_inertia_kg_m2)
        self.wheel_distance_m = float(wheel_distance_m)
        self.positions = wheel_positions(wheel_distance_m)
        self.mu = config.resolved('friction_coefficient')
        self.radius_m = config.resolved('wheel_radius_m')
        self.c_kappa = config.resolved('longitudinal_stiffness_per_load')
        self.c_alpha = config.resolved('cornering_stiffness_per_load')
        self.wheel_inertia = config.wheel_inertia_kg_m2
        self._wheel_xy = [tuple(row) for row in self.positions.tolist()]
        self._tangential = np.column_stack([-self.positions[:, 1], self.positions[:, 0]])
        self.reset()

    def reset(self, pose: np.ndarray | None = None) -> None:
        """Stand still at ``pose`` = (x, y, yaw) in odom (default the origin)."""
        self._pose = np.zeros(3) if pose is None else np.array(pose, dtype=float)
        self._velocity = np.zeros(3)
        self._wheel_speed = np.zeros(3)
        self._steering = np.zeros(3)
        zero3, zero32 = np.zeros(3), np.zeros((3, 2))
        self.state = self._make_state(np.zeros(3), zero32, zero3, zero3, zero3, zero3)

    # -- helpers ------------------------------------------------------------------------------

    def _contact_velocities_body(self, velocity_body: np.ndarray, yaw_rate: float) -> np.ndarray:
        """(3, 2) contact-point velocities in the platform frame: v + ω × r_i."""
        return velocity_body[None, :] + yaw_rate * self._tangential

    def _make_state(self, acceleration: np.ndarray, force_body: np.ndarray, f_long: np.ndarray,
                    f_lat: np.ndarray, slip: np.ndarray, slip_angle: np.ndarray) -> PlatformState:
        yaw = self._pose[2]
        cos_yaw, sin_yaw = math.cos(yaw), math.sin(yaw)
        rotation = np.array([[cos_yaw, -sin_yaw], [sin_yaw, cos_yaw]])
        velocity_body = rotation.T @ self._velocity[:2]
        acceleration_body = rotation.T @ acceleration[:2]
        contact = self._pose[None, :2] + self.positions @ rotation.T
        contact_velocity = (self._contact_velocities_body(velocity_body, self._velocity[2])
                            @ rotation.T)
        return PlatformState(
            pose=self._pose.copy(), velocity=self._velocity.copy(), acceleration=acceleration,
            velocity_body=velocity_body, acceleration_body=acceleration_body,
            contact_points=contact, contact_velocities=contact_velocity,
            tyre_force_body=force_body, longitudinal_force_n=f_long, lateral_force_n=f_lat,
            steering_angle_rad=self._steering.copy(),
            wheel_speed_radps=(np.full(3, np.nan) if self.config.ideal_tracking
                               else self._wheel_speed.copy()),
            longitudinal_slip=slip, slip_angle_rad=slip_angle)

    # -- step ---------------------------------------------------------------------------------

    def step(self, wheel_load_n: np.ndarray, dt_s: float, *, wheels: WheelCommands | None = None,
             demanded: DemandedMotion | None = None) -> PlatformState:
        """Advance by ``dt_s`` with the vertical wheel loads of the previous plant step.

        Parameters
        ----------
        wheel_load_n
            (3,) vertical tyre forces on the road, N (>= 0; 0 = wheel lifted off).
        dt_s
            Step, s.
        wheels
            Wheel commands (required with the tyre model).
        demanded
            Demanded motion (required with ``ideal_tracking``).
        """
        load = np.asarray(wheel_load_n, dtype=float)
        if load.shape != (3,) or not np.all(np.isfinite(load)) or np.any(load < 0.0):
            msg = f'wheel_load_n: expected 3 finite loads >= 0 N, got {load.tolist()!r}'
            raise PlatformError(msg)
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            msg = f'dt_s: must be a finite time > 0 s, got {dt_s!r} s'
            raise PlatformError(msg)
        if self.config.ideal_tracking:
            if demanded is None:
                msg = 'demanded: ideal_tracking needs a demanded acceleration, got None'
                raise PlatformError(msg)
            self.state = self._step_ideal(demanded, dt_s)
        else:
            if wheels is None:
                msg = 'wheels: the tyre model needs wheel commands, got None'
                raise PlatformError(msg)
            self.state = self._step_tyres(wheels, load, dt_s)
        return self.state

    def _step_ideal(self, demanded: DemandedMotion, dt_s: float) -> PlatformState:
        accel_body = np.asarray(demanded.acceleration_mps2, dtype=float)
        yaw_accel = float(demanded.yaw_acceleration_radps2)
        # The demanded acceleration is constant in the platform frame over the step; it is
        # rotated with the mid-step yaw (exact for straight motion, second order in yaw).
        yaw_mid = self._pose[2] + 0.5 * dt_s * self._velocity[2] + 0.125 * dt_s**2 * yaw_accel
        cos_yaw, sin_yaw = math.cos(yaw_mid), math.sin(yaw_mid)
        accel = np.array([cos_yaw * accel_body[0] - sin_yaw * accel_body[1],
                          sin_yaw * accel_body[0] + cos_yaw * accel_body[1], yaw_accel])
        self._pose += self._velocity * dt_s + 0.5 * accel * dt_s**2
        self._velocity += accel * dt_s
        # Equal split of m a and equal tangential yaw forces, F_yaw = M_z / (3 l / sqrt(3)).
        lever = self.wheel_distance_m / math.sqrt(3.0)
        tangential = np.column_stack([-self.positions[:, 1], self.positions[:, 0]]) / lever
        yaw_force = self.yaw_inertia_kg_m2 * yaw_accel / (3.0 * lever)
        force_body = self.mass_kg * accel_body[None, :] / 3.0 + yaw_force * tangential
        velocity_body = self._contact_velocities_body(
            np.array([math.cos(self._pose[2]) * self._velocity[0]
                      + math.sin(self._pose[2]) * self._velocity[1],
                      -math.sin(self._pose[2]) * self._velocity[0]
                      + math.cos(self._pose[2]) * self._velocity[1]]), self._velocity[2])
        # Kinematic steering (digest §6 (b)): along the contact-point velocity, else along the
        # force, else unchanged.
        for wheel in range(3):
            if math.hypot(*velocity_body[wheel]) > 1e-6:
                self._steering[wheel] = math.atan2(velocity_body[wheel, 1],
                                                   velocity_body[wheel, 0])
            elif math.hypot(*force_body[wheel]) > 1e-9:
                self._steering[wheel] = math.atan2(force_body[wheel, 1], force_body[wheel, 0])
        cos_d, sin_d = np.cos(self._steering), np.sin(self._steering)
        f_long = cos_d * force_body[:, 0] + sin_d * force_body[:, 1]
        f_lat = -sin_d * force_body[:, 0] + cos_d * force_body[:, 1]
        nan3 = np.full(3, np.nan)
        return self._make_state(accel, force_body, f_long, f_lat, nan3, nan3.copy())

    def _brush(self, load: float, slip: float, tan_alpha: float) -> tuple[float, float, float]:
        """Brush-model forces (wheel frame) and dF_x/dκ at load ``load`` (N)."""
        limit = self.mu * load
        if limit <= 0.0:
            return 0.0, 0.0, 0.0
        stiff_long = self.c_kappa * load
        linear_long = stiff_long * slip
        linear_lat = -self.c_alpha * load * tan_alpha
        q = math.hypot(linear_long, linear_lat) / limit
        h, dh = _brush_factor(q)
        # dF_x/dκ = C (h + κ_lin h'(q) dq/dκ) with dq/dκ = C F_lin,x / (q limit²).
        dq = stiff_long * linear_long / (q * limit * limit) if q > 0.0 else 0.0
        return linear_long * h, linear_lat * h, stiff_long * h + linear_long * dh * dq

    def _wheel_kinematics(self, wheel: int, velocity_body: tuple[float, float],
                          yaw_rate: float) -> tuple[float, float]:
        """Longitudinal and lateral contact-point speed of ``wheel`` in its own frame."""
        px, py = self._wheel_xy[wheel]
        cvx = velocity_body[0] - yaw_rate * py
        cvy = velocity_body[1] + yaw_rate * px
        cos_d, sin_d = self._steer_cos[wheel], self._steer_sin[wheel]
        return cos_d * cvx + sin_d * cvy, -sin_d * cvx + cos_d * cvy

    def _step_tyres(self, wheels: WheelCommands, load: np.ndarray, dt_s: float) -> PlatformState:
        # Plain floats: three wheels are far too few for numpy to pay off per step.
        steering = [float(angle) for angle in wheels.steering_angle_rad]
        self._steering = np.array(steering)
        self._steer_cos = [math.cos(angle) for angle in steering]
        self._steer_sin = [math.sin(angle) for angle in steering]
        torques = [float(torque) for torque in wheels.drive_torque_nm]
        loads = load.tolist()
        x, y, yaw = self._pose.tolist()
        vx, vy, yaw_rate = self._velocity.tolist()
        cos_yaw, sin_yaw = math.cos(yaw), math.sin(yaw)
        velocity_body = (cos_yaw * vx + sin_yaw * vy, -sin_yaw * vx + cos_yaw * vy)
        radius, inertia = self.radius_m, self.wheel_inertia
        low_speed = self.config.low_speed_m_per_s
        omega = self._wheel_speed.tolist()
        f_long_all, f_lat_all, force_x, force_y = [0.0] * 3, [0.0] * 3, [0.0] * 3, [0.0] * 3
        for wheel in range(3):
            v_long, v_lat = self._wheel_kinematics(wheel, velocity_body, yaw_rate)
            reference_speed = max(abs(v_long), low_speed)
            tan_alpha = v_lat / reference_speed
            slip = (omega[wheel] * radius - v_long) / reference_speed
            f_long, f_lat, df_dkappa = self._brush(loads[wheel], slip, tan_alpha)
            # Linearly implicit Euler for the stiff spin mode: J dω = h (T - r (F + F' dω)),
            # F' = dF_x/dω = dF_x/dκ · r / v_ref; then the force is evaluated exactly at the
            # new spin rate, so it never leaves the friction circle.
            df_domega = df_dkappa * radius / reference_speed
            d_omega = (dt_s * (torques[wheel] - radius * f_long)
                       / (inertia + dt_s * radius * df_domega))
            omega[wheel] += d_omega
            slip = (omega[wheel] * radius - v_long) / reference_speed
            f_long, f_lat, _ = self._brush(loads[wheel], slip, tan_alpha)
            cos_d, sin_d = self._steer_cos[wheel], self._steer_sin[wheel]
            f_long_all[wheel], f_lat_all[wheel] = f_long, f_lat
            force_x[wheel] = cos_d * f_long - sin_d * f_lat
            force_y[wheel] = sin_d * f_long + cos_d * f_lat
        self._wheel_speed = np.array(omega)
        total_x, total_y = sum(force_x), sum(force_y)
        moment = sum(px * fy - py * fx for (px, py), fx, fy
                     in zip(self._wheel_xy, force_x, force_y, strict=True))
        ax = (cos_yaw * total_x - sin_yaw * total_y) / self.mass_kg
        ay = (sin_yaw * total_x + cos_yaw * total_y) / self.mass_kg
        yaw_accel = moment / self.yaw_inertia_kg_m2
        # Semi-implicit Euler: velocity first, then the position with the new velocity.
        vx, vy, yaw_rate = vx + ax * dt_s, vy + ay * dt_s, yaw_rate + yaw_accel * dt_s
        self._velocity = np.array([vx, vy, yaw_rate])
        self._pose = np.array([x + vx * dt_s, y + vy * dt_s, yaw + yaw_rate * dt_s])
        # Slips reported at the new state.
        cos_yaw, sin_yaw = math.cos(self._pose[2]), math.sin(self._pose[2])
        velocity_body = (cos_yaw * vx + sin_yaw * vy, -sin_yaw * vx + cos_yaw * vy)
        slips, slip_angles = [0.0] * 3, [0.0] * 3
        for wheel in range(3):
            v_long, v_lat = self._wheel_kinematics(wheel, velocity_body, yaw_rate)
            reference_speed = max(abs(v_long), low_speed)
            slips[wheel] = (omega[wheel] * radius - v_long) / reference_speed
            slip_angles[wheel] = math.atan(v_lat / reference_speed)
        return self._make_state(
            np.array([ax, ay, yaw_accel]), np.column_stack([force_x, force_y]),
            np.array(f_long_all), np.array(f_lat_all), np.array(slips), np.array(slip_angles))
