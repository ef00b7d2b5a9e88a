"""``wmds analyze BAG``: recompute every metric of a recorded run and write a report.

:func:`analyse_bag` is the one code path: the command calls it, and so does ``wmds run`` after a
run (with the run's resolved system configuration).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

__all__ = ['RunConfiguration', 'analyse_bag', 'analysis_errors', 'format_table', 'register',
           'run_configuration', 'sections_of']

_HEADER = ('metric', 'value', 'criterion', 'verdict')


def analysis_errors() -> tuple[type[BaseException], ...]:
    """The exceptions :func:`analyse_bag` raises for a bad bag, configuration or report path.

    Each message names the file, topic or key; print it as ``ERROR: <message>``.
    """
    from wmds_sim.core.schema import ConfigError

    from .bagio import BagError
    from .core.analysis import AnalysisError
    from .core.tyre_horizontal import TyreError
    from .core.vibration import VibrationError
    from .core.weber import WeberError
    from .report import ReportError

    return (BagError, AnalysisError, ConfigError, ReportError, TyreError, VibrationError,
            WeberError)


class RunConfiguration(NamedTuple):
    """The sections of a run's system configuration the analysis needs, and where they came from.

    ``plant`` is ``wmds_sim.core.plant.PlantConfig`` (its hexapod limits and tyre are the
    analysis's), ``evaluation`` is ``wmds_eval.core.vibration.EvaluationConfig``; ``notes`` go
    into the summary.
    """

    plant: Any
    evaluation: Any
    source: str
    notes: tuple[str, ...]


def sections_of(document: Mapping[str, Any], *, where: str) -> tuple[Any, Any]:
    """``PlantConfig`` and ``EvaluationConfig`` of a system-configuration mapping.

    Only the ``plant`` and ``evaluation`` sections are read (a missing one takes its defaults,
    as in ``wmds_bringup.system_config``). Errors are ``ConfigError`` prefixed with ``where``.
    """
    from wmds_sim.core.plant import PlantConfig
    from wmds_sim.core.schema import ConfigError, from_mapping

    from .core.vibration import EvaluationConfig

    try:
        plant = from_mapping(PlantConfig, document.get('plant'), where='plant')
        evaluation = from_mapping(EvaluationConfig, document.get('evaluation'),
                                  where='evaluation')
    except ConfigError as err:
        msg = f'{where}: {err}'
        raise ConfigError(msg) from None
    return plant, evaluation


def run_configuration(config_file: Path | None, manifest: Mapping[str, str] | None = None, *,
                      bag: Path | None = None) -> RunConfiguration:
    """The run's configuration: ``config_file``, else the bag's manifest, else ``default``.

    Parameters
    ----------
    config_file
        A system configuration YAML (the run's ``config.yaml`` or any other).
    manifest
        The bag's ``wmds_run`` metadata (:attr:`wmds_eval.bagio.BagSignals.manifest`); its
        ``config_yaml`` is the resolved configuration the run used.
    bag
        The bag, to name it in messages.

    Raises
    ------
    ConfigError
        Naming the file (or the bag's manifest) and the dotted key.
    """
    import yaml

    from wmds_sim.core.resources import package_path
    from wmds_sim.core.schema import ConfigError, load_yaml

    from .bagio import RUN_MANIFEST

    if config_file is not None:
        where = str(config_file)
        plant, evaluation = sections_of(load_yaml(config_file), where=where)
        return RunConfiguration(plant, evaluation, where, ())
    text = (manifest or {}).get('config_yaml')
    if text:
        where = f'{bag if bag is not None else "bag"}: run manifest ({RUN_MANIFEST} config_yaml)'
        hint = ' (pass --config FILE to analyse with another configuration)'
        try:
            document = yaml.safe_load(text)
        except yaml.YAMLError as err:
            msg = f'{where}: invalid YAML: {getattr(err, "problem", None) or err}{hint}'
            raise ConfigError(msg) from None
        if not isinstance(document, Mapping):
            msg = f'{where}: expected a mapping, got {type(document).__name__}{hint}'
            raise ConfigError(msg)
        try:
            plant, evaluation = sections_of(document, where=where)
        except ConfigError as err:
            raise ConfigError(f'{err}{hint}') from None
        return RunConfiguration(plant, evaluation, where, ())
    default = package_path('wmds_bringup', 'config', 'systems', 'default.yaml')
    plant, evaluation = sections_of(load_yaml(default), where=str(default))
    note = (f"no --config and no configuration in the bag's run manifest: analysed with the "
            f'shipped default configuration ({default}); its hexapod limits and tyre '
            f'({plant.vertical.tyre}) may not be those of the run')
    return RunConfiguration(plant, evaluation, f'shipped default ({default})', (note,))


def format_table(summary: dict[str, Any]) -> list[str]:
    """Printable lines of the summary table (aligned columns), then one line per note."""
    from .report import summary_table

    rows = summary_table(summary)
    widths = [max(len(row[i]) for row in [*rows, _HEADER]) for i in range(len(_HEADER))]
    lines = ['  '.join(cell.ljust(width) for cell, width in zip(row, widths, strict=True))
             .rstrip() for row in [_HEADER, *rows]]
    lines += [f'note: {note}' for note in summary.get('notes', [])]
    return lines


def analyse_bag(bag: Path, *, report_dir: Path | None, config_file: Path | None) -> dict[str, Any]:
    """Analyse one recorded bag: the numbers, the printable table and the report.

    Parameters
    ----------
    bag
        Bag directory (with ``metadata.yaml``) or ``.mcap`` file.
    report_dir
        Where to write the report (:func:`wmds_eval.report.write_report`: ``report.html``, the
        PNG figures, ``index.md`` and ``summary.json``); None: no report.
    config_file
        A system configuration YAML (``wmds run`` passes the run's resolved ``config.yaml``):
        its ``evaluation`` section, and from its ``plant`` section the hexapod limits
        (``plant.hexapod``) and the tyre (``plant.vertical.tyre``). None: the configuration
        stored in the bag's run manifest, else the shipped ``default`` one (with a note in the
        summary). See :func:`run_configuration`.

    Returns
    -------
    dict
        ``{'summary': <summary, strict JSON types>, 'answer': [lines in words], 'table':
        [lines], 'report': <path of report.html, the page to open, or None>, 'index': <path
        of index.md beside it, or None>}``.

    Raises
    ------
    Exception
        One of :func:`analysis_errors` (bag, configuration, analysis or report problems), or
        ``OSError`` if a file cannot be read.
    """
    from wmds_sim.core.hexapod import hexapod_limits

    from .bagio import read_bag
    from .core.analysis import analyze
    from .report import answer_lines, json_ready, write_report

    given = run_configuration(config_file) if config_file is not None else None
    signals = read_bag(bag)
    configuration = given or run_configuration(None, signals.manifest, bag=Path(bag))
    plant = configuration.plant
    # The road-induced part needs the configuration's closed loop and surface, which the study
    # layer assembles (wmds_bringup.road_induced; the same code path as wmds sweep).
    from wmds_bringup.road_induced import for_bag

    road, unavailable = for_bag(signals.series, signals.manifest, config_file)
    result = analyze(signals.series, configuration.evaluation,
                     limits=hexapod_limits(plant.hexapod), tyre=plant.vertical.tyre,
                     source=str(bag), road_induced=road, road_induced_unavailable=unavailable,
                     imu_config=plant.imu_subject)
    result.summary['configuration'] = {'source': configuration.source,
                                       'tyre': plant.vertical.tyre}
    result.summary['notes'][:0] = [*signals.notes, *configuration.notes]
    interrupted = signals.manifest.get('interrupted_by')
    result.summary['interrupted_by'] = interrupted
    if interrupted:
        result.summary['notes'].insert(0, f'run interrupted by the user ({interrupted}): the '
                                          f'bag and this analysis cover the recorded part')
    files = write_report(result, report_dir) if report_dir is not None else {}
    summary = json_ready(result.summary)
    return {'summary': summary, 'answer': answer_lines(summary), 'table': format_table(summary),
            'report': str(files['html']) if files else None,
            'index': str(files['index']) if files else None}


def _run(args: argparse.Namespace) -> int:
    from .verdicts import exit_code_for_criteria

    try:
        outcome = analyse_bag(Path(args.bag), report_dir=Path(args.report) if args.report
                              else None, config_file=args.config)
        if args.json:
            Path(args.json).write_text(json.dumps(outcome['summary'], indent=2) + '\n',
                                       encoding='utf-8')
    except analysis_errors() as err:
        print(f'ERROR: {err}')
        return 1
    except OSError as err:
        print(f'ERROR: {err.filename or args.json}: {err.strerror}')
        return 1
    for line in [*outcome['answer'], '', *outcome['table']]:
        print(line)
    if outcome['report']:
        print(f"report: {outcome['report']}")
    return exit_code_for_criteria(outcome['summary'], fail_on_criteria=args.fail_on_criteria)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``wmds analyze``."""
    from wmds_sim.cli_args import output_directory, output_file

    parser = subparsers.add_parser(
        'analyze', help='recompute every metric of a recorded bag and write a report',
        description='Read an MCAP rosbag2 bag (rosbags, no ROS needed), recompute the ISO 2631 '
                    'and Weber-ratio metrics from the raw signals and print a summary table.',
        epilog='exit status: 0 the bag was analysed (whatever the verdicts), 1 an error, 2 a bad '
               'command line, 3 with --fail-on-criteria a criterion failed')
    parser.add_argument('bag', help='bag directory (with metadata.yaml) or .mcap file')
    parser.add_argument('--json', type=output_file, metavar='FILE',
                        help='write the summary as JSON to FILE')
    parser.add_argument('--report', type=output_directory, metavar='DIR',
                        help='write report.html (one self-contained page: open it), the PNG '
                             'figures, index.md and summary.json into DIR')
    parser.add_argument('--config', metavar='YAML',
                        help='system configuration whose evaluation and plant sections to use '
                             "(default: the one in the bag's run manifest, else the shipped "
                             'default)')
    parser.add_argument('--fail-on-criteria', dest='fail_on_criteria', action='store_true',
                        help='exit 3 when a criterion failed')
    parser.set_defaults(func=_run)
