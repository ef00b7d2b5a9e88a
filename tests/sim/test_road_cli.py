"""Tests of wmds_sim/cli_road.py: `wmds road stats` and `wmds road convert`."""

from __future__ import annotations

import argparse
import json

import pytest

from wmds_sim import cli_road


def run(argv: list[str], capsys) -> tuple[int, str]:
    parser = argparse.ArgumentParser(prog='wmds')
    cli_road.register(parser.add_subparsers())
    args = parser.parse_args(argv)
    code = args.func(args)
    return code, capsys.readouterr().out


def test_convert_roughness_prints_the_eq_3_4_depth_gauge_as_json(capsys) -> None:
    code, out = run(['road', 'convert', '--roughness', '1', '--json'], capsys)
    document = json.loads(out)
    assert code == 0
    assert document['depth_gauge_mm'] == pytest.approx(2.17)  # k_rho_Phi sqrt(1 cm^3)
    assert document['roughness_mm3'] == pytest.approx(1000.0)
    assert document['iso8608_one_sided_psd_cm3'] == pytest.approx(0.5)  # digest §2.3 factor 2


def test_convert_depth_gauge_back_to_roughness(capsys) -> None:
    code, out = run(['road', 'convert', '--depth-gauge', '0.833', '--json'], capsys)
    # Table 9-1: 0.833 mm <-> 147.4 mm^3 (the table rounds the gauge to 3 digits: 0.3 %).
    assert code == 0
    assert json.loads(out)['roughness_mm3'] == pytest.approx(147.4, rel=3e-3)


def test_convert_text_output_names_constant_and_convention(capsys) -> None:
    code, out = run(['road', 'convert', '--roughness', '0.15'], capsys)
    assert code == 0
    assert 'depth gauge 0.8404 mm' in out and 'k_rho_Phi = 2.17' in out
    assert 'dissertation convention' in out


def test_convert_rejects_a_negative_depth_gauge(capsys) -> None:
    # Checked while the arguments are parsed (wmds_sim.cli_args), as --roughness below.
    with pytest.raises(SystemExit) as stopped:
        run(['road', 'convert', '--depth-gauge', '-2'], capsys)
    assert stopped.value.code == 2
    assert 'argument --depth-gauge: must be >= 0 mm, got -2.0 mm' in capsys.readouterr().err


def test_stats_json_reports_the_calibration_quantities(capsys) -> None:
    code, out = run(['road', 'stats', '--roughness', '4', '--seed', '3', '--resolution', '0.04',
                     '--json'], capsys)
    document = json.loads(out)
    assert code == 0
    assert document['roughness_cm3'] == 4.0 and document['seed'] == 3
    assert document['expected_psd_at_1_m3'] == pytest.approx(2e-6, rel=1e-3)  # Phi0 / 2
    # One seed on a 4 cm grid: band ratio and w scatter ~5 % / 0.05; k_rho_Phi ~3 % low on
    # 4 cm (docs/road.md), so 15 % bounds.
    assert document['band_ratio_x'] == pytest.approx(1.0, abs=0.15)
    assert document['waviness_y'] == pytest.approx(2.0, abs=0.15)
    assert document['k_rho_phi'] == pytest.approx(2.17, rel=0.15)
    assert set(document['coherence']) == {'0.5', '1', '2'}
    assert set(document['coherence']['1']['2']) == {'measured', 'model'}


def test_stats_text_output_lists_psd_waviness_gauge_and_coherence(capsys) -> None:
    code, out = run(['road', 'stats', '--class', 'B', '--resolution', '0.04'], capsys)
    assert code == 0
    assert 'Phi0 = 4 cm^3' in out and 'ISO one-sided PSD = Phi0/2' in out
    for part in ('PSD at 1 rad/m', 'waviness w', 'depth gauge over 4 m', 'k_rho_Phi',
                 'd = 0.5 m', 'd = 2 m'):
        assert part in out


def test_stats_rejects_a_negative_roughness(capsys) -> None:
    # A command-line value is checked while the arguments are parsed (wmds_sim.cli_args): the
    # dispatcher prints it as "ERROR: --roughness: ..." (tests/bringup/test_cli_arguments.py).
    with pytest.raises(SystemExit) as stopped:
        run(['road', 'stats', '--roughness', '-1'], capsys)
    assert stopped.value.code == 2
    assert 'argument --roughness: must be >= 0 cm^3, got -1.0 cm^3' in capsys.readouterr().err


def test_stats_rejects_a_zero_roughness(capsys) -> None:
    code, out = run(['road', 'stats', '--roughness', '0', '--resolution', '0.04'], capsys)
    assert code == 1
    assert out.startswith('ERROR: measure_surface needs a roughness > 0 cm^3, got 0.0')


def test_road_without_a_subcommand_prints_usage_and_fails(capsys) -> None:
    code, out = run(['road'], capsys)
    assert code == 1
    assert 'stats' in out and 'convert' in out
