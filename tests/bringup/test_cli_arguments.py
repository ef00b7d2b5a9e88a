"""Every `wmds` command checks its numbers and output paths before it starts anything.

A bad value is one `ERROR: --option: reason` line on stderr and exit status 2
(`wmds_sim.cli_args.USAGE_EXIT_CODE`), raised while the arguments are parsed: no run directory,
report, bag or engine run exists afterwards. The commands are run through the dispatcher
(`wmds_bringup.cli.main`), as `./wmds` runs them.
"""

from __future__ import annotations

import argparse
import os
import stat
from pathlib import Path

import pytest

from wmds_bringup import cli
from wmds_sim import cli_args

#: Commands whose command line takes a simulated duration in s, with the arguments they need.
DURATION_COMMANDS = {
    'run': ['run'],
    'launch': ['launch', 'sim'],
    'simulate': ['simulate', '--config', 'default'],
    'sweep': ['sweep', '--cache', ''],
    'soak': ['soak'],
    'check-driver': ['check-driver', '--live'],
}


@pytest.fixture
def repository(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An empty repository root (``WMDS_ROOT``) and working directory: default run
    directories would appear in ``bags/`` below it."""
    root = tmp_path / 'repo'
    root.mkdir()
    monkeypatch.setenv('WMDS_ROOT', str(root))
    monkeypatch.chdir(root)
    return root


def wmds_error(argv: list[str], capsys: pytest.CaptureFixture) -> str:
    """The one stderr line of a command stopped by its command line (nothing on stdout)."""
    with pytest.raises(SystemExit) as stopped:
        cli.main(argv)
    assert stopped.value.code == cli_args.USAGE_EXIT_CODE
    captured = capsys.readouterr()
    assert captured.out == ''
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    return lines[0]


def nothing_created(root: Path) -> bool:
    return not any(root.iterdir())


@pytest.mark.parametrize('command', list(DURATION_COMMANDS))
@pytest.mark.parametrize(('value', 'message'), [
    ('-5', 'ERROR: --duration: must be > 0 s, got -5.0 s'),
    ('0', 'ERROR: --duration: must be > 0 s, got 0.0 s'),
    ('nan', "ERROR: --duration: expected a finite number in s, got 'nan'"),
    ('inf', "ERROR: --duration: expected a finite number in s, got 'inf'"),
    ('30s', "ERROR: --duration: expected a number in s, got '30s'"),
])
def test_a_duration_that_is_not_a_positive_finite_time_stops_the_command(
        command: str, value: str, message: str, repository: Path,
        capsys: pytest.CaptureFixture) -> None:
    # 0 s used to mean "the scenario length" silently; -5 and nan started the whole graph.
    assert wmds_error([*DURATION_COMMANDS[command], '--duration', value], capsys) == message
    assert nothing_created(repository)


def test_scenario_duration_is_checked_the_same_way(repository: Path,
                                                   capsys: pytest.CaptureFixture) -> None:
    assert wmds_error(['scenario', 'export', '--out', 'x.csv', '--duration-s', '-1'],
                      capsys) == 'ERROR: --duration-s: must be > 0 s, got -1.0 s'
    assert nothing_created(repository)


@pytest.mark.parametrize('command', ['run', 'launch'])
def test_an_unwritable_run_directory_stops_the_command_before_the_graph(
        command: str, repository: Path, capsys: pytest.CaptureFixture) -> None:
    blocker = repository / 'a_file'
    blocker.write_text('')
    out = blocker / 'run'
    assert wmds_error([*DURATION_COMMANDS[command], '--out', str(out)], capsys) == \
        f'ERROR: --out: {out}: {blocker} is not a directory'
    assert sorted(repository.iterdir()) == [blocker]


@pytest.mark.parametrize('command', ['run', 'launch'])
def test_a_run_directory_in_use_stops_the_command(command: str, repository: Path,
                                                  capsys: pytest.CaptureFixture) -> None:
    used = repository / 'used'
    used.mkdir()
    (used / 'config.yaml').write_text('')
    assert wmds_error([*DURATION_COMMANDS[command], '--out', str(used)], capsys) == \
        f'ERROR: --out: {used}: the run directory exists and is not empty'


@pytest.mark.skipif(os.geteuid() == 0, reason='root writes into read-only directories')
def test_a_directory_without_write_permission_is_named_with_the_reason(
        repository: Path, capsys: pytest.CaptureFixture) -> None:
    locked = repository / 'locked'
    locked.mkdir()
    locked.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        line = wmds_error(['run', '--out', str(locked / 'run')], capsys)
    finally:
        locked.chmod(stat.S_IRWXU)
    assert line == (f'ERROR: --out: {locked / "run"}: cannot create files in {locked} '
                    '(Permission denied)')


#: Commands with an output file, the option and the arguments they need besides it.
OUTPUT_FILE_COMMANDS = [
    (['analyze', 'no_such_bag'], '--json'),
    (['soak'], '--json'),
    (['bench'], '--json'),
    (['sweep', '--cache', ''], '--json'),
    (['sweep', '--cache', ''], '--report'),
    (['sweep'], '--cache'),
    (['scenario', 'export'], '--out'),
    (['design-controller', '--config', 'no_such.yaml'], '--output'),
]


@pytest.mark.parametrize(('argv', 'option'), OUTPUT_FILE_COMMANDS)
def test_an_output_file_below_a_file_stops_the_command(
        argv: list[str], option: str, repository: Path, capsys: pytest.CaptureFixture) -> None:
    blocker = repository / 'a_file'
    blocker.write_text('')
    target = blocker / 'out.json'
    assert wmds_error([*argv, option, str(target)], capsys) == \
        f'ERROR: {option}: {target}: {blocker} is not a directory'
    assert sorted(repository.iterdir()) == [blocker]


@pytest.mark.parametrize(('argv', 'option'), OUTPUT_FILE_COMMANDS)
def test_an_output_file_that_is_a_directory_stops_the_command(
        argv: list[str], option: str, repository: Path, capsys: pytest.CaptureFixture) -> None:
    assert wmds_error([*argv, option, str(repository)], capsys) == \
        f'ERROR: {option}: {repository}: is a directory, expected a file'


@pytest.mark.parametrize('argv', [['analyze', 'no_such_bag', '--json', 'missing/s.json'],
                                  ['scenario', 'export', '--out', 'missing/x.csv'],
                                  ['bench', '--json', 'missing/b.json']])
def test_a_file_in_a_missing_directory_stops_a_command_that_does_not_create_it(
        argv: list[str], repository: Path, capsys: pytest.CaptureFixture) -> None:
    option, value = argv[-2:]
    assert wmds_error(argv, capsys) == \
        f'ERROR: {option}: {value}: no directory {repository / "missing"}'
    assert nothing_created(repository)


@pytest.mark.parametrize(('argv', 'option'), [
    (['analyze', 'no_such_bag'], '--report'),
    (['design-controller', '--config', 'no_such.yaml'], '--report'),
    (['params', 'sim'], '--out'),
    (['bag', 'recover', 'no_such_bag'], '--out'),
])
def test_an_output_directory_that_is_a_file_stops_the_command(
        argv: list[str], option: str, repository: Path, capsys: pytest.CaptureFixture) -> None:
    blocker = repository / 'a_file'
    blocker.write_text('')
    assert wmds_error([*argv, option, str(blocker)], capsys) == \
        f'ERROR: {option}: {blocker}: exists and is not a directory'


@pytest.mark.parametrize(('argv', 'message'), [
    (['simulate', '--config', 'default', '--seed', '-1'], 'ERROR: --seed: must be >= 0, got -1'),
    (['scenario', 'stats', '--seed', '1.5'], "ERROR: --seed: expected an integer, got '1.5'"),
    (['sweep', '--seeds', '0'], 'ERROR: --seeds: must be >= 1, got 0'),
    (['sweep', '--jobs', '0'], 'ERROR: --jobs: must be >= 1, got 0'),
    (['sweep', '--scalings', '0.7,x'], "ERROR: --scalings: expected a number, got 'x'"),
    (['sweep', '--scalings', '1.5'], 'ERROR: --scalings: must be <= 1, got 1.5'),
    (['sweep', '--exceedances', '0,100'], 'ERROR: --exceedances: must be < 100 %, got 100.0 %'),
    (['sweep', '--verify-duration', '-1'], 'ERROR: --verify-duration: must be >= 0 s, got -1.0 s'),
    (['weighting', '--freqs', '1,x'], "ERROR: --freqs: expected a number in Hz, got 'x'"),
    (['weighting', '--freqs=1,-2'], 'ERROR: --freqs: must be >= 0 Hz, got -2.0 Hz'),
    (['identify', 'bag', '--band', '4', '-1'], 'ERROR: --band: must be > 0 Hz, got -1.0 Hz'),
    (['identify', 'bag', '--mass-per-wheel-kg', '0'],
     'ERROR: --mass-per-wheel-kg: must be > 0 kg, got 0.0 kg'),
    (['check-driver', '--live', '--rate-tolerance', '-0.1'],
     'ERROR: --rate-tolerance: must be > 0, got -0.1'),
    (['road', 'stats', '--roughness', '-1'],
     'ERROR: --roughness: must be >= 0 cm^3, got -1.0 cm^3'),
    (['road', 'stats', '--roughness', '1', '--resolution', '0'],
     'ERROR: --resolution: must be > 0 m, got 0.0 m'),
    (['road', 'convert', '--depth-gauge', 'nan'],
     "ERROR: --depth-gauge: expected a finite number in mm, got 'nan'"),
    (['weighting', '--fs', '-1000'], 'ERROR: --fs: must be > 0 Hz, got -1000.0 Hz'),
    (['model', 'modes', '--wheel-load', '-1'], 'ERROR: --wheel-load: must be >= 0 N, got -1.0 N'),
    (['run', '--no-such-option'], 'ERROR: unrecognized arguments: --no-such-option'),
])
def test_other_numbers_are_checked_with_their_unit(argv: list[str], message: str,
                                                   repository: Path,
                                                   capsys: pytest.CaptureFixture) -> None:
    assert wmds_error(argv, capsys) == message
    assert nothing_created(repository)


def test_the_checks_return_the_parsed_values(repository: Path) -> None:
    assert cli_args.number('s', gt=0.0)('2.5') == 2.5
    assert cli_args.numbers('Hz', ge=0.0)('0, 1.5,') == [0.0, 1.5]
    assert cli_args.integer(ge=1)('3') == 3
    assert cli_args.output_file('new.json') == Path('new.json')
    assert cli_args.output_file_with_parents('a/b/c.json') == Path('a/b/c.json')
    assert cli_args.new_run_directory('a/run') == Path('a/run')
    # Checking creates nothing, not even the parents a command would create.
    assert nothing_created(repository)


def test_a_bound_is_inclusive_or_exclusive_as_declared() -> None:
    assert cli_args.number('s', ge=0.0)('0') == 0.0
    with pytest.raises(argparse.ArgumentTypeError, match=r'^must be > 0 s, got 0.0 s$'):
        cli_args.number('s', gt=0.0)('0')
    with pytest.raises(argparse.ArgumentTypeError, match=r'^must be <= 1, got 1.5$'):
        cli_args.number(le=1.0)('1.5')
    with pytest.raises(argparse.ArgumentTypeError, match=r"^expected comma-separated numbers"):
        cli_args.numbers()(',')
