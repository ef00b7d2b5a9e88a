"""``wmds model modes``: argument handling, text and JSON output, error reporting."""

from __future__ import annotations

import argparse
import json

import pytest
import yaml

from wmds_sim.cli_model import register


def run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog='wmds')
    register(parser.add_subparsers(dest='command'))
    args = parser.parse_args(argv)
    return args.func(args)


def test_modes_of_the_pneumatic_suspension_are_printed_as_json(capsys):
    assert run(['model', 'modes', '--parameters', 'morpheus', '--model', 'suspension',
                '--tyre', 'pneumatic', '--json']) == 0
    report = json.loads(capsys.readouterr().out)
    names = [mode['name'] for mode in report['modes']]
    assert report['config']['model'] == 'suspension'
    assert {'body heave', 'body roll', 'body pitch', 'wheel hop heave', 'belt heave'} <= set(names)
    heave = next(m for m in report['modes'] if m['name'] == 'body heave')
    # f0 = 1 Hz, D = 0.1 design; the pneumatic tyre in series lowers f by ≈ 3 %
    assert heave['frequency_hz'] == pytest.approx(1.0, rel=0.05)
    assert heave['damping_ratio'] == pytest.approx(0.1, rel=0.15)
    frequencies = [m['frequency_hz'] for m in report['modes']]
    assert frequencies == sorted(frequencies)


def test_a_config_file_with_an_inline_vehicle_and_a_plant_section_is_read(tmp_path, capsys):
    shipped = yaml.safe_load(open(_shipped(), encoding='utf-8'))['vehicle']
    path = tmp_path / 'system.yaml'
    path.write_text(yaml.safe_dump({'vehicle': shipped,
                                    'plant': {'vertical': {'model': 'tyre_sprung'}}}),
                    encoding='utf-8')
    assert run(['model', 'modes', '--config', str(path), '--wheel-load', '4000']) == 0
    text = capsys.readouterr().out
    assert 'body heave' in text
    assert '7.800' in text            # MRB/DB pole at 4000 N (§7.3.2)


def test_a_config_file_naming_the_parameter_set_is_read(tmp_path, capsys):
    path = tmp_path / 'system.yaml'
    path.write_text('vehicle: morpheus\nplant:\n  vertical:\n    tyre: pneumatic\n',
                    encoding='utf-8')
    assert run(['model', 'modes', '--config', str(path), '--json']) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['config']['tyre'] == 'pneumatic'
    assert any(mode['name'].startswith('belt') for mode in report['modes'])


def test_an_invalid_model_field_is_reported_as_an_error(tmp_path, capsys):
    path = tmp_path / 'system.yaml'
    path.write_text('vehicle: morpheus\nplant:\n  vertical:\n    substeps: 0\n', encoding='utf-8')
    assert run(['model', 'modes', '--config', str(path)]) == 1
    assert capsys.readouterr().out.startswith('ERROR: plant.vertical.substeps: must be >= 1')


def test_an_unknown_parameter_set_is_reported_as_an_error(capsys):
    assert run(['model', 'modes', '--parameters', 'nosuchcar']) == 1
    assert "ERROR: parameter set 'nosuchcar' not found" in capsys.readouterr().out


def test_a_negative_wheel_load_is_reported_as_an_error(capsys):
    # Checked while the arguments are parsed (wmds_sim.cli_args); the dispatcher prints it as
    # "ERROR: --wheel-load: ..." (tests/bringup/test_cli_arguments.py).
    with pytest.raises(SystemExit) as stopped:
        run(['model', 'modes', '--wheel-load', '-1'])
    assert stopped.value.code == 2
    assert 'argument --wheel-load: must be >= 0 N, got -1.0 N' in capsys.readouterr().err


def _shipped():
    from wmds_sim.core.params import resolve_parameter_file
    return resolve_parameter_file('morpheus')
