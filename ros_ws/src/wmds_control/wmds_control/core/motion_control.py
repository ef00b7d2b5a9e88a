"""Motion control of the three-wheeled WMDS: tyre-force distribution, steering, drive torques.

Betz's motion control (2013; dissertation §2.6.2.2, Fig. A.1-3, digest §6) and the distributions
of §8.5.2 (digest §5.4):

(a) **Forces.** ``F = m_tot·a_dem`` and ``M_z = J_z·ψ̈_dem`` at the CG. The translational share
    of every wheel is parallel to ``a_dem``; its magnitude follows the distribution:

    * FMC (8.44): ``F_i = F_z,T,i(a)·a/g`` (equal friction utilisation),
    * EMC (8.51): ``F_i = m_tot·a/3``,
    * DMC (8.56–8.59): ``F_i = F_z,T,i(a_Fix)·a/g`` with the fixed design acceleration a_Fix,
    * EFMC / EDMC: EMC, moving to FMC / DMC when the friction criterion (8.55)
      ``μ_act,i = (m_tot·a/3)/F_z,T,i ≥ μ_lim`` is met,

    with the wheel loads of the rigid vehicle (8.45–8.47)
    ``F_z,T,i = m_tot·g/3 − 2·h_CG,tot/(√3·ℓ)·m_tot·a·cos(θ_i − ξ)``. The yaw share is equal and
    tangential on every wheel, ``M_z/(3·ℓ/√3)``, and is added as a vector. All distributions sum
    to ``m_tot·a`` and create no yaw moment of their own (the load-transfer terms are parallel
    to ``a`` and sum to zero), so the moment is exactly ``J_z·ψ̈``.

    **Switching (EFMC/EDMC)** — a decision the dissertation leaves open (digest §10 item 8): the
    switch is *worst-wheel* (one blend weight ``w`` for all wheels, because per-wheel switching
    would break ``ΣF = m·a``) and *continuous*: ``F_i = (1 − w)·F_EMC,i + w·F_FMC/DMC,i`` with
    the smallest ``w ∈ [0, 1]`` that keeps every wheel at or below μ_lim. Since μ_i(w) is
    linear in ``w``, ``w = max_i (μ_E,i − μ_lim)/(μ_E,i − μ_F,i)``. Pure EMC up to the limit
    (front wheel at 4.5 m/s², ξ = 0°, with h/ℓ = 0.217), FMC from ``a = μ_lim·g``. Being a
    continuous function of the demand, it cannot chatter and needs no hysteresis.

(b) **Kinematic steering.** Wheel velocity ``v_i = v_CG + ψ̇ × r_i`` from the platform
    velocities; ``δ_kin,i = atan2(v_y,i, v_x,i)``, or that angle + π when rolling backwards is
    closer to the present steering angle (the wheel reverses instead of turning half a circle,
    §8.8.4.2).
(c) **Slip angle** (2.7): ``|F_i|·sin(ξ_i − δ_kin,i − α_i) − σ·c_α·α_i = 0`` (σ = +1 rolling
    forwards, −1 backwards) by safeguarded Newton iteration inside the bracket
    ``|α| ≤ |F|/c_α``, which always contains a root; bisection is the fallback.
(d) **Drive torque** ``F_x,W·r_roll`` with ``F_x,W = |F|·cos(ξ − δ)``.

**Singular configurations** (§8.8.4.2: wheel speed near zero, washout reversal off the radial
line) can be avoided upstream: the cueing's direction-rate limit (off by default) plans the
platform motion so that no wheel velocity turns faster than the wheel can be steered
(docs/motion.md §2.6). Here the steering follows the velocity direction; near a wheel's
standstill the turn is weighted with ``s²/(s² + u_0²)`` so a stopped wheel holds its angle, the
slip angle is faded with ``w = s⁴/(s⁴ + v_0⁴)``, and the steering rate is limited to
``steering_rate_limit_radps`` every step, so the steering never jumps. :class:`SingularStates`
counts what is left (steps at the steering-rate limit, reversals under force) for the node's
diagnostics and the engine summary.

The streaming :class:`MotionControl` and the whole-record :func:`motion_control` give the same
numbers: the force distribution is vectorised for the record and runs over plain floats in the
step with the same IEEE operations in the same order (bitwise equal); the steering recursion
(which depends on the previous angle) is one shared plain-float kernel.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, NamedTuple

import numpy as np

from wmds_sim.core.params import GRAVITY_MPS2
from wmds_sim.core.plant import platform_config_for
from wmds_sim.core.schema import param

__all__ = [
    'DISTRIBUTION_DMC',
    'DISTRIBUTION_EDMC',
    'DISTRIBUTION_EFMC',
    'DISTRIBUTION_EMC',
    'DISTRIBUTION_FMC',
    'GRAVITY_MPS2',
    'WHEEL_ANGLES_RAD',
    'ForceDistribution',
    'MotionControl',
    'MotionControlConfig',
    'MotionControlError',
    'MotionControlGeometry',
    'SingularStates',
    'WheelCommands',
    'distribute_forces',
    'geometry_for_plant',
    'geometry_from_vehicle_params',
    'motion_control',
    'singular_states',
    'solve_slip_angle',
    'wheel_loads',
]


# uint8 codes of wmds_msgs/msg/WheelCommand.msg
DISTRIBUTION_FMC = 0
DISTRIBUTION_EMC = 1
DISTRIBUTION_DMC = 2
DISTRIBUTION_EFMC = 3
DISTRIBUTION_EDMC = 4
_MODE_CODES = {'fmc': DISTRIBUTION_FMC, 'emc': DISTRIBUTION_EMC, 'dmc': DISTRIBUTION_DMC,
               'efmc': DISTRIBUTION_EFMC, 'edmc': DISTRIBUTION_EDMC}

#: Angular positions θ_i of the wheels (front, rear-left, rear-right) around the CG.
WHEEL_ANGLES_RAD = (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)
_COS = np.cos(np.array(WHEEL_ANGLES_RAD))
_SIN = np.sin(np.array(WHEEL_ANGLES_RAD))


class MotionControlError(ValueError):
    """Invalid input to the motion control (time step, shapes, non-physical values)."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class MotionControlGeometry:
    """Vehicle numbers the motion control needs; see :func:`geometry_from_vehicle_params`."""

    mass_kg: float = param(1199.0, unit='kg', gt=0.0, doc='m_tot, whole vehicle with subject',
                           source='wmds_sim config morpheus.yaml (m_BP + m_TP), digest §1.1')
    yaw_inertia_kg_m2: float = param(900.0, unit='kg m^2', gt=0.0, doc='J_z about the CG',
                                     source='morpheus.yaml (J_BP,z + J_TP,z)')
    wheel_distance_m: float = param(1.85, unit='m', gt=0.0, doc='ℓ, edge of the wheel triangle',
                                    source='digest §1.1 (1.8–1.9 m), morpheus.yaml')
    cg_height_m: float = param(0.4013, unit='m', gt=0.0, doc='h_CG,tot above ground',
                               source='digest §1.1 (h/ℓ = 0.217, eq. 8.55)')
    rolling_radius_m: float = param(0.150, unit='m', gt=0.0, doc='effective rolling radius',
                                    source='§2.6.1.1 (solid tyre radius 150 mm); a run takes '
                                           'the plant\'s (geometry_for_plant)')
    cornering_stiffness_n_per_rad: float = param(
        17000.0, unit='N/rad', gt=0.0, doc='c_α, linear cornering stiffness per wheel',
        source='solid preset 4.34/rad × 3921 N (docs/motion.md §3.3); a run takes the '
               'plant\'s (geometry_for_plant)')

    @property
    def wheel_positions_m(self) -> np.ndarray:
        """(3, 2) wheel contact points in the CG frame, radius ℓ/√3."""
        radius = self.wheel_distance_m / math.sqrt(3.0)
        return np.column_stack((radius * _COS, radius * _SIN))


def geometry_from_vehicle_params(params: Any, platform: Any) -> MotionControlGeometry:
    """Build the geometry from ``VehicleParams`` and the run's resolved platform section.

    ``platform`` is the ``PlatformConfig`` the plant rolls on, as
    ``wmds_sim.core.plant.platform_config_for`` resolves it (tyre preset, vehicle tyre radius):
    the rolling radius is its ``wheel_radius_m`` and the cornering stiffness is the plant's own
    linear one at the static wheel load, ``c_α = (C_α/F_z)·m_tot·g/3``, so the slip angle of
    eq. 2.7 is the one the platform's tyres need (the brush model's slope at zero slip angle).
    ``J_z`` is the sum of the HBP and HTP yaw inertias about the CG.
    """
    return MotionControlGeometry(
        mass_kg=params.mass_total_kg,
        yaw_inertia_kg_m2=params.inertia_hbp_z_kg_m2 + params.inertia_htp_z_kg_m2,
        wheel_distance_m=params.wheel_distance_m,
        cg_height_m=params.cg_height_total_m,
        rolling_radius_m=platform.resolved('wheel_radius_m'),
        cornering_stiffness_n_per_rad=(platform.resolved('cornering_stiffness_per_load')
                                       * params.static_wheel_load_n),
    )


def geometry_for_plant(plant: Any, params: Any) -> MotionControlGeometry:
    """The geometry of a run: :func:`geometry_from_vehicle_params` of the plant's platform.

    The one place the motion-control node and the offline engine take their geometry from, so
    the tyre the motion control assumes is the tyre the plant simulates.
    """
    return geometry_from_vehicle_params(params, platform_config_for(plant, params))


@dataclasses.dataclass(frozen=True, kw_only=True)
class MotionControlConfig:
    """YAML section ``motion_control``."""

    distribution: str = param('efmc', choices=('fmc', 'emc', 'dmc', 'efmc', 'edmc'),
                              doc='tyre-force distribution', source='§8.5.2 (EFMC selected)')
    friction_limit: float = param(0.7, gt=0.0, le=1.5, doc='μ_lim of the switching criterion',
                                  source='§8.5.2, eq. 8.55')
    design_accel_mps2: float = param(8.0, unit='m/s^2', gt=0.0,
                                     doc='a_Fix of the DMC wheel loads',
                                     source='§8.5.2, eqs. 8.56–8.59')
    steering_rate_limit_radps: float = param(3.0, unit='rad/s', gt=0.0,
                                             doc='largest steering rate commanded',
                                             source='docs/motion.md (n.g.)')
    low_speed_mps: float = param(0.1, unit='m/s', gt=0.0,
                                 doc='v_0: below it the slip angle of eq. 2.7 fades out',
                                 source='docs/motion.md §3.3')
    steering_hold_speed_mps: float = param(
        0.005, unit='m/s', gt=0.0,
        doc='u_0: wheel speed below which the steering holds its angle',
        source='docs/motion.md §3.3 (above the odometry noise, far below the 0.1 m/s of v_0)')
    singular_episode_gap_s: float = param(
        1.0, unit='s', gt=0.0,
        doc='steps at the steering-rate limit closer than this form one singular episode',
        source='docs/motion.md §3.4 (one situation of §8.8.4.2 lasts ≈ 0.1–1 s)')
    reversal_force_n: float = param(
        100.0, unit='N', ge=0.0,
        doc='drive force above which a sign change of the rolling speed is counted',
        source='docs/motion.md §3.4 (above the washout share m_tot/3 · 0.15 m/s² ≈ 60 N)')
    slip_correction: bool = param(True, doc='add the slip angle of eq. 2.7 to δ_kin',
                                  source='§2.6.2.2')
    slip_tolerance_n: float = param(1e-6, unit='N', gt=0.0,
                                    doc='residual of eq. 2.7 at convergence',
                                    source='docs/motion.md')
    slip_max_iterations: int = param(50, ge=1, doc='iteration limit of the slip solver',
                                     source='docs/motion.md')


# ----------------------------------------------------------------------------------------------
# (a) Force distribution (vectorised, only + − × ÷ and sqrt)
# ----------------------------------------------------------------------------------------------


class ForceDistribution(NamedTuple):
    """Per-wheel results of :func:`distribute_forces`; arrays of shape (N, 3), blend (N,)."""

    force_x_n: np.ndarray
    force_y_n: np.ndarray
    wheel_load_n: np.ndarray
    friction_utilisation: np.ndarray   # |F_translational,i| / F_z,i (criterion 8.55 basis)
    blend: np.ndarray                  # w: 0 = EMC, 1 = FMC/DMC (EFMC/EDMC only)
    mode: np.ndarray                   # DISTRIBUTION_* per wheel


def wheel_loads(geometry: MotionControlGeometry, accel_x_mps2: np.ndarray,
                accel_y_mps2: np.ndarray) -> np.ndarray:
    """Rigid-vehicle tyre loads (8.45–8.47), shape (N, 3) (N).

    ``a·cos(θ_i − ξ)`` is evaluated as ``a_x·cos θ_i + a_y·sin θ_i``.
    """
    ax = np.asarray(accel_x_mps2, dtype=float)[..., None]
    ay = np.asarray(accel_y_mps2, dtype=float)[..., None]
    m, h, ell = geometry.mass_kg, geometry.cg_height_m, geometry.wheel_distance_m
    transfer = 2.0 * h / (math.sqrt(3.0) * ell) * m
    return m * GRAVITY_MPS2 / 3.0 - transfer * (ax * _COS + ay * _SIN)


def distribute_forces(geometry: MotionControlGeometry, config: MotionControlConfig,
                      accel_x_mps2: np.ndarray, accel_y_mps2: np.ndarray,
                      yaw_accel_radps2: np.ndarray) -> ForceDistribution:
    """Step (a): demanded tyre forces in the platform frame for N samples."""
    ax = np.atleast_1d(np.asarray(accel_x_mps2, dtype=float))
    ay = np.atleast_1d(np.asarray(accel_y_mps2, dtype=float))
    yaw_acc = np.atleast_1d(np.asarray(yaw_accel_radps2, dtype=float))
    m, g = geometry.mass_kg, GRAVITY_MPS2
    loads = wheel_loads(geometry, ax, ay)
    positive = np.maximum(loads, 1e-9)  # a lifted wheel gets (almost) no force share
    accel = np.sqrt(ax * ax + ay * ay)[:, None]
    emc = np.full_like(loads, m / 3.0)       # force per unit acceleration, along a_dem
    fmc = positive / g
    if config.distribution in ('dmc', 'edmc'):
        safe = np.where(accel > 0.0, accel, 1.0)
        cos_rel = np.where(accel > 0.0, (ax[:, None] * _COS + ay[:, None] * _SIN) / safe, 0.0)
        fixed = (m * g / 3.0 - 2.0 * geometry.cg_height_m / (math.sqrt(3.0)
                 * geometry.wheel_distance_m) * m * config.design_accel_mps2 * cos_rel)
        target = np.maximum(fixed, 0.0) / g
    else:
        target = fmc
    count = ax.shape[0]
    code = _MODE_CODES[config.distribution]
    if config.distribution in ('fmc', 'dmc'):
        per_accel = target
        blend = np.ones(count)
        mode = np.full((count, 3), code, dtype=np.uint8)
    elif config.distribution == 'emc':
        per_accel = emc
        blend = np.zeros(count)
        mode = np.full((count, 3), code, dtype=np.uint8)
    else:
        mu_emc = emc * accel / positive
        mu_target = target * accel / positive
        limit = config.friction_limit
        over = mu_emc > limit
        # μ_i(w) = (1 − w) μ_E,i + w μ_T,i; smallest w with μ_i(w) <= μ_lim on every wheel.
        gap = mu_emc - mu_target
        need = np.where(over & (mu_target < limit), (mu_emc - limit) / np.where(
            gap > 0.0, gap, 1.0), np.where(over, 1.0, 0.0))
        blend = np.clip(np.max(need, axis=1), 0.0, 1.0)
        per_accel = (1.0 - blend[:, None]) * emc + blend[:, None] * target
        switched = DISTRIBUTION_FMC if config.distribution == 'efmc' else DISTRIBUTION_DMC
        row = np.where(blend <= 0.0, DISTRIBUTION_EMC, np.where(blend >= 1.0, switched, code))
        mode = np.repeat(row.astype(np.uint8)[:, None], 3, axis=1)
    force_x = per_accel * ax[:, None]
    force_y = per_accel * ay[:, None]
    utilisation = per_accel * accel / positive
    yaw_force = geometry.yaw_inertia_kg_m2 * yaw_acc[:, None] / (math.sqrt(3.0)
                                                                  * geometry.wheel_distance_m)
    force_x = force_x - yaw_force * _SIN   # tangential direction (−sin θ_i, cos θ_i)
    force_y = force_y + yaw_force * _COS
    return ForceDistribution(force_x, force_y, loads, utilisation, blend, mode)


_COS_L = _COS.tolist()
_SIN_L = _SIN.tolist()


def _distribute_one(geometry: MotionControlGeometry, config: MotionControlConfig, ax: float,
                    ay: float, yaw_acc: float) -> tuple[list[float], ...]:
    """:func:`distribute_forces` for one sample over plain floats (the streaming step).

    The same IEEE operations in the same order as the vectorised version (only + − × ÷ and
    sqrt, which are correctly rounded), so both give identical numbers.
    """
    m, g = geometry.mass_kg, GRAVITY_MPS2
    h, ell = geometry.cg_height_m, geometry.wheel_distance_m
    transfer = 2.0 * h / (math.sqrt(3.0) * ell) * m
    projections = [ax * _COS_L[i] + ay * _SIN_L[i] for i in range(3)]
    loads = [m * g / 3.0 - transfer * projections[i] for i in range(3)]
    positive = [max(load, 1e-9) for load in loads]
    accel = math.sqrt(ax * ax + ay * ay)
    emc = m / 3.0
    distribution = config.distribution
    if distribution in ('dmc', 'edmc'):
        scale = 2.0 * h / (math.sqrt(3.0) * ell) * m * config.design_accel_mps2
        target = [max(m * g / 3.0 - scale * (projections[i] / accel if accel > 0.0 else 0.0),
                      0.0) / g for i in range(3)]
    else:
        target = [positive[i] / g for i in range(3)]
    code = _MODE_CODES[distribution]
    if distribution in ('fmc', 'dmc'):
        per_accel, blend, modes = target, 1.0, [float(code)] * 3
    elif distribution == 'emc':
        per_accel, blend, modes = [emc] * 3, 0.0, [float(code)] * 3
    else:
        limit = config.friction_limit
        blend = 0.0
        for i in range(3):
            mu_emc = emc * accel / positive[i]
            mu_target = target[i] * accel / positive[i]
            if mu_emc > limit:
                gap = mu_emc - mu_target
                need = (mu_emc - limit) / (gap if gap > 0.0 else 1.0) if mu_target < limit \
                    else 1.0
                blend = max(blend, need)
        blend = min(max(blend, 0.0), 1.0)
        per_accel = [(1.0 - blend) * emc + blend * target[i] for i in range(3)]
        switched = DISTRIBUTION_FMC if distribution == 'efmc' else DISTRIBUTION_DMC
        row = DISTRIBUTION_EMC if blend <= 0.0 else (switched if blend >= 1.0 else code)
        modes = [float(row)] * 3
    yaw_force = geometry.yaw_inertia_kg_m2 * yaw_acc / (math.sqrt(3.0) * ell)
    force_x = [per_accel[i] * ax - yaw_force * _SIN_L[i] for i in range(3)]
    force_y = [per_accel[i] * ay + yaw_force * _COS_L[i] for i in range(3)]
    utilisation = [per_accel[i] * accel / positive[i] for i in range(3)]
    return force_x, force_y, loads, utilisation, [blend], modes


# ----------------------------------------------------------------------------------------------
# (b)–(d) Steering kernels (plain floats)
# ----------------------------------------------------------------------------------------------


def _wrap_pi(angle: float) -> float:
    """Angle in [−π, π)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def solve_slip_angle(force_n: float, relative_angle_rad: float, cornering_stiffness: float,
                     *, rolling_sign: float = 1.0, tolerance_n: float = 1e-6,
                     max_iterations: int = 50) -> tuple[float, int]:
    """Slip angle α of eq. 2.7: ``|F|·sin(β − α) − σ·c_α·α = 0`` with β = ξ − δ_kin.

    Safeguarded Newton iteration in the bracket ``|α| ≤ |F|/c_α`` (it contains a root because
    ``σ c_α α`` spans ``[−|F|, |F|]`` there); a Newton step leaving the bracket is replaced by
    bisection. Returns ``(α, iterations)``.

    Raises
    ------
    MotionControlError
        If ``force_n`` is negative or ``cornering_stiffness`` not positive.
    """
    if force_n < 0.0 or cornering_stiffness <= 0.0:
        msg = (f'force_n must be >= 0 N and cornering_stiffness > 0 N/rad, got {force_n!r} N '
               f'and {cornering_stiffness!r} N/rad')
        raise MotionControlError(msg)
    if force_n == 0.0:
        return 0.0, 0
    sigma = 1.0 if rolling_sign >= 0.0 else -1.0
    width = min(force_n / cornering_stiffness, 0.5 * math.pi)
    # Oriented bracket: residual(low) >= 0 >= residual(high) (σ = −1 mirrors it).
    low, high = (-width, width) if sigma > 0.0 else (width, -width)

    def residual(alpha: float) -> float:
        return force_n * math.sin(relative_angle_rad - alpha) - sigma * cornering_stiffness * alpha

    if width < force_n / cornering_stiffness and residual(low) < residual(high):
        # Very soft tyre: the bracket was cut to ±π/2, orient it by evaluation.
        low, high = high, low
    denominator = sigma * cornering_stiffness + force_n * math.cos(relative_angle_rad)
    alpha = force_n * math.sin(relative_angle_rad) / denominator if abs(
        denominator) > 1e-12 else 0.0
    if not min(low, high) <= alpha <= max(low, high):
        alpha = 0.5 * (low + high)
    for iteration in range(1, max_iterations + 1):
        value = residual(alpha)
        if abs(value) <= tolerance_n:
            return alpha, iteration
        if value > 0.0:
            low = alpha
        else:
            high = alpha
        slope = -force_n * math.cos(relative_angle_rad - alpha) - sigma * cornering_stiffness
        step = alpha - value / slope if slope != 0.0 else 0.5 * (low + high)
        alpha = step if min(low, high) < step < max(low, high) else 0.5 * (low + high)
    return alpha, max_iterations


def _half_turn(angle: float) -> float:
    """Angle modulo π in [−π/2, π/2): the same wheel axis line, either rolling direction."""
    return (angle + 0.5 * math.pi) % math.pi - 0.5 * math.pi


def _steer_wheel(vx: float, vy: float, fx: float, fy: float, previous: float, dt_s: float,
                 geometry: MotionControlGeometry,
                 config: MotionControlConfig) -> tuple[float, float, float, float, float]:
    """One wheel, one step: (unwrapped steering angle, rate, slip angle, F_x,W, rolling speed).

    The kinematic target is the velocity direction, taken modulo π relative to the present
    angle (so the wheel reverses instead of turning half a circle). The cueing's direction-rate
    limit, where enabled, plans the platform motion so that this direction never turns faster
    than the wheel can follow (docs/motion.md §2.6); near a wheel's standstill, where the
    measured direction is noise, the turn is weighted with ``s²/(s² + u_0²)`` of the wheel
    speed s, so a stopped wheel holds its angle and a wheel reversing along its line does not
    steer. The step is then rate-limited.
    """
    speed2 = vx * vx + vy * vy
    rolling = 1.0
    turn_velocity = 0.0
    if speed2 > 0.0:
        heading = _wrap_pi(math.atan2(vy, vx) - previous)
        turn_velocity = _half_turn(heading)
        if abs(heading) > 0.5 * math.pi:
            rolling = -1.0
    force = math.hypot(fx, fy)
    direction = math.atan2(fy, fx) if force > 0.0 else previous
    hold_2 = config.steering_hold_speed_mps * config.steering_hold_speed_mps
    kinematic = previous + speed2 / (speed2 + hold_2) * turn_velocity
    v0_2 = config.low_speed_mps * config.low_speed_mps
    weight = speed2 * speed2 / (speed2 * speed2 + v0_2 * v0_2)
    slip = 0.0
    if config.slip_correction and force > 0.0:
        slip, _ = solve_slip_angle(
            force, _wrap_pi(direction - kinematic), geometry.cornering_stiffness_n_per_rad,
            rolling_sign=rolling, tolerance_n=config.slip_tolerance_n,
            max_iterations=config.slip_max_iterations)
        slip *= weight  # a slip angle needs rolling; at standstill the wheel is not steered
    change = kinematic + slip - previous
    limit = config.steering_rate_limit_radps * dt_s
    if change > limit:
        change = limit
    elif change < -limit:
        change = -limit
    angle = previous + change
    rolling_speed = vx * math.cos(angle) + vy * math.sin(angle)
    return angle, change / dt_s, slip, force * math.cos(direction - angle), rolling_speed


# ----------------------------------------------------------------------------------------------
# Outputs
# ----------------------------------------------------------------------------------------------


class WheelCommands(NamedTuple):
    """Per-wheel commands (wmds_msgs/WheelCommand) plus diagnostics; arrays (N, 3) or (3,)."""

    steering_angle_rad: np.ndarray     # in [−π, π), from the platform x axis
    steering_rate_radps: np.ndarray
    drive_torque_nm: np.ndarray        # positive drives the wheel along its heading
    force_x_n: np.ndarray              # demanded tyre force, platform frame
    force_y_n: np.ndarray
    distribution_mode: np.ndarray      # DISTRIBUTION_* (uint8)
    wheel_load_n: np.ndarray           # F_z,T,i (8.45–8.47)
    slip_angle_rad: np.ndarray         # α_i of eq. 2.7
    friction_utilisation: np.ndarray   # translational |F_i| / F_z,i
    blend: np.ndarray                  # EMC → FMC/DMC weight, (N,) or ()
    rolling_speed_mps: np.ndarray      # wheel velocity along the commanded heading


def _check_dt(dt_s: float) -> None:
    if not dt_s > 0.0 or not math.isfinite(dt_s):
        msg = f'dt_s must be a positive finite time step in s, got {dt_s!r}'
        raise MotionControlError(msg)


class MotionControl:
    """Streaming motion control; one :meth:`step` per MCA sample.

    Parameters
    ----------
    geometry
        Vehicle numbers (mass, inertia, ℓ, h_CG,tot, rolling radius, c_α).
    config
        The ``motion_control`` section.
    initial_steering_rad
        Steering angles of the three wheels at reset.
    """

    def __init__(self, geometry: MotionControlGeometry, config: MotionControlConfig, *,
                 initial_steering_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        self.geometry = geometry
        self.config = config
        self._initial = tuple(float(angle) for angle in initial_steering_rad)
        self._positions = geometry.wheel_positions_m.tolist()
        self.reset()

    def reset(self) -> None:
        """Platform at rest, steering at the initial angles."""
        self._steering = list(self._initial)
        self._vx = self._vy = self._yaw_rate = 0.0

    def step(self, accel_x_mps2: float, accel_y_mps2: float, yaw_accel_radps2: float,
             dt_s: float, *, velocity: tuple[float, float, float] | None = None
             ) -> WheelCommands:
        """Commands for the demand of this step (platform frame).

        Parameters
        ----------
        accel_x_mps2, accel_y_mps2, yaw_accel_radps2
            Demanded platform accelerations (MCA output).
        dt_s
            Step (s).
        velocity
            Platform velocity ``(v_x, v_y, ψ̇)`` in the platform frame at this sample (MCA
            output). Without it the demands are integrated internally (exact rotation of the
            body-frame velocity, constant acceleration over the step).
        """
        _check_dt(dt_s)
        if velocity is not None:
            self._vx, self._vy, self._yaw_rate = (float(value) for value in velocity)
        vx, vy, yaw_rate = self._vx, self._vy, self._yaw_rate
        fx, fy, loads, utilisation, blend, modes = _distribute_one(
            self.geometry, self.config, accel_x_mps2, accel_y_mps2, yaw_accel_radps2)
        angles, rates, slips, longitudinal, rolling = self._steer(vx, vy, yaw_rate, fx, fy, dt_s)
        # Internal integration for the next sample (used when no velocity is passed).
        turn = yaw_rate * dt_s + 0.5 * yaw_accel_radps2 * dt_s * dt_s
        bx, by = vx + accel_x_mps2 * dt_s, vy + accel_y_mps2 * dt_s
        cos_t, sin_t = math.cos(turn), math.sin(turn)
        self._vx, self._vy = cos_t * bx + sin_t * by, -sin_t * bx + cos_t * by
        self._yaw_rate = yaw_rate + yaw_accel_radps2 * dt_s
        radius = self.geometry.rolling_radius_m
        wrapped = [angle if -math.pi <= angle < math.pi else _wrap_pi(angle) for angle in angles]
        return WheelCommands(
            steering_angle_rad=np.array(wrapped), steering_rate_radps=np.array(rates),
            drive_torque_nm=np.array([f_long * radius for f_long in longitudinal]),
            force_x_n=np.array(fx), force_y_n=np.array(fy),
            distribution_mode=np.array(modes, dtype=np.uint8), wheel_load_n=np.array(loads),
            slip_angle_rad=np.array(slips), friction_utilisation=np.array(utilisation),
            blend=np.array(blend[0]), rolling_speed_mps=np.array(rolling))

    def _steer(self, vx: float, vy: float, yaw_rate: float, fx: list[float], fy: list[float],
               dt_s: float) -> tuple[list[float], ...]:
        angles, rates, slips, longitudinal, rolling = [], [], [], [], []
        for wheel, (x, y) in enumerate(self._positions):
            angle, rate, slip, f_long, speed = _steer_wheel(
                vx - yaw_rate * y, vy + yaw_rate * x, fx[wheel], fy[wheel],
                self._steering[wheel], dt_s, self.geometry, self.config)
            self._steering[wheel] = angle
            angles.append(angle)
            rates.append(rate)
            slips.append(slip)
            longitudinal.append(f_long)
            rolling.append(speed)
        return angles, rates, slips, longitudinal, rolling


def _commands(angles: np.ndarray, rates: np.ndarray, longitudinal: np.ndarray,
              slips: np.ndarray, rolling: np.ndarray, forces: ForceDistribution,
              geometry: MotionControlGeometry) -> WheelCommands:
    inside = (angles >= -math.pi) & (angles < math.pi)  # leave those untouched by rounding
    wrapped = np.where(inside, angles, (angles + math.pi) % (2.0 * math.pi) - math.pi)
    return WheelCommands(
        steering_angle_rad=wrapped, steering_rate_radps=rates,
        drive_torque_nm=longitudinal * geometry.rolling_radius_m,
        force_x_n=forces.force_x_n, force_y_n=forces.force_y_n,
        distribution_mode=forces.mode, wheel_load_n=forces.wheel_load_n,
        slip_angle_rad=slips, friction_utilisation=forces.friction_utilisation,
        blend=forces.blend, rolling_speed_mps=rolling)


def motion_control(geometry: MotionControlGeometry, config: MotionControlConfig,
                   accel_x_mps2: np.ndarray, accel_y_mps2: np.ndarray,
                   yaw_accel_radps2: np.ndarray, dt_s: float, *,
                   velocity_x_mps: np.ndarray | None = None,
                   velocity_y_mps: np.ndarray | None = None,
                   yaw_rate_radps: np.ndarray | None = None,
                   initial_steering_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
                   ) -> WheelCommands:
    """Whole-record motion control; equal to :class:`MotionControl` stepped sample by sample.

    The velocities (platform frame, e.g. from ``CueingRecord``) are given all three or none;
    without them the demands are integrated as in :meth:`MotionControl.step`.
    """
    _check_dt(dt_s)
    ax = np.asarray(accel_x_mps2, dtype=float)
    count = ax.shape[0] if ax.ndim == 1 else -1
    arrays = {'accel_y_mps2': accel_y_mps2, 'yaw_accel_radps2': yaw_accel_radps2}
    given = [velocity_x_mps is not None, velocity_y_mps is not None, yaw_rate_radps is not None]
    if any(given) and not all(given):
        msg = 'velocity_x_mps, velocity_y_mps and yaw_rate_radps must be given together'
        raise MotionControlError(msg)
    if all(given):
        arrays.update(velocity_x_mps=velocity_x_mps, velocity_y_mps=velocity_y_mps,
                      yaw_rate_radps=yaw_rate_radps)
    checked = {}
    for name, values in {'accel_x_mps2': ax, **arrays}.items():
        array = np.asarray(values, dtype=float)
        if array.ndim != 1 or array.shape[0] != count:
            msg = f'{name} must be a 1-D array of {max(count, 0)} samples, got {array.shape!r}'
            raise MotionControlError(msg)
        if not np.all(np.isfinite(array)):
            msg = f'{name} must be finite; first bad sample {int(np.argmin(np.isfinite(array)))}'
            raise MotionControlError(msg)
        checked[name] = array
    forces = distribute_forces(geometry, config, ax, checked['accel_y_mps2'],
                               checked['yaw_accel_radps2'])
    controller = MotionControl(geometry, config, initial_steering_rad=initial_steering_rad)
    angles = np.empty((count, 3))
    rates = np.empty((count, 3))
    slips = np.empty((count, 3))
    longitudinal = np.empty((count, 3))
    rolling = np.empty((count, 3))
    fx_rows, fy_rows = forces.force_x_n.tolist(), forces.force_y_n.tolist()
    ax_l, ay_l = ax.tolist(), checked['accel_y_mps2'].tolist()
    yaw_acc_l = checked['yaw_accel_radps2'].tolist()
    if all(given):
        vel = list(zip(checked['velocity_x_mps'].tolist(), checked['velocity_y_mps'].tolist(),
                       checked['yaw_rate_radps'].tolist(), strict=True))
    vx = vy = yaw_rate = 0.0
    for k in range(count):
        if all(given):
            vx, vy, yaw_rate = vel[k]
        result = controller._steer(vx, vy, yaw_rate, fx_rows[k], fy_rows[k], dt_s)
        angles[k], rates[k], slips[k], longitudinal[k], rolling[k] = result
        if not all(given):
            turn = yaw_rate * dt_s + 0.5 * yaw_acc_l[k] * dt_s * dt_s
            bx, by = vx + ax_l[k] * dt_s, vy + ay_l[k] * dt_s
            cos_t, sin_t = math.cos(turn), math.sin(turn)
            vx, vy = cos_t * bx + sin_t * by, -sin_t * bx + cos_t * by
            yaw_rate = yaw_rate + yaw_acc_l[k] * dt_s
    return _commands(angles, rates, longitudinal, slips, rolling, forces, geometry)


# ----------------------------------------------------------------------------------------------
# Singular wheel states (§8.8.4.2)
# ----------------------------------------------------------------------------------------------


class SingularStates:
    """Counts of singular wheel states, one :meth:`update` per motion-control step.

    * **Rate-limit episodes**: steps with a wheel at its steering-rate limit; steps less than
      ``singular_episode_gap_s`` apart are one episode (one "situation" of §8.8.4.2).
    * **Reversals under force**: a wheel's rolling speed (velocity along its heading) changes
      sign while it transmits a drive force of at least ``reversal_force_n`` — the wheel is
      pushed through its standstill instead of stopping on its line first.
    """

    def __init__(self, config: MotionControlConfig) -> None:
        self.config = config
        self._limit = config.steering_rate_limit_radps * (1.0 - 1e-9)
        self.time_s = 0.0
        self.steps = 0
        self.rate_limited_steps = 0
        self.rate_limited_time_s = 0.0
        self.rate_limit_episodes = 0
        self.reversals_under_force = 0
        self._last_limited_s: float | None = None
        self._previous_speed: list[float] | None = None

    def update(self, steering_rate_radps: Any, rolling_speed_mps: Any, drive_force_n: Any,
               dt_s: float) -> None:
        """Count one step of duration ``dt_s`` (per-wheel sequences of 3)."""
        rates = [abs(float(rate)) for rate in steering_rate_radps]
        speeds = [float(speed) for speed in rolling_speed_mps]
        forces = [abs(float(force)) for force in drive_force_n]
        if max(rates) >= self._limit:
            self.rate_limited_steps += 1
            self.rate_limited_time_s += dt_s
            last = self._last_limited_s
            if last is None or self.time_s - last > self.config.singular_episode_gap_s:
                self.rate_limit_episodes += 1
            self._last_limited_s = self.time_s
        previous = self._previous_speed
        if previous is not None:
            self.reversals_under_force += sum(
                1 for before, now, force in zip(previous, speeds, forces, strict=True)
                if before * now < 0.0 and force >= self.config.reversal_force_n)
        self._previous_speed = speeds
        self.steps += 1
        self.time_s += dt_s

    def counts(self) -> dict[str, float]:
        """JSON-ready numbers (episodes, steps, seconds, reversals)."""
        return {'rate_limit_episodes': self.rate_limit_episodes,
                'rate_limited_steps': self.rate_limited_steps,
                'rate_limited_time_s': self.rate_limited_time_s,
                'reversals_under_force': self.reversals_under_force,
                'steps': self.steps}


def singular_states(config: MotionControlConfig, steering_rate_radps: np.ndarray,
                    rolling_speed_mps: np.ndarray, drive_force_n: np.ndarray,
                    dt_s: float) -> dict[str, float]:
    """:class:`SingularStates` over a whole record of (N, 3) arrays; the same counts."""
    _check_dt(dt_s)
    counter = SingularStates(config)
    for rates, speeds, forces in zip(np.asarray(steering_rate_radps).tolist(),
                                     np.asarray(rolling_speed_mps).tolist(),
                                     np.asarray(drive_force_n).tolist(), strict=True):
        counter.update(rates, speeds, forces, dt_s)
    return counter.counts()
