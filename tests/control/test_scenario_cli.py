"""Tests of the ``wmds scenario`` command (wmds_control.cli_scenario)."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from wmds_control.cli_scenario import register
from wmds_control.core.scenario import load_scenario_csv


def _run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog='wmds')
    register(parser.add_subparsers(dest='command', required=True))
    args = parser.parse_args(argv)
    return args.func(args)


def test_stats_reports_the_simulator_motion_for_the_three_scalings(capsys) -> None:
    assert _run(['scenario', 'stats', '--duration-s', '180', '--json']) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['scenario'] == {'kind': 'urban', 'seed': 0}
    assert report['vehicle']['duration_s'] == pytest.approx(180.0)
    simulator = report['simulator']
    assert sorted(simulator) == ['0.5', '0.7', '1']
    # A lower scaling gives lower simulator speeds (§3.3, Fig. 3-5).
    speeds = [simulator[key]['speed_mps']['p99'] for key in ('0.5', '0.7', '1')]
    assert speeds[0] < speeds[1] < speeds[2]
    for stats in simulator.values():
        assert set(stats['speed_mps']) == {'p50', 'p90', 'p95', 'p99', 'max'}
        # Default area: circle of 15 m with 0.5 m margin.
        assert stats['distance_from_centre_m']['max'] <= 14.5 + 1e-3


def test_stats_prints_a_readable_table(capsys) -> None:
    assert _run(['scenario', 'stats', '--duration-s', '60']) == 0
    out = capsys.readouterr().out
    assert 'scenario urban, seed 0, 1.0 min at 100 Hz' in out
    assert 'sim 0.7: speed [m/s]' in out


def test_export_writes_a_csv_that_reads_back(tmp_path, capsys) -> None:
    out = tmp_path / 'course.csv'
    assert _run(['scenario', 'export', '--out', str(out), '--duration-s', '30',
                 '--seed', '3']) == 0
    assert 'wrote 3001 samples' in capsys.readouterr().out
    scenario = load_scenario_csv(out)
    assert scenario.time_s[-1] == pytest.approx(30.0)
    assert np.all(scenario.speed_mps >= 0.0)


def test_a_config_file_sets_the_sections(tmp_path, capsys) -> None:
    config = tmp_path / 'system.yaml'
    config.write_text('scenario:\n  kind: step\n  duration_s: 20.0\n  step_magnitude_mps2: 2.0\n'
                      'motion_cueing:\n  area_radius_m: 5.0\n')
    assert _run(['scenario', 'stats', '--config', str(config), '--json']) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['scenario']['kind'] == 'step'
    assert report['vehicle']['accel_abs_mps2']['max'] == pytest.approx(2.0)
    assert report['simulator']['1']['distance_from_centre_m']['max'] <= 4.5 + 1e-3


@pytest.mark.parametrize(('yaml_text', 'match'), [
    ('scenario:\n  kind: highway\n', 'ERROR: scenario.kind: must be one of'),
    ('motion_cueing:\n  scaling: 2.0\n', 'ERROR: motion_cueing.scaling: must be <= 1.0'),
    ('scenario:\n  kind: csv\n  csv_path: /nonexistent/x.csv\n',
     'ERROR: /nonexistent/x.csv: cannot read scenario CSV'),
])
def test_configuration_errors_are_reported_with_exit_code_1(tmp_path, capsys, yaml_text: str,
                                                            match: str) -> None:
    config = tmp_path / 'bad.yaml'
    config.write_text(yaml_text)
    assert _run(['scenario', 'stats', '--config', str(config)]) == 1
    assert capsys.readouterr().out.startswith(match)


