"""`wmds run`'s exit status and the parts of its summary that say whether and how far it ran.

0: ran and analysed, whatever the verdicts; 1: an error; 3: a failed criterion with
--fail-on-criteria; 128 + signal (130 for Ctrl-C): interrupted. The real interrupted run is
tests/bringup/test_run_interrupted.py.
"""

from __future__ import annotations

import signal
from pathlib import Path
from typing import Any

import pytest

from wmds_bringup import cli
from wmds_bringup.cli_run import (
    EXIT_STATUS_HELP,
    interruption_line,
    interruption_text,
    recorded_until_s,
    run_exit_code,
)
from wmds_bringup.recording import (
    INTERRUPTED_KEY,
    INTERRUPTED_MARKER,
    BagRecorder,
    interrupted_by,
    read_manifest,
)
from wmds_eval.verdicts import CRITERIA_FAILED_EXIT_CODE, criteria_failed, exit_code_for_criteria


def criterion(name: str, passed: bool) -> dict[str, Any]:
    """One verdict in the shape the analysis summary lists them under 'criteria'."""
    return {'name': name, 'quantity': 'road-induced max TVV', 'value': 0.02,
            'criterion': 'TVV above 0.015 m/s^2 at most 0 % of the time',
            'source': 'dissertation Table 9-1', 'passed': passed}


MIXED = {'criteria': [criterion('floor 0 %', False), criterion('floor 50 %', True),
                      criterion('rendering pitch acceleration', False)]}
PASSED = {'criteria': [criterion('floor 0 %', True)]}


def run_summary(analysis_summary: dict[str, Any] | None, *, launcher_exit_code: int = 0,
                lost: dict | None = None, analysis_error: bool = False) -> dict[str, Any]:
    analysis = None if analysis_summary is None else (
        {'error': 'bag: no topic imu/subject', 'table': [], 'report': None} if analysis_error
        else {'summary': analysis_summary, 'table': [], 'report': 'index.md'})
    summary = {'interrupted': None, 'launcher_exit_code': launcher_exit_code,
               'messages_not_recorded': lost or {}, 'planned_s': 30.0, 'simulated_s': 30.0}
    if analysis is not None:
        summary['analysis'] = analysis
    return summary


def test_the_failed_criteria_are_named_in_their_order() -> None:
    assert criteria_failed(MIXED) == ['floor 0 %', 'rendering pitch acceleration']
    assert criteria_failed(PASSED) == []
    # A summary without verdicts (a bag without the needed topics) fails none.
    assert criteria_failed({}) == []


def test_failed_criteria_fail_the_command_only_when_asked() -> None:
    assert exit_code_for_criteria(MIXED, fail_on_criteria=False) == 0
    assert exit_code_for_criteria(MIXED, fail_on_criteria=True) == CRITERIA_FAILED_EXIT_CODE == 3
    assert exit_code_for_criteria(PASSED, fail_on_criteria=True) == 0


@pytest.mark.parametrize(('summary', 'fail_on_criteria', 'expected'), [
    (run_summary(MIXED), False, 0),
    (run_summary(MIXED), True, 3),
    (run_summary(PASSED), True, 0),
    # A node failed: no analysis, and the run did not work (wmds launch would say 10 + index).
    (run_summary(None, launcher_exit_code=12), False, 1),
    (run_summary(PASSED, lost={'/imu/subject': {'published': 10, 'recorded': 9}}), True, 1),
    (run_summary(PASSED, analysis_error=True), False, 1),
])
def test_the_exit_status_says_whether_the_run_worked(summary: dict, fail_on_criteria: bool,
                                                     expected: int) -> None:
    assert run_exit_code(summary, interrupted_by=None,
                         fail_on_criteria=fail_on_criteria) == expected


@pytest.mark.parametrize(('name', 'expected'), [('SIGINT', 130), ('SIGTERM', 143)])
def test_an_interrupted_run_exits_128_plus_the_signal_whatever_its_verdicts(
        name: str, expected: int) -> None:
    assert expected == 128 + signal.Signals[name].value
    for summary in (run_summary(MIXED), run_summary(None, launcher_exit_code=12)):
        assert run_exit_code(summary, interrupted_by=name, fail_on_criteria=True) == expected


def test_an_interrupted_run_says_so_first_with_what_was_simulated() -> None:
    assert interruption_text('SIGINT') == 'interrupted by the user (SIGINT)'
    assert interruption_text('SIGTERM') == 'stopped by SIGTERM'
    summary = {**run_summary(PASSED), 'interrupted': interruption_text('SIGINT'),
               'simulated_s': 15.234}
    assert interruption_line(summary) == (
        'INTERRUPTED: interrupted by the user (SIGINT) after 15.2 s of the 30 s planned; '
        'everything below covers the recorded 15.2 s')
    assert interruption_line(run_summary(PASSED)) is None


def test_the_exit_statuses_are_in_the_help_of_wmds_run(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit):
        cli.main(['run', '--help'])
    shown = capsys.readouterr().out
    assert EXIT_STATUS_HELP in shown
    for code in ('0 ', '1 ', '2 ', '3 ', '130'):
        assert f'\n  {code}' in EXIT_STATUS_HELP
    assert '--fail-on-criteria' in shown


def test_the_recorded_time_is_the_last_stamp_of_the_bag(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    assert recorded_until_s(bag) is None     # no closed bag: the caller falls back to /clock
    recorder = BagRecorder(bag)
    channel = recorder.add_topic('/clock', 'rosgraph_msgs/msg/Clock', {
        'reliability': 'best_effort', 'durability': 'volatile', 'history': 'keep_last',
        'depth': 1}, definition=b'builtin_interfaces/Time clock', rihs01='RIHS01_' + '0' * 64)
    for stamp_ns in (0, 10_000_000, 831_000_000):
        recorder.write(channel, b'', receive_ns=stamp_ns, log_ns=stamp_ns)
    recorder.close()
    assert recorded_until_s(bag) == pytest.approx(0.831, abs=1e-12)


def test_an_interruption_reaches_the_run_manifest_as_its_last_record(tmp_path: Path) -> None:
    run_dir = tmp_path / 'run'
    run_dir.mkdir()
    assert interrupted_by(run_dir) is None
    (run_dir / INTERRUPTED_MARKER).write_text('SIGINT')
    assert interrupted_by(run_dir) == 'SIGINT'
    recorder = BagRecorder(run_dir / 'bag', manifest={'run_name': 'default', 'seed': '1'})
    recorder.close(manifest_update={INTERRUPTED_KEY: interrupted_by(run_dir)})
    assert read_manifest(run_dir / 'bag') == {'run_name': 'default', 'seed': '1',
                                              'interrupted_by': 'SIGINT'}
    completed = BagRecorder(tmp_path / 'completed', manifest={'run_name': 'default'})
    completed.close()
    assert read_manifest(tmp_path / 'completed') == {'run_name': 'default'}


class _OfflineResult:
    """What ``run_offline`` returns, reduced to the summary ``wmds simulate`` prints."""

    def __init__(self, summary: dict[str, Any]) -> None:
        self._summary = summary

    def summary(self) -> dict[str, Any]:
        return self._summary


@pytest.mark.parametrize(('verdicts', 'argv', 'expected'), [
    (MIXED, [], 0),
    (MIXED, ['--fail-on-criteria'], 3),
    (PASSED, ['--fail-on-criteria'], 0),
])
def test_simulate_and_analyze_fail_on_criteria_only_when_asked(
        verdicts: dict, argv: list[str], expected: int, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture) -> None:
    # The engine and the bag analysis are replaced by their summaries: what is tested is how the
    # commands turn verdicts into an exit status (the numbers are tests/bringup/test_engine.py's
    # and tests/eval/test_analysis.py's).
    from wmds_bringup import engine
    from wmds_eval import cli_analyze

    monkeypatch.setattr(engine, 'run_offline',
                        lambda config, **_: _OfflineResult(verdicts))
    assert cli.main(['simulate', '--config', 'default', '--json', *argv]) == expected
    monkeypatch.setattr(cli_analyze, 'analyse_bag', lambda bag, **_: {
        'summary': verdicts, 'answer': ['an answer'], 'table': ['a table'], 'report': None})
    assert cli.main(['analyze', 'some_bag', *argv]) == expected
    capsys.readouterr()
