"""Read the raw signals of a wmds run from an MCAP rosbag2 bag, without ROS.

Reading uses rosbags only (``AnyReader`` with the ``ROS2_JAZZY`` typestore plus the wmds_msgs
types registered from their ``.msg`` files). Before rosbags opens the bag, a small structural
scan of each MCAP file (magic at both ends, record framing, chunk CRCs, channel-to-schema
references) turns the usual failure modes into specific errors:

=========================  ===================================================================
:class:`BagNotFoundError`  the path does not exist or holds no MCAP file
:class:`BagFormatError`    the file does not start with the MCAP magic (not an MCAP file)
:class:`BagTruncatedError` the file ends early (no end magic, a record runs past the end)
:class:`BagCorruptError`   a chunk CRC does not match, or rosbags cannot decode the bag
:class:`BagSchemaError`    a channel refers to a schema the file does not contain
:class:`BagTopicError`     a required topic is missing (or ambiguous)
:class:`BagTypeError`      a topic carries another message type than the interface contract
=========================  ===================================================================

All subclass :class:`BagError` (an ``Exception``); every message names the file or topic.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from . import mcap_records
from .core.analysis import Series

__all__ = [
    'REQUIRED_TOPICS',
    'RUN_MANIFEST',
    'TOPICS',
    'BagCorruptError',
    'BagError',
    'BagFormatError',
    'BagNotFoundError',
    'BagSchemaError',
    'BagSignals',
    'BagTopicError',
    'BagTruncatedError',
    'BagTypeError',
    'Series',
    'find_msg_dir',
    'make_typestore',
    'read_bag',
    'rpy_from_quaternion',
    'scan_mcap',
]

# Interface contract (ros_ws/src/wmds_msgs/contract/interface_contract.yaml): signal key ->
# (topic relative to the run namespace, message type).
# Topics match a bag topic equal to the name or ending in '/' + name (e.g. '/wmds/imu/subject').
TOPICS: dict[str, tuple[str, str]] = {
    'subject_imu': ('imu/subject', 'sensor_msgs/msg/Imu'),
    'base_imu': ('imu/base', 'sensor_msgs/msg/Imu'),
    'demanded_acceleration': ('motion/demanded_acceleration', 'geometry_msgs/msg/AccelStamped'),
    'tilt': ('motion/tilt', 'wmds_msgs/msg/TiltCommand'),
    'reference_specific_force': ('motion/reference_specific_force',
                                 'geometry_msgs/msg/Vector3Stamped'),
    'wheels': ('wheels/states', 'wmds_msgs/msg/WheelStates'),
    'hexapod': ('hexapod/state', 'wmds_msgs/msg/HexapodState'),
    'vibration': ('evaluation/vibration', 'wmds_msgs/msg/VibrationMetrics'),
    'weber': ('evaluation/weber', 'wmds_msgs/msg/WeberRatio'),
}
REQUIRED_TOPICS: tuple[str, ...] = ('subject_imu',)

RUN_MANIFEST = 'wmds_run'
"""Name of the MCAP metadata record holding the run manifest (``wmds_bringup.recording``)."""


class BagError(Exception):
    """A bag cannot be analysed; the message names the file or topic and the problem."""


class BagNotFoundError(BagError):
    """The bag path does not exist or contains no MCAP file."""


class BagFormatError(BagError):
    """The file is not an MCAP file."""


class BagTruncatedError(BagError):
    """The MCAP file ends before its footer."""


class BagCorruptError(BagError):
    """The MCAP content is damaged (CRC mismatch, undecodable records)."""


class BagSchemaError(BagError):
    """A channel's message schema is missing."""


class BagTopicError(BagError):
    """A required topic is missing or ambiguous."""


class BagTypeError(BagError):
    """A topic has an unexpected message type."""


# -- MCAP structural scan -------------------------------------------------------------------

_ERRORS: dict[str, type[BagError]] = {'format': BagFormatError, 'truncated': BagTruncatedError,
                                      'corrupt': BagCorruptError, 'schema': BagSchemaError}


def scan_mcap(path: str | Path) -> dict[int, tuple[int, str]]:
    """Check the structure of one MCAP file; return its channels {id: (schema_id, topic)}.

    Raises
    ------
    BagFormatError, BagTruncatedError, BagCorruptError, BagSchemaError
    """
    return _scan_mcap(Path(path))[0]


def _scan_mcap(path: Path) -> tuple[dict[int, tuple[int, str]], dict[str, dict[str, str]]]:
    """:func:`scan_mcap`, plus the file's metadata records {name: {key: value}}.

    The record walk is :func:`wmds_eval.mcap_records.scan` (the tolerant reader of ``wmds bag``);
    here its first problem, in file order, is an error.
    """
    result = mcap_records.scan(path, keep_messages=False)
    if result.damage:
        first = result.damage[0]
        msg = f'{path}: {first.reason}'
        raise _ERRORS[first.kind](msg)
    return ({channel.id: (channel.schema_id, channel.topic)
             for channel in result.channels.values()}, result.metadata)


# -- typestore ------------------------------------------------------------------------------

def find_msg_dir() -> Path:
    """The wmds_msgs ``msg`` directory, by the project's one lookup rule.

    :func:`wmds_sim.core.resources.package_path`: the installed ``share/wmds_msgs/msg`` if the
    workspace is built and sourced, else the source tree's ``ros_ws/src/wmds_msgs/msg``.
    """
    from wmds_sim.core.resources import package_path

    candidate = package_path('wmds_msgs', 'msg')
    if not candidate.is_dir():
        msg = f'cannot find the wmds_msgs msg directory (looked for {candidate})'
        raise BagError(msg)
    return candidate


def make_typestore(msg_dir: str | Path | None = None) -> Any:
    """``Stores.ROS2_JAZZY`` typestore plus every wmds_msgs type from ``msg_dir``."""
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg

    directory = Path(msg_dir) if msg_dir is not None else find_msg_dir()
    typestore = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, Any] = {}
    for file in sorted(directory.glob('*.msg')):
        types.update(get_types_from_msg(file.read_text(encoding='utf-8'),
                                        f'wmds_msgs/msg/{file.stem}'))
    typestore.register(types)
    return typestore


# -- extraction -----------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class BagSignals:
    """Everything the analysis reads from one bag, keyed like :data:`TOPICS`."""

    path: Path
    series: dict[str, Series]
    missing: tuple[str, ...]
    notes: tuple[str, ...] = ()
    manifest: Mapping[str, str] = dataclasses.field(default_factory=dict)
    """The ``wmds_run`` metadata record the recorder writes (run name, seed, config hash,
    ``config_yaml`` = the resolved system configuration); empty if the bag has none."""

    def __getitem__(self, key: str) -> Series:
        return self.series[key]

    def has(self, key: str) -> bool:
        """True if the bag holds the signal ``key`` with at least one message."""
        return key in self.series and len(self.series[key]) > 0


def _xyz(vector: Any) -> tuple[float, float, float]:
    return (vector.x, vector.y, vector.z)


def rpy_from_quaternion(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Roll, pitch, yaw (ZYX) of a unit quaternion, rad (the evaluator node uses it too)."""
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)


def _rpy(q: Any) -> tuple[float, float, float]:
    return rpy_from_quaternion(q.w, q.x, q.y, q.z)


_EXTRACTORS: dict[str, Callable[[Any], dict[str, Any]]] = {
    'sensor_msgs/msg/Imu': lambda m: {
        'linear_acceleration': _xyz(m.linear_acceleration),
        'angular_velocity': _xyz(m.angular_velocity),
        'orientation_rpy': _rpy(m.orientation),
    },
    'geometry_msgs/msg/AccelStamped': lambda m: {
        'linear': _xyz(m.accel.linear),
        'angular': _xyz(m.accel.angular),
    },
    'geometry_msgs/msg/Vector3Stamped': lambda m: {'vector': _xyz(m.vector)},
    'wmds_msgs/msg/WeberRatio': lambda m: {
        'kappa': m.kappa, 'delta_a_mps2': m.delta_a_mps2, 'a_ref_mps2': m.a_ref_mps2,
        'direction_deviation_rad': m.direction_deviation_rad,
    },
    'wmds_msgs/msg/TiltCommand': lambda m: {
        'roll_rad': m.roll_rad, 'pitch_rad': m.pitch_rad,
        'roll_rate_radps': m.roll_rate_radps, 'pitch_rate_radps': m.pitch_rate_radps,
    },
    'wmds_msgs/msg/WheelStates': lambda m: {
        'vertical_load_n': tuple(m.vertical_load_n),
        'contact_point_m': tuple(_xyz(point) for point in m.contact_point),
        'suspension_stroke_m': tuple(m.suspension_stroke_m),
        'tyre_deflection_m': tuple(m.tyre_deflection_m),
        'longitudinal_force_n': tuple(m.longitudinal_force_n),
    },
    'wmds_msgs/msg/HexapodState': lambda m: {
        'position_m': _xyz(m.pose.position),
        'orientation_rpy': _rpy(m.pose.orientation),
        'linear_velocity_mps': _xyz(m.velocity.linear),
        'angular_velocity_radps': _xyz(m.velocity.angular),
        'saturation': tuple(m.saturation),
    },
    'wmds_msgs/msg/VibrationMetrics': lambda m: {
        'total_vibration_value_mps2': m.total_vibration_value_mps2,
        'running_rms_z_mps2': m.running_rms_z_mps2,
        'exceedance_share': m.exceedance_share,
        'max_total_vibration_value_mps2': m.max_total_vibration_value_mps2,
        'evaluated_time_s': m.evaluated_time_s,
    },
}


def _match(topic: str, name: str) -> bool:
    name = name.strip('/')
    return topic.strip('/') == name or topic.endswith('/' + name)


def _mcap_files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    files = sorted(path.glob('*.mcap'))
    if not files:
        msg = f'{path}: no .mcap file in the bag directory'
        raise BagNotFoundError(msg)
    return files


def read_bag(path: str | Path, *, topics: Mapping[str, tuple[str, str]] | None = None,
             required: tuple[str, ...] = REQUIRED_TOPICS,
             typestore: Any = None) -> BagSignals:
    """Read the raw signals of ``topics`` (default :data:`TOPICS`) from a rosbag2 MCAP bag.

    Parameters
    ----------
    path
        The bag directory (with ``metadata.yaml``) or a single ``.mcap`` file.
    required
        Keys of ``topics`` that must be present with at least one message.

    Raises
    ------
    BagError
        One of its subclasses, naming the file or topic.
    """
    from rosbags.highlevel import AnyReader

    topics = dict(TOPICS if topics is None else topics)
    path = Path(path)
    if not path.exists():
        msg = f'{path}: no such bag'
        raise BagNotFoundError(msg)
    files = _mcap_files(path)
    manifest: dict[str, str] = {}
    for file in files:
        records = _scan_mcap(file)[1]
        if not manifest and RUN_MANIFEST in records:
            manifest = records[RUN_MANIFEST]
    # A bag directory whose metadata.yaml is gone (a crash before close, or deleted) is read
    # from its MCAP files directly: they hold everything the analysis needs.
    sources = [path] if path.is_file() or (path / 'metadata.yaml').exists() else files
    notes = () if sources == [path] else (
        f'{path}: no metadata.yaml in the bag directory; read its MCAP files directly '
        f'(run `wmds bag recover` to rebuild it)',)
    typestore = typestore if typestore is not None else make_typestore()
    collected: dict[str, dict[str, Any]] = {}
    try:
        with AnyReader(sources, default_typestore=typestore) as reader:
            selected = {}
            for key, (name, msgtype) in topics.items():
                found = [c for c in reader.connections if _match(c.topic, name)]
                if len({c.topic for c in found}) > 1:
                    msg = (f'{path}: topic {name!r} is ambiguous: '
                           f'{", ".join(sorted({c.topic for c in found}))}')
                    raise BagTopicError(msg)
                for connection in found:
                    if connection.msgtype != msgtype:
                        msg = (f'{path}: topic {connection.topic!r} has type '
                               f'{connection.msgtype!r}, expected {msgtype!r}')
                        raise BagTypeError(msg)
                    selected[connection.id] = key
            connections = [c for c in reader.connections if c.id in selected]
            for connection, log_ns, raw in reader.messages(connections=connections):
                key = selected[connection.id]
                message = reader.deserialize(raw, connection.msgtype)
                entry = collected.setdefault(key, {'topic': connection.topic,
                                                   'msgtype': connection.msgtype,
                                                   'stamp': [], 'log': [], 'rows': []})
                header = getattr(message, 'header', None)
                stamp = (header.stamp.sec * 1_000_000_000 + header.stamp.nanosec
                         if header is not None else 0)
                entry['stamp'].append(stamp)
                entry['log'].append(log_ns)
                entry['rows'].append(_EXTRACTORS[connection.msgtype](message))
    except BagError:
        raise
    except Exception as err:  # noqa: BLE001 - rosbags raises many types; translate them all
        msg = f'{path}: cannot read the bag: {type(err).__name__}: {err}'
        raise BagCorruptError(msg) from err
    series = {}
    for key, entry in collected.items():
        stamps = np.array(entry['stamp'], dtype=np.int64)
        if not np.any(stamps):
            stamps = np.array(entry['log'], dtype=np.int64)  # no header stamps: log time
        order = np.argsort(stamps, kind='stable')
        fields = {name: np.array([row[name] for row in entry['rows']], dtype=float)[order]
                  for name in entry['rows'][0]}
        series[key] = Series(entry['topic'], entry['msgtype'], stamps[order], fields)
    missing = tuple(key for key in topics if key not in series)
    for key in required:
        if key not in series:
            name, msgtype = topics[key]
            msg = f'{path}: required topic {name!r} ({msgtype}) has no messages in the bag'
            raise BagTopicError(msg)
    return BagSignals(path, series, missing, notes, manifest)
