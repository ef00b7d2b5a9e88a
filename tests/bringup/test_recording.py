"""The recorder writes rosbag2-conformant MCAP; a bag cut short by SIGKILL is recoverable."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from wmds_bringup import recording
from wmds_bringup.recording import (
    BagRecorder,
    BagRecoveryError,
    read_manifest,
    recover_bag,
    stamp_from_cdr,
)
from wmds_eval.bagio import make_typestore

SENSOR_QOS = {'reliability': 'reliable', 'durability': 'volatile', 'history': 'keep_last',
              'depth': 200}


@pytest.fixture(scope='module')
def typestore():
    return make_typestore()


def imu_bytes(typestore, stamp_ns: int, az: float) -> bytes:
    types = typestore.types
    time = types['builtin_interfaces/msg/Time'](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    vector = types['geometry_msgs/msg/Vector3']
    import numpy as np

    message = types['sensor_msgs/msg/Imu'](
        header=types['std_msgs/msg/Header'](stamp=time, frame_id='subject_link'),
        orientation=types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=np.full(9, -1.0), angular_velocity=vector(x=0.0, y=0.0, z=0.0),
        angular_velocity_covariance=np.zeros(9),
        linear_acceleration=vector(x=0.0, y=0.0, z=az),
        linear_acceleration_covariance=np.zeros(9))
    return bytes(typestore.serialize_cdr(message, 'sensor_msgs/msg/Imu'))


def record(bag: Path, typestore, count: int, *, close: bool = True,
           flush_period_s: float = 0.25) -> BagRecorder:
    recorder = BagRecorder(bag, typestore=typestore, flush_period_s=flush_period_s,
                           manifest={'config_hash': 'abc', 'seed': '7'})
    channel = recorder.add_topic('/imu/subject', 'sensor_msgs/msg/Imu', SENSOR_QOS)
    for index in range(count):
        recorder.write(channel, imu_bytes(typestore, 10**6 * index, 9.81 + index * 1e-3),
                       receive_ns=0)
    if close:
        recorder.close()
    return recorder


def test_the_bag_has_the_layout_and_records_rosbag2_expects(tmp_path: Path, typestore) -> None:
    bag = tmp_path / 'run'
    record(bag, typestore, 50)
    assert sorted(path.name for path in bag.iterdir()) == ['metadata.yaml', 'run_0.mcap']
    with (bag / 'run_0.mcap').open('rb') as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        (schema,) = summary.schemas.values()
        assert (schema.name, schema.encoding) == ('sensor_msgs/msg/Imu', 'ros2msg')
        # rosbag2 appends every dependency's definition after a separator line.
        assert b'MSG: std_msgs/Header' in schema.data
        (channel,) = summary.channels.values()
        assert channel.message_encoding == 'cdr'
        assert channel.metadata['topic_type_hash'] == typestore.hash_rihs01('sensor_msgs/msg/Imu')
        qos = yaml.safe_load(channel.metadata['offered_qos_profiles'])
        assert qos[0]['reliability'] == 'reliable' and qos[0]['depth'] == 200
        metadata = {record.name: record.metadata for record in reader.iter_metadata()}
    information = yaml.safe_load(metadata['rosbag2']['serialized_metadata'])
    assert information['version'] == 9 and information['message_count'] == 50
    assert metadata['wmds_run'] == {'config_hash': 'abc', 'seed': '7'}
    on_disk = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert on_disk == information


def test_rosbags_reads_the_bag_with_stamps_as_log_times(tmp_path: Path, typestore) -> None:
    bag = tmp_path / 'run'
    record(bag, typestore, 20)
    with AnyReader([bag], default_typestore=typestore) as reader:
        rows = [(timestamp, reader.deserialize(raw, connection.msgtype).linear_acceleration.z)
                for connection, timestamp, raw in reader.messages()]
    assert [timestamp for timestamp, _ in rows] == [10**6 * index for index in range(20)]
    assert rows[5][1] == pytest.approx(9.815, abs=1e-12)


def test_stamps_are_read_from_the_leading_header_of_cdr(typestore) -> None:
    assert stamp_from_cdr(imu_bytes(typestore, 3_000_000_123, 0.0)) == 3_000_000_123
    assert stamp_from_cdr(b'\x00\x01') is None


def test_a_bag_without_summary_is_recovered_up_to_the_last_flushed_chunk(
        tmp_path: Path, typestore) -> None:
    # What SIGKILL leaves behind: an open recorder's file, flushed chunks, no footer.
    recorder = record(tmp_path / 'live', typestore, 300, close=False, flush_period_s=0.0)
    killed = tmp_path / 'killed'
    killed.mkdir()
    shutil.copy(recorder.path, killed / 'killed_0.mcap')
    recovered = recover_bag(killed, tmp_path / 'recovered')
    assert recovered.message_count == 300
    assert not recovered.complete
    assert read_manifest(tmp_path / 'recovered') == {'config_hash': 'abc', 'seed': '7'}
    with AnyReader([tmp_path / 'recovered'], default_typestore=typestore) as reader:
        assert sum(1 for _ in reader.messages()) == 300


def test_a_chunk_cut_in_half_and_everything_after_it_is_left_out(tmp_path: Path,
                                                                  typestore) -> None:
    recorder = record(tmp_path / 'live', typestore, 100, close=False, flush_period_s=0.0)
    data = recorder.path.read_bytes()
    truncated = tmp_path / 'cut'
    truncated.mkdir()
    (truncated / 'cut_0.mcap').write_bytes(data[:-40])
    recovered = recover_bag(truncated, tmp_path / 'recovered')
    assert 90 <= recovered.message_count < 100


def test_a_file_that_is_not_mcap_is_refused_with_a_clear_error(tmp_path: Path) -> None:
    bogus = tmp_path / 'bogus'
    bogus.mkdir()
    (bogus / 'bogus_0.mcap').write_bytes(b'NOTMCAP!' + b'\0' * 100)
    with pytest.raises(BagRecoveryError, match='not an MCAP file'):
        recover_bag(bogus, tmp_path / 'out')


def _record_two_topics(bag: Path, typestore, count: int) -> BagRecorder:
    """Small chunks by size (not by wall time), so the bag is the same on every run.

    The directory name is part of the bag (file name in the rosbag2 metadata): call it with
    the same name under different parents to compare bags.
    """
    recorder = BagRecorder(bag, typestore=typestore, chunk_size=4096, flush_period_s=1e9,
                           manifest={'config_hash': 'abc', 'seed': '7'})
    channels = [recorder.add_topic(topic, 'sensor_msgs/msg/Imu', SENSOR_QOS)
                for topic in ('/imu/subject', '/imu/base')]
    for index in range(count):
        recorder.write(channels[index % 2], imu_bytes(typestore, 10**6 * index, float(index)),
                       receive_ns=0)
    recorder.close()
    return recorder


def test_packed_chunk_indexes_leave_the_bag_byte_for_byte_the_same(
        tmp_path: Path, typestore, monkeypatch: pytest.MonkeyPatch) -> None:
    packed = _record_two_topics(tmp_path / 'packed' / 'run', typestore, 600)
    assert packed.chunk_indexes_packed  # the locked mcap version keeps a list we can replace
    monkeypatch.setattr(recording, 'pack_chunk_indexes', lambda writer: False)
    plain = _record_two_topics(tmp_path / 'plain' / 'run', typestore, 600)
    assert not plain.chunk_indexes_packed
    assert packed.path.read_bytes() == plain.path.read_bytes()
    with open(packed.path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert len(summary.chunk_indexes) > 50  # many chunks, each indexed with both channels
    assert all(len(index.message_index_offsets) == 2 for index in summary.chunk_indexes)
    # The connection filter of rosbags reads the per-chunk channel lists of these indexes.
    with AnyReader([packed.bag_dir], default_typestore=typestore) as reader:
        base = [c for c in reader.connections if c.topic == '/imu/base']
        stamps = [timestamp for _, timestamp, _ in reader.messages(connections=base)]
    assert stamps == [10**6 * index for index in range(1, 600, 2)]


def test_packed_chunk_indexes_cost_their_encoded_size() -> None:
    from mcap.records import ChunkIndex

    indexes = recording.PackedChunkIndexes()
    for chunk in range(1000):
        indexes.append(ChunkIndex(
            message_start_time=chunk, message_end_time=chunk + 1, chunk_start_offset=100 * chunk,
            chunk_length=90, message_index_offsets={channel: 100 * chunk + channel
                                                    for channel in range(12)},
            message_index_length=40, compression='zstd', compressed_size=80,
            uncompressed_size=200))
    # 9 (opcode, length) + 32 + 4 + 12 x 10 + 8 + 4 + 4 ('zstd') + 16 = 197 bytes per chunk.
    assert indexes.nbytes == 1000 * 197 and len(indexes) == 1000
    decoded = list(indexes)
    assert decoded[-1].chunk_start_offset == 99_900
    assert decoded[-1].message_index_offsets == {channel: 99_900 + channel
                                                 for channel in range(12)}
