"""Fixtures of the evaluation tests: synthetic runs and the bags they are written into."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from wmds_sim.core.params import GRAVITY_MPS2

G = GRAVITY_MPS2


@dataclasses.dataclass(frozen=True)
class SyntheticRun:
    """Raw signals of a short run, all at the subject IMU rate unless noted."""

    rate_hz: float
    t: np.ndarray
    felt: np.ndarray  # (n, 3) subject IMU specific force (leveled axes), m/s^2
    rates: np.ndarray  # (n, 3) subject IMU angular velocity, rad/s
    attitude: np.ndarray  # (n, 3) subject IMU orientation as roll, pitch, yaw, rad
    demanded: np.ndarray  # (n, 3) demanded platform acceleration, m/s^2
    tilt: np.ndarray  # (n, 4) roll, pitch, roll rate, pitch rate
    wheel_loads: np.ndarray  # (n, 3) N
    hexapod_position: np.ndarray  # (n, 3) m
    hexapod_rpy: np.ndarray  # (n, 3) rad
    hexapod_velocity: np.ndarray  # (n, 3) m/s
    hexapod_rates: np.ndarray  # (n, 3) rad/s


def make_run(duration_s: float = 6.0, rate_hz: float = 500.0, seed: int = 7) -> SyntheticRun:
    """A forward acceleration cue with tilt coordination plus road vibration at the subject."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration_s * rate_hz))) / rate_hz
    n = t.size
    demanded = np.zeros((n, 3))
    demanded[:, 0] = 1.5 * np.clip(t / 2.0, 0.0, 1.0)  # ramp to 1.5 m/s^2
    pitch = -0.02 * np.clip(t / 3.0, 0.0, 1.0)  # nose up: adds a forward cue
    pitch_rate = np.where(t < 3.0, -0.02 / 3.0, 0.0)
    tilt = np.stack([np.zeros(n), pitch, np.zeros(n), pitch_rate], axis=1)
    vibration_z = 0.03 * np.sin(2 * np.pi * 6.0 * t) + 0.005 * rng.standard_normal(n)
    # Contract: imu/subject gives specific force in leveled axes and the subject attitude as
    # its orientation; the subject follows the tilt command plus a small unintended roll.
    felt = np.stack([demanded[:, 0] + 0.01 * np.sin(2 * np.pi * 3.0 * t),
                     0.004 * rng.standard_normal(n),
                     G + vibration_z], axis=1)
    attitude = np.stack([0.003 * np.sin(2 * np.pi * 0.5 * t), pitch, np.zeros(n)], axis=1)
    rates = np.stack([0.002 * np.sin(2 * np.pi * 2.0 * t), pitch_rate
                      + 0.001 * np.sin(2 * np.pi * 4.0 * t), np.zeros(n)], axis=1)
    loads = 3440.0 + 150.0 * np.sin(2 * np.pi * 8.0 * t)[:, None] * np.array([1.0, -0.5, -0.5])
    hexapod_position = np.stack([np.zeros(n), np.zeros(n),
                                 0.004 * np.sin(2 * np.pi * 1.0 * t)], axis=1)
    hexapod_velocity = np.stack([np.zeros(n), np.zeros(n),
                                 0.004 * 2 * np.pi * np.cos(2 * np.pi * 1.0 * t)], axis=1)
    hexapod_rpy = np.stack([0.002 * np.sin(2 * np.pi * 0.5 * t), pitch, np.zeros(n)], axis=1)
    hexapod_rates = np.stack([0.002 * np.pi * np.cos(2 * np.pi * 0.5 * t), pitch_rate,
                              np.zeros(n)], axis=1)
    return SyntheticRun(rate_hz, t, felt, rates, attitude, demanded, tilt, loads, hexapod_position,
                        hexapod_rpy, hexapod_velocity, hexapod_rates)


def _quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def write_run_bag(path: Path, run: SyntheticRun, *, namespace: str = '/wmds',
                  skip: tuple[str, ...] = (), wrong_type_for: str | None = None,
                  vibration_values: np.ndarray | None = None,
                  with_reference: bool = False) -> Path:
    """Write ``run`` as an MCAP rosbag2 bag with rosbags (one message per sample)."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from wmds_eval.bagio import make_typestore

    ts = make_typestore()
    T = ts.types
    Time, Header = T['builtin_interfaces/msg/Time'], T['std_msgs/msg/Header']
    Vector3, Quaternion = T['geometry_msgs/msg/Vector3'], T['geometry_msgs/msg/Quaternion']
    Point, Pose, Twist = (T['geometry_msgs/msg/Point'], T['geometry_msgs/msg/Pose'],
                          T['geometry_msgs/msg/Twist'])
    Accel = T['geometry_msgs/msg/Accel']

    def header(ns: int, frame: str) -> object:
        return Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
                      frame_id=frame)

    def vec(v: np.ndarray) -> object:
        return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))

    cov = np.zeros(9)
    topics = {
        'subject_imu': ('imu/subject', 'sensor_msgs/msg/Imu'),
        'demanded_acceleration': ('motion/demanded_acceleration',
                                  'geometry_msgs/msg/AccelStamped'),
        'tilt': ('motion/tilt', 'wmds_msgs/msg/TiltCommand'),
        'wheels': ('wheels/states', 'wmds_msgs/msg/WheelStates'),
        'hexapod': ('hexapod/state', 'wmds_msgs/msg/HexapodState'),
        'vibration': ('evaluation/vibration', 'wmds_msgs/msg/VibrationMetrics'),
    }
    if with_reference:
        topics['reference_specific_force'] = ('motion/reference_specific_force',
                                              'geometry_msgs/msg/Vector3Stamped')
    start_ns = 1_000_000_000
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {}
        for key, (name, msgtype) in topics.items():
            if key in skip:
                continue
            if key == wrong_type_for:
                msgtype = 'geometry_msgs/msg/AccelStamped' if key != 'demanded_acceleration' \
                    else 'sensor_msgs/msg/Imu'
            connections[key] = (writer.add_connection(f'{namespace}/{name}', msgtype,
                                                      typestore=ts), msgtype)
        step_ns = int(round(1e9 / run.rate_hz))
        for i in range(run.t.size):
            ns = start_ns + i * step_ns
            messages = {}
            qw, qx, qy, qz = _quaternion(*run.attitude[i])
            messages['sensor_msgs/msg/Imu'] = T['sensor_msgs/msg/Imu'](
                header=header(ns, 'subject_link'),
                orientation=Quaternion(x=qx, y=qy, z=qz, w=qw), orientation_covariance=cov,
                angular_velocity=vec(run.rates[i]), angular_velocity_covariance=cov,
                linear_acceleration=vec(run.felt[i]), linear_acceleration_covariance=cov)
            messages['geometry_msgs/msg/AccelStamped'] = T['geometry_msgs/msg/AccelStamped'](
                header=header(ns, 'base_link'),
                accel=Accel(linear=vec(run.demanded[i]), angular=vec(np.zeros(3))))
            messages['wmds_msgs/msg/TiltCommand'] = T['wmds_msgs/msg/TiltCommand'](
                header=header(ns, 'base_link'), roll_rad=float(run.tilt[i, 0]),
                pitch_rad=float(run.tilt[i, 1]), roll_rate_radps=float(run.tilt[i, 2]),
                pitch_rate_radps=float(run.tilt[i, 3]))
            zeros3 = np.zeros(3)
            messages['wmds_msgs/msg/WheelStates'] = T['wmds_msgs/msg/WheelStates'](
                header=header(ns, 'odom'), vertical_load_n=run.wheel_loads[i].copy(),
                contact_point=[Point(x=0.0, y=0.0, z=0.0) for _ in range(3)],
                road_height_m=zeros3, road_slope_x=zeros3, road_slope_y=zeros3,
                suspension_stroke_m=zeros3, tyre_deflection_m=zeros3,
                steering_angle_rad=zeros3, longitudinal_force_n=zeros3,
                lateral_force_n=zeros3)
            pitch, roll = run.tilt[i, 1], run.tilt[i, 0]
            a_x = run.demanded[i, 0]
            # R^T (a_x, 0, g) for R = R_y(pitch) R_x(roll): the intended specific force.
            ux = np.cos(pitch) * a_x - np.sin(pitch) * G
            uz = np.sin(pitch) * a_x + np.cos(pitch) * G
            messages['geometry_msgs/msg/Vector3Stamped'] = T['geometry_msgs/msg/Vector3Stamped'](
                header=header(ns, 'subject_link'),
                vector=Vector3(x=float(ux), y=float(np.sin(roll) * uz), z=0.0))
            w, x, y, z = _quaternion(*run.hexapod_rpy[i])
            messages['wmds_msgs/msg/HexapodState'] = T['wmds_msgs/msg/HexapodState'](
                header=header(ns, 'hexapod_base_link'),
                pose=Pose(position=Point(x=float(run.hexapod_position[i, 0]),
                                         y=float(run.hexapod_position[i, 1]),
                                         z=float(run.hexapod_position[i, 2])),
                          orientation=Quaternion(x=x, y=y, z=z, w=w)),
                velocity=Twist(linear=vec(run.hexapod_velocity[i]),
                               angular=vec(run.hexapod_rates[i])),
                pod_length_m=np.full(6, np.nan), saturation=np.zeros(6, dtype=np.uint8))
            for key, (connection, msgtype) in connections.items():
                if key == 'vibration':
                    continue
                writer.write(connection, ns, ts.serialize_cdr(messages[msgtype], msgtype))
            if 'vibration' in connections and vibration_values is not None and i % 50 == 49:
                connection, msgtype = connections['vibration']
                message = T[msgtype](
                    header=header(ns, 'subject_link'), running_rms_x_mps2=0.0,
                    running_rms_y_mps2=0.0, running_rms_z_mps2=0.0,
                    running_rms_roll_radps2=0.0, running_rms_pitch_radps2=0.0,
                    total_vibration_value_mps2=float(vibration_values[i]),
                    threshold_mps2=0.015, exceedance_share=0.0,
                    max_total_vibration_value_mps2=0.0, evaluated_time_s=float(run.t[i]),
                    samples_rejected=0)
                writer.write(connection, ns, ts.serialize_cdr(message, msgtype))
    return path


def copy_with_manifest(source: Path, destination: Path, manifest: dict[str, str]) -> Path:
    """Copy every message of ``source`` into a bag the project's recorder writes, with the
    ``wmds_run`` manifest (``BagRecorder``: zstd chunks, CRCs, metadata records)."""
    from rosbags.highlevel import AnyReader
    from wmds_bringup.recording import BagRecorder

    from wmds_eval.bagio import make_typestore

    typestore = make_typestore()
    qos = {'history': 'keep_last', 'depth': 10, 'reliability': 'reliable',
           'durability': 'volatile'}
    recorder = BagRecorder(destination, typestore=typestore, manifest=manifest)
    with AnyReader([source], default_typestore=typestore) as reader:
        channels = {connection.id: recorder.add_topic(connection.topic, connection.msgtype, qos)
                    for connection in reader.connections}
        for connection, log_ns, raw in reader.messages():
            recorder.write(channels[connection.id], raw, receive_ns=log_ns)
    recorder.close()
    return destination


@pytest.fixture(scope='session')
def run_factory():  # noqa: ANN201 - returns make_run
    """``make_run(duration_s=6.0, rate_hz=500.0, seed=7) -> SyntheticRun``."""
    return make_run


@pytest.fixture(scope='session')
def bag_writer():  # noqa: ANN201 - returns write_run_bag
    """``write_run_bag(path, run, *, namespace, skip, wrong_type_for, vibration_values)``."""
    pytest.importorskip('rosbags')
    return write_run_bag


@pytest.fixture(scope='session')
def synthetic_run() -> SyntheticRun:
    return make_run()


@pytest.fixture(scope='session')
def run_bag(tmp_path_factory: pytest.TempPathFactory, synthetic_run: SyntheticRun) -> Path:
    """A complete bag of the synthetic run (session-scoped: writing it takes about a second)."""
    pytest.importorskip('rosbags')
    path = tmp_path_factory.mktemp('bags') / 'run'
    return write_run_bag(path, synthetic_run)


@pytest.fixture(scope='session')
def manifest_copier():  # noqa: ANN201 - returns copy_with_manifest
    """``copy_with_manifest(source, destination, manifest) -> destination``."""
    pytest.importorskip('rosbags')
    pytest.importorskip('mcap')
    return copy_with_manifest
