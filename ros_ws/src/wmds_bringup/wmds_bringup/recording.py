"""rosbag2-conformant MCAP bags: writing, recovery after a crash, and a summary.

A bag is a directory ``<name>/`` holding ``<name>_0.mcap`` and ``metadata.yaml``, as
``ros2 bag record -s mcap`` on Jazzy writes it, so ``ros2 bag info``/``play`` and Foxglove read it:

- MCAP profile ``ros2``; one schema per message type with encoding ``ros2msg`` and the full
  definition (dependencies appended after ``=====`` separator lines, as rosbag2 does); channels
  with message encoding ``cdr`` and the metadata keys ``offered_qos_profiles`` (YAML) and
  ``topic_type_hash`` (RIHS01).
- A metadata record ``rosbag2`` with ``serialized_metadata`` (the bag information of
  ``metadata.yaml``, version 9), written on close, and ``metadata.yaml`` beside the file.
- wmds adds a metadata record ``wmds_run`` (the run manifest: configuration, its hash, seed,
  version), written first, so even a recovered bag says what it recorded. A run interrupted
  before its end (the launcher's marker ``<run_dir>/interrupted``) gets the manifest once more on
  close, with ``interrupted_by: SIGINT``; readers take a name's last record.

Crash safety: the chunk in progress is closed and the file flushed to the kernel at least every
``flush_period_s`` of wall time, so after SIGKILL everything up to the last flush is on disk and
:func:`recover_bag` gets it back.

Memory: the MCAP summary needs one chunk index per chunk, which the mcap writer keeps until the
bag is closed — as Python objects of ≈ 1 kB each with a dozen channels, ≈ 6 kB per second of
wall time at the 0.25 s flush period, an unbounded growth over a long run. :class:`BagRecorder`
hands the writer a :class:`PackedChunkIndexes` instead, which keeps each index as its encoded
record (≈ 70 + 10 bytes per channel) and decodes them only when the summary is written; the bag
is byte-for-byte the same (tested).

Log times are the messages' header stamps (simulated time), not receive times, so two runs of the
same configuration give the same bag contents. The one exception is set by the recorder node: in a
lockstep run ``/diagnostics`` is stamped by the nodes' wall clock (health must advance when the
simulation stalls), so it is logged at the simulated time of its receipt instead — what rosbag2
does with ``use_sim_time`` — and the bag keeps one time axis.
"""

from __future__ import annotations

import io
import struct
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import yaml

__all__ = [
    'INTERRUPTED_KEY',
    'INTERRUPTED_MARKER',
    'BagRecorder',
    'BagRecoveryError',
    'BagSummary',
    'PackedChunkIndexes',
    'RecordedTopic',
    'RecoveredBag',
    'bag_info',
    'interrupted_by',
    'read_manifest',
    'recover_bag',
    'stamp_from_cdr',
]

_INFINITE = {'sec': 9223372036, 'nsec': 854775807}
#: File in a run directory that names the signal which stopped the run before its end (written by
#: ``wmds_bringup.launcher``).
INTERRUPTED_MARKER = 'interrupted'
#: Run-manifest key of that signal's name.
INTERRUPTED_KEY = 'interrupted_by'
_LIBRARY = 'wmds recorder (mcap-python)'


class BagRecoveryError(Exception):
    """A bag cannot be recovered (not an MCAP file, no complete chunk)."""


def interrupted_by(run_dir: Path) -> str | None:
    """The signal that interrupted the run in ``run_dir`` (``'SIGINT'``), or None."""
    marker = Path(run_dir) / INTERRUPTED_MARKER
    return marker.read_text(encoding='utf-8').strip() if marker.exists() else None


class RecordedTopic(NamedTuple):
    name: str
    msgtype: str
    count: int


class BagSummary(NamedTuple):
    path: Path
    message_count: int
    topics: tuple[RecordedTopic, ...]
    start_ns: int
    end_ns: int


def stamp_from_cdr(data: bytes | memoryview) -> int | None:
    """The stamp (ns) of a CDR message whose first field is a Header or a Time, else None.

    CDR starts with a 4-byte encapsulation header (byte 1: 0 big endian, 1 little endian),
    followed by ``int32 sec`` and ``uint32 nanosec`` of the leading time.
    """
    if len(data) < 12:
        return None
    order = '<' if data[1] & 1 else '>'
    sec, nanosec = struct.unpack_from(f'{order}iI', data, 4)
    if sec < 0 or nanosec >= 1_000_000_000:
        return None
    return sec * 1_000_000_000 + nanosec


def qos_yaml(profile: Mapping[str, Any]) -> str:
    """``offered_qos_profiles`` in the rosbag2 v9 form for one contract QoS profile."""
    entry = {
        'history': profile['history'],
        'depth': int(profile['depth']),
        'reliability': profile['reliability'],
        'durability': profile['durability'],
        'deadline': dict(_INFINITE),
        'lifespan': dict(_INFINITE),
        'liveliness': 'automatic',
        'liveliness_lease_duration': dict(_INFINITE),
        'avoid_ros_namespace_conventions': False,
    }
    return yaml.safe_dump([entry], sort_keys=False).strip()


class _Channel(NamedTuple):
    channel_id: int
    topic: str
    msgtype: str
    rihs01: str
    qos: str


class PackedChunkIndexes:
    """The mcap writer's list of chunk indexes, held as their encoded records.

    The writer only appends to the list and iterates over it when it writes the summary; both
    are served here, decoding one record at a time.
    """

    def __init__(self) -> None:
        self._records = bytearray()
        self._count = 0

    @property
    def nbytes(self) -> int:
        return len(self._records)

    def append(self, index: Any) -> None:
        from mcap.data_stream import RecordBuilder

        builder = RecordBuilder()
        index.write(builder)
        self._records += builder.end()
        self._count += 1

    def __len__(self) -> int:
        return self._count

    def __iter__(self):  # noqa: ANN204 - Iterator[ChunkIndex]
        from mcap.data_stream import ReadDataStream
        from mcap.records import ChunkIndex

        stream = ReadDataStream(io.BytesIO(bytes(self._records)))
        for _ in range(self._count):
            stream.read1()  # opcode
            stream.read8()  # record length
            yield ChunkIndex.read(stream)


def pack_chunk_indexes(writer: Any) -> bool:
    """Give ``writer`` (an unstarted ``mcap.writer.Writer``) a :class:`PackedChunkIndexes`.

    Returns False, leaving the writer as it is, if this mcap version keeps its chunk indexes
    differently (the bag is then the same, only the memory grows with it).
    """
    attribute = '_Writer__chunk_indices'
    if getattr(writer, attribute, None) != []:
        return False
    setattr(writer, attribute, PackedChunkIndexes())
    return True


class BagRecorder:
    """Write one rosbag2 MCAP bag directory.

    Parameters
    ----------
    bag_dir
        Directory to create; must not exist.
    typestore
        rosbags typestore that knows every recorded type (standard and wmds_msgs); needed
        unless every :meth:`add_topic` call passes the definition and hash itself.
    manifest
        Key/value strings stored as the ``wmds_run`` metadata record.
    chunk_size
        Uncompressed chunk size in bytes.
    flush_period_s
        Longest wall time a message waits in memory before its chunk is written.
    """

    def __init__(self, bag_dir: Path, *, typestore: Any = None, manifest: Mapping[str, str] | None = None,
                 chunk_size: int = 256 * 1024, flush_period_s: float = 0.25) -> None:
        from mcap.writer import CompressionType, Writer

        self.bag_dir = Path(bag_dir)
        self.bag_dir.mkdir(parents=True, exist_ok=False)
        self.path = self.bag_dir / f'{self.bag_dir.name}_0.mcap'
        self._stream = open(self.path, 'wb')  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._stream, chunk_size=chunk_size,
                              compression=CompressionType.ZSTD)
        self.chunk_indexes_packed = pack_chunk_indexes(self._writer)
        self._writer.start(profile='ros2', library=_LIBRARY)
        self._typestore = typestore
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, _Channel] = {}
        self._counts: dict[int, int] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self._flush_period_s = flush_period_s
        self._last_flush = time.monotonic()
        self._closed = False
        self._manifest = dict(manifest or {})
        if manifest:
            self._writer.add_metadata('wmds_run', dict(self._manifest))

    def add_topic(self, topic: str, msgtype: str, qos_profile: Mapping[str, Any], *,
                  definition: bytes | None = None, rihs01: str | None = None) -> int:
        """Register a topic (absolute name) and return its channel id.

        ``definition`` (ros2msg text) and ``rihs01`` default to what the typestore generates.
        """
        if topic in self._channels:
            return self._channels[topic].channel_id
        if msgtype not in self._schemas:
            if definition is None:
                definition = self._typestore.generate_msgdef(msgtype, ros_version=2)[0].encode()
            self._schemas[msgtype] = self._writer.register_schema(
                name=msgtype, encoding='ros2msg', data=definition)
        if rihs01 is None:
            rihs01 = self._typestore.hash_rihs01(msgtype)
        qos = qos_yaml(qos_profile)
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=self._schemas[msgtype],
            metadata={'offered_qos_profiles': qos, 'topic_type_hash': rihs01})
        self._channels[topic] = _Channel(channel_id, topic, msgtype, rihs01, qos)
        self._counts[channel_id] = 0
        return channel_id

    def write(self, channel_id: int, data: bytes, *, receive_ns: int,
              log_ns: int | None = None) -> None:
        """Write one serialized message.

        Its log time is ``log_ns`` if given, else its header stamp, else ``receive_ns``.
        """
        if log_ns is None:
            stamp = stamp_from_cdr(data)
            log_ns = stamp if stamp is not None else receive_ns
        self._counts[channel_id] += 1
        self._writer.add_message(channel_id, log_time=log_ns, data=bytes(data),
                                 publish_time=log_ns, sequence=self._counts[channel_id])
        if self._start_ns is None or log_ns < self._start_ns:
            self._start_ns = log_ns
        self._end_ns = max(self._end_ns, log_ns)
        self.flush_if_due()

    def flush_if_due(self) -> None:
        """Write the chunk in progress if it is older than ``flush_period_s``.

        Called after every message and, by the recorder node, from a steady timer, so a quiet
        topic's last messages reach the disk too.
        """
        now = time.monotonic()
        if now - self._last_flush >= self._flush_period_s and not self._closed:
            self._writer.flush()
            self._last_flush = now

    def counts(self) -> dict[str, int]:
        return {channel.topic: self._counts[channel.channel_id]
                for channel in self._channels.values()}

    def close(self, *, manifest_update: Mapping[str, str] | None = None) -> BagSummary:
        """Write the rosbag2 metadata record, the summary and ``metadata.yaml``.

        ``manifest_update`` (what only the end of the run knows, such as
        :data:`INTERRUPTED_KEY`) goes into a second, complete ``wmds_run`` record.
        """
        if self._closed:
            return self.summary()
        self._closed = True
        if manifest_update:
            self._manifest.update(manifest_update)
            self._writer.add_metadata('wmds_run', dict(self._manifest))
        information = self._bag_information()
        self._writer.add_metadata('rosbag2', {
            'serialized_metadata': yaml.safe_dump(information, sort_keys=False)})
        self._writer.finish()
        self._stream.close()
        (self.bag_dir / 'metadata.yaml').write_text(
            yaml.safe_dump({'rosbag2_bagfile_information': information}, sort_keys=False),
            encoding='utf-8')
        return self.summary()

    def summary(self) -> BagSummary:
        topics = tuple(RecordedTopic(channel.topic, channel.msgtype,
                                     self._counts[channel.channel_id])
                       for channel in self._channels.values())
        return BagSummary(self.bag_dir, sum(self._counts.values()), topics,
                          self._start_ns or 0, self._end_ns)

    def _bag_information(self) -> dict[str, Any]:
        start = self._start_ns or 0
        duration = max(0, self._end_ns - start)
        count = sum(self._counts.values())
        return {
            'version': 9,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': [
                {
                    'topic_metadata': {
                        'name': channel.topic,
                        'type': channel.msgtype,
                        'serialization_format': 'cdr',
                        'offered_qos_profiles': yaml.safe_load(channel.qos),
                        'type_description_hash': channel.rihs01,
                    },
                    'message_count': self._counts[channel.channel_id],
                }
                for channel in self._channels.values()
            ],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [self.path.name],
            'files': [{
                'path': self.path.name,
                'starting_time': {'nanoseconds_since_epoch': start},
                'duration': {'nanoseconds': duration},
                'message_count': count,
            }],
            'custom_data': {},
            'ros_distro': 'jazzy',
        }


class RecoveredBag(NamedTuple):
    source: Path
    destination: Path
    message_count: int
    topics: tuple[RecordedTopic, ...]
    complete: bool
    damage: tuple[str, ...]
    lost_data: bool   # damaged chunks or undefined schemas: some messages could not be kept


def _mcap_file(bag: Path) -> Path:
    if not bag.exists():
        msg = f'{bag}: no such bag (neither a bag directory nor an .mcap file)'
        raise BagRecoveryError(msg)
    if bag.is_file():
        return bag
    files = sorted(bag.glob('*.mcap'))
    if not files:
        msg = f'{bag}: no .mcap file in the bag directory'
        raise BagRecoveryError(msg)
    return files[0]


def _scan(bag: Path):  # noqa: ANN202 - McapScan
    from wmds_eval.mcap_records import scan

    result = scan(_mcap_file(Path(bag)))
    if result.damage and result.damage[0].kind == 'format':
        msg = f'{result.path}: {result.damage[0].reason}'
        raise BagRecoveryError(msg)
    return result


def recover_bag(bag: Path, destination: Path) -> RecoveredBag:
    """Copy every message of the intact chunks of ``bag`` into a new, complete bag.

    The source may lack its summary, footer and ``metadata.yaml`` (a recorder killed with
    SIGKILL) or contain damaged chunks; those are skipped and every intact one is kept.
    """
    result = _scan(Path(bag))
    channels = {channel_id: channel for channel_id, channel in result.channels.items()
                if channel.schema_id in result.schemas}
    if not channels:
        reasons = '; '.join(item.reason for item in result.damage) or 'no channels'
        msg = f'{result.path}: no intact chunk with channel definitions; nothing to recover ' \
              f'({reasons})'
        raise BagRecoveryError(msg)
    recorder = BagRecorder(destination, manifest=result.metadata.get('wmds_run') or None)
    new_ids = {}
    for channel_id, channel in channels.items():
        schema = result.schemas[channel.schema_id]
        qos = yaml.safe_load(channel.metadata.get('offered_qos_profiles', '[]')) or [{}]
        profile = {key: qos[0].get(key, default) for key, default in (
            ('history', 'keep_last'), ('depth', 10), ('reliability', 'reliable'),
            ('durability', 'volatile'))}
        new_ids[channel_id] = recorder.add_topic(
            channel.topic, schema.name, profile, definition=schema.data,
            rihs01=channel.metadata.get('topic_type_hash', ''))
    for message in result.messages:
        if message.channel_id in new_ids:
            recorder.write(new_ids[message.channel_id], message.data,
                           receive_ns=message.log_time, log_ns=message.log_time)
    summary = recorder.close()
    lost = len(result.messages) != summary.message_count or any(
        item.kind != 'truncated' for item in result.damage)
    return RecoveredBag(result.path, recorder.bag_dir, summary.message_count, summary.topics,
                        result.complete, tuple(item.reason for item in result.damage), lost)


def read_manifest(bag: Path) -> dict[str, str]:
    """The ``wmds_run`` metadata of a bag ({} if it has none)."""
    return dict(_scan(Path(bag)).metadata.get('wmds_run', {}))


def bag_info(bag: Path) -> dict[str, Any]:
    """Topics, counts, rates, time span, completeness, damage and manifest of a bag."""
    bag = Path(bag)
    result = _scan(bag)
    if not result.channels and result.damage:
        reasons = '; '.join(item.reason for item in result.damage)
        msg = f'{result.path}: nothing readable: {reasons}'
        raise BagRecoveryError(msg)
    counts: dict[int, int] = {}
    first: dict[int, int] = {}
    last: dict[int, int] = {}
    for message in result.messages:
        counts[message.channel_id] = counts.get(message.channel_id, 0) + 1
        first.setdefault(message.channel_id, message.log_time)
        last[message.channel_id] = message.log_time
    start = min(first.values(), default=0)
    end = max(last.values(), default=0)
    topics = []
    for channel_id, channel in sorted(result.channels.items(), key=lambda item: item[1].topic):
        count = counts.get(channel_id, 0)
        span = (last.get(channel_id, 0) - first.get(channel_id, 0)) / 1e9
        schema = result.schemas.get(channel.schema_id)
        topics.append({'name': channel.topic, 'type': schema.name if schema else 'MISSING SCHEMA',
                       'count': count, 'rate_hz': (count - 1) / span if span > 0 else 0.0})
    problems = [item.reason for item in result.damage]
    if bag.is_dir():
        metadata_file = bag / 'metadata.yaml'
        if not metadata_file.exists():
            problems.append('metadata.yaml is missing (ros2 bag and rosbags cannot open the '
                            'directory; wmds bag recover writes a new one)')
        else:
            try:
                information = yaml.safe_load(metadata_file.read_text(encoding='utf-8'))
                information['rosbag2_bagfile_information']['message_count']
            except (yaml.YAMLError, TypeError, KeyError) as err:
                problems.append(f'metadata.yaml is unreadable ({type(err).__name__}: {err})')
    return {'path': str(result.path), 'complete': result.complete and not problems,
            'footer': result.footer, 'problems': problems,
            'message_count': len(result.messages), 'chunks': result.chunks,
            'start_ns': start, 'end_ns': end, 'duration_s': (end - start) / 1e9,
            'topics': topics, 'manifest': dict(result.metadata.get('wmds_run', {}))}
