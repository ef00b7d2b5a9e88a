"""The offline engine: the node graph's cores stepped in one process, in the graph's data flow.

``run_offline(config)`` runs exactly the cores the nodes run (``Plant``, ``HexapodController``,
``MotionCueing``, ``MotionControl``, the scenario) with the inputs the deterministic data-flow rule
of ``docs/node-graph.md`` assigns to every step (``wmds_sim.core.lockstep.required_stamp_ns``):

=======================  ===========================  =========  ==============================
consumer                 input                        period     latency
=======================  ===========================  =========  ==============================
motion cueing            ``odom``                     10 ms      0 (triggered by it)
motion control           cueing demand, ``odom``      10 ms      0
hexapod controller       ``imu/subject``, ``imu/base``,  IMU       0 (one step per IMU sample)
                         ``hexapod/state``
hexapod controller       ``motion/tilt``              10 ms      10 ms
plant step from t_k      ``hexapod/setpoint``         1 ms       ``plant.command_latency_s``
plant step from t_k      ``wheels/command`` (or the   10 ms      10 ms
                         demand with ideal tracking)
=======================  ===========================  =========  ==============================

Before an input's first sample exists its neutral default is used (zero pose, zero wheel
commands, zero tilt), exactly as the nodes' inboxes do. Values cross node boundaries the way the
messages carry them: the hexapod set-point and ``hexapod/state`` orientation travel as
quaternions (``quaternion_from_rpy`` → ``rpy_from_quaternion``), the odometry yaw is recovered
from its quaternion with the motion-cueing node's formula; everything else is float64 in the
messages and passes unchanged. So the graph in lockstep and :func:`run_offline` with
``path='per_step'`` compute the same numbers.

Two paths:

``per_step``
    Every core stepped sample by sample (any configuration). Costs what the cores cost: the
    plant step dominates (hundreds of µs at 1 kHz, docs/hexapod-and-platform.md §5).
``vectorised``
    For configurations whose closed loop is linear and open (``plant.vertical.linear``,
    hexapod controller ``off`` in every DoF, ``plant.platform.ideal_tracking``, one vertical
    substep, IMU at the plant rate without bias random walk): the horizontal chain (cueing on the
    odometry grid + ideal platform) is stepped on the 10 ms grid, the controller (which then
    depends on the tilt command only) per IMU sample, and everything at 1 kHz is computed over
    the whole record at once: the hexapod actuator as the ZOH discretisation of its transfer
    function (7.9) at its internal rate with the interface sample-and-hold and the dead time, the
    road heights under the wheels with one vectorised ``surface.sample``, the vertical model with
    its modal whole-record recursion (``VerticalModel.simulate``), the IMUs with the plant's own
    random streams. If a hexapod limit would act (stroke, velocity, acceleration, or the
    cascade's internal velocity reference / acceleration command) the run falls back to
    ``per_step`` and says so (``EngineResult.fallback_reason``).

``auto`` (default) takes the vectorised path when the configuration allows it.

Seeds: every random element is derived from ``config.seed`` by the component itself — the plant
(road surface, IMU streams ``SeedSequence(seed, spawn_key=(101,))``/``(102,)``) and the scenario
(``default_rng(seed + scenario.seed_offset)``) — so :func:`component_seed` hands the master seed
to both; the nodes must do the same (the plant and motion-cueing nodes already pass
``run.seed``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections import deque
from typing import Any

import numpy as np
from scipy import signal

from wmds_control.core.hexapod_controller import (
    DOFS,
    ControllerInputs,
    HexapodController,
    controller_for_plant,
)
from wmds_control.core.motion_control import (
    MotionControl,
    geometry_for_plant,
    motion_control,
    singular_states,
)
from wmds_control.core.motion_cueing import MotionCueing, PlatformState, VehicleSample
from wmds_control.core.scenario import Scenario, demand_at, make_scenario
from wmds_eval.core.analysis import AnalysisResult, Series, analyze
from wmds_sim.core.hexapod import (
    actuator_transfer_function,
    hexapod_limits,
    quaternion_from_rpy,
    rpy_from_quaternion,
)
from wmds_sim.core.lockstep import required_stamp_ns
from wmds_sim.core.plant import (
    Plant,
    PlantCommands,
    PlantConfig,
    PlantOutputs,
)
from wmds_sim.core.platform import DemandedMotion, WheelCommands, wheel_positions
from wmds_sim.core.schema import ConfigError
from wmds_sim.core.vertical import VerticalInputs
from wmds_sim.ros_adapter.contract import load_contract

from .system_config import SystemConfig

__all__ = [
    'PATHS',
    'SEEDED_COMPONENTS',
    'EngineError',
    'EngineRecord',
    'EngineResult',
    'IdealTrajectory',
    'component_seed',
    'ideal_trajectory',
    'run_offline',
    'vectorised_path_blocker',
]

_NS = 1_000_000_000
PATHS = ('auto', 'per_step', 'vectorised')

SEEDED_COMPONENTS: dict[str, str] = {
    'plant': 'Plant(..., seed): road surface and both IMUs derive their streams from it',
    'scenario': 'make_scenario(..., seed=): urban course default_rng(seed + seed_offset)',
}
"""Components that take a seed, and what they derive from it."""


class EngineError(ValueError):
    """The engine cannot run this configuration (the message says why)."""


def component_seed(master_seed: int, component: str) -> int:
    """The seed ``component``'s constructor gets from the run's master seed.

    Every seeded core derives its own independent streams (``SeedSequence`` spawn keys, seed
    offsets), so each one receives the master seed itself. The nodes call this with
    ``run.seed`` so that the graph and the engine draw the same numbers.
    """
    if component not in SEEDED_COMPONENTS:
        msg = (f'component: expected one of {", ".join(SEEDED_COMPONENTS)}, got {component!r}')
        raise EngineError(msg)
    if isinstance(master_seed, bool) or not isinstance(master_seed, int) or master_seed < 0:
        msg = f'master_seed: expected an integer >= 0, got {master_seed!r}'
        raise EngineError(msg)
    return master_seed


def _through_quaternion(pose: tuple[float, ...] | np.ndarray) -> np.ndarray:
    """A pose as it arrives after a geometry_msgs/Pose (angles via the quaternion)."""
    x, y, z, roll, pitch, yaw = (float(value) for value in pose)
    return np.array([x, y, z, *rpy_from_quaternion(*quaternion_from_rpy(roll, pitch, yaw))])


def _odom_yaw(roll: float, pitch: float, yaw: float) -> float:
    """The yaw the motion-cueing node reads from the odometry quaternion."""
    return rpy_from_quaternion(*quaternion_from_rpy(roll, pitch, yaw))[2]


# ----------------------------------------------------------------------------------------------
# Records and results
# ----------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class EngineRecord:
    """Per-step signals of a run, each stamped with integer nanoseconds as the graph stamps them.

    Plant grid (``plant_stamp_ns``, t_0 … t_N, what the plant publishes after each step):
    IMU outputs as published (``imu/subject``, ``imu/base``: measured, noise and bias included),
    the true subject specific force, ``hexapod/state`` pose/velocity (the pose as the plant
    holds it), wheel loads, platform motion. Controller grid (``setpoint_stamp_ns``): the
    ``hexapod/setpoint`` pose as the plant receives it (angles through the quaternion). Odometry
    grid (``odom_stamp_ns``): cueing outputs and ``wheels/command``.
    """

    plant_stamp_ns: np.ndarray
    subject_specific_force_mps2: np.ndarray
    subject_angular_rate_radps: np.ndarray
    base_specific_force_mps2: np.ndarray
    base_angular_rate_radps: np.ndarray
    subject_true_specific_force_mps2: np.ndarray
    subject_attitude_rad: np.ndarray
    """(N, 2) true subject roll, pitch against the leveled frame (``PlantOutputs``): the
    orientation of ``imu/subject``, which turns its leveled specific force into the subject
    frame for the Weber ratio"""
    hexapod_pose: np.ndarray
    hexapod_velocity: np.ndarray
    hexapod_acceleration: np.ndarray
    wheel_load_n: np.ndarray
    platform_pose: np.ndarray
    platform_velocity_body_mps: np.ndarray
    platform_acceleration_body_mps2: np.ndarray
    setpoint_stamp_ns: np.ndarray
    setpoint: np.ndarray
    odom_stamp_ns: np.ndarray
    demanded_acceleration: np.ndarray
    """(J, 3) demanded platform acceleration x, y (m/s²) and yaw acceleration (rad/s²)"""
    tilt: np.ndarray
    """(J, 4) roll, pitch (rad), roll rate, pitch rate (rad/s)"""
    reference_specific_force_mps2: np.ndarray
    """(J, 2) a_ref of the Weber ratio: horizontal specific force the commanded platform
    acceleration and tilt produce at the subject (subject frame), ``CueingSample.cue_force``"""
    wheel_steering_angle_rad: np.ndarray
    wheel_steering_rate_radps: np.ndarray
    wheel_drive_torque_nm: np.ndarray
    wheel_rolling_speed_mps: np.ndarray
    """(J, 3) wheel velocity along the commanded heading (``WheelCommands.rolling_speed_mps``):
    its sign changes are the wheel reversals the singular-state count looks at"""

    def wheel_contact_series(self, wheel_distance_m: float) -> Series:
        """The contact points as ``wheels/states`` reports them (odometry grid, 100 Hz): the
        CG position plus the wheel positions turned by the yaw, as the platform forms them."""
        rows = np.isin(self.plant_stamp_ns, self.odom_stamp_ns)
        pose = self.platform_pose[rows]
        cos_yaw, sin_yaw = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        positions = wheel_positions(wheel_distance_m)
        contact = np.empty((pose.shape[0], 3, 3))
        contact[:, :, 0] = (pose[:, 0:1] + positions[None, :, 0] * cos_yaw[:, None]
                            - positions[None, :, 1] * sin_yaw[:, None])
        contact[:, :, 1] = (pose[:, 1:2] + positions[None, :, 0] * sin_yaw[:, None]
                            + positions[None, :, 1] * cos_yaw[:, None])
        contact[:, :, 2] = 0.0
        return Series('wheels/states', 'wmds_msgs/msg/WheelStates', self.plant_stamp_ns[rows],
                      {'contact_point_m': contact})

    def series(self, *, wheels: bool = True) -> dict[str, Series]:
        """The record as the analysis reads a bag of the graph (keys of ``wmds_eval.bagio``).

        ``wheels=False`` leaves out ``wheels/states`` (the analysis then skips the isolated
        horizontal tyre model, a per-sample simulation that costs about as much as a vectorised
        run).
        """
        odom = self.odom_stamp_ns
        demanded = np.column_stack([self.demanded_acceleration[:, :2],
                                    np.zeros(odom.size)])
        slow = np.isin(self.plant_stamp_ns, odom)
        rpy = self.hexapod_pose[:, 3:6]
        series = {
            'subject_imu': Series('imu/subject', 'sensor_msgs/msg/Imu', self.plant_stamp_ns, {
                'linear_acceleration': self.subject_specific_force_mps2,
                'angular_velocity': self.subject_angular_rate_radps,
                'orientation_rpy': np.column_stack([self.subject_attitude_rad,
                                                    np.zeros(self.plant_stamp_ns.size)])}),
            'base_imu': Series('imu/base', 'sensor_msgs/msg/Imu', self.plant_stamp_ns, {
                'linear_acceleration': self.base_specific_force_mps2,
                'angular_velocity': self.base_angular_rate_radps}),
            'demanded_acceleration': Series(
                'motion/demanded_acceleration', 'geometry_msgs/msg/AccelStamped', odom,
                {'linear': demanded}),
            'tilt': Series('motion/tilt', 'wmds_msgs/msg/TiltCommand', odom, {
                'roll_rad': self.tilt[:, 0], 'pitch_rad': self.tilt[:, 1],
                'roll_rate_radps': self.tilt[:, 2], 'pitch_rate_radps': self.tilt[:, 3]}),
            'reference_specific_force': Series(
                'motion/reference_specific_force', 'geometry_msgs/msg/Vector3Stamped', odom,
                {'vector': np.column_stack([self.reference_specific_force_mps2,
                                            np.zeros(odom.size)])}),
            'wheels': Series('wheels/states', 'wmds_msgs/msg/WheelStates',
                             self.plant_stamp_ns[slow], {
                                 'vertical_load_n': self.wheel_load_n[slow]}),
            'hexapod': Series('hexapod/state', 'wmds_msgs/msg/HexapodState', self.plant_stamp_ns, {
                'position_m': self.hexapod_pose[:, :3], 'orientation_rpy': rpy,
                'linear_velocity_mps': self.hexapod_velocity[:, :3],
                'angular_velocity_radps': self.hexapod_velocity[:, 3:6]}),
        }
        if not wheels:
            del series['wheels']
        return series


@dataclasses.dataclass(frozen=True)
class EngineResult:
    """Outcome of :func:`run_offline`: the record, the analysis and how it was computed."""

    name: str
    seed: int
    config_hash: str
    path: str
    """``'per_step'`` or ``'vectorised'``: the path that computed the record"""
    fallback_reason: str
    """why the vectorised path was not used ('' if it was, or if ``per_step`` was asked for)"""
    duration_s: float
    wall_time_s: float
    record: EngineRecord
    analysis: AnalysisResult
    hexapod_saturation_steps: dict[str, int]
    singular_wheel_states: dict[str, float]
    """``wmds_control.core.motion_control.singular_states`` of the commanded wheels (§8.8.4.2)"""
    notes: tuple[str, ...] = ()

    @property
    def real_time_factor(self) -> float:
        return self.duration_s / self.wall_time_s if self.wall_time_s > 0.0 else math.inf

    @property
    def time_s(self) -> np.ndarray:
        """Time of the evaluated subject samples, s (from t_0)."""
        return self.analysis.time_s

    @property
    def total_vibration_value_mps2(self) -> np.ndarray:
        """Running TVV (eq. 2.2) of the subject disturbance at every IMU sample."""
        return self.analysis.vibration.running.total_vibration_value_mps2

    @property
    def running_rms(self) -> np.ndarray:
        """(samples, 5) running r.m.s. of x, y, z (m/s²), roll, pitch (rad/s²)."""
        return self.analysis.vibration.running.running_rms

    def summary(self) -> dict[str, Any]:
        """JSON-ready numbers of the run."""
        analysis = self.analysis.summary
        vibration = analysis['vibration']
        record = self.record
        loads = record.wheel_load_n[1:]
        speed = np.hypot(record.platform_velocity_body_mps[:, 0],
                         record.platform_velocity_body_mps[:, 1])
        accel = np.hypot(record.platform_acceleration_body_mps2[:, 0],
                         record.platform_acceleration_body_mps2[:, 1])
        levels = (0.5, 0.9, 0.99, 1.0)
        radius = np.hypot(record.platform_pose[:, 0], record.platform_pose[:, 1])
        return {
            'name': self.name,
            'seed': self.seed,
            'config_hash': self.config_hash,
            'path': self.path,
            'fallback_reason': self.fallback_reason,
            'notes': list(self.notes) + list(analysis.get('notes', [])),
            'duration_s': self.duration_s,
            'wall_time_s': self.wall_time_s,
            'real_time_factor': self.real_time_factor,
            'tvv': {
                'max_mps2': vibration['max_total_vibration_value_mps2'],
                'overall_mps2': vibration['overall_total_mps2'],
                'threshold_mps2': vibration['threshold_mps2'],
                'exceedance_share': vibration['exceedance_share'],
                'quantiles_mps2': vibration['tvv_quantiles'],
                'overall_rms': vibration['overall_rms'],
                'mtvv': vibration['mtvv'],
            },
            'wheel_loads_n': {
                'min': loads.min(axis=0).tolist(), 'max': loads.max(axis=0).tolist(),
                'mean': loads.mean(axis=0).tolist(), 'std': loads.std(axis=0).tolist(),
                'lift_off_share': float(np.mean(np.any(loads <= 0.0, axis=1))),
            },
            'tyre': analysis.get('tyre'),
            'hexapod': {'requirements': analysis.get('hexapod'),
                        'saturation_steps': dict(self.hexapod_saturation_steps)},
            'motion_control': {'singular_wheel_states': dict(self.singular_wheel_states)},
            'simulator': {
                'speed_mps': {'max': float(speed.max()), 'mean': float(speed.mean()),
                              'quantiles': _quantiles(speed, levels)},
                'acceleration_mps2': {'max': float(accel.max()), 'mean': float(accel.mean()),
                                      'quantiles': _quantiles(accel, levels)},
                'max_distance_from_start_m': float(radius.max()),
            },
            'road_induced': analysis.get('road_induced'),
            'rendering': analysis.get('rendering'),
            'superposition': analysis.get('superposition'),
            'weber_online': analysis.get('weber_online'),
            'criteria': analysis.get('criteria'),
        }


def _quantiles(values: np.ndarray, levels: tuple[float, ...]) -> dict[str, float]:
    return {f'{q:g}': float(v) for q, v in zip(levels, np.quantile(values, levels), strict=True)}


# ----------------------------------------------------------------------------------------------
# Set-up shared by both paths
# ----------------------------------------------------------------------------------------------


@dataclasses.dataclass
class _Setup:
    config: SystemConfig
    plant_config: PlantConfig
    steps: int
    step_ns: int
    step_s: float
    odom_period_ns: int
    tilt_period_ns: int
    tilt_latency_ns: int
    motion_period_ns: int
    motion_latency_ns: int
    setpoint_period_ns: int
    setpoint_latency_ns: int
    imu_period_ns: int
    controller_dt_s: float
    scenario: Scenario


def _setup(config: SystemConfig, duration_s: float | None) -> _Setup:
    if not isinstance(config, SystemConfig):
        msg = f'config: expected a SystemConfig (load_system_config), got {type(config).__name__}'
        raise EngineError(msg)
    plant_config: PlantConfig = config['plant']
    controller = config['hexapod_controller']
    if any(controller.mode(dof) == 'preview' for dof in DOFS):
        msg = ('hexapod_controller: preview mode needs road-preview heights, which no node of the '
               'graph publishes yet; the engine does not run it')
        raise EngineError(msg)
    if duration_s is None:
        duration_s = float(config['scenario'].duration_s)
    if not (isinstance(duration_s, (int, float)) and math.isfinite(duration_s)
            and duration_s > 0.0):
        msg = f'duration_s: expected a finite time > 0 s, got {duration_s!r}'
        raise EngineError(msg)
    contract = load_contract()

    def period(topic: str) -> int:
        return round(_NS / contract.topic(topic).rate_hz)

    step_ns = plant_config.step_ns
    imu_period_ns = round(_NS / plant_config.imu_subject.rate_hz)
    if abs(controller.rate_hz - plant_config.imu_subject.rate_hz) > 1e-9 * controller.rate_hz:
        msg = (f'hexapod_controller.rate_hz: the controller steps once per subject-IMU sample, so '
               f'it must equal plant.imu_subject.rate_hz ({plant_config.imu_subject.rate_hz!r} '
               f'Hz), got {controller.rate_hz!r} Hz')
        raise EngineError(msg)
    if imu_period_ns != period('hexapod/setpoint'):
        msg = (f'plant.imu_subject.rate_hz: the controller publishes one hexapod/setpoint per '
               f'subject-IMU sample, and the plant expects one every '
               f'{period("hexapod/setpoint")} ns (contract), got an IMU period of '
               f'{imu_period_ns} ns')
        raise EngineError(msg)
    odom_period_ns = period('odom')
    if odom_period_ns % step_ns:
        msg = f'plant.rate_hz: the odometry period ({odom_period_ns} ns) is not a whole number ' \
              f'of plant steps ({step_ns} ns)'
        raise EngineError(msg)
    motion_topic = ('motion/demanded_acceleration' if plant_config.platform.ideal_tracking
                    else 'wheels/command')
    motion_period_ns = period(motion_topic)
    return _Setup(
        config=config, plant_config=plant_config,
        steps=round(duration_s * _NS / step_ns), step_ns=step_ns,
        step_s=1.0 / plant_config.rate_hz,
        odom_period_ns=odom_period_ns, tilt_period_ns=period('motion/tilt'),
        tilt_latency_ns=period('motion/tilt'), motion_period_ns=motion_period_ns,
        motion_latency_ns=motion_period_ns, setpoint_period_ns=period('hexapod/setpoint'),
        setpoint_latency_ns=round(plant_config.command_latency_s * _NS),
        imu_period_ns=imu_period_ns,
        controller_dt_s=round(_NS / controller.rate_hz) / _NS,   # as the controller node
        scenario=make_scenario(config['scenario'],
                               seed=component_seed(config.seed, 'scenario')))


def _plant(setup: _Setup) -> Plant:
    config = setup.config
    return Plant(setup.plant_config, config['vehicle'], config['road'],
                 component_seed(config.seed, 'plant'))


class _Stamped:
    """Samples of one stream by stamp: the inbox rule without waiting (everything is in order)."""

    def __init__(self, period_ns: int, latency_ns: int, default: Any) -> None:
        self.period_ns, self.latency_ns, self.default = period_ns, latency_ns, default
        self._samples: dict[int, Any] = {}
        self._order: deque[int] = deque()

    def push(self, stamp_ns: int, sample: Any) -> None:
        self._samples[stamp_ns] = sample
        self._order.append(stamp_ns)

    def take(self, step_ns: int) -> Any:
        wanted = required_stamp_ns(step_ns, period_ns=self.period_ns, latency_ns=self.latency_ns)
        if wanted is None:
            return self.default
        while self._order and self._order[0] < wanted:
            del self._samples[self._order.popleft()]
        try:
            return self._samples[wanted]
        except KeyError:
            msg = (f'internal data-flow error: no sample stamped {wanted} ns for the step at '
                   f'{step_ns} ns')
            raise EngineError(msg) from None


# ----------------------------------------------------------------------------------------------
# Per-step path
# ----------------------------------------------------------------------------------------------


class _Recorder:
    """Growing lists of the per-step signals, turned into an :class:`EngineRecord` at the end."""

    def __init__(self) -> None:
        self.plant: dict[str, list] = {name: [] for name in (
            'stamp', 'subject_force', 'subject_rate', 'base_force', 'base_rate', 'subject_true',
            'attitude', 'pose', 'velocity', 'acceleration', 'load', 'platform_pose',
            'velocity_body', 'acceleration_body')}
        self.setpoint_stamp: list[int] = []
        self.setpoint: list[np.ndarray] = []
        self.odom: dict[str, list] = {name: [] for name in (
            'stamp', 'demand', 'tilt', 'reference', 'steering', 'rate', 'torque', 'rolling')}

    def plant_outputs(self, stamp_ns: int, outputs: PlantOutputs) -> None:
        p = self.plant
        p['stamp'].append(stamp_ns)
        p['subject_force'].append(outputs.imu_subject.specific_force_mps2)
        p['subject_rate'].append(outputs.imu_subject.angular_rate_radps)
        p['base_force'].append(outputs.imu_base.specific_force_mps2)
        p['base_rate'].append(outputs.imu_base.angular_rate_radps)
        p['subject_true'].append(outputs.subject_specific_force_mps2)
        p['attitude'].append(outputs.subject_attitude_rad)
        p['pose'].append(outputs.hexapod.pose)
        p['velocity'].append(outputs.hexapod.velocity)
        p['acceleration'].append(outputs.hexapod.acceleration)
        p['load'].append(outputs.wheels.vertical_load_n)
        p['platform_pose'].append(outputs.platform.pose)
        p['velocity_body'].append(outputs.platform.velocity_body)
        p['acceleration_body'].append(outputs.platform.acceleration_body)

    def record(self) -> EngineRecord:
        p, o = self.plant, self.odom

        def stack(values: list, width: int) -> np.ndarray:
            return np.array(values, dtype=float).reshape(len(values), width)

        return EngineRecord(
            plant_stamp_ns=np.array(p['stamp'], dtype=np.int64),
            subject_specific_force_mps2=stack(p['subject_force'], 3),
            subject_angular_rate_radps=stack(p['subject_rate'], 3),
            base_specific_force_mps2=stack(p['base_force'], 3),
            base_angular_rate_radps=stack(p['base_rate'], 3),
            subject_true_specific_force_mps2=stack(p['subject_true'], 3),
            subject_attitude_rad=stack(p['attitude'], 2),
            hexapod_pose=stack(p['pose'], 6), hexapod_velocity=stack(p['velocity'], 6),
            hexapod_acceleration=stack(p['acceleration'], 6), wheel_load_n=stack(p['load'], 3),
            platform_pose=stack(p['platform_pose'], 3),
            platform_velocity_body_mps=stack(p['velocity_body'], 2),
            platform_acceleration_body_mps2=stack(p['acceleration_body'], 2),
            setpoint_stamp_ns=np.array(self.setpoint_stamp, dtype=np.int64),
            setpoint=stack(self.setpoint, 6),
            odom_stamp_ns=np.array(o['stamp'], dtype=np.int64),
            demanded_acceleration=stack(o['demand'], 3), tilt=stack(o['tilt'], 4),
            reference_specific_force_mps2=stack(o['reference'], 2),
            wheel_steering_angle_rad=stack(o['steering'], 3),
            wheel_steering_rate_radps=stack(o['rate'], 3),
            wheel_drive_torque_nm=stack(o['torque'], 3),
            wheel_rolling_speed_mps=stack(o['rolling'], 3))


def _controller(setup: _Setup) -> HexapodController:
    return controller_for_plant(setup.config['hexapod_controller'], setup.plant_config)


def _motion_geometry(config: SystemConfig) -> Any:
    """Motion-control geometry with the tyre the platform rolls on (as the node)."""
    return geometry_for_plant(config['plant'], config['vehicle'])


def _cueing(config: SystemConfig) -> MotionCueing:
    """The cueing with the plant's wheels as the points its direction-rate limit bounds."""
    return MotionCueing(config['motion_cueing'],
                        wheel_positions_m=wheel_positions(config['vehicle'].wheel_distance_m))


def _singular_wheel_states(config: SystemConfig, record: EngineRecord,
                           setup: _Setup) -> dict[str, float]:
    """Singular-state counts of the commanded wheels, as the motion_control node counts them."""
    drive_force = record.wheel_drive_torque_nm / _motion_geometry(config).rolling_radius_m
    return singular_states(config['motion_control'], record.wheel_steering_rate_radps,
                           record.wheel_rolling_speed_mps, drive_force,
                           setup.odom_period_ns / _NS)


def _run_per_step(setup: _Setup) -> tuple[EngineRecord, Plant]:
    config = setup.config
    plant = _plant(setup)
    controller = _controller(setup)
    cueing = _cueing(config)
    control = MotionControl(_motion_geometry(config), config['motion_control'])
    scenario = setup.scenario
    ideal = setup.plant_config.platform.ideal_tracking
    zero3 = np.zeros(3)
    tilt_inbox = _Stamped(setup.tilt_period_ns, setup.tilt_latency_ns, (0.0, 0.0, 0.0, 0.0))
    setpoint_inbox = _Stamped(setup.setpoint_period_ns, setup.setpoint_latency_ns, np.zeros(6))
    motion_inbox = _Stamped(setup.motion_period_ns, setup.motion_latency_ns,
                            DemandedMotion(np.zeros(2), 0.0) if ideal
                            else WheelCommands(zero3, zero3.copy(), zero3.copy()))
    recorder = _Recorder()
    odom_dt_s = setup.odom_period_ns / _NS
    outputs = plant.outputs
    for k in range(setup.steps + 1):
        stamp = k * setup.step_ns
        recorder.plant_outputs(stamp, outputs)
        if stamp % setup.odom_period_ns == 0:
            odometry = outputs.odometry
            roll, pitch, yaw = odometry.orientation_rpy_rad.tolist()
            position = odometry.position_m.tolist()
            velocity = odometry.linear_velocity_body_mps.tolist()
            state = PlatformState(position[0], position[1], _odom_yaw(roll, pitch, yaw),
                                  velocity[0], velocity[1])
            cue = cueing.step(VehicleSample(*demand_at(scenario, stamp / _NS)), odom_dt_s,
                              platform=state)
            yaw_rate = float(odometry.angular_velocity_radps[2])
            commands = control.step(cue.accel_x_mps2, cue.accel_y_mps2, cue.yaw_accel_radps2,
                                    odom_dt_s, velocity=(velocity[0], velocity[1], yaw_rate))
            tilt = (cue.roll_rad, cue.pitch_rad, cue.roll_rate_radps, cue.pitch_rate_radps)
            tilt_inbox.push(stamp, tilt)
            if ideal:
                motion_inbox.push(stamp, DemandedMotion(
                    np.array([cue.accel_x_mps2, cue.accel_y_mps2]), cue.yaw_accel_radps2))
            else:
                motion_inbox.push(stamp, WheelCommands(
                    commands.steering_angle_rad.copy(), commands.steering_rate_radps.copy(),
                    commands.drive_torque_nm.copy()))
            o = recorder.odom
            o['stamp'].append(stamp)
            o['demand'].append((cue.accel_x_mps2, cue.accel_y_mps2, cue.yaw_accel_radps2))
            o['tilt'].append(tilt)
            o['reference'].append((cue.cue_force_x_mps2, cue.cue_force_y_mps2))
            o['steering'].append(commands.steering_angle_rad)
            o['rate'].append(commands.steering_rate_radps)
            o['torque'].append(commands.drive_torque_nm)
            o['rolling'].append(commands.rolling_speed_mps)
        if stamp % setup.imu_period_ns == 0:
            hexapod = outputs.hexapod
            command = controller.step(ControllerInputs(
                stamp_s=stamp * 1e-9, valid=True,
                subject_specific_force=outputs.imu_subject.specific_force_mps2.tolist(),
                subject_angular_rate=outputs.imu_subject.angular_rate_radps.tolist(),
                base_specific_force=outputs.imu_base.specific_force_mps2.tolist(),
                base_angular_rate=outputs.imu_base.angular_rate_radps.tolist(),
                tilt=tilt_inbox.take(stamp),
                hexapod_pose=_through_quaternion(hexapod.pose),
                hexapod_velocity=hexapod.velocity.tolist()), setup.controller_dt_s)
            setpoint = _through_quaternion(command.pose)
            setpoint_inbox.push(stamp, setpoint)
            recorder.setpoint_stamp.append(stamp)
            recorder.setpoint.append(setpoint)
        if k == setup.steps:
            break
        motion = motion_inbox.take(stamp)
        commands_k = (PlantCommands(setpoint_inbox.take(stamp), demanded=motion) if ideal
                      else PlantCommands(setpoint_inbox.take(stamp), wheels=motion))
        outputs = plant.step(commands_k, plant.step_s)
    return recorder.record(), plant


# ----------------------------------------------------------------------------------------------
# Vectorised path
# ----------------------------------------------------------------------------------------------


def vectorised_path_blocker(config: SystemConfig) -> str:
    """Why ``config`` cannot take the vectorised path ('' if it can)."""
    plant: PlantConfig = config['plant']
    controller = config['hexapod_controller']
    if not plant.vertical.linear:
        return 'plant.vertical.linear is false: the tyre and support forces are nonlinear'
    if plant.vertical.substeps != 1:
        return 'plant.vertical.substeps != 1: the whole-record vertical path needs one substep'
    closed = [f'{dof} {controller.mode(dof)}' for dof in DOFS if controller.mode(dof) != 'off']
    if closed:
        return ('hexapod control closes a loop through the plant (' + ', '.join(closed)
                + '); only passive (off) configurations are vectorised')
    if not plant.platform.ideal_tracking:
        return ('plant.platform.ideal_tracking is false: the brush-tyre platform model is '
                'nonlinear and coupled to the wheel loads')
    for name in ('imu_subject', 'imu_base'):
        imu = getattr(plant, name)
        if abs(imu.rate_hz - plant.rate_hz) > 1e-9 * plant.rate_hz:
            return f'plant.{name}.rate_hz differs from the plant rate (decimation)'
        if imu.accel_bias_random_walk > 0.0 or imu.gyro_bias_random_walk > 0.0:
            return f'plant.{name} has a bias random walk'
    return ''


def _imu_record(plant: Plant, stream: str, force: np.ndarray,
                rate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Measured IMU outputs at t_1 … t_N and t_0, drawn from the plant's own random stream.

    Replicates :class:`wmds_sim.core.imu.Imu` at factor 1 without random walk: the turn-on biases
    are the first six normal draws of ``SeedSequence(seed, spawn_key=(stream,))``, then six
    standard normals per step (a Generator fills an (N, 6) block with the same numbers as N
    calls of size 6).
    """
    config = plant.config.imu_subject if stream == 'subject' else plant.config.imu_base
    rng = np.random.default_rng(np.random.SeedSequence(
        entropy=plant.seed, spawn_key=(Plant._IMU_STREAMS[stream],)))  # noqa: SLF001
    accel_bias = rng.normal(0.0, config.accel_bias_sigma, 3)
    gyro_bias = rng.normal(0.0, config.gyro_bias_sigma, 3)
    noise = rng.standard_normal((force.shape[0] - 1, 6))
    accel_sigma = config.accel_noise_density * math.sqrt(config.rate_hz)
    gyro_sigma = config.gyro_noise_density * math.sqrt(config.rate_hz)
    measured_force = np.empty_like(force)
    measured_rate = np.empty_like(rate)
    measured_force[0] = force[0] + accel_bias
    measured_rate[0] = rate[0] + gyro_bias
    measured_force[1:] = force[1:] + accel_bias + accel_sigma * noise[:, :3]
    measured_rate[1:] = rate[1:] + gyro_bias + gyro_sigma * noise[:, 3:]
    return measured_force, measured_rate


class _HexapodRecord:
    """Linear-mode response of the actuator DoFs (heave, roll, pitch) to a set-point record.

    The plant's ``Hexapod`` clips to the stroke, samples the set-point at the interface rate
    (first internal tick at or after m / input_rate_hz), delays it by the dead time (whole
    internal ticks) and integrates the cascade exactly at the internal rate. Without a limit the
    cascade is the transfer function (7.9); its ZOH discretisation at the internal rate gives
    the same trajectory. The outputs checked against the limits are the position, velocity,
    acceleration and the cascade's velocity reference V_Pos (u − l) and acceleration command
    a + 2 T_P ȧ (the current loop 2 T_P a' = a_cmd − a).
    """

    def __init__(self, plant: Plant) -> None:
        config = plant.config.actuator_hexapod
        self.config = config
        self.substeps = plant.hexapod.substeps
        self.internal_step_s = plant.hexapod.internal_step_s
        self.delay = plant.hexapod.delay_samples
        num, den = actuator_transfer_function(config)
        a, b, c, _ = signal.tf2ss(num, den)
        rows = [c, c @ a, c @ a @ a]
        rows.append(rows[2] + 2.0 * config.time_constant_p_s * (rows[2] @ a))
        outputs = np.vstack(rows)
        ad, bd, _, _, _ = signal.cont2discrete((a, b, outputs, np.zeros((4, 1))),
                                               self.internal_step_s, method='zoh')
        self._filters = []
        for row in outputs:
            b_z, a_z = signal.ss2tf(ad, bd, row[None, :], np.zeros((1, 1)))
            self._filters.append((b_z[0], a_z))

    def run(self, setpoints: np.ndarray) -> tuple[np.ndarray, str]:
        """Pose/velocity/acceleration (N, 3, 3) at the end of every plant step and a message.

        ``setpoints`` (N, 3): heave, roll, pitch applied in each plant step. The message is ''
        if no limit acts, else it names the first limit that would.
        """
        config = self.config
        stroke = np.array(config.stroke_limit[2:5])
        vmax = np.array(config.velocity_limit[2:5])
        amax = np.array(config.acceleration_limit[2:5])
        if np.any(np.abs(setpoints) > stroke):
            return np.empty(0), 'a set-point exceeds the hexapod stroke'
        steps, n = setpoints.shape[0], self.substeps
        ticks = steps * n
        rate_per_tick = config.input_rate_hz * self.internal_step_s
        samples = np.arange(0, math.floor(ticks * rate_per_tick) + 2)
        sample_ticks = np.ceil(samples / rate_per_tick - 1e-9).astype(np.int64)
        sample_ticks = sample_ticks[sample_ticks < ticks]
        tick_index = np.arange(ticks)
        last = np.searchsorted(sample_ticks, tick_index, side='right') - 1
        held = np.zeros((ticks, 3))
        valid = last >= 0
        held[valid] = setpoints[sample_ticks[last[valid]] // n]
        u = np.zeros((ticks, 3))
        if self.delay < ticks:
            u[self.delay:] = held[:ticks - self.delay]
        # Signals at the start of every internal tick (state before its input) and the state
        # after the last one: filter one extra zero-input tick.
        padded = np.vstack([u, np.zeros((1, 3))])
        signals = [signal.lfilter(b_z, a_z, padded, axis=0) for b_z, a_z in self._filters]
        position, velocity, acceleration, command = signals
        reference = config.position_gain_per_s * (padded - position)
        ends = slice(1, ticks + 1)
        tolerance = 1e-12
        checks = (('velocity reference', reference[:ticks], vmax),
                  ('acceleration command', command[:ticks], amax),
                  ('velocity', velocity[ends], vmax), ('acceleration', acceleration[ends], amax),
                  ('stroke', position[ends], stroke))
        for name, values, limit in checks:
            over = np.abs(values) > limit * (1.0 + tolerance)
            if np.any(over):
                tick, dof = np.argwhere(over)[0]
                return np.empty(0), (f'the hexapod {("heave", "roll", "pitch")[dof]} '
                                     f'{name} limit would act at {tick * self.internal_step_s:.4f}'
                                     ' s')
        at = np.arange(1, steps + 1) * n
        return np.stack([position[at], velocity[at], acceleration[at]], axis=1), ''


@dataclasses.dataclass(frozen=True)
class IdealTrajectory:
    """The horizontal chain with ideal tracking: cueing on the odometry grid, the platform
    integrating the demanded motion of the previous odometry stamp (``Platform`` with
    ``ideal_tracking``) at the plant rate. Rows t_0 … t_N."""

    pose: np.ndarray
    """(N+1, 3) x, y (m), yaw (rad) in odom"""
    velocity: np.ndarray
    """(N+1, 3) world-frame vx, vy (m/s), yaw rate (rad/s)"""
    acceleration_world: np.ndarray
    """(N+1, 3) world-frame acceleration applied over the step ending at the row"""
    demand_body: np.ndarray
    """(N+1, 3) demanded body acceleration x, y, yaw applied over the step ending at the row"""
    cues: tuple
    """the cueing samples on the odometry grid"""

    def body_motion(self) -> tuple[np.ndarray, np.ndarray]:
        """Platform velocity and acceleration x, y in the body frame, each (N, 2), at t_1 … t_N."""
        yaw_end = self.pose[1:, 2]
        cos_e, sin_e = np.cos(yaw_end), np.sin(yaw_end)

        def to_body(world: np.ndarray) -> np.ndarray:
            return np.column_stack([cos_e * world[1:, 0] + sin_e * world[1:, 1],
                                    -sin_e * world[1:, 0] + cos_e * world[1:, 1]])

        return to_body(self.velocity), to_body(self.acceleration_world)

    def contact_points(self, wheel_distance_m: float) -> tuple[np.ndarray, ...]:
        """Contact-point x, y and velocity x, y in odom, each (N, 3), at t_1 … t_N."""
        positions = wheel_positions(wheel_distance_m)
        tangential = np.column_stack([-positions[:, 1], positions[:, 0]])
        pose, velocity = self.pose, self.velocity
        yaw_end = pose[1:, 2]
        cos_e, sin_e = np.cos(yaw_end), np.sin(yaw_end)
        v_body, _ = self.body_motion()
        contact_x = pose[1:, 0:1] + positions[None, :, 0] * cos_e[:, None] \
            - positions[None, :, 1] * sin_e[:, None]
        contact_y = pose[1:, 1:2] + positions[None, :, 0] * sin_e[:, None] \
            + positions[None, :, 1] * cos_e[:, None]
        wz_end = velocity[1:, 2:3]
        cv_bx = v_body[:, 0:1] + wz_end * tangential[None, :, 0]
        cv_by = v_body[:, 1:2] + wz_end * tangential[None, :, 1]
        cv_x = cv_bx * cos_e[:, None] - cv_by * sin_e[:, None]
        cv_y = cv_bx * sin_e[:, None] + cv_by * cos_e[:, None]
        return contact_x, contact_y, cv_x, cv_y


def ideal_trajectory(config: SystemConfig, duration_s: float | None = None) -> IdealTrajectory:
    """The horizontal chain of ``config`` with ideal platform tracking (no ROS, no plant)."""
    try:
        setup = _setup(config, duration_s)
    except ConfigError as err:
        raise EngineError(str(err)) from None
    return _ideal_trajectory(setup)


def _ideal_trajectory(setup: _Setup) -> IdealTrajectory:
    config = setup.config
    cueing = _cueing(config)
    scenario = setup.scenario
    steps, step_ns = setup.steps, setup.step_ns
    dt = setup.step_s
    per_cell = setup.odom_period_ns // step_ns
    cells = steps // per_cell + 1                     # odometry stamps t_0 … within the run
    odom_dt_s = setup.odom_period_ns / _NS
    pose = np.empty((steps + 1, 3))
    velocity = np.empty((steps + 1, 3))
    accel_world = np.zeros((steps + 1, 3))
    demand_body = np.zeros((steps + 1, 3))           # demanded motion applied over each step
    px = py = yaw = vx = vy = wz = 0.0
    pose[0] = (0.0, 0.0, 0.0)
    velocity[0] = (0.0, 0.0, 0.0)
    cues = []
    applied = (0.0, 0.0, 0.0)
    for j in range(cells):
        stamp = j * setup.odom_period_ns
        k0 = j * per_cell
        cos_y, sin_y = math.cos(yaw), math.sin(yaw)
        state = PlatformState(px, py, _odom_yaw(0.0, 0.0, yaw), cos_y * vx + sin_y * vy,
                              -sin_y * vx + cos_y * vy)
        cue = cueing.step(VehicleSample(*demand_at(scenario, stamp / _NS)), odom_dt_s,
                          platform=state)
        cues.append(cue)
        for k in range(k0, min(k0 + per_cell, steps)):
            # the demand of the previous odometry stamp (latency one period, default zero)
            ax_b, ay_b, yaw_acc = applied
            yaw_mid = yaw + 0.5 * dt * wz + 0.125 * dt**2 * yaw_acc
            c_m, s_m = math.cos(yaw_mid), math.sin(yaw_mid)
            ax = c_m * ax_b - s_m * ay_b
            ay = s_m * ax_b + c_m * ay_b
            px = px + (vx * dt + 0.5 * ax * dt**2)
            py = py + (vy * dt + 0.5 * ay * dt**2)
            yaw = yaw + (wz * dt + 0.5 * yaw_acc * dt**2)
            vx, vy, wz = vx + ax * dt, vy + ay * dt, wz + yaw_acc * dt
            pose[k + 1] = (px, py, yaw)
            velocity[k + 1] = (vx, vy, wz)
            accel_world[k + 1] = (ax, ay, yaw_acc)
            demand_body[k + 1] = applied
        applied = (cue.accel_x_mps2, cue.accel_y_mps2, cue.yaw_accel_radps2)
    return IdealTrajectory(pose, velocity, accel_world, demand_body, tuple(cues))


def _run_vectorised(setup: _Setup) -> tuple[EngineRecord | None, Plant | None, str]:
    config = setup.config
    plant = _plant(setup)
    vehicle = config['vehicle']
    controller = _controller(setup)
    steps, step_ns, dt = setup.steps, setup.step_ns, plant.step_s
    odom_dt_s = setup.odom_period_ns / _NS
    cells = steps // (setup.odom_period_ns // step_ns) + 1
    # -- horizontal chain: cueing on the odometry grid, ideal platform at the plant rate -------
    trajectory = _ideal_trajectory(setup)
    pose, velocity = trajectory.pose, trajectory.velocity
    demand_body, cues = trajectory.demand_body, trajectory.cues
    tilt = np.array([(c.roll_rad, c.pitch_rad, c.roll_rate_radps, c.pitch_rate_radps)
                     for c in cues])
    odom_stamps = np.arange(cells, dtype=np.int64) * setup.odom_period_ns
    # -- hexapod controller (off in every DoF: a function of the tilt command alone) ---------
    rest = plant.outputs
    rest_subject = (rest.imu_subject.specific_force_mps2.tolist(),
                    rest.imu_subject.angular_rate_radps.tolist())
    rest_base = (rest.imu_base.specific_force_mps2.tolist(),
                 rest.imu_base.angular_rate_radps.tolist())
    zeros6 = [0.0] * 6
    per_imu = setup.imu_period_ns // step_ns
    imu_samples = steps // per_imu + 1
    setpoints = np.empty((imu_samples, 6))
    tilt_list = tilt.tolist()
    for i in range(imu_samples):
        stamp = i * setup.imu_period_ns
        wanted = required_stamp_ns(stamp, period_ns=setup.tilt_period_ns,
                                   latency_ns=setup.tilt_latency_ns)
        tilt_i = (0.0, 0.0, 0.0, 0.0) if wanted is None else \
            tuple(tilt_list[wanted // setup.odom_period_ns])
        command = controller.step(ControllerInputs(
            stamp_s=stamp * 1e-9, valid=True, subject_specific_force=rest_subject[0],
            subject_angular_rate=rest_subject[1], base_specific_force=rest_base[0],
            base_angular_rate=rest_base[1], tilt=tilt_i, hexapod_pose=zeros6,
            hexapod_velocity=zeros6), setup.controller_dt_s)
        setpoints[i] = _through_quaternion(command.pose)
    setpoint_stamps = np.arange(imu_samples, dtype=np.int64) * setup.imu_period_ns
    applied_setpoint = np.zeros((steps, 6))
    for k in range(steps):
        wanted = required_stamp_ns(k * step_ns, period_ns=setup.setpoint_period_ns,
                                   latency_ns=setup.setpoint_latency_ns)
        if wanted is not None:
            applied_setpoint[k] = setpoints[wanted // setup.imu_period_ns]
    # -- hexapod actuators ---------------------------------------------------------------------
    if np.any(applied_setpoint[:, [0, 1, 5]]):
        return None, None, 'the set-point moves surge, sway or yaw'
    hexapod, saturation = _HexapodRecord(plant).run(applied_setpoint[:, 2:5])
    if saturation:
        return None, None, saturation
    # -- contact points, road, vertical model --------------------------------------------------
    positions = wheel_positions(vehicle.wheel_distance_m)
    tangential = np.column_stack([-positions[:, 1], positions[:, 0]])
    v_body, a_body = trajectory.body_motion()
    contact_x, contact_y, cv_x, cv_y = trajectory.contact_points(vehicle.wheel_distance_m)
    road = plant.surface.sample(contact_x, contact_y)
    road_height = np.asarray(road.height_m, dtype=float)
    road_rate = (np.asarray(road.slope_x, dtype=float) * cv_x
                 + np.asarray(road.slope_y, dtype=float) * cv_y)
    lever = vehicle.wheel_distance_m / math.sqrt(3.0)
    yaw_force = (vehicle.inertia_hbp_z_kg_m2 + vehicle.inertia_htp_z_kg_m2) \
        * demand_body[1:, 2] / (3.0 * lever)
    mass = vehicle.mass_total_kg
    force_x = (mass * demand_body[1:, 0:1] / 3.0
               + yaw_force[:, None] * tangential[None, :, 0] / lever)
    force_y = (mass * demand_body[1:, 1:2] / 3.0
               + yaw_force[:, None] * tangential[None, :, 1] / lever)
    model = plant.vertical_model
    # the plant's t_0: static equilibrium on the road heights under the wheels (Plant.reset)
    model.reset(road_height_m=rest.wheels.road_height_m)
    vertical = model.simulate(VerticalInputs(
        road_height_m=road_height, road_rate_mps=road_rate, hexapod_pose=hexapod[:, 0],
        hexapod_velocity=hexapod[:, 1], hexapod_acceleration=hexapod[:, 2],
        tyre_force_x_n=force_x, tyre_force_y_n=force_y, platform_acceleration_mps2=a_body), dt)
    # -- assemble the plant outputs at t_0 … t_N -----------------------------------------------
    n_out = steps + 1

    def with_rest(first: np.ndarray, rest_rows: np.ndarray) -> np.ndarray:
        out = np.empty((n_out, rest_rows.shape[1]))
        out[0] = first
        out[1:] = rest_rows
        return out

    subject_force = with_rest(rest.subject_specific_force_mps2,
                              vertical.subject_specific_force_mps2)
    subject_rate = with_rest(rest.subject_angular_rate_radps, vertical.subject_angular_rate_radps)
    subject_rate[1:, 2] += velocity[1:, 2]
    base_force = with_rest(rest.vertical.hbp_specific_force_mps2, vertical.hbp_specific_force_mps2)
    base_rate = with_rest(rest.vertical.hbp_angular_rate_radps, vertical.hbp_angular_rate_radps)
    base_rate[1:, 2] += velocity[1:, 2]
    subject_measured, subject_rate_measured = _imu_record(plant, 'subject', subject_force,
                                                          subject_rate)
    # PlantOutputs.subject_attitude_rad: body tilt plus (split model) the hexapod's
    attitude_rows = np.array(vertical.body_pose[:, 1:3], dtype=float)
    if plant.config.vertical.hexapod == 'split':
        attitude_rows += hexapod[:, 0, 1:3]
    attitude = with_rest(rest.subject_attitude_rad, attitude_rows)
    base_measured, base_rate_measured = _imu_record(plant, 'base', base_force, base_rate)
    pose6 = np.zeros((n_out, 6))
    vel6 = np.zeros((n_out, 6))
    acc6 = np.zeros((n_out, 6))
    pose6[1:, 2:5], vel6[1:, 2:5], acc6[1:, 2:5] = hexapod[:, 0], hexapod[:, 1], hexapod[:, 2]
    v_body_all = np.vstack([np.zeros((1, 2)), v_body])
    a_body_all = np.vstack([np.zeros((1, 2)), a_body])
    # motion control on the odometry grid (its record path equals the streaming step bitwise)
    odom_rows = odom_stamps // step_ns
    wheels = motion_control(
        _motion_geometry(config), config['motion_control'],
        np.array([c.accel_x_mps2 for c in cues]), np.array([c.accel_y_mps2 for c in cues]),
        np.array([c.yaw_accel_radps2 for c in cues]), odom_dt_s,
        velocity_x_mps=v_body_all[odom_rows, 0], velocity_y_mps=v_body_all[odom_rows, 1],
        yaw_rate_radps=velocity[odom_rows, 2])
    record = EngineRecord(
        plant_stamp_ns=np.arange(n_out, dtype=np.int64) * step_ns,
        subject_specific_force_mps2=subject_measured,
        subject_angular_rate_radps=subject_rate_measured,
        base_specific_force_mps2=base_measured, base_angular_rate_radps=base_rate_measured,
        subject_true_specific_force_mps2=subject_force, subject_attitude_rad=attitude,
        hexapod_pose=pose6,
        hexapod_velocity=vel6, hexapod_acceleration=acc6,
        wheel_load_n=with_rest(rest.wheels.vertical_load_n, vertical.wheel_load_n),
        platform_pose=pose, platform_velocity_body_mps=v_body_all,
        platform_acceleration_body_mps2=a_body_all,
        setpoint_stamp_ns=setpoint_stamps, setpoint=setpoints, odom_stamp_ns=odom_stamps,
        demanded_acceleration=np.array([(c.accel_x_mps2, c.accel_y_mps2, c.yaw_accel_radps2)
                                        for c in cues]),
        tilt=tilt,
        reference_specific_force_mps2=np.array([(c.cue_force_x_mps2, c.cue_force_y_mps2)
                                                for c in cues]),
        wheel_steering_angle_rad=wheels.steering_angle_rad,
        wheel_steering_rate_radps=wheels.steering_rate_radps,
        wheel_drive_torque_nm=wheels.drive_torque_nm,
        wheel_rolling_speed_mps=wheels.rolling_speed_mps)
    return record, plant, ''


# ----------------------------------------------------------------------------------------------
# Entry point
# ----------------------------------------------------------------------------------------------


def run_offline(config: SystemConfig, *, duration_s: float | None = None,
                path: str = 'auto', tyre_analysis: bool = False) -> EngineResult:
    """Run ``config`` offline and evaluate it.

    Parameters
    ----------
    config
        A validated system configuration (:func:`~wmds_bringup.system_config.load_system_config`).
    duration_s
        Simulated time; default the scenario length. The run has ``round(duration_s · rate_hz)``
        plant steps and records t_0 … t_N.
    path
        ``'auto'`` (vectorised where the configuration allows it), ``'per_step'`` or
        ``'vectorised'`` (falls back to per-step, with the reason, where it cannot be used).
    tyre_analysis
        Also run the isolated horizontal tyre analysis of the wheel loads (``wmds analyze``'s
        indirect disturbance, ``summary()['tyre']``); off by default because it is a per-sample
        simulation of its own.
    """
    if path not in PATHS:
        msg = f'path: expected one of {", ".join(PATHS)}, got {path!r}'
        raise EngineError(msg)
    try:
        setup = _setup(config, duration_s)
    except ConfigError as err:
        raise EngineError(str(err)) from None
    start = time.perf_counter()
    reason = ''
    record = plant = None
    used = 'per_step'
    if path != 'per_step':
        reason = vectorised_path_blocker(config)
        if not reason:
            record, plant, reason = _run_vectorised(setup)
            if record is not None:
                used = 'vectorised'
    if record is None:
        record, plant = _run_per_step(setup)
    notes: list[str] = []
    if used == 'vectorised':
        saturation = {}
    else:
        counts = plant.hexapod.saturation_counts
        saturation = {f'{dof} {limit}': int(counts[row, column])
                      for row, limit in enumerate(('stroke', 'velocity', 'acceleration'))
                      for column, dof in enumerate(('surge', 'sway', 'heave', 'roll', 'pitch',
                                                    'yaw')) if counts[row, column]}
    if np.any(record.wheel_load_n <= 0.0):
        notes.append('a wheel lifted off (load 0) during the run')
    plant_config = setup.plant_config
    from .road_induced import road_induced_or_reason   # it builds on this module

    road, unavailable = road_induced_or_reason(
        config, {'wheels': record.wheel_contact_series(config['vehicle'].wheel_distance_m)},
        simulated=True)
    analysis = analyze(record.series(wheels=tyre_analysis), config['evaluation'],
                       limits=hexapod_limits(plant_config.hexapod),
                       tyre=plant_config.vertical.tyre, source=f'engine:{config.name}',
                       road_induced=road, road_induced_unavailable=unavailable,
                       imu_config=plant_config.imu_subject)
    wall = time.perf_counter() - start
    return EngineResult(
        name=config.name, seed=config.seed, config_hash=config.hash, path=used,
        fallback_reason=reason if path != 'per_step' else '',
        duration_s=setup.steps * setup.step_ns / _NS, wall_time_s=wall, record=record,
        analysis=analysis, hexapod_saturation_steps=saturation,
        singular_wheel_states=_singular_wheel_states(config, record, setup), notes=tuple(notes))

