"""The graph benchmark: its arithmetic and /proc parsing, and one tiny run of the real graph."""

from __future__ import annotations

import math

import pytest

from wmds_bringup.bench_graph import (
    BenchError,
    ProcessSample,
    delivery,
    parse_cpu_ticks,
    parse_status_kib,
    speed_figures,
    stepping_cpu_shares,
)

STATUS = """Name:\tpython
VmPeak:\t  812000 kB
VmHWM:\t  150684 kB
VmRSS:\t  149000 kB
"""
# /proc/<pid>/stat of a process whose name holds a space and a parenthesis; utime 1234,
# stime 56 are fields 14 and 15.
STAT = ('4242 (py (node) x) S 1 4242 4242 0 -1 4194304 9999 0 0 0 1234 56 0 0 20 0 7 0 '
        '100 800000000 36000 18446744073709551615 1 1 0 0 0 0 0 16781312 16386 0 0 0 17 1 0 0')


def test_the_peak_resident_set_is_read_from_vmhwm() -> None:
    assert parse_status_kib(STATUS, 'VmHWM') == 150684


def test_a_status_without_vmhwm_is_an_error_naming_the_field() -> None:
    with pytest.raises(BenchError, match='no VmHWM line'):
        parse_status_kib('Name:\tzombie\nState:\tZ (zombie)\n', 'VmHWM')


def test_the_resident_set_now_is_read_beside_the_peak() -> None:
    assert parse_status_kib(STATUS, 'VmRSS') == 149000
    with pytest.raises(BenchError, match='no VmRSS line'):
        parse_status_kib('Name:\tzombie\nState:\tZ (zombie)\n', 'VmRSS')


def test_cpu_ticks_are_user_plus_system_time_even_if_the_name_has_spaces() -> None:
    assert parse_cpu_ticks(STAT) == 1234 + 56


def test_cpu_shares_are_taken_between_the_first_and_last_sample_of_the_stepping_phase() -> None:
    samples = [ProcessSample(0.0, {'plant': 0.0}),      # start-up: outside the phase
               ProcessSample(1.0, {'plant': 2.0}),
               ProcessSample(3.0, {'plant': 3.0}),
               ProcessSample(5.0, {'plant': 3.5}),
               ProcessSample(9.0, {'plant': 9.0})]      # shutdown: outside the phase
    shares = stepping_cpu_shares(samples, start_s=0.5, end_s=6.0)
    assert shares == {'plant': pytest.approx((3.5 - 2.0) / (5.0 - 1.0), rel=1e-12)}


def test_a_node_that_ended_before_the_last_sample_has_no_share() -> None:
    samples = [ProcessSample(1.0, {'plant': 1.0, 'gone': 1.0}),
               ProcessSample(2.0, {'plant': 1.5})]
    assert set(stepping_cpu_shares(samples, start_s=0.0, end_s=3.0)) == {'plant'}


def test_cpu_shares_need_two_samples_inside_the_stepping_phase() -> None:
    with pytest.raises(BenchError, match='fewer than two process samples'):
        stepping_cpu_shares([ProcessSample(1.0, {'plant': 1.0})], start_s=0.0, end_s=2.0)


def test_speed_figures_relate_simulated_time_steps_and_the_ceiling() -> None:
    figures = speed_figures(simulated_s=10.0, stepping_wall_s=20.0, step_rate_hz=1000.0,
                            ceiling_round_trips_per_s=2500.0)
    assert figures['real_time_factor'] == 0.5
    assert figures['steps_per_s'] == 500.0
    assert figures['graph_to_ceiling'] == 0.2


@pytest.mark.parametrize(('wall_s', 'ceiling'), [(0.0, 2500.0), (1.0, 0.0), (-1.0, 2500.0)])
def test_speed_figures_reject_non_positive_times_and_ceilings(wall_s: float,
                                                              ceiling: float) -> None:
    with pytest.raises(BenchError, match='must be positive'):
        speed_figures(10.0, wall_s, 1000.0, ceiling)


def evaluator_inputs(imu_accepted: int) -> dict:
    inputs = {topic: {'accepted': 100, 'rejected': {}, 'dropped': 0, 'held': 0}
              for topic in ('motion/demanded_acceleration', 'motion/tilt',
                            'motion/reference_specific_force')}
    inputs['imu/subject'] = {'accepted': imu_accepted, 'rejected': {'out_of_range': 2},
                             'dropped': 1, 'held': 0}
    return inputs


COUNTS = {'/imu/subject': {'published': 1001, 'recorded': 1001},
          '/motion/demanded_acceleration': {'published': 100, 'recorded': 100},
          '/motion/tilt': {'published': 100, 'recorded': 100},
          '/motion/reference_specific_force': {'published': 100, 'recorded': 100},
          '/hexapod/setpoint': {'published': 1001, 'recorded': 999}}


def test_samples_the_evaluator_rejected_or_dropped_itself_were_received_not_lost() -> None:
    result = delivery(COUNTS, evaluator_inputs(imu_accepted=1001 - 3))
    assert result['evaluator_lost'] == {}
    assert result['recorder_lost'] == {'/hexapod/setpoint': 2}
    assert result['dropped_messages'] == 2
    assert result['published'] == 2302 and result['recorded'] == 2300


def test_samples_that_never_reached_the_evaluator_count_as_lost() -> None:
    result = delivery(COUNTS, evaluator_inputs(imu_accepted=990))
    assert result['evaluator_lost'] == {'/imu/subject': 1001 - 993}
    assert result['dropped_messages'] == 2 + 8


def test_an_evaluator_summary_without_one_of_its_inputs_is_an_error() -> None:
    inputs = evaluator_inputs(imu_accepted=998)
    del inputs['motion/tilt']
    with pytest.raises(BenchError, match="no input 'motion/tilt'"):
        delivery(COUNTS, inputs)


@pytest.mark.ros
@pytest.mark.slow
def test_a_tiny_graph_benchmark_returns_sane_numbers_for_both_process_layouts() -> None:
    pytest.importorskip('rclpy')
    from wmds_bringup.bench_graph import bench_graph
    from wmds_bringup.launcher import load_nodeset

    result = bench_graph(duration_s=1.0, ceiling_s=0.5)
    ceiling = result['ceiling']
    assert ceiling['before']['round_trips'] > 0 and ceiling['after']['round_trips'] > 0
    assert ceiling['round_trips_per_s'] == pytest.approx(
        (ceiling['before']['round_trips_per_s'] + ceiling['after']['round_trips_per_s']) / 2,
        rel=1e-12)
    nodes = {node.name for node in load_nodeset('sim').nodes}
    for layout, units in (('separate', nodes | {'launcher'}),
                          ('single_process', {'composed', 'launcher'})):
        run = result[layout]
        # The stepping phase runs from the /clock at 0 to the one at the end: all of it.
        assert run['simulated_s'] == 1.0, layout
        for key in ('real_time_factor', 'steps_per_s', 'graph_to_ceiling',
                    'recorder_messages_per_s', 'evaluator_samples_per_s'):
            assert run[key] > 0 and math.isfinite(run[key]), (layout, key)
        assert run['steps_per_s'] == pytest.approx(run['real_time_factor'] * 1000.0,
                                                   rel=1e-12), layout
        assert run['graph_to_ceiling'] == pytest.approx(
            run['steps_per_s'] / ceiling['round_trips_per_s'], rel=1e-12), layout
        # CPU per step and CPU share are one measurement in two units.
        assert run['cpu_ms_per_step']['launcher'] == pytest.approx(
            run['cpu_share']['launcher'] / run['steps_per_s'] * 1e3, rel=1e-12), layout
        assert run['dropped_messages'] == 0, (layout, run['recorder_lost'],
                                              run['evaluator_lost'])
        assert run['recorded'] == run['published'] > 0, layout
        # Every step's subject IMU sample, plus the initial state.
        assert 1000 <= run['evaluator_received_imu'] <= 1001, layout
        assert set(run['peak_rss_mb']) == units, layout
        # A Python process with rclpy loaded holds tens of MB; below 10 MB the parse is wrong.
        assert all(mb > 10 for mb in run['peak_rss_mb'].values()), (layout, run['peak_rss_mb'])
        assert set(run['cpu_share']) == units, layout
        assert all(share >= 0 for share in run['cpu_share'].values()), layout
        assert run['lockstep_timeouts'] >= 0
    assert result['dropped_messages'] == 0
