"""Tests of the offline analysis: bag reading (wmds_eval.bagio), core.analysis, the report
and ``wmds analyze``."""

from __future__ import annotations

import argparse
import math
import dataclasses
import json
import shutil
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip('rosbags')
pytest.importorskip('matplotlib')

from wmds_eval import bagio  # noqa: E402
from wmds_eval.core.analysis import (AnalysisError, AnalysisResult, Series,  # noqa: E402
                                     analyze, lockstep_indices)
from wmds_eval.core.vibration import EvaluationConfig, evaluate_record  # noqa: E402
from wmds_eval.core.weber import (horizontal_cue_deviation, level_to_subject,  # noqa: E402
                                  specific_force_in_subject_frame)
from wmds_eval.core.weighting import analog_response  # noqa: E402
from wmds_sim.core.hexapod import HexapodConfig, hexapod_limits  # noqa: E402
from wmds_sim.core.params import GRAVITY_MPS2  # noqa: E402
from wmds_sim.core.plant import PlantConfig  # noqa: E402

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


LIMITS = hexapod_limits(PlantConfig().hexapod)


def _analyze(series: dict, config: EvaluationConfig | None = None,
             **kwargs: object) -> AnalysisResult:
    """``analyze`` with the default plant's hexapod limits and the solid tyre unless given."""
    kwargs.setdefault('limits', LIMITS)
    kwargs.setdefault('tyre', 'solid')
    return analyze(series, config, **kwargs)


def _criterion(summary: dict, quantity: str) -> dict:
    """The one criterion of ``summary`` that judges ``quantity``."""
    (entry,) = [c for c in summary['criteria'] if c['quantity'] == quantity]
    return entry


def _analyze_cli(argv: list[str]) -> argparse.Namespace:
    from wmds_eval import cli_analyze

    parser = argparse.ArgumentParser()
    cli_analyze.register(parser.add_subparsers())
    return parser.parse_args(['analyze', *argv])


def test_bag_roundtrip_returns_the_written_signals(run_bag: Path, synthetic_run) -> None:
    signals = bagio.read_bag(run_bag)
    imu = signals['subject_imu']
    assert imu.topic == '/wmds/imu/subject'  # namespaced topic matched by its relative name
    assert len(imu) == synthetic_run.t.size
    # CDR float64 round trip is exact.
    np.testing.assert_array_equal(imu.fields['linear_acceleration'], synthetic_run.felt)
    np.testing.assert_array_equal(signals['wheels'].fields['vertical_load_n'],
                                  synthetic_run.wheel_loads)
    steps = np.diff(imu.stamp_ns)
    assert np.all(steps == int(round(1e9 / synthetic_run.rate_hz)))
    assert set(signals.missing) == {'base_imu', 'reference_specific_force', 'vibration',
                                    'weber'}
    # The hexapod orientation quaternion comes back as the written roll/pitch (1e-12 rad).
    np.testing.assert_allclose(signals['hexapod'].fields['orientation_rpy'][:, :2],
                               synthetic_run.hexapod_rpy[:, :2], atol=1e-12)


def test_analysis_numbers_match_the_core_on_the_same_signals(run_bag: Path,
                                                             synthetic_run) -> None:
    signals = bagio.read_bag(run_bag)
    run = synthetic_run
    # The fixture publishes the cueing topics with every IMU sample (2 ms). The plant applies a
    # demand one cueing period after its stamp (the lockstep latency of wheels/command and
    # motion/tilt), so each IMU sample is compared with the previous sample's demand, the first
    # one with the neutral default 0.
    result = _analyze(signals.series, source=str(run_bag),
                     reference_period_ns=round(1e9 / run.rate_hz))
    config = EvaluationConfig(sample_rate_hz=run.rate_hz, angular_input='rate')

    def applied(values):
        return np.concatenate([np.zeros_like(values[:1]), values[:-1]])

    disturbance = run.felt - applied(run.demanded) - np.array([0.0, 0.0, GRAVITY_MPS2])
    direct = evaluate_record(disturbance, run.rates[:, :2] - applied(run.tilt[:, 2:]), config)
    summary = result.summary['vibration']
    # Same signals, same code path: equal to rounding of the summation order.
    assert summary['max_total_vibration_value_mps2'] == pytest.approx(
        direct.statistics.max_total_vibration_value_mps2, rel=1e-9)
    assert summary['exceedance_share'] == direct.statistics.exceedance_share
    assert result.summary['sample_rate_hz'] == pytest.approx(run.rate_hz, rel=1e-12)
    assert result.summary['inputs'].startswith('disturbance')
    # The intended cue (1.5 m/s^2 ramp with tilt coordination) is removed: what is left in x
    # is the injected 0.01 m/s^2 sine at 3 Hz, weighted by W_d. 5 %: the 6-s run includes the
    # start-up of the 0.4 Hz band limit and W_d's 0.7 % digital error.
    expected_x = 0.01 / np.sqrt(2.0) * abs(analog_response('Wd', [3.0])[0])
    assert summary['overall_rms']['x'] == pytest.approx(expected_x, rel=0.05)
    # Online cue: felt = IMU turned by the attitude, intended = demand + tilt share of g; the
    # only difference is the unintended 0.003-rad roll (and the injected x sine), so
    # delta_a <= g sin(0.003) + 0.01 = 0.0394 m/s^2 plus the lateral noise (4 sigma = 0.016).
    online = result.summary['weber_online']
    assert online['intended_cue_from'] == 'demanded acceleration and tilt command'
    assert online['kappa_quantiles']['1'] < (0.0394 + 0.016) / 0.2
    felt = level_to_subject(run.felt, run.attitude[:, 0], run.attitude[:, 1])[:, :2]
    intended = specific_force_in_subject_frame(run.demanded * [1, 1, 0], run.tilt[:, 0],
                                               run.tilt[:, 1])[:, :2]
    kappa = horizontal_cue_deviation(felt, intended).kappa
    # Attitude comes back through a quaternion: 1e-9 covers its rounding.
    assert online['kappa_quantiles']['1'] == pytest.approx(float(np.max(kappa)), rel=1e-9)
    assert result.summary['tyre']['a_ref_mps2'][0] == 1.0
    assert result.summary['hexapod']['heave_stroke']['peak'] == pytest.approx(0.004, rel=1e-3)


def test_analysis_without_cue_topics_evaluates_the_raw_imu(tmp_path: Path, run_factory,
                                                           bag_writer) -> None:
    run = run_factory(duration_s=3.0)
    bag = bag_writer(tmp_path / 'raw', run, skip=('demanded_acceleration', 'tilt',
                                                     'wheels', 'hexapod'))
    result = _analyze(bagio.read_bag(bag).series)
    assert result.summary['weber_online'] is None and result.cue is None
    assert result.summary['tyre'] is None and result.summary['hexapod'] is None
    assert any('no demanded acceleration or tilt' in note for note in result.summary['notes'])
    assert result.summary['inputs'].startswith('raw subject IMU minus gravity')


def test_reference_specific_force_topic_is_the_intended_cue(tmp_path: Path, run_factory,
                                                            bag_writer) -> None:
    run = run_factory(duration_s=2.0)
    without = _analyze(bagio.read_bag(bag_writer(tmp_path / 'a', run)).series)
    bag = bag_writer(tmp_path / 'b', run, with_reference=True)
    result = _analyze(bagio.read_bag(bag).series)
    online = result.summary['weber_online']
    assert online['intended_cue_from'] == 'motion/reference_specific_force'
    # The published reference is the same intended force: same Weber ratios to rounding.
    np.testing.assert_allclose(result.cue.kappa, without.cue.kappa, rtol=1e-9, atol=1e-12)


def test_node_metrics_are_compared_with_the_recomputed_tvv(tmp_path: Path, run_factory,
                                                          bag_writer) -> None:
    run = run_factory(duration_s=3.0)
    first = _analyze(bagio.read_bag(bag_writer(tmp_path / 'a', run)).series)
    published = first.vibration.running.total_vibration_value_mps2
    bag = bag_writer(tmp_path / 'b', run, vibration_values=published)
    summary = _analyze(bagio.read_bag(bag).series).summary['node_metrics']
    assert summary['messages'] == run.t.size // 50
    # The node's values are the recomputed ones at sample stamps: difference is rounding.
    assert summary['max_abs_tvv_difference_mps2'] < 1e-12


@pytest.mark.slow
def test_analyze_cli_writes_a_report_and_prints_the_summary(
        run_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    report = tmp_path / 'report'
    summary_file = tmp_path / 'summary.json'
    args = _analyze_cli([str(run_bag), '--report', str(report), '--json', str(summary_file)])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    # The answer in words first, then every criterion with its source.
    assert out.startswith('Floor: not judged')
    for row in ('superposition max TVV', 'rendering Weber ratio (99 % quantile)',
                'rendering transient pitch_accel_degps2', 'hexapod '):
        assert row in out, row
    assert 'Table 3-1' in out
    for name in ('tvv.png', 'tvv_cdf.png', 'psd.png', 'weber.png', 'hexapod.png'):
        data = (report / name).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 10_000, name
    index = (report / 'index.md').read_text()
    for name in ('tvv.png', 'tvv_cdf.png', 'psd.png', 'weber.png', 'hexapod.png',
                 'summary.json'):
        assert f']({name})' in index
    document = json.loads(summary_file.read_text())
    assert document == json.loads((report / 'summary.json').read_text())
    direct = _analyze(bagio.read_bag(run_bag).series).summary
    assert document['vibration']['max_total_vibration_value_mps2'] == pytest.approx(
        direct['vibration']['max_total_vibration_value_mps2'], rel=1e-12)


PITCH_ACCELERATION_LIMIT = [7.0, 7.0, 7.0, 1.0, 0.5, 3.0]
"""An acceleration_limit of plant.hexapod whose pitch entry (0.5 rad/s^2) marks the tests."""


def _system_yaml(*, tyre: str = 'pneumatic', evaluation: dict | None = None) -> str:
    return yaml.safe_dump({
        'plant': {'vertical': {'tyre': tyre}, 'platform': {'tyre': tyre},
                  'hexapod': {'acceleration_limit': PITCH_ACCELERATION_LIMIT}},
        'evaluation': evaluation or {'threshold_mps2': 0.5, 'tyre': {'a_ref_mps2': [2.0]}}})


@pytest.fixture(scope='module')
def short_bag(tmp_path_factory: pytest.TempPathFactory, run_factory, bag_writer) -> Path:
    """A 1-s bag of the synthetic run (rosbags writer: no run manifest)."""
    return bag_writer(tmp_path_factory.mktemp('short') / 'bag', run_factory(duration_s=1.0))


def test_analyze_cli_takes_evaluation_hexapod_limits_and_tyre_from_the_system_file(
        short_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    system = tmp_path / 'system.yaml'
    system.write_text(_system_yaml())
    summary_file = tmp_path / 's.json'
    args = _analyze_cli([str(short_bag), '--config', str(system), '--json', str(summary_file)])
    assert args.func(args) == 0
    assert 'wheel-load Weber ratio (max, pneumatic)' in capsys.readouterr().out
    document = json.loads(summary_file.read_text())
    assert document['vibration']['threshold_mps2'] == 0.5
    assert document['tyre']['a_ref_mps2'] == [2.0]
    assert document['tyre']['tyre'] == 'pneumatic'
    assert document['configuration'] == {'source': str(system), 'tyre': 'pneumatic'}
    # plant.hexapod's pitch acceleration limit 0.5 rad/s^2, reported in deg/s^2.
    assert document['hexapod']['pitch_acceleration']['limit'] == pytest.approx(
        np.degrees(0.5), rel=1e-12)
    system.write_text('evaluation:\n  threshold: 0.5\n')
    assert args.func(args) == 1
    assert capsys.readouterr().out.splitlines()[-1].startswith(
        f'ERROR: {system}: evaluation.threshold: unknown key')
    system.write_text('plant:\n  vertical: {tyre: wooden}\n')
    assert args.func(args) == 1
    assert capsys.readouterr().out.splitlines()[-1].startswith(
        f"ERROR: {system}: plant.vertical.tyre: must be one of solid, pneumatic; got 'wooden'")


def test_without_a_config_file_the_bag_manifest_configuration_is_used(
        short_bag: Path, tmp_path: Path, manifest_copier) -> None:
    from wmds_eval.cli_analyze import analyse_bag

    manifest = {'run_name': 'r', 'seed': '1', 'config_yaml': _system_yaml()}
    bag = manifest_copier(short_bag, tmp_path / 'bag', manifest)
    assert bagio.read_bag(bag).manifest == manifest   # the recorder's metadata record
    assert bagio.read_bag(short_bag).manifest == {}
    summary = analyse_bag(bag, report_dir=None, config_file=None)['summary']
    assert summary['configuration'] == {
        'source': f'{bag}: run manifest (wmds_run config_yaml)', 'tyre': 'pneumatic'}
    assert summary['tyre']['tyre'] == 'pneumatic'
    assert summary['vibration']['threshold_mps2'] == 0.5
    assert summary['hexapod']['pitch_acceleration']['limit'] == pytest.approx(
        np.degrees(0.5), rel=1e-12)
    assert not any('default' in note for note in summary['notes'])
    # A config file, when given, wins over the manifest.
    system = tmp_path / 'system.yaml'
    system.write_text(_system_yaml(tyre='solid'))
    assert analyse_bag(bag, report_dir=None, config_file=system)['summary']['tyre'][
        'tyre'] == 'solid'


def test_without_config_file_and_manifest_the_shipped_default_is_used_with_a_note(
        short_bag: Path) -> None:
    from wmds_eval.cli_analyze import analyse_bag
    from wmds_sim.core.resources import package_path

    default = package_path('wmds_bringup', 'config', 'systems', 'default.yaml')
    summary = analyse_bag(short_bag, report_dir=None, config_file=None)['summary']
    # default.yaml: suspension, pneumatic tyres; plant.hexapod at its defaults.
    assert summary['configuration'] == {'source': f'shipped default ({default})',
                                        'tyre': 'pneumatic'}
    assert summary['tyre']['tyre'] == 'pneumatic'
    assert summary['hexapod']['pitch_acceleration']['limit'] == pytest.approx(
        np.degrees(LIMITS.acceleration[2]), rel=1e-12)
    assert summary['notes'][0].startswith(
        "no --config and no configuration in the bag's run manifest: analysed with the shipped "
        f'default configuration ({default})')


def test_an_invalid_manifest_configuration_names_the_bag_and_the_way_out(
        short_bag: Path, tmp_path: Path, manifest_copier,
        capsys: pytest.CaptureFixture) -> None:
    bag = manifest_copier(short_bag, tmp_path / 'bag',
                          {'config_yaml': 'plant:\n  vertical: {tyre: wooden}\n'})
    args = _analyze_cli([str(bag)])
    assert args.func(args) == 1
    out = capsys.readouterr().out.strip()
    assert out == (f'ERROR: {bag}: run manifest (wmds_run config_yaml): plant.vertical.tyre: '
                   f"must be one of solid, pneumatic; got 'wooden' (pass --config FILE to "
                   f'analyse with another configuration)')
    broken = manifest_copier(short_bag, tmp_path / 'broken', {'config_yaml': 'plant: [1,\n'})
    args = _analyze_cli([str(broken)])
    assert args.func(args) == 1
    assert capsys.readouterr().out.startswith(
        f'ERROR: {broken}: run manifest (wmds_run config_yaml): invalid YAML: ')


def test_the_hexapod_requirements_are_checked_against_the_given_plant_limits(
        run_bag: Path) -> None:
    series = {key: value for key, value in bagio.read_bag(run_bag).series.items()
              if key != 'wheels'}   # no tyre analysis: not needed here
    # The heave/roll/pitch entries (indices 2..4) of plant.hexapod, in m and rad.
    config = HexapodConfig(stroke_limit=(1.0, 1.0, 0.002, 0.1, 0.2, 1.0),
                           velocity_limit=(1.0, 1.0, 0.5, 0.6, 0.7, 1.0),
                           acceleration_limit=(9.0, 9.0, 3.0, 4.0, 5.0, 9.0))
    limits = hexapod_limits(config)
    assert limits == ((0.002, 0.1, 0.2), (0.5, 0.6, 0.7), (3.0, 4.0, 5.0))
    summary = _analyze(series, limits=limits).summary
    hexapod = summary['hexapod']
    # The synthetic heave is 4 mm amplitude: twice the 2 mm limit (1e-3: sampling of the peak).
    assert hexapod['heave_stroke']['limit'] == 0.002
    assert hexapod['heave_stroke']['share_of_limit'] == pytest.approx(2.0, rel=1e-3)
    assert hexapod['pitch_velocity']['limit'] == pytest.approx(np.degrees(0.7), rel=1e-12)
    assert _criterion(summary, 'hexapod')['passed'] is False
    # The plant reported no limit acting (saturation bits 0 in the bag).
    assert {entry['limit_active_share'] for entry in hexapod.values()} == {0.0}
    assert 'hexapod heave reached the stroke limit (end stop): the acceleration peak there ' \
           'includes the end-stop impact' in summary['notes']
    default = _analyze(series).summary
    assert _criterion(default, 'hexapod')['passed'] is True
    assert not any('end stop' in note for note in default['notes'])


def test_the_saturation_bits_give_the_share_of_time_each_plant_limit_acted(
        run_bag: Path) -> None:
    from wmds_sim.core.hexapod import LIMIT_ACCELERATION, LIMIT_STROKE, LIMIT_VELOCITY

    series = {key: value for key, value in bagio.read_bag(run_bag).series.items()
              if key != 'wheels'}
    hexapod = series['hexapod']
    n = len(hexapod)
    bits = np.zeros((n, 6))
    bits[:30, 4] = LIMIT_STROKE | LIMIT_VELOCITY      # pitch at its end stop for 30 samples
    bits[30:40, 4] = LIMIT_ACCELERATION
    bits[:n // 2, 0] = LIMIT_VELOCITY                  # surge: not a checked DoF
    series['hexapod'] = dataclasses.replace(hexapod, fields={**hexapod.fields,
                                                             'saturation': bits})
    summary = _analyze(series).summary
    shares = {key: entry['limit_active_share'] for key, entry in summary['hexapod'].items()}
    assert shares == {'heave_stroke': 0.0, 'heave_velocity': 0.0, 'heave_acceleration': 0.0,
                      'roll_stroke': 0.0, 'roll_velocity': 0.0, 'roll_acceleration': 0.0,
                      'pitch_stroke': 30 / n, 'pitch_velocity': 30 / n,
                      'pitch_acceleration': 10 / n}
    assert any(note.startswith('hexapod pitch reached the stroke limit (end stop)')
               for note in summary['notes'])


def test_the_tyre_analysis_uses_the_given_tyre(short_bag: Path) -> None:
    from wmds_eval.core.tyre_horizontal import TyreError

    series = bagio.read_bag(short_bag).series
    solid = _analyze(series, tyre='solid')
    pneumatic = _analyze(series, tyre='pneumatic')
    assert (solid.tyre.tyre, pneumatic.tyre.tyre) == ('solid', 'pneumatic')
    assert solid.summary['tyre']['tyre'] == 'solid'
    # Different tyre models give different deviations under the same loads; the solid tyre
    # (mu 0.8) cannot carry 8 m/s^2, the pneumatic one (mu 1.05) can.
    assert solid.summary['tyre']['saturated'][-1] == [True, True, True]
    assert pneumatic.summary['tyre']['saturated'][-1] == [False, False, False]
    assert not np.allclose(solid.tyre.platform_quantiles, pneumatic.tyre.platform_quantiles)
    without_wheels = {key: value for key, value in series.items() if key != 'wheels'}
    with pytest.raises(TyreError, match=r"tyre: expected one of solid, pneumatic, got 'steel'"):
        _analyze(without_wheels, tyre='steel')


def test_a_damaged_metadata_record_is_reported_as_corrupt(short_bag: Path, tmp_path: Path,
                                                          manifest_copier) -> None:
    bag = manifest_copier(short_bag, tmp_path / 'bag', {'config_yaml': _system_yaml()})
    path = _mcap(bag)
    data = bytearray(path.read_bytes())
    for opcode, offset, body, _ in _records(bytes(data), 8, len(data) - 8):
        if opcode == 0x0C and data[body + 4:body + 12] == b'wmds_run':
            struct.pack_into('<I', data, body + 12, 0x7FFFFFFF)   # map length past the record
            break
    else:
        raise AssertionError('no wmds_run metadata record')
    path.write_bytes(bytes(data))
    with pytest.raises(bagio.BagCorruptError, match=rf'corrupt: the metadata record at byte '
                                                    rf'{offset} is damaged'):
        bagio.read_bag(bag)


# -- corrupt bags ---------------------------------------------------------------------------

def _mcap(bag: Path) -> Path:
    return next(bag.glob('*.mcap'))


def _records(data: bytes, start: int, end: int):  # noqa: ANN202 - generator of tuples
    offset = start
    while offset + 9 <= end:
        opcode = data[offset]
        (length,) = struct.unpack_from('<Q', data, offset + 1)
        yield opcode, offset, offset + 9, offset + 9 + length
        offset += 9 + length


def _first_chunk(data: bytes) -> tuple[int, int, int]:
    """Offset of the CRC field and the span of the (uncompressed) records of the first chunk."""
    for opcode, _, body, _ in _records(data, 8, len(data) - 8):
        if opcode == 0x06:
            (name_length,) = struct.unpack_from('<I', data, body + 28)
            assert name_length == 0, 'the rosbags writer stores chunks uncompressed'
            (records_length,) = struct.unpack_from('<Q', data, body + 32)
            start = body + 40
            return body + 24, start, start + records_length
    raise AssertionError('no chunk')


def _corrupt(bag: Path, case: str) -> None:
    path = _mcap(bag)
    data = bytearray(path.read_bytes())
    if case == 'truncated':
        del data[len(data) // 2:]
    elif case == 'wrong_magic':
        data[1:5] = b'ZCAP'
    elif case == 'bad_chunk_crc':
        crc_at, start, end = _first_chunk(bytes(data))
        struct.pack_into('<I', data, crc_at, zlib.crc32(bytes(data[start:end])))
        data[end - 3] ^= 0xFF  # damage the last message, keep the framing intact
    elif case == 'missing_schema':
        crc_at, start, end = _first_chunk(bytes(data))
        spans = [(8, len(data) - 8), (start, end)]
        for span_start, span_end in spans:
            for opcode, _, body, _ in _records(bytes(data), span_start, span_end):
                if opcode == 0x04:
                    struct.pack_into('<H', data, body + 2, 0x7777)  # schema id of a channel
    path.write_bytes(bytes(data))


@pytest.fixture
def small_bag(tmp_path_factory: pytest.TempPathFactory, run_factory, bag_writer) -> Path:
    base = tmp_path_factory.getbasetemp() / 'small_bag_template'
    if not base.exists():
        bag_writer(base, run_factory(duration_s=0.2, rate_hz=500.0),
                      skip=('wheels', 'hexapod'))
    copy = tmp_path_factory.mktemp('corrupt') / 'bag'
    shutil.copytree(base, copy)
    return copy


@pytest.mark.parametrize(('case', 'error', 'match'), [
    ('truncated', bagio.BagTruncatedError, r'truncated: the file ends without the closing '
                                           r'MCAP magic'),
    ('wrong_magic', bagio.BagFormatError, r'not an MCAP file \(wrong magic'),
    ('bad_chunk_crc', bagio.BagCorruptError, r'corrupt: chunk at byte \d+ fails its CRC check'),
    ('missing_schema', bagio.BagSchemaError, r"topic '/wmds/imu/subject' \(channel \d+\) "
                                             r'refers to schema 30583, which the file does not '
                                             r'contain'),
])
def test_each_corrupt_bag_ends_with_an_error_naming_the_problem(
        small_bag: Path, case: str, error: type, match: str,
        capsys: pytest.CaptureFixture) -> None:
    bagio.read_bag(small_bag)  # intact before the damage
    _corrupt(small_bag, case)
    with pytest.raises(error, match=match):
        bagio.read_bag(small_bag)
    args = _analyze_cli([str(small_bag)])
    assert args.func(args) == 1
    assert capsys.readouterr().out.startswith('ERROR: ')


def test_truncated_record_inside_the_file_is_reported(small_bag: Path) -> None:
    path = _mcap(small_bag)
    data = path.read_bytes()
    # Cut the middle out but keep the closing magic: a record then runs past the end.
    path.write_bytes(data[:len(data) // 2] + data[-8:])
    with pytest.raises(bagio.BagTruncatedError, match=r'truncated: record 0x[0-9a-f]{2} at byte'):
        bagio.read_bag(small_bag)


def test_missing_required_topic_is_named(tmp_path: Path, run_factory, bag_writer) -> None:
    bag = bag_writer(tmp_path / 'no_imu', run_factory(duration_s=0.2), skip=('subject_imu',))
    with pytest.raises(bagio.BagTopicError, match=r"required topic 'imu/subject' "
                                                  r'\(sensor_msgs/msg/Imu\) has no messages'):
        bagio.read_bag(bag)


def test_wrong_message_type_is_named(tmp_path: Path, run_factory, bag_writer) -> None:
    bag = bag_writer(tmp_path / 'wrong', run_factory(duration_s=0.2),
                     wrong_type_for='subject_imu')
    with pytest.raises(bagio.BagTypeError, match=r"topic '/wmds/imu/subject' has type "
                                                 r"'geometry_msgs/msg/AccelStamped', expected "
                                                 r"'sensor_msgs/msg/Imu'"):
        bagio.read_bag(bag)


def test_missing_bag_path_is_named(tmp_path: Path) -> None:
    with pytest.raises(bagio.BagNotFoundError, match=r'no_such_bag: no such bag'):
        bagio.read_bag(tmp_path / 'no_such_bag')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(bagio.BagNotFoundError, match=r'no .mcap file in the bag directory'):
        bagio.read_bag(tmp_path / 'empty')


def test_topic_names_are_a_module_level_contract() -> None:
    assert bagio.TOPICS['subject_imu'] == ('imu/subject', 'sensor_msgs/msg/Imu')
    assert bagio.TOPICS['vibration'] == ('evaluation/vibration',
                                         'wmds_msgs/msg/VibrationMetrics')
    assert bagio.find_msg_dir().joinpath('VibrationMetrics.msg').is_file()


def test_analysis_rejects_unusable_signals() -> None:
    imu = Series('imu/subject', 'sensor_msgs/msg/Imu', np.array([0, 1_000_000, 1_000_000]),
                 {'linear_acceleration': np.zeros((3, 3)), 'angular_velocity': np.zeros((3, 3))})
    with pytest.raises(AnalysisError, match=r'subject_imu: stamps are not strictly increasing '
                                            r'\(sample 2\)'):
        _analyze({'subject_imu': imu})
    with pytest.raises(AnalysisError, match=r'subject_imu: the subject IMU signal is required'):
        _analyze({})


def test_bag_without_footer_is_truncated(small_bag: Path) -> None:
    path = _mcap(small_bag)
    data = path.read_bytes()
    footer = next(offset for opcode, offset, _, _ in _records(data, 8, len(data) - 8)
                  if opcode == 0x02)
    path.write_bytes(data[:footer] + data[-8:])
    with pytest.raises(bagio.BagTruncatedError, match=r'truncated: no footer record before the '
                                                      r'end of the file'):
        bagio.read_bag(small_bag)


def test_unreadable_bag_metadata_is_reported_as_corrupt(small_bag: Path) -> None:
    (small_bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [unclosed\n')
    with pytest.raises(bagio.BagCorruptError, match=r'cannot read the bag: '):
        bagio.read_bag(small_bag)


def test_ambiguous_topic_is_named(tmp_path: Path) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer

    typestore = bagio.make_typestore()
    tilt_type = 'wmds_msgs/msg/TiltCommand'
    T = typestore.types
    message = T[tilt_type](header=T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=1, nanosec=0), frame_id='base_link'),
        roll_rad=0.0, pitch_rad=0.0, roll_rate_radps=0.0, pitch_rate_radps=0.0)
    with Writer(tmp_path / 'two', version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for namespace in ('/left', '/right'):
            connection = writer.add_connection(f'{namespace}/motion/tilt', tilt_type,
                                               typestore=typestore)
            writer.write(connection, 1_000_000_000,
                         typestore.serialize_cdr(message, tilt_type))
    with pytest.raises(bagio.BagTopicError, match=r"topic 'motion/tilt' is ambiguous: "
                                                  r'/left/motion/tilt, /right/motion/tilt'):
        bagio.read_bag(tmp_path / 'two', required=('tilt',))


def test_report_directory_that_is_a_file_is_an_error(run_bag: Path, tmp_path: Path) -> None:
    from wmds_eval.report import ReportError, write_report

    blocker = tmp_path / 'report'
    blocker.write_text('not a directory')
    result = _analyze(bagio.read_bag(run_bag).series)
    with pytest.raises(ReportError, match=r'report: cannot create the report directory'):
        write_report(result, blocker)


def test_single_sample_signal_has_no_rate() -> None:
    imu = Series('imu/subject', 'sensor_msgs/msg/Imu', np.array([0]),
                 {'linear_acceleration': np.zeros((1, 3)), 'angular_velocity': np.zeros((1, 3))})
    with pytest.raises(AnalysisError, match=r'subject_imu: needs at least 2 samples to know its '
                                            r'rate, got 1'):
        _analyze({'subject_imu': imu})


# -- the lockstep selection of the cueing inputs (what the evaluator node's Inboxes do) -------


def test_each_step_uses_the_sample_of_its_own_10_ms_slot() -> None:
    steps = np.arange(0, 30_000_000, 1_000_000)
    samples = np.array([0, 10_000_000, 20_000_000])
    expected = np.repeat([0, 1, 2], 10)
    assert np.array_equal(lockstep_indices(steps, samples, period_ns=10_000_000), expected)


def test_a_missing_slot_holds_the_sample_used_last_and_before_any_the_default() -> None:
    steps = np.array([0, 5, 10, 15, 20, 25, 30]) * 1_000_000
    samples = np.array([10, 30]) * 1_000_000  # slots 0 and 20 never came
    assert lockstep_indices(steps, samples, period_ns=10_000_000).tolist() == [
        -1, -1, 0, 0, 0, 0, 1]


def test_off_grid_and_repeated_samples_are_never_used() -> None:
    steps = np.array([0, 10, 20]) * 1_000_000
    # 5 ms is off the grid; of the two 10 ms samples the first counts (the node drops the
    # second), and the 20 ms slot is missing, so its step holds the first 10 ms sample.
    samples = np.array([0, 5, 10, 10]) * 1_000_000
    assert lockstep_indices(steps, samples, period_ns=10_000_000).tolist() == [0, 2, 2]


def test_a_latency_shifts_the_slot_and_yields_the_default_before_it() -> None:
    steps = np.array([0, 9, 10, 19, 20]) * 1_000_000
    samples = np.array([0, 10]) * 1_000_000
    assert lockstep_indices(steps, samples, period_ns=10_000_000,
                            latency_ns=10_000_000).tolist() == [-1, -1, 0, 0, 1]
    with pytest.raises(AnalysisError, match=r'period_ns must be > 0 and latency_ns >= 0, '
                                            r'got 0, 0'):
        lockstep_indices(steps, samples, period_ns=0)


def test_the_selection_is_the_lockstep_inbox_rule() -> None:
    from wmds_sim.core.lockstep import MISSING, Inbox

    rng = np.random.default_rng(3)
    steps = np.arange(0, 500_000_000, 1_000_000)
    slots = np.arange(0, 500_000_000, 10_000_000)
    samples = slots[rng.random(slots.size) > 0.2]  # a fifth of the slots lost
    inbox = Inbox('x', period_ns=10_000_000, latency_ns=0, default=-1)
    for index, stamp in enumerate(samples):
        inbox.push(int(stamp), index)
    chosen = []
    for step in steps:
        value = inbox.take(int(step))
        chosen.append(inbox.hold_last() if value is MISSING else value)
    assert lockstep_indices(steps, samples, period_ns=10_000_000).tolist() == chosen


def test_a_bag_directory_without_metadata_is_read_from_its_mcap_file(run_bag: Path,
                                                                     tmp_path: Path) -> None:
    from wmds_eval.cli_analyze import analyse_bag

    copy = tmp_path / 'run'
    shutil.copytree(run_bag, copy)
    (copy / 'metadata.yaml').unlink()
    signals = bagio.read_bag(copy)
    assert len(signals['subject_imu']) == len(bagio.read_bag(run_bag)['subject_imu'])
    assert signals.notes == (f'{copy}: no metadata.yaml in the bag directory; read its MCAP '
                             f'files directly (run `wmds bag recover` to rebuild it)',)
    outcome = analyse_bag(copy, report_dir=None, config_file=None)
    assert outcome['report'] is None
    assert outcome['table'][0].split() == ['metric', 'value', 'criterion', 'verdict']
    assert f'note: {signals.notes[0]}' in outcome['table']
    assert outcome['summary']['notes'][0] == signals.notes[0]


def test_the_rotational_acceleration_keeps_the_cue_band_and_cuts_the_gyro_noise() -> None:
    from wmds_eval.core.analysis import rotational_acceleration, sensor_noise_floor
    from wmds_eval.core.weber import transient_exceedances
    from wmds_sim.core.imu import ImuConfig

    rate_hz, cutoff_hz = 1000.0, 5.0
    t = np.arange(0.0, 20.0, 1.0 / rate_hz)
    amplitude = np.radians(2.0)
    # A 1 Hz rate of 2 °/s: the acceleration is 2π·2 °/s² times the low-pass gain at 1 Hz,
    # 1/√(1 + (1/5)⁴) = 0.9992 (analog Butterworth; 1e-3 covers the digital warping).
    cue = rotational_acceleration(np.column_stack([amplitude * np.sin(2 * np.pi * t)] * 2),
                                  rate_hz, cutoff_hz)
    settled = cue[round(5 * rate_hz):, 0]
    assert np.max(np.abs(settled)) == pytest.approx(
        2 * np.pi * amplitude / math.sqrt(1 + (1 / 5) ** 4), rel=1e-3)
    # White gyro noise of the shipped density, one sample's σ = density·√fs as the IMU model
    # draws it: the measured 99 % quantiles equal the analytic floor (200 000 samples: the
    # quantile's sampling error is ~1 %; 3 % allowed).
    imu = ImuConfig(accel_bias_sigma=0.0, gyro_bias_sigma=0.0)
    rng = np.random.default_rng(7)
    noise = rng.standard_normal((200_000, 2)) * imu.gyro_noise_density * math.sqrt(rate_hz)
    measured = transient_exceedances(
        {'roll_rate_radps': noise[:, 0],
         'roll_accel_radps2': rotational_acceleration(noise, rate_hz, cutoff_hz)[:, 0]},
        sample_rate_hz=rate_hz).quantile
    floor = sensor_noise_floor(imu, rate_hz, cutoff_hz)
    assert measured['roll_rate_degps'] == pytest.approx(floor['roll_rate_degps'], rel=0.03)
    assert measured['roll_accel_degps2'] == pytest.approx(floor['roll_accel_degps2'], rel=0.03)
    # A plain central difference of the same noise is ≈ 26 °/s² r.m.s. (four times the 6 °/s²
    # threshold); behind the 5 Hz low-pass its 99 % quantile is 5 % of the threshold.
    assert floor['roll_accel_degps2'] < 0.06 * 6.0
    raw = np.degrees(np.std(np.gradient(noise[:, 0]) * rate_hz))
    assert raw > 3 * 6.0
