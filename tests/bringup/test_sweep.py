"""Tests of the acceptable-roughness sweep (wmds_bringup/sweep.py, cli_sweep.py)."""

from __future__ import annotations

import argparse
import json
import math
import re

import numpy as np
import pytest

from wmds_bringup import cli_sweep
from wmds_bringup import sweep as sweep_module
from wmds_bringup.sweep import (
    CONFIGURATIONS,
    SearchSettings,
    SweepCache,
    SweepError,
    SweepTask,
    aggregate,
    cache_key,
    code_fingerprint,
    engine_evaluation,
    make_tasks,
    order_statistic,
    reproduction_report,
    run_sweep,
    run_task,
    search_acceptable_roughness,
    select_configurations,
)
from wmds_sim.core.schema import ConfigError, from_mapping

THRESHOLD = 0.015  # m/s^2, VDI 2057 perception threshold of the TVV (digest §7.2)
RNG = np.random.default_rng(7)
ROAD_SHAPE = np.abs(RNG.normal(size=2000))      # road-induced TVV shape per unit sqrt(Phi)
MOTION = 0.004 * np.abs(np.sin(np.linspace(0.0, 9.0, 2000)))  # flat-road TVV, m/s^2


def linear_tvv(phi_cm3: float) -> np.ndarray:
    """TVV of a linear model: uncorrelated road (∝ sqrt(Phi)) and flat-road mean squares add."""
    return np.sqrt(MOTION ** 2 + 4.0 * phi_cm3 * ROAD_SHAPE ** 2)


def share_above(tvv: np.ndarray) -> float:
    return float(np.mean(tvv > THRESHOLD))


def evaluator_of(tvv_of, shares, calls):
    def evaluate(phi):
        calls.append(phi)
        tvv = tvv_of(phi)
        return {p: order_statistic(tvv, p) for p in shares}
    return evaluate


# --- the order statistic ---------------------------------------------------------------------

@pytest.mark.parametrize('share', [0.0, 0.1, 0.5, 0.37])
def test_the_order_statistic_is_below_the_threshold_exactly_when_the_share_is_allowed(share):
    tvv = RNG.uniform(0.0, 0.03, size=997)
    for threshold in np.linspace(0.0, 0.03, 301):
        assert (order_statistic(tvv, share) <= threshold) == (np.mean(tvv > threshold) <= share)


def test_the_order_statistic_of_zero_share_is_the_maximum():
    tvv = RNG.uniform(size=100)
    assert order_statistic(tvv, 0.0) == tvv.max()


def test_the_order_statistic_rejects_an_empty_series_and_shares_outside_0_1():
    with pytest.raises(SweepError, match='tvv: expected at least one sample'):
        order_statistic(np.empty(0), 0.0)
    with pytest.raises(SweepError, match=r'share: expected an exceedance share in \[0, 1\)'):
        order_statistic(np.ones(3), 1.0)


# --- the search --------------------------------------------------------------------------------

def test_the_search_finds_the_roughness_where_the_exceedance_crosses_each_share():
    shares = (0.0, 0.1, 0.5)
    calls = []
    results = search_acceptable_roughness(evaluator_of(linear_tvv, shares, calls), shares,
                                          threshold_mps2=THRESHOLD)
    tol = SearchSettings().tvv_tolerance
    for share, result in results.items():
        assert result.status == 'converged'
        assert share_above(linear_tvv(result.phi_cm3)) <= share
        # Converged means within the TVV tolerance of the threshold: q ∝ sqrt(Phi) at most, so
        # a Phi 4.1 % (> (1 + 2 %)^2) larger must exceed the share.
        assert share_above(linear_tvv(result.phi_cm3 * (1.0 + tol) ** 2 * 1.001)) > share
    assert calls[0] == 0.0                        # the flat road first
    # the flat-road part peaks at other times than the road part: the first guess
    # (mean squares add) is not exact, the bracket refines it within the budget
    assert len(calls) <= SearchSettings().max_evaluations


def test_a_linear_model_with_a_uniform_flat_road_part_needs_one_run_per_share():
    def uniform_floor(phi):
        return np.sqrt(0.006 ** 2 + 4.0 * phi * ROAD_SHAPE ** 2)

    shares = (0.0, 0.1, 0.5)
    calls = []
    results = search_acceptable_roughness(evaluator_of(uniform_floor, shares, calls), shares,
                                          threshold_mps2=THRESHOLD)
    assert all(r.status == 'converged' for r in results.values())
    # q^2 = q_0^2 + c Phi holds exactly: flat road + reference + one first guess per share
    assert len(calls) == 2 + len(shares)
    for share, result in results.items():
        # the guess aims at q_p = (1 - tol/2) threshold = 0.99 threshold, and hits it exactly
        # (rel 1e-9: round-off of the log-space arithmetic)
        target = 0.99 * THRESHOLD
        root = (target ** 2 - 0.006 ** 2) / (4.0 * order_statistic(ROAD_SHAPE, share) ** 2)
        assert result.phi_cm3 == pytest.approx(root, rel=1e-9)
        assert result.order_statistic_mps2 == pytest.approx(target, rel=1e-9)


def test_the_search_brackets_and_bisects_a_nonlinear_model_to_a_verified_bracket():
    def stiffening(phi):
        # road part grows like Phi^0.3 and the peaks are of the max-of-sums kind
        return np.maximum(MOTION, 0.02 * phi ** 0.15 * ROAD_SHAPE)

    shares = (0.0, 0.5)
    calls = []
    results = search_acceptable_roughness(evaluator_of(stiffening, shares, calls), shares,
                                          threshold_mps2=THRESHOLD)
    for share, result in results.items():
        assert result.status == 'converged'
        assert share_above(stiffening(result.phi_cm3)) <= share
        q = order_statistic(stiffening(result.phi_cm3), share)
        # converged: within the 2 % TVV tolerance below the threshold, or a narrow bracket
        assert q >= THRESHOLD * 0.98 or result.phi_upper_cm3 <= result.phi_cm3 * 1.02 ** 2
    assert len(calls) <= SearchSettings().max_evaluations


def test_a_flat_road_above_the_threshold_leaves_no_acceptable_roughness():
    def loud(phi):
        return 0.02 + 0.0 * ROAD_SHAPE + phi * ROAD_SHAPE

    results = search_acceptable_roughness(evaluator_of(loud, (0.0,), []), (0.0,),
                                          threshold_mps2=THRESHOLD)
    assert results[0.0].status == 'flat_road_exceeds'
    assert results[0.0].phi_cm3 == 0.0
    assert results[0.0].flat_road_order_statistic_mps2 == pytest.approx(0.02)


def test_a_roughness_acceptable_at_the_top_of_the_range_is_reported_above_range():
    settings = SearchSettings(max_roughness_cm3=1e-2)
    results = search_acceptable_roughness(
        evaluator_of(lambda phi: 1e-3 * ROAD_SHAPE * math.sqrt(phi), (0.0,), []), (0.0,),
        threshold_mps2=THRESHOLD, settings=settings)
    assert results[0.0].status == 'above_range'
    assert results[0.0].phi_cm3 == pytest.approx(1e-2)


def test_the_search_rejects_a_bad_threshold_and_bad_shares():
    with pytest.raises(SweepError, match='threshold_mps2: expected a finite TVV > 0'):
        search_acceptable_roughness(lambda phi: {}, (0.0,), threshold_mps2=0.0)
    with pytest.raises(SweepError, match=r'shares: expected exceedance shares in \[0, 1\)'):
        search_acceptable_roughness(lambda phi: {}, (1.5,), threshold_mps2=THRESHOLD)


def test_search_settings_reject_a_reference_outside_the_searched_range():
    with pytest.raises(ConfigError, match='reference_roughness_cm3 .* must lie between'):
        from_mapping(SearchSettings, {'reference_roughness_cm3': 500.0}, where='sweep')


# --- caching and resume ------------------------------------------------------------------------

def fake_task(duration_s=2.0):
    return SweepTask(name='tyre_sprung_solid_passive', config_hash='abc', scaling=0.7, seed=3,
                     duration_s=duration_s, shares=(0.0, 0.1), threshold_mps2=THRESHOLD)


def fake_evaluator(calls):
    def evaluator(name, scaling, seed, phi, duration, shares):
        calls.append((name, scaling, seed, phi, duration))
        total = linear_tvv(phi)
        road = np.sqrt(4.0 * phi) * ROAD_SHAPE
        return {'phi_cm3': phi,
                'order_statistics_mps2': {
                    source: {f'{p:.6g}': order_statistic(tvv, p) for p in (0.0, 0.1, 0.5)}
                    for source, tvv in (('road_induced', road), ('total', total))},
                'threshold_mps2': THRESHOLD,
                'exceedance_share': {'road_induced': share_above(road),
                                     'total': share_above(total)},
                'max_tvv_mps2': {'road_induced': float(road.max()), 'total': float(total.max())},
                'samples': total.size, 'path': 'fake',
                'wall_time_s': 0.0,
                'hexapod': {'heave_stroke': {'peak': phi, 'limit': 0.1, 'unit': 'm',
                                             'share_of_limit': phi / 0.1}},
                'hexapod_saturation_steps': {},
                'weber': {'kappa_max_unsaturated': 10.0 * phi},
                'wheel_lift_off_share': 0.0}
    return evaluator


def test_a_second_run_of_a_task_takes_every_run_from_the_cache(tmp_path):
    cache = tmp_path / 'cache.jsonl'
    calls = []
    first = run_task(fake_task(), cache, evaluator=fake_evaluator(calls))
    assert first.engine_runs == len(calls) > 0
    again = []
    second = run_task(fake_task(), cache, evaluator=fake_evaluator(again))
    assert again == []
    assert second.engine_runs == 0
    assert {s: r.phi_cm3 for s, r in second.results.items()} == \
        {s: r.phi_cm3 for s, r in first.results.items()}
    # one line per run, keyed by configuration hash + scaling + seed + Phi + duration
    keys = [json.loads(line)['key'] for line in cache.read_text().splitlines()]
    assert keys[0] == cache_key('abc', 0.7, 3, 0.0, 2.0)
    assert keys[0] == 'abc|scaling=0.7|seed=3|phi_cm3=0|duration_s=2'


def test_the_cache_key_holds_the_code_fingerprint_of_the_cores():
    fingerprint = code_fingerprint()
    assert re.fullmatch('[0-9a-f]{16}', fingerprint) and fingerprint == code_fingerprint()
    assert cache_key('abc', 0.7, 3, 0.0, 2.0, fingerprint) == \
        f'abc|scaling=0.7|seed=3|phi_cm3=0|duration_s=2|code={fingerprint}'
    task = make_tasks(['tyre_sprung_solid_passive'], [0.7], 1, [0.0], 2.0)[0]
    assert task.code == fingerprint and task.tvv_source == 'road_induced'
    with pytest.raises(SweepError, match="tvv_source: expected one of road_induced, total"):
        make_tasks(['tyre_sprung_solid_passive'], [0.7], 1, [0.0], 2.0, 'felt')


def test_another_duration_is_a_different_cache_entry(tmp_path):
    cache = tmp_path / 'cache.jsonl'
    run_task(fake_task(2.0), cache, evaluator=fake_evaluator([]))
    calls = []
    run_task(fake_task(3.0), cache, evaluator=fake_evaluator(calls))
    assert calls and all(call[4] == 3.0 for call in calls)


def test_an_interrupted_cache_resumes_and_a_corrupt_one_is_rejected(tmp_path):
    cache = tmp_path / 'cache.jsonl'
    calls = []
    run_task(fake_task(), cache, evaluator=fake_evaluator(calls))
    lines = cache.read_text().splitlines()
    cache.write_text('\n'.join(lines[:-1]) + '\n' + lines[-1][:20])   # killed mid-line
    resumed = []
    run_task(fake_task(), cache, evaluator=fake_evaluator(resumed))
    assert len(resumed) == 1                       # only the lost run is repeated
    cache.write_text('garbage\n' + '\n'.join(lines) + '\n')
    with pytest.raises(SweepError, match=r'cache.jsonl:1: not a sweep cache line'):
        SweepCache(cache)


def test_parallel_workers_give_the_results_of_a_serial_sweep(tmp_path):
    tasks = [fake_task(), SweepTask(**{**fake_task().__dict__, 'seed': 4})]
    serial = run_sweep(tasks, cache_path=None, jobs=1, evaluator=fake_evaluator([]))
    parallel = run_sweep(tasks, cache_path=tmp_path / 'c.jsonl', jobs=2,
                         evaluator=_module_level_evaluator)
    for a, b in zip(serial, parallel, strict=True):
        assert a.task == b.task
        assert {s: r.phi_cm3 for s, r in a.results.items()} == \
            {s: r.phi_cm3 for s, r in b.results.items()}
    with pytest.raises(SweepError, match='jobs: expected a number of worker processes >= 1'):
        run_sweep(tasks, cache_path=None, jobs=0)


def _module_level_evaluator(name, scaling, seed, phi, duration, shares):
    return fake_evaluator([])(name, scaling, seed, phi, duration, shares)


# --- JSON document and report --------------------------------------------------------------------

def test_the_document_holds_every_number_with_the_depth_gauge_of_eq_3_4():
    result = run_task(fake_task(), None, evaluator=fake_evaluator([]))
    document = aggregate([result], wall_time_s=1.0)
    json.dumps(document)                           # JSON-ready
    block = document['configurations']['tyre_sprung_solid_passive']['scalings']['0.7']
    for share in ('0', '10'):
        point = block['exceedances'][share]
        phi_mm3 = point['phi_mm3']['geometric_mean']
        assert phi_mm3 == pytest.approx(result.results[float(share) / 100].phi_cm3 * 1000.0)
        # eq. 3.4: rho = 2.17 mm/sqrt(cm^3) sqrt(Phi)
        assert point['depth_gauge_mm']['geometric_mean'] == \
            pytest.approx(2.17 * math.sqrt(phi_mm3 / 1000.0))
        row = point['per_seed'][0]
        assert row['seed'] == 3 and row['status'] == 'converged'
        assert row['on_acceptable_surface']['weber']['kappa_max_unsaturated'] == \
            pytest.approx(10.0 * result.results[float(share) / 100].phi_cm3)
        assert 'heave_stroke' in point['worst_on_acceptable_surface']['hexapod_share_of_limit']
    over_phi = block['requirements_over_phi']
    assert [r['phi_cm3'] for r in over_phi] == sorted(result.evaluations)
    assert document['engine_runs'] == result.engine_runs


def test_the_report_puts_our_numbers_beside_the_dissertations_with_ratios():
    result = run_task(fake_task(), None, evaluator=fake_evaluator([]))
    document = aggregate([result])
    phi_mm3 = result.results[0.0].phi_cm3 * 1000.0
    tables = {'table_7_1': [{'row': 'CLC ideal', 'dof': 'heave', 'tyre': 'pneumatic',
                             'ours': 0.22, 'dissertation': 0.10}], 'table_8_1': []}
    report = reproduction_report(document, tables=tables)
    assert '**Quick numbers**: runs of 2 s' in report
    ratio = phi_mm3 / 0.036                        # Table 9-1, solid passive: 0.036 mm^3
    assert f'| {phi_mm3:.3g} [{phi_mm3:.3g}–{phi_mm3:.3g}] | 0.036 | {ratio:.2f} |' in report
    assert '| CLC ideal | heave | pneumatic | 22% | 10% | 2.20 |' in report
    assert 'Table 7-1, CLC ideal heave pneumatic** (ratio 2.20)' in report
    assert 'the ISO 8608 one-sided PSD of the same surface is Φ/2' in report
    if ratio > 2.0 or ratio < 0.5:
        assert '**Table 9-1, tyre_sprung_solid_passive**' in report
    assert '| suspension_solid_clc | not run | 147.4 |' in report


def test_the_report_lists_the_flat_road_tvv_and_explains_a_configuration_with_no_road():
    loud = SweepTask(**{**fake_task().__dict__, 'tvv_source': 'total'})

    def evaluator(name, scaling, seed, phi, duration, shares):
        entry = fake_evaluator([])(name, scaling, seed, phi, duration, shares)
        # the motion alone exceeds: total TVV 0.02 m/s^2 on the flat road
        entry['order_statistics_mps2']['total'] = {k: 0.02 + v for k, v in
                                                   entry['order_statistics_mps2']['total'].items()}
        return entry

    result = run_task(loud, None, evaluator=evaluator)
    assert result.engine_runs == 1 and result.results[0.0].status == 'flat_road_exceeds'
    report = reproduction_report(aggregate([result]))
    flat = linear_tvv(0.0).max() + 0.02
    assert f'| tyre_sprung_solid_passive | 0.7 | {flat:.4f} |' in report
    assert f'{flat / THRESHOLD:.2f} |' in report
    assert '| tyre_sprung_solid_passive | none acceptable | 0.008–0.087 |' in report
    assert '**Range, tyre_sprung_solid_passive**: no acceptable roughness at any point; the ' \
        'TVV exceeds the threshold on the flat road' in report


# --- configurations and the engine -------------------------------------------------------------

def test_configuration_patterns_select_from_the_twelve_configurations():
    assert len(CONFIGURATIONS) == 12
    assert select_configurations('suspension_*_clc') == ['suspension_solid_clc',
                                                         'suspension_pneumatic_clc']
    assert select_configurations(None) == list(CONFIGURATIONS)
    with pytest.raises(SweepError, match="--configs: no configuration matches 'nothing'"):
        select_configurations('nothing')


@pytest.fixture(scope='module')
def real_runs():
    """Flat road, 0.1 and 0.4 mm^3 on 5 s of the urban course (one flat record shared; the
    platform stands still for the first 2 s, where the road excites nothing)."""
    return {phi: engine_evaluation('tyre_sprung_solid_passive', 0.7, 1, phi, 5.0, (0.0, 0.1))
            for phi in (0.0, 1e-4, 4e-4)}


@pytest.mark.slow
def test_real_engine_runs_give_order_statistics_consistent_with_their_exceedance(real_runs):
    assert real_runs[0.0]['max_tvv_mps2']['road_induced'] == 0.0   # the flat road adds nothing
    entry = real_runs[1e-4]
    for source in ('road_induced', 'total'):
        stats = entry['order_statistics_mps2'][source]
        assert stats['0'] == entry['max_tvv_mps2'][source]
        assert stats['0'] >= stats['0.1'] >= stats['0.5'] > 0.0
        # exact equivalence of order statistic and share (see the order-statistic test)
        assert (stats['0.1'] <= THRESHOLD) == (entry['exceedance_share'][source] <= 0.1)
    assert entry['samples'] == 5001                  # t_0 ... t_N at 1 kHz
    assert 'heave_stroke' in entry['hexapod'] and entry['weber']['a_ref_mps2'][0] == 1.0


@pytest.mark.slow
def test_the_road_induced_tvv_scales_with_the_square_root_of_the_roughness(real_runs):
    # Same seeds: the difference to the flat run is the road response; the solid tyre is
    # nonlinear, so the sqrt(Phi) law holds only approximately: 4x Phi -> 2x TVV within 15 %.
    ratio = (real_runs[4e-4]['max_tvv_mps2']['road_induced']
             / real_runs[1e-4]['max_tvv_mps2']['road_induced'])
    assert ratio == pytest.approx(2.0, rel=0.15)


@pytest.mark.slow
def test_a_real_short_search_ends_on_a_verified_acceptable_roughness(tmp_path):
    # 5 s: the platform moves from 2 s on (before, the road excites nothing)
    task = SweepTask(name='tyre_sprung_solid_passive', config_hash='h', scaling=0.5, seed=0,
                     duration_s=5.0, shares=(0.0,), threshold_mps2=THRESHOLD)
    result = run_task(task, tmp_path / 'c.jsonl', SearchSettings(max_evaluations=10))
    found = result.results[0.0]
    assert found.status in ('converged', 'flat_road_exceeds')
    if found.status == 'converged':
        entry = result.evaluations[found.phi_cm3]
        assert entry['exceedance_share']['road_induced'] == 0.0
        if found.phi_upper_cm3 is not None:
            upper = result.evaluations[found.phi_upper_cm3]
            assert upper['exceedance_share']['road_induced'] > 0.0
    again = run_task(task, tmp_path / 'c.jsonl', SearchSettings(max_evaluations=10))
    assert again.engine_runs == 0


# --- command line ------------------------------------------------------------------------------

def parse(*argv):
    parser = argparse.ArgumentParser()
    cli_sweep.register(parser.add_subparsers())
    return parser.parse_args(['sweep', *argv])


@pytest.mark.parametrize(('argv', 'message'), [
    (('--configs', 'nothing'), "ERROR: --configs: no configuration matches 'nothing'"),
    (('--tvv-source', 'total'), 'ERROR: tvv_source: the linear model computes the road-induced'),
])
def test_the_command_reports_bad_arguments_as_errors(argv, message, capsys):
    args = parse('--cache', '', *argv)
    assert args.func(args) == 1
    assert re.search(message, capsys.readouterr().out)


@pytest.mark.slow
def test_the_command_writes_json_and_report_and_resumes_from_its_cache(tmp_path, capsys):
    argv = ('--configs', 'tyre_sprung_solid_passive', '--scalings', '0.5', '--exceedances',
            '0,50', '--seeds', '1', '--duration', '1.5', '--jobs', '1',
            '--cache', str(tmp_path / 'c.jsonl'), '--json', str(tmp_path / 's.json'),
            '--report', str(tmp_path / 'r.md'), '--no-tables', '--verify-duration', '1.5')
    args = parse(*argv)
    assert args.func(args) == 0
    document = json.loads((tmp_path / 's.json').read_text())
    assert document['engine_runs'] > 0
    assert set(document['configurations']['tyre_sprung_solid_passive']['scalings']['0.5']
               ['exceedances']) == {'0', '50'}
    assert '## Table 9-1' in (tmp_path / 'r.md').read_text()
    args = parse(*argv)
    assert args.func(args) == 0
    assert json.loads((tmp_path / 's.json').read_text())['engine_runs'] == 0


# --- the linear model -----------------------------------------------------------------------

def test_linear_tasks_are_ordered_so_that_workers_share_trajectory_and_road():
    names = ['suspension_solid_clc', 'tyre_sprung_solid_passive']
    tasks = make_tasks(names, [0.7, 0.5], 2, [0.0], 2.0, model='linear')
    order = [(t.scaling, t.seed, t.name) for t in tasks]
    assert order == sorted(order, key=lambda o: (o[0], o[1], names.index(o[2])))
    assert {t.model for t in tasks} == {'linear'}
    with pytest.raises(SweepError, match="model: expected one of linear, engine, got 'fast'"):
        make_tasks(names, [0.7], 1, [0.0], 2.0, model='fast')


def test_the_cache_keeps_linear_and_engine_evaluations_apart():
    engine = cache_key('abc', 0.7, 3, 1e-3, 2.0, 'f')
    assert engine.endswith('|code=f')
    assert cache_key('abc', 0.7, 3, 1e-3, 2.0, 'f', 'linear') == engine + '|model=linear'


def test_an_unstable_linear_loop_has_no_acceptable_roughness_in_any_share():
    task = make_tasks(['tyre_sprung_pneumatic_olc'], [0.7], 1, [0.0, 0.5], 1.0,
                      model='linear')[0]
    result = run_task(task, None)
    assert {r.status for r in result.results.values()} == {'unstable'}
    assert all(r.phi_cm3 == 0.0 for r in result.results.values())
    assert result.engine_runs == 1      # the reference run shows the instability: no search


def test_the_report_states_the_findings_and_whether_each_holds():
    def cell(phi_mm3, status='converged'):
        return {'scalings': {'0.7': {'exceedances': {'0': {
            'phi_mm3': {'geometric_mean': phi_mm3}, 'statuses': [status]}}}}}

    configurations = {
        'tyre_sprung_solid_passive': cell(0.1), 'suspension_solid_passive': cell(50.0),
        'tyre_sprung_pneumatic_passive': cell(0.1), 'suspension_pneumatic_passive': cell(5.0),
        'tyre_sprung_solid_olc': cell(0.0, 'unstable')}
    lines = '\n'.join(sweep_module._findings(configurations))
    # 50 / 0.1 = 500 >= 100 holds; 5 / 0.1 = 50 does not; diss. 11.8 / 0.036 = 328
    assert re.search(r'suspension over tyre-sprung, solid tyre, passive \(≥ 100\) \| 500 \| '
                     r'328 \| yes', lines)
    assert re.search(r'pneumatic tyre, passive \(≥ 100\) \| 50 \| 255 \| \*\*no\*\*', lines)
    assert re.search(r'unstable \(tyre_sprung_solid_olc\) \| unstable \| unstable \| yes', lines)
    assert re.search(r'CLC over passive, tyre-sprung, solid \(≥ 3\) \| — ', lines)


def test_the_report_shows_the_engine_verification_of_the_linear_model():
    verification = [{'name': 'suspension_solid_clc', 'scaling': 0.7, 'seed': 0,
                     'phi_cm3': 0.5, 'duration_s': 30.0, 'engine_max_tvv_mps2': 0.0152,
                     'linear_max_tvv_mps2': 0.0149, 'ratio_engine_to_linear': 0.0152 / 0.0149,
                     'engine_rms_tvv_mps2': 0.006, 'linear_rms_tvv_mps2': 0.006,
                     'engine_notes': [], 'engine_saturation_steps': {'roll acceleration': 3}}]
    lines = '\n'.join(sweep_module._verification_table(verification))
    assert 'first 30 s of the course' in lines
    assert re.search(r'\| suspension_solid_clc \| 0.7 \| 500 \| 0.0152 \| 0.0149 \| 1.020 \| '
                     r'1.000 \| roll acceleration: 3 steps \|', lines)


def test_the_hexapod_requirements_give_the_roughness_where_the_first_limit_is_reached():
    def row(phi_cm3, shares):
        return {'phi_cm3': phi_cm3, 'on_acceptable_surface': {'hexapod': {
            key: {'share_of_limit': share} for key, share in shares.items()}}}

    configurations = {'suspension_solid_clc': {'scalings': {'0.7': {'exceedances': {'0': {
        'phi_mm3': {'geometric_mean': 400.0}, 'statuses': ['converged'],
        'per_seed': [row(0.4, {'roll_acceleration': 0.05, 'heave_pose': 0.01}),
                     row(0.4, {'roll_acceleration': 0.10, 'heave_pose': 0.01})]}}}}}}
    lines = '\n'.join(sweep_module._hexapod_requirements(configurations))
    # requirements grow with sqrt(Phi): a share s at 400 mm^3 reaches the limit at 400 / s^2;
    # seeds 160 000 and 40 000 mm^3, geometric mean 80 000
    assert re.search(r'\| suspension_solid_clc \| 400 \| roll_acceleration 7.5% \| '
                     r'8e\+04 \(roll_acceleration\) \|', lines)


def test_the_report_can_be_rebuilt_from_a_saved_document(tmp_path, capsys):
    result = run_task(fake_task(), None, evaluator=fake_evaluator([]))
    document = aggregate([result])
    saved = tmp_path / 'sweep.json'
    saved.write_text(json.dumps(document))
    args = parse('--from-json', str(saved), '--report', str(tmp_path / 'r.md'), '--no-tables')
    assert args.func(args) == 0
    assert '## Table 9-1' in (tmp_path / 'r.md').read_text()
    other = tmp_path / 'other.json'
    other.write_text('{"format": "something else"}')
    args = parse('--from-json', str(other))
    assert args.func(args) == 1
    assert "not a sweep document (format 'something else'" in capsys.readouterr().out
