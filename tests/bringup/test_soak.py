"""The soak run (wmds_bringup/soak.py, ``wmds soak``)."""

from __future__ import annotations

import pytest

from wmds_bringup.bench_graph import BenchError, lockstep_timeout_events, lockstep_timeouts
from wmds_bringup.soak import GROWTH_LIMIT, memory_growth, soak


def test_memory_growth_compares_the_settled_with_the_final_resident_set():
    samples = [(0.0, {'plant': 50_000}), (1.0, {'plant': 100_000, 'recorder': 80_000}),
               (2.0, {'plant': 101_000, 'recorder': 84_000}),
               (9.0, {'plant': 105_000, 'recorder': 96_000}),
               (11.0, {'plant': 500_000})]                 # after the end: ignored
    growth = memory_growth(samples, start_s=0.0, end_s=10.0, settle_share=0.1)
    # settled = first sample at or after t = 1 s (start-up allocation before it is no growth)
    assert growth['plant'] == {'settled_mb': 100_000 / 1024, 'final_mb': 105_000 / 1024,
                               'growth': pytest.approx(0.05)}
    assert growth['recorder']['growth'] == pytest.approx(0.2)
    assert growth['recorder']['growth'] > GROWTH_LIMIT > growth['plant']['growth']


def test_memory_growth_needs_samples_inside_the_stepping_phase_and_a_valid_share():
    with pytest.raises(BenchError, match='no memory samples in the stepping phase'):
        memory_growth([(0.0, {'plant': 1})], start_s=5.0, end_s=6.0, settle_share=0.1)
    with pytest.raises(BenchError, match=r'settle_share: expected a share in \[0, 1\)'):
        memory_growth([], start_s=0.0, end_s=1.0, settle_share=1.0)


def test_lockstep_timeouts_are_read_with_their_simulated_time_and_held_inputs(tmp_path):
    (tmp_path / 'plant.log').write_text(
        '[WARN] [1.0] [plant]: lockstep timeout at 1220.457 s: holding the last hexapod/setpoint\n'
        '[WARN] [9.0] [plant]: lockstep timeout at 12.000 s: holding the last '
        'hexapod/setpoint, wheels/command\n'
        '[INFO] [9.5] [plant]: run complete at 1500.000 s simulated time (1500000 steps, 2 lockstep timeouts)\n')
    (tmp_path / 'recorder.log').write_text('')
    assert lockstep_timeout_events(tmp_path) == [
        {'at_s': 12.0, 'holding': ['hexapod/setpoint', 'wheels/command']},
        {'at_s': 1220.457, 'holding': ['hexapod/setpoint']}]
    assert lockstep_timeouts(tmp_path) == 2


@pytest.mark.ros
@pytest.mark.slow
def test_a_short_soak_reports_memory_timeouts_and_losses_of_every_node():
    report = soak(3.0, settle_share=0.0)
    assert report["simulated_s"] > 2.5
    assert {'plant', 'hexapod_controller', 'recorder', 'evaluator'} <= set(report['memory'])
    assert all(entry['final_mb'] > 10.0 for entry in report['memory'].values())
    assert report['lockstep_timeouts'] == 0 and report['dropped_messages'] == 0
    assert report['lockstep_timeout_events'] == []
    assert report['recorder_lost'] == {} and report['evaluator_lost'] == {}
    assert set(report['criteria']) == {'memory_growth_below_10_percent', 'no_lockstep_timeout',
                                       'no_message_lost'}
