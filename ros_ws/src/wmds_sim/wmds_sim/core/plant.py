"""The simulated WMDS: road surface + vertical model + hexapod + platform + IMUs.

One :meth:`Plant.step` advances everything by one plant step (default 1 kHz) in this order:

1. **hexapod** — the pose set-point goes through stroke clip, sample-and-hold, dead time and the
   saturated actuator cascade; the actual pose, velocity and acceleration come out;
2. **platform** — wheel commands (or the demanded acceleration with ``ideal_tracking``) and the
   wheel loads of the previous step give the horizontal motion, the contact points and the tyre
   forces (so wheel-load variations disturb the horizontal acceleration);
3. **road** — height and slope under each contact point at the end of the step; the road rate
   is ``dz/dt = slope · contact-point velocity``;
4. **vertical model** — road, hexapod heave/roll/pitch, tyre forces and platform acceleration,
   held over the step, give the subject and HBP motion and the wheel loads;
5. **IMUs** — the true specific force (gravity included) and angular rate at the subject (HTP)
   and at the HBP, in the leveled frame that heads with the platform (as the ADMA outputs them,
   §2.6.1.3), plus the yaw rate of the platform, go through the IMU models.

Surge, sway and yaw of the hexapod do not enter the vertical model (it carries heave, roll and
pitch, §7.3.1.2); their accelerations and the yaw rate are added kinematically at the subject.

**Time.** The state after ``k`` steps belongs to ``t_k = k · step`` (``step_index`` k); right
after :meth:`Plant.reset` :attr:`Plant.outputs` already holds the state at ``t_0`` (at rest), so
a caller can publish it before the first command is needed. The commands passed to the step
from ``t_k`` to ``t_(k+1)`` are held over it (zero-order hold).

**Command latency.** The hexapod set-point reaches the actuators through a transport delay
``command_latency_s`` (the lockstep data flow grants it to ``hexapod/setpoint``,
``docs/node-graph.md``) and the actuator dead time. The configured ``hexapod.dead_time_s`` is the
whole measurement-to-motion dead time, so the actuator model is built with
``dead_time_s - command_latency_s`` (:attr:`PlantConfig.actuator_hexapod`). The plant node's
inbox applies the latency; an offline caller that feeds the controller output straight into
:meth:`Plant.step` delays it by ``command_latency_s`` itself (or sets it to 0).

Commands are checked before anything is integrated: NaN/Inf or values outside
:data:`COMMAND_BOUNDS` raise :class:`PlantInputError` naming the field, and the plant state is
left untouched (the node counts and drops such commands). Every random element is derived from
the seed, so the same configuration and seed give bit-identical outputs, also after
:meth:`Plant.reset`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .hexapod import Hexapod, HexapodConfig, HexapodState
from .imu import Imu, ImuConfig, ImuSample
from .params import VehicleParams
from .platform import DemandedMotion, Platform, PlatformConfig, PlatformState, WheelCommands
from .road import RoadConfig, Surface, surface_from_config
from .schema import ConfigError, param
from .vertical import VerticalInputs, VerticalOutputs, build_vertical_model
from .vertical_config import VerticalModelConfig

__all__ = [
    'COMMAND_BOUNDS',
    'Odometry',
    'Plant',
    'PlantCommands',
    'PlantConfig',
    'PlantInputError',
    'PlantOutputs',
    'WheelStates',
    'check_demanded_motion',
    'check_hexapod_setpoint',
    'check_wheel_commands',
    'platform_config_for',
]

COMMAND_BOUNDS: dict[str, float] = {
    # Plausibility bounds: values beyond them are garbage, not demanding commands. Commands
    # inside them but beyond the actuator limits are accepted and saturate (reported).
    'hexapod_translation_m': 1.0,         # > 4x the largest stroke of the Mevea 1200E
    'hexapod_angle_rad': math.pi / 2,     # the z-y-x angles are meaningless beyond
    'steering_angle_rad': 4 * math.pi,    # the steering crank turns through 360 deg (§8.6.2)
    'steering_rate_radps': 100.0,
    'drive_torque_nm': 5000.0,            # > 10x the 490 N m of 8 m/s^2 on the solid tyre
    'acceleration_mps2': 30.0,            # > 3x the 8 m/s^2 design maximum (§8.5.2)
    'yaw_acceleration_radps2': 50.0,
}
"""Plausibility bounds of :class:`PlantCommands` fields (absolute values)."""


class PlantInputError(ValueError):
    """A command is garbage (NaN/Inf or out of range); the message names the field."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class PlantConfig:
    """Configuration section ``plant``."""

    rate_hz: float = param(
        1000.0, unit='Hz', gt=0.0, le=100000.0, doc='plant rate (one step per 1/rate_hz)',
        source='docs/hexapod-and-platform.md#sample-rates')
    lockstep_timeout_s: float = param(
        1.0, unit='s', gt=0.0,
        doc='wall time the plant node waits for a lockstep command before it holds the last one',
        source='docs/hexapod-and-platform.md#plant-node')
    command_latency_s: float = param(
        0.005, unit='s', ge=0.0, le=1.0,
        doc='transport latency of hexapod/setpoint (lockstep data flow); the actuator dead time '
            'is hexapod.dead_time_s minus this, so measurement to motion stays dead_time_s',
        source='docs/node-graph.md; docs/hexapod-and-platform.md#plant-node')
    start_timeout_s: float = param(
        10.0, unit='s', ge=0.0,
        doc='wall time the plant node waits at start for discovery to match every endpoint '
            'the other nodes of the run declared in their ready markers before it starts '
            'anyway, naming the unmatched ones',
        source='docs/hexapod-and-platform.md#plant-node')
    vertical: VerticalModelConfig = param(
        VerticalModelConfig, doc='vertical vibration model', source='docs/vehicle-model.md')
    hexapod: HexapodConfig = param(HexapodConfig, doc='hexapod actuators',
                                   source='docs/hexapod-and-platform.md#hexapod')
    platform: PlatformConfig = param(PlatformConfig, doc='horizontal platform motion',
                                     source='docs/hexapod-and-platform.md#platform')
    imu_subject: ImuConfig = param(ImuConfig, doc='IMU at the subject (HTP)',
                                   source='docs/hexapod-and-platform.md#imu')
    imu_base: ImuConfig = param(ImuConfig, doc='IMU at the hexapod bottom plate (HBP)',
                                source='docs/hexapod-and-platform.md#imu')

    def __post_init__(self) -> None:
        ratio = self.hexapod.internal_rate_hz / self.rate_hz
        if round(ratio) < 1 or abs(round(ratio) - ratio) > 1e-9 * ratio:
            msg = (f'rate_hz: hexapod.internal_rate_hz ({self.hexapod.internal_rate_hz!r} Hz) '
                   f'must be an integer multiple of the plant rate, got {self.rate_hz!r} Hz')
            raise ConfigError(msg)
        for name in ('imu_subject', 'imu_base'):
            imu_rate = getattr(self, name).rate_hz
            ratio = self.rate_hz / imu_rate
            if round(ratio) < 1 or abs(round(ratio) - ratio) > 1e-9 * ratio:
                msg = (f'{name}.rate_hz: the plant rate {self.rate_hz!r} Hz must be an integer '
                       f'multiple of it, got {imu_rate!r} Hz')
                raise ConfigError(msg)
        if self.platform.tyre != self.vertical.tyre:
            msg = (f'platform.tyre: must match vertical.tyre ({self.vertical.tyre!r}), '
                   f'got {self.platform.tyre!r}')
            raise ConfigError(msg)
        step_ns = 1e9 / self.rate_hz
        if abs(step_ns - round(step_ns)) > 1e-6 or 10_000_000 % round(step_ns) != 0:
            msg = (f'rate_hz: the plant step must be a whole number of nanoseconds that divides '
                   f'the 10 ms of the 100 Hz outputs, got {self.rate_hz!r} Hz')
            raise ConfigError(msg)
        latency_steps = self.command_latency_s * self.rate_hz
        if abs(latency_steps - round(latency_steps)) > 1e-6:
            msg = (f'command_latency_s: must be a whole number of plant steps '
                   f'({1.0 / self.rate_hz!r} s), got {self.command_latency_s!r} s')
            raise ConfigError(msg)
        if self.command_latency_s > self.hexapod.dead_time_s + 1e-12:
            msg = (f'command_latency_s: the hexapod dead time ({self.hexapod.dead_time_s!r} s) '
                   f'includes the transport latency and must be >= it, got '
                   f'{self.command_latency_s!r} s')
            raise ConfigError(msg)

    @property
    def step_ns(self) -> int:
        """The plant step in integer nanoseconds (exact by validation)."""
        return round(1e9 / self.rate_hz)

    @property
    def actuator_hexapod(self) -> HexapodConfig:
        """The hexapod section the actuator model is built with: dead time minus the latency."""
        dead_time = max(self.hexapod.dead_time_s - self.command_latency_s, 0.0)
        return dataclasses.replace(self.hexapod, dead_time_s=dead_time)


@dataclasses.dataclass(frozen=True)
class PlantCommands:
    """Inputs of one plant step."""

    hexapod_setpoint: np.ndarray
    """(6,) pose set-point surge, sway, heave (m), roll, pitch, yaw (rad) relative to neutral"""
    wheels: WheelCommands | None = None
    """wheel commands; required unless ``plant.platform.ideal_tracking``"""
    demanded: DemandedMotion | None = None
    """demanded horizontal motion; required with ``plant.platform.ideal_tracking``"""


@dataclasses.dataclass(frozen=True)
class WheelStates:
    """State of the three wheels (``WheelStates.msg``)."""

    vertical_load_n: np.ndarray
    contact_point_m: np.ndarray
    """(3, 3) contact points x, y, z in odom (z = road height)"""
    road_height_m: np.ndarray
    road_slope_x: np.ndarray
    road_slope_y: np.ndarray
    road_rate_mps: np.ndarray
    suspension_stroke_m: np.ndarray
    tyre_deflection_m: np.ndarray
    steering_angle_rad: np.ndarray
    longitudinal_force_n: np.ndarray
    lateral_force_n: np.ndarray


@dataclasses.dataclass(frozen=True)
class Odometry:
    """Platform odometry: horizontal motion from the platform, vertical pose of the HBP."""

    position_m: np.ndarray
    """(3,) x, y of the CG in odom and the HBP heave deviation z"""
    orientation_rpy_rad: np.ndarray
    """(3,) roll, pitch of the HBP, yaw of the platform"""
    linear_velocity_body_mps: np.ndarray
    """(3,) vx, vy in base_link; vz = 0 (vertical rates are in the IMU outputs)"""
    angular_velocity_radps: np.ndarray
    """(3,) HBP roll and pitch rate, platform yaw rate"""
    linear_acceleration_body_mps2: np.ndarray
    """(2,) horizontal acceleration of the CG in base_link"""


@dataclasses.dataclass(frozen=True)
class PlantOutputs:
    """Everything the plant node publishes after one step."""

    time_s: float
    step_index: int
    imu_subject: ImuSample
    imu_base: ImuSample
    subject_specific_force_mps2: np.ndarray
    """(3,) true specific force at the subject (leveled, platform heading), m/s²"""
    subject_angular_rate_radps: np.ndarray
    """(3,) true angular rate at the subject, rad/s"""
    subject_angular_acceleration_radps2: np.ndarray
    """(3,) true roll, pitch angular acceleration at the subject (yaw 0), rad/s²"""
    hexapod: HexapodState
    wheels: WheelStates
    odometry: Odometry
    platform: PlatformState
    vertical: VerticalOutputs
    subject_attitude_rad: np.ndarray
    """(2,) true roll, pitch of the subject (HTP) against the leveled frame, rad (ISO 8855):
    the body's tilt plus, with the split hexapod model, the hexapod's. It turns the leveled
    specific force into the subject frame (what the subject feels, the Weber ratio's felt cue);
    the orientation an attitude-reporting IMU such as the ADMA gives with ``imu/subject``."""


def _seed_sequence(seed: int, stream: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(stream,)))


# -- command checks -----------------------------------------------------------------------------

def _as_array(name: str, value: object, size: int, unit: str) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        msg = f'{name}: expected {size} numbers ({unit}), got {value!r}'
        raise PlantInputError(msg) from None
    if array.shape != (size,):
        msg = f'{name}: expected {size} values ({unit}), got shape {array.shape!r}'
        raise PlantInputError(msg)
    return array


def _check_bounds(name: str, array: np.ndarray, bounds: tuple[float, ...],
                  units: tuple[str, ...]) -> None:
    """Raise naming the first element that is not finite or beyond its bound (fast when fine)."""
    values = array.tolist()
    # One comparison chain per value: NaN fails it, and so does ±Inf (the bounds are finite).
    if all(-bound <= item <= bound for item, bound in zip(values, bounds, strict=True)):
        return
    for index, (item, bound) in enumerate(zip(values, bounds, strict=True)):
        unit = units[index % len(units)]
        if not math.isfinite(item):
            msg = f'{name}[{index}]: must be finite, got {item!r} {unit}'
            raise PlantInputError(msg)
        if abs(item) > bound:
            msg = f'{name}[{index}]: |value| must be <= {bound!r} {unit}, got {item!r} {unit}'
            raise PlantInputError(msg)


_SETPOINT_BOUNDS = (COMMAND_BOUNDS['hexapod_translation_m'],) * 3 + (
    COMMAND_BOUNDS['hexapod_angle_rad'],) * 3
_SETPOINT_UNITS = ('m', 'm', 'm', 'rad', 'rad', 'rad')


def check_hexapod_setpoint(value: object) -> np.ndarray:
    """The (6,) pose set-point as floats; :class:`PlantInputError` names a garbage element."""
    array = _as_array('hexapod_setpoint', value, 6, 'm | rad')
    _check_bounds('hexapod_setpoint', array, _SETPOINT_BOUNDS, _SETPOINT_UNITS)
    return array


def _checked(name: str, value: object, size: int, bound: float, unit: str) -> np.ndarray:
    array = _as_array(name, value, size, unit)
    _check_bounds(name, array, (bound,) * size, (unit,))
    return array


def check_wheel_commands(wheels: object) -> WheelCommands:
    """Wheel commands as float arrays; :class:`PlantInputError` names a garbage field."""
    if not isinstance(wheels, WheelCommands):
        msg = f'wheels: expected WheelCommands, got {type(wheels).__name__}'
        raise PlantInputError(msg)
    bounds = COMMAND_BOUNDS
    return WheelCommands(
        _checked('wheels.steering_angle_rad', wheels.steering_angle_rad, 3,
                 bounds['steering_angle_rad'], 'rad'),
        _checked('wheels.steering_rate_radps', wheels.steering_rate_radps, 3,
                 bounds['steering_rate_radps'], 'rad/s'),
        _checked('wheels.drive_torque_nm', wheels.drive_torque_nm, 3,
                 bounds['drive_torque_nm'], 'N m'))


def check_demanded_motion(demanded: object) -> DemandedMotion:
    """A demanded motion as floats; :class:`PlantInputError` names a garbage field."""
    if not isinstance(demanded, DemandedMotion):
        msg = f'demanded: expected DemandedMotion, got {type(demanded).__name__}'
        raise PlantInputError(msg)
    acceleration = _checked('demanded.acceleration_mps2', demanded.acceleration_mps2, 2,
                            COMMAND_BOUNDS['acceleration_mps2'], 'm/s^2')
    yaw = _checked('demanded.yaw_acceleration_radps2', [demanded.yaw_acceleration_radps2], 1,
                   COMMAND_BOUNDS['yaw_acceleration_radps2'], 'rad/s^2')
    return DemandedMotion(acceleration, float(yaw[0]))


def platform_config_for(config: PlantConfig, vehicle: VehicleParams) -> PlatformConfig:
    """The platform section with friction and radius of the vehicle's tyre where unset.

    Motion control must compute its drive torques with the same rolling radius the platform
    rolls on, so both take it from here.
    """
    platform = config.platform
    if platform.tyre == 'solid':
        friction = vehicle.solid_tyre.friction_coefficient
        radius = vehicle.solid_tyre.radius_m
    else:
        friction = vehicle.pneumatic_tyre.friction_coefficient
        radius = vehicle.pneumatic_tyre.unloaded_radius_m
    return dataclasses.replace(
        platform,
        friction_coefficient=(friction if platform.friction_coefficient is None
                              else platform.friction_coefficient),
        wheel_radius_m=radius if platform.wheel_radius_m is None else platform.wheel_radius_m)


class Plant:
    """The simulated WMDS, stepped at ``config.rate_hz``.

    Parameters
    ----------
    config
        The ``plant`` section.
    vehicle
        Vehicle parameters (``load_vehicle_parameters('morpheus')``).
    road
        The ``road`` section.
    seed
        Master seed (integer >= 0) of the road and the IMUs.
    """

    _IMU_STREAMS = {'subject': 101, 'base': 102}

    def __init__(self, config: PlantConfig, vehicle: VehicleParams, road: RoadConfig,
                 seed: int) -> None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            msg = f'seed: must be an integer >= 0, got {seed!r}'
            raise ConfigError(msg)
        self.config = config
        self.vehicle = vehicle
        self.seed = int(seed)
        self.step_s = 1.0 / config.rate_hz
        self.surface: Surface = surface_from_config(road, self.seed)
        self.vertical_model = build_vertical_model(vehicle, config.vertical)
        self.hexapod = Hexapod(config.actuator_hexapod, self.step_s)
        self.platform = Platform(
            platform_config_for(config, vehicle), self.step_s, mass_kg=vehicle.mass_total_kg,
            yaw_inertia_kg_m2=vehicle.inertia_hbp_z_kg_m2 + vehicle.inertia_htp_z_kg_m2,
            wheel_distance_m=vehicle.wheel_distance_m)
        self.reset()

    def reset(self) -> None:
        """Back to ``t_0``: at rest at the origin, static loads, fresh IMU biases (seeded).

        The vertical model starts in the static equilibrium on the road heights under the three
        contact points at ``t_0`` (``VerticalModel.reset(road_height_m)``), not on a flat road:
        otherwise the unevenness under the wheels would start every run with a transient.
        :attr:`outputs` then holds the state at ``t_0``; its IMU samples are the true rest
        values plus the turn-on biases (no noise is drawn, so the random streams of the steps do
        not depend on whether ``t_0`` is used).
        """
        self.hexapod.reset()
        self.platform.reset()
        platform = self.platform.state
        contact = platform.contact_points
        road = self.surface.sample(contact[:, 0], contact[:, 1])
        self.vertical_model.reset(road_height_m=np.asarray(road.height_m, dtype=float))
        self.imu_subject = Imu(self.config.imu_subject, self.step_s,
                               _seed_sequence(self.seed, self._IMU_STREAMS['subject']))
        self.imu_base = Imu(self.config.imu_base, self.step_s,
                            _seed_sequence(self.seed, self._IMU_STREAMS['base']))
        self._wheel_load = np.full(3, self.vehicle.static_wheel_load_n)
        self._step_index = 0
        self.outputs: PlantOutputs = self._assemble(
            self.hexapod.state, platform, road, np.zeros(3), self.vertical_model.outputs(),
            initial=True)

    # -- validation ---------------------------------------------------------------------------

    def _validate(self, commands: PlantCommands, dt_s: float) -> PlantCommands:
        if not isinstance(commands, PlantCommands):
            msg = f'commands: expected PlantCommands, got {type(commands).__name__}'
            raise PlantInputError(msg)
        if not (isinstance(dt_s, (int, float)) and math.isfinite(dt_s)) or (
                abs(dt_s - self.step_s) > 1e-9 * self.step_s):
            msg = (f'dt_s: the plant runs at {self.config.rate_hz!r} Hz and steps by '
                   f'{self.step_s!r} s, got {dt_s!r} s')
            raise PlantInputError(msg)
        setpoint = check_hexapod_setpoint(commands.hexapod_setpoint)
        wheels, demanded = None, None
        if self.config.platform.ideal_tracking:
            if commands.demanded is None:
                msg = 'demanded: ideal_tracking needs a demanded acceleration, got None'
                raise PlantInputError(msg)
            demanded = check_demanded_motion(commands.demanded)
        else:
            if commands.wheels is None:
                msg = 'wheels: the tyre model needs wheel commands, got None'
                raise PlantInputError(msg)
            wheels = check_wheel_commands(commands.wheels)
        return PlantCommands(setpoint, wheels, demanded)

    # -- step ---------------------------------------------------------------------------------

    def step(self, commands: PlantCommands, dt_s: float) -> PlantOutputs:
        """Advance from ``t_k`` to ``t_(k+1)``; see the module docstring for the order.

        Raises
        ------
        PlantInputError
            If a command is NaN/Inf or out of range, or ``dt_s`` is not the plant step; nothing
            has been integrated then.
        """
        checked = self._validate(commands, dt_s)
        dt_s = self.step_s
        hexapod = self.hexapod.step(checked.hexapod_setpoint, dt_s)
        platform = self.platform.step(self._wheel_load, dt_s, wheels=checked.wheels,
                                      demanded=checked.demanded)
        contact = platform.contact_points
        road = self.surface.sample(contact[:, 0], contact[:, 1])
        slope_x = np.asarray(road.slope_x, dtype=float)
        slope_y = np.asarray(road.slope_y, dtype=float)
        road_rate = (slope_x * platform.contact_velocities[:, 0]
                     + slope_y * platform.contact_velocities[:, 1])
        vertical = self.vertical_model.step(VerticalInputs(
            road_height_m=np.asarray(road.height_m, dtype=float),
            road_rate_mps=road_rate,
            hexapod_pose=hexapod.pose[2:5],
            hexapod_velocity=hexapod.velocity[2:5],
            hexapod_acceleration=hexapod.acceleration[2:5],
            tyre_force_x_n=platform.tyre_force_body[:, 0],
            tyre_force_y_n=platform.tyre_force_body[:, 1],
            platform_acceleration_mps2=platform.acceleration_body,
        ), dt_s)
        self._wheel_load = np.asarray(vertical.wheel_load_n, dtype=float)
        self._step_index += 1
        self.outputs = self._assemble(hexapod, platform, road, road_rate, vertical, initial=False)
        return self.outputs

    def _assemble(self, hexapod: HexapodState, platform: PlatformState, road: object,
                  road_rate: np.ndarray, vertical: VerticalOutputs, *,
                  initial: bool) -> PlantOutputs:
        """The outputs of the current state; ``initial``: IMU samples without noise (t_0)."""
        road_height = np.asarray(road.height_m, dtype=float)
        slope_x = np.asarray(road.slope_x, dtype=float)
        slope_y = np.asarray(road.slope_y, dtype=float)
        yaw_rate = platform.velocity[2]
        subject_force = np.array(vertical.subject_specific_force_mps2, dtype=float)
        subject_force[:2] += hexapod.acceleration[:2]
        subject_rate = np.array(vertical.subject_angular_rate_radps, dtype=float)
        subject_rate[2] += yaw_rate + hexapod.velocity[5]
        base_force = np.asarray(vertical.hbp_specific_force_mps2, dtype=float)
        base_rate = np.array(vertical.hbp_angular_rate_radps, dtype=float)
        base_rate[2] += yaw_rate
        if initial:
            imu_subject = ImuSample(subject_force + self.imu_subject.accel_bias,
                                    subject_rate + self.imu_subject.gyro_bias, fresh=True)
            imu_base = ImuSample(base_force + self.imu_base.accel_bias,
                                 base_rate + self.imu_base.gyro_bias, fresh=True)
        else:
            imu_subject = self.imu_subject.step(subject_force, subject_rate)
            imu_base = self.imu_base.step(base_force, base_rate)
        body_pose = np.asarray(vertical.body_pose, dtype=float)
        contact = platform.contact_points
        wheels = WheelStates(
            vertical_load_n=np.array(vertical.wheel_load_n, dtype=float),
            contact_point_m=np.column_stack([contact, road_height]),
            road_height_m=road_height, road_slope_x=slope_x, road_slope_y=slope_y,
            road_rate_mps=road_rate,
            suspension_stroke_m=np.asarray(vertical.suspension_stroke_m, dtype=float),
            tyre_deflection_m=np.asarray(vertical.tyre_deflection_m, dtype=float),
            steering_angle_rad=platform.steering_angle_rad,
            longitudinal_force_n=platform.longitudinal_force_n,
            lateral_force_n=platform.lateral_force_n)
        odometry = Odometry(
            position_m=np.array([platform.pose[0], platform.pose[1], body_pose[0]]),
            orientation_rpy_rad=np.array([body_pose[1], body_pose[2], platform.pose[2]]),
            linear_velocity_body_mps=np.array([*platform.velocity_body, 0.0]),
            angular_velocity_radps=base_rate.copy(),
            linear_acceleration_body_mps2=platform.acceleration_body)
        return PlantOutputs(
            time_s=self._step_index * self.step_s, step_index=self._step_index,
            imu_subject=imu_subject, imu_base=imu_base,
            subject_specific_force_mps2=subject_force, subject_angular_rate_radps=subject_rate,
            subject_angular_acceleration_radps2=np.asarray(
                vertical.subject_angular_acceleration_radps2, dtype=float),
            hexapod=hexapod, wheels=wheels, odometry=odometry, platform=platform,
            vertical=vertical, subject_attitude_rad=self._subject_attitude(body_pose, hexapod))

    def _subject_attitude(self, body_pose: np.ndarray, hexapod: HexapodState) -> np.ndarray:
        """Body roll/pitch plus the hexapod's (split model; rigid: the HTP is the HBP).

        The vertical model's subject rates and accelerations are body + hexapod in the same
        small-angle sense (``linear._output_matrices``), so the angle is their sum too.
        """
        attitude = np.array(body_pose[1:3], dtype=float)
        if self.config.vertical.hexapod == 'split':
            attitude += hexapod.pose[3:5]
        return attitude
