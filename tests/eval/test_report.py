"""Tests of the run report (wmds_eval.report): the self-contained HTML page, its figures and
their interpretations, with and without a road-induced part."""

from __future__ import annotations

import base64
import binascii
import dataclasses
import math
import re
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('rosbags')
pytest.importorskip('matplotlib')

from wmds_bringup.road_induced import floor_verdict  # noqa: E402
from wmds_eval import bagio  # noqa: E402
from wmds_eval.core.analysis import (AnalysisResult, RoadInducedSignals, Series,  # noqa: E402
                                     analyze)
from wmds_eval.core.vibration import EvaluationConfig, evaluate_record  # noqa: E402
from wmds_eval.report import (_decimate_envelope, _decimate_max, _figure_tvv,  # noqa: E402
                              _pyplot, _stretches, answer_lines, json_ready, write_report)
from wmds_sim.core.hexapod import hexapod_limits  # noqa: E402
from wmds_sim.core.plant import PlantConfig  # noqa: E402

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'
LIMITS = hexapod_limits(PlantConfig().hexapod)
DPI = 60
"""Small figures keep the tests fast; the layout (and the legend test) does not depend on it."""

PATCH_S = (2.0, 4.0)
"""A rough patch: the road-induced part of the separated run is 6 Hz heave inside it only."""
PATCH_AMPLITUDE_MPS2 = 0.03
"""The amplitude of make_run's 6 Hz "road vibration at the subject"; weighted (W_k ≈ 1 at
6 Hz) its r.m.s. 0.021 m/s² lies above the 0.015 m/s² threshold, so the patch is exceeded."""
ROUGHNESS_CM3 = 1.0
"""Φ the synthetic floor is said to have (the report only quotes it)."""


def _road_part(imu: Series) -> RoadInducedSignals:
    """The patch on a 1 kHz grid over the IMU span, with its floor verdict (the builder of
    ``wmds_bringup.road_induced``)."""
    step_ns = np.arange(int(imu.stamp_ns[0]), int(imu.stamp_ns[-1]) + 1, 1_000_000)
    force = _patch_force((step_ns - step_ns[0]) * 1e-9)
    config = EvaluationConfig(sample_rate_hz=1000.0, angular_input='rate')
    tvv = evaluate_record(force, np.zeros((step_ns.size, 2)),
                          config).running.total_vibration_value_mps2
    summary = {**floor_verdict(tvv, roughness_cm3=ROUGHNESS_CM3,
                               threshold_mps2=config.threshold_mps2, quantiles=config.quantiles),
               'hexapod': {}}
    return RoadInducedSignals(step_ns=step_ns, specific_force_mps2=force,
                              angular_rate_radps=np.zeros((step_ns.size, 2)),
                              total_vibration_value_mps2=tvv, summary=summary)


def _patch_force(t: np.ndarray) -> np.ndarray:
    force = np.zeros((t.size, 3))
    inside = (t >= PATCH_S[0]) & (t < PATCH_S[1])
    force[inside, 2] = PATCH_AMPLITUDE_MPS2 * np.sin(2.0 * np.pi * 6.0 * t[inside])
    return force


@dataclasses.dataclass
class Report:
    result: AnalysisResult
    files: dict[str, Path]
    page: str


@pytest.fixture(scope='module')
def reports(run_bag: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Report]:
    """The synthetic run's report as measured (no road-induced part: a hardware bag) and with
    the patch added to the measured IMU and given as its road-induced part."""
    series = dict(bagio.read_bag(run_bag).series)
    imu = series['subject_imu']
    out = {}
    plain = analyze(series, limits=LIMITS, tyre='solid', source=str(run_bag),
                    road_induced_unavailable='a hardware bag: no surface model of the floor')
    road = _road_part(imu)
    felt = imu.fields['linear_acceleration'] + _patch_force((imu.stamp_ns - imu.stamp_ns[0])
                                                            * 1e-9)
    series['subject_imu'] = dataclasses.replace(
        imu, fields={**imu.fields, 'linear_acceleration': felt})
    separated = analyze(series, limits=LIMITS, tyre='solid', source=str(run_bag),
                        road_induced=road)
    for name, result in (('plain', plain), ('separated', separated)):
        files = write_report(result, tmp_path_factory.mktemp(name), dpi=DPI)
        out[name] = Report(result, files, files['html'].read_text(encoding='utf-8'))
    return out


_VOID = {'meta', 'img', 'br', 'hr', 'link', 'input'}


class _Page(HTMLParser):
    """The structure of a report page: nesting checked, references, texts by element."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.open: list[str] = []
        self.errors: list[str] = []
        self.references: list[tuple[str, str]] = []
        self.images: list[str] = []
        self.figures: list[dict[str, list[str]]] = []
        self.answer: list[str] = []
        self.cells: list[str] = []
        self.order: list[str] = []
        self._text: list[str] | None = None
        self._section = ''

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        attributes = dict(attrs)
        for name in ('href', 'src', 'action', 'srcset'):
            if name in attributes:
                self.references.append((name, attributes[name] or ''))
        if tag == 'section':
            self._section = attributes.get('id') or ''
            self.order.append(self._section)
        if tag == 'figure':
            self.figures.append({'key': attributes.get('id') or '', 'images': [],
                                 'interpretations': []})
        if tag == 'img':
            self.images.append(attributes.get('src') or '')
            if self.figures:
                self.figures[-1]['images'].append(attributes.get('src') or '')
        if tag in ('li', 'td', 'p'):
            self._text = []
            self._kind = (tag, attributes.get('class'))
        if tag not in _VOID:
            self.open.append(tag)

    def handle_endtag(self, tag: str) -> None:
        if not self.open or self.open[-1] != tag:
            self.errors.append(f'</{tag}> closes <{self.open[-1] if self.open else None}>')
            return
        self.open.pop()
        if self._text is not None and tag == self._kind[0]:
            text = ''.join(self._text).strip()
            if tag == 'li' and self._section == 'answer':
                self.answer.append(text)
            elif tag == 'td':
                self.cells.append(text)
            elif tag == 'p' and self._kind[1] == 'interpretation' and self.figures:
                self.figures[-1]['interpretations'].append(text)
            self._text = None

    def handle_data(self, data: str) -> None:
        if self._text is not None:
            self._text.append(data)


def _parse(page: str) -> _Page:
    parser = _Page()
    parser.feed(page)
    parser.close()
    return parser


def _png_files(files: dict[str, Path]) -> list[Path]:
    return [path for path in files.values() if path.suffix == '.png']


@pytest.mark.parametrize('name', ['plain', 'separated'])
def test_the_page_is_one_self_contained_file_with_every_figure_embedded(
        reports: dict[str, Report], name: str) -> None:
    report = reports[name]
    page = _parse(report.page)
    assert page.errors == [] and page.open == [], (page.errors, page.open)
    pngs = _png_files(report.files)
    # tvv, tvv_cdf, psd, motion, weber, hexapod, hexapod_use: the run has every input
    assert len(pngs) == 7
    assert len(page.images) == len(page.figures) == len(pngs)
    embedded = []
    for source in page.images:
        prefix = 'data:image/png;base64,'
        assert source.startswith(prefix), source[:40]
        try:
            embedded.append(base64.b64decode(source[len(prefix):], validate=True))
        except binascii.Error as err:  # pragma: no cover - the assertion's message
            pytest.fail(f'an image is not valid base64: {err}')
    assert all(data.startswith(PNG_MAGIC) for data in embedded)
    # The embedded images are the PNG files beside the page, in the report's order.
    assert embedded == [path.read_bytes() for path in pngs]
    # Nothing to fetch: no link, no external or relative reference, no CSS url().
    assert [ref for ref in page.references if not ref[1].startswith('data:')] == []
    assert 'src="http' not in report.page and 'url(' not in report.page
    assert 'href' not in report.page


@pytest.mark.parametrize('name', ['plain', 'separated'])
def test_the_page_starts_with_the_answer_then_every_criterion_then_the_figures(
        reports: dict[str, Report], name: str) -> None:
    report = reports[name]
    page = _parse(report.page)
    summary = json_ready(report.result.summary)
    assert page.order == ['answer', 'criteria', 'figures', 'notes']
    assert page.answer == answer_lines(summary)
    expected_floor = 'Floor (Table 9-1' if name == 'separated' else 'Floor: not judged'
    assert page.answer[0].startswith(expected_floor)
    names = page.cells[::4]
    for criterion in summary['criteria']:
        assert criterion['name'] in names, criterion['name']
    assert any(name.startswith('road-induced TVV') for name in names) == (name == 'separated')
    assert [figure['key'] for figure in page.figures] == [path.stem
                                                         for path in _png_files(report.files)]
    for figure in page.figures:
        (interpretation,) = figure['interpretations']
        # 2–4 sentences: what it shows and how to read it, then what the run's numbers mean.
        sentences = re.split(r'(?<=[.])\s+(?=[A-Z])', interpretation)
        assert 2 <= len(sentences) <= 4 and interpretation.endswith('.'), sentences


def test_the_tvv_interpretation_says_where_each_part_exceeds_the_threshold(
        reports: dict[str, Report]) -> None:
    separated = reports['separated']
    figures = _parse(separated.page).figures
    text = figures[0]['interpretations'][0]
    result = separated.result
    t = result.time_s
    # The patch (2–4 s) is above the threshold from when the 1-s window holds enough of it to
    # when it holds too little: one stretch, read independently of the report's code.
    above = np.flatnonzero(result.road_tvv_mps2 > result.config.threshold_mps2)
    start, end = t[above[0]], t[above[-1]]
    assert PATCH_S[0] < start < PATCH_S[1] < end < PATCH_S[1] + result.config.tau_s
    road_max = result.summary['road_induced']['max_tvv_mps2']
    assert (f'The road-induced part (what the floor verdict judges, Table 9-1) exceeds the '
            f"threshold {100 * result.summary['road_induced']['exceedance_share']:.1f} % of the "
            f'time in one stretch, from {start:.1f} to {end:.1f} s; max {road_max:.3g} m/s²'
            in text), text
    # Without the patch the rendering part is the synthetic run's own disturbance: its maximum.
    plain = reports['plain'].result
    assert result.rendering.statistics.max_total_vibration_value_mps2 == pytest.approx(
        plain.vibration.statistics.max_total_vibration_value_mps2, rel=1e-9)
    assert ('The motion-rendering part (judged by the transient thresholds and Weber ratios, '
            'not by this TVV) exceeds') in text
    plain_text = _parse(reports['plain'].page).figures[0]['interpretations'][0]
    assert 'a hardware bag: no surface model of the floor' in plain_text
    assert 'road-induced part (what the floor' not in plain_text


def test_the_motion_and_hexapod_interpretations_quote_the_run(
        reports: dict[str, Report]) -> None:
    report = reports['separated']
    by_key = {figure['key']: figure for figure in _parse(report.page).figures}
    transient = report.result.summary['rendering']['transient']
    motion = by_key['motion']['interpretations'][0]
    assert f"its 99 % quantile is {transient['roll_accel_degps2']['quantile']:.3g} °/s² in " \
           f"roll and {transient['pitch_accel_degps2']['quantile']:.3g} °/s² in pitch" in motion
    # make_run's unintended roll of 0.003 rad is the whole tilt tracking error: 0.172°.
    assert f'at most {math.degrees(0.003):.3g}° in roll' in motion
    # make_run's hexapod: heave 4 mm, roll 0.002 rad, pitch ramped to 0.02 rad; of their
    # stroke limits pitch uses the most.
    stroke = 100 * np.array([0.004, 0.002, 0.02]) / np.asarray(LIMITS.stroke)
    assert int(np.argmax(stroke)) == 2
    use = by_key['hexapod_use']['interpretations'][0]
    assert f'Peaks: stroke {stroke[2]:.0f} % (pitch, at ' in use, use
    assert 'No level reaches its limit.' in use
    share = max(entry['share_of_limit'] for entry in report.result.hexapod.values())
    assert f'at {100 * share:.0f} %' in by_key['hexapod']['interpretations'][0]


def test_the_tvv_legend_sits_beside_the_axes_and_hides_no_peak(
        reports: dict[str, Report]) -> None:
    result = reports['separated'].result
    plt = _pyplot()
    fig = _figure_tvv(plt, result).figure   # the figure write_report saves as tvv.png
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        (ax,) = fig.axes
        legend = ax.get_legend().get_window_extent(renderer)
        axes = ax.get_window_extent(renderer)
        assert not legend.overlaps(axes)
        # The whole legend is on the figure (not cut off at its edge).
        assert fig.bbox.x0 <= legend.x0 and legend.x1 <= fig.bbox.x1
        assert fig.bbox.y0 <= legend.y0 and legend.y1 <= fig.bbox.y1
        t = result.time_s
        for values in (result.road_tvv_mps2, result.rendering.running.total_vibration_value_mps2,
                       result.vibration.running.total_vibration_value_mps2):
            peak = int(np.argmax(values))
            x, y = ax.transData.transform((t[peak], values[peak]))
            assert axes.contains(x, y) and not legend.contains(x, y)
    finally:
        plt.close(fig)


def test_exceedance_stretches_merge_gaps_up_to_the_window() -> None:
    t = np.arange(0.0, 100.0, 0.01)
    above = ((t >= 40.0) & (t < 50.0)) | ((t >= 50.5) & (t < 60.0)) | ((t >= 80.0) & (t < 81.0))
    stretches = _stretches(t, above, 1.0)
    np.testing.assert_allclose(stretches, [(40.0, 59.99), (80.0, 80.99)], atol=1e-9)
    assert len(_stretches(t, above, 0.4)) == 3
    assert _stretches(t, np.zeros(t.size, dtype=bool), 1.0) == []


def test_decimation_keeps_the_peaks_of_long_series() -> None:
    t = np.arange(1_000_000) * 1e-3
    signed = np.sin(t)
    signed[123_457], signed[765_433] = 9.0, -7.0
    t_plot, y_plot = _decimate_envelope(t, signed)
    assert y_plot.size <= 20_000
    assert y_plot.max() == 9.0 and y_plot.min() == -7.0
    shares = np.abs(np.stack([signed, 0.5 * signed, np.zeros(t.size)], axis=1))
    t_plot, s_plot = _decimate_max(t, shares)
    assert s_plot.shape[1] == 3 and t_plot.size == s_plot.shape[0] <= 20_000
    assert s_plot[:, 0].max() == 9.0 and s_plot[:, 1].max() == 4.5


def test_analyse_bag_returns_the_page_to_open_and_the_markdown_beside_it(
        reports: dict[str, Report], tmp_path: Path, run_factory, bag_writer,
        monkeypatch: pytest.MonkeyPatch) -> None:
    from wmds_eval import cli_analyze, report

    bag = bag_writer(tmp_path / 'bag', run_factory(duration_s=1.0))
    # The written report is the fixture's; here only which of its files analyse_bag names.
    files = reports['plain'].files
    monkeypatch.setattr(report, 'write_report', lambda result, out_dir: files)
    outcome = cli_analyze.analyse_bag(bag, report_dir=tmp_path / 'report', config_file=None)
    assert outcome['report'] == str(files['html']) and files['html'].name == 'report.html'
    assert outcome['index'] == str(files['index']) and files['index'].name == 'index.md'
    assert files['html'].parent == files['index'].parent
    index = files['index'].read_text(encoding='utf-8')
    assert '](report.html)' in index and '](motion.png)' in index
    assert cli_analyze.analyse_bag(bag, report_dir=None, config_file=None)[
        'report'] is None


def test_an_unstable_road_loop_is_named_not_plotted(reports: dict[str, Report]) -> None:
    from wmds_eval.report import _figure_cdf

    result = reports['separated'].result
    # An unstable linear closed loop: road_induced reports an infinite TVV (and maximum).
    unstable = dataclasses.replace(
        result, road_tvv_mps2=np.full(result.time_s.size, np.inf),
        summary={**result.summary, 'road_induced': {**result.summary['road_induced'],
                                                    'max_tvv_mps2': math.inf}})
    plt = _pyplot()
    tvv = _figure_tvv(plt, unstable)
    cdf = _figure_cdf(plt, unstable)
    try:
        assert 'is unbounded — its linear closed loop is unstable' in tvv.interpretation
        (ax,) = tvv.figure.axes
        labels = [text.get_text() for text in ax.get_legend().get_texts()]
        assert not any(label.startswith('road-induced') for label in labels)
        assert all(np.isfinite(ax.get_ylim())) and all(np.isfinite(cdf.figure.axes[0].get_xlim()))
    finally:
        plt.close(tvv.figure)
        plt.close(cdf.figure)


def test_an_interrupted_run_says_so_above_the_answer(reports: dict[str, Report]) -> None:
    from wmds_eval.report import _html_page

    summary = {**json_ready(reports['plain'].result.summary), 'interrupted_by': 'SIGINT'}
    page = _html_page(summary, answer_lines(summary), [])
    banner = page.index('Interrupted by the user (SIGINT): this report covers the recorded '
                        f"{summary['duration_s']:.1f} s")
    assert banner < page.index('<section id="answer">')
    assert 'Interrupted by the user' not in reports['plain'].page
