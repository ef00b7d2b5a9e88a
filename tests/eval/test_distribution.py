"""Whole-run quantiles in fixed memory (wmds_eval.core.distribution)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from wmds_eval.core import vibration as v
from wmds_eval.core.distribution import DistributionError, LogHistogram

LEVELS = (0.0, 0.001, 0.25, 0.5, 0.9, 0.99, 0.999, 1.0)


def _relative_bound(resolution: float) -> float:
    """The documented error bound: half a bin (geometric centre), sqrt(1 + r) - 1."""
    return math.sqrt(1.0 + resolution) - 1.0


@pytest.mark.parametrize('resolution', [1e-3, 1e-2, 0.2])
@pytest.mark.parametrize('blocks', [1, 7, 500])
def test_quantiles_match_numpy_within_half_a_bin(resolution: float, blocks: int) -> None:
    rng = np.random.default_rng(11)
    values = rng.lognormal(mean=-4.0, sigma=2.0, size=20_001)  # seven decades, like a TVV
    histogram = LogHistogram(resolution)
    for block in np.array_split(values, blocks):
        histogram.add(block)
    exact = np.quantile(values, LEVELS)
    approximate = np.array(histogram.quantiles(LEVELS))
    # The bound is a property of the method, not a tuned tolerance; 1e-12 covers the rounding
    # of the bin index near an edge.
    np.testing.assert_array_less(np.abs(approximate / exact - 1.0),
                                 _relative_bound(resolution) + 1e-12)
    assert approximate[0] == values.min() and approximate[-1] == values.max()
    assert histogram.count == values.size


def test_the_error_bound_is_reached_not_just_respected() -> None:
    # A check that cannot fail would pass with exact quantiles too: with 10 % bins and values
    # spread over a decade, the median is off by a visible fraction of the bound.
    values = np.linspace(1.0, 10.0, 1001)
    histogram = LogHistogram(0.1)
    histogram.add(values)
    median = histogram.quantiles([0.5])[0]
    error = abs(median / np.median(values) - 1.0)
    assert 1e-4 < error <= _relative_bound(0.1)


def test_values_below_the_floor_and_above_the_ceiling() -> None:
    histogram = LogHistogram(1e-3, floor=1e-6, ceiling=1e3)
    histogram.add([0.0, 0.0, 1e-9, 5e4, 1e6])
    assert histogram.quantiles([0.0, 1.0]) == [0.0, 1e6]
    # Order statistic 2 (1e-9) is in the underflow bin: represented within the floor.
    assert abs(histogram.quantiles([0.5])[0] - 1e-9) <= 1e-6
    # Order statistic 3 (5e4) lies above the ceiling: represented by the maximum.
    assert histogram.quantiles([0.75])[0] == 1e6


def test_one_sample_and_no_sample() -> None:
    histogram = LogHistogram()
    assert all(math.isnan(q) for q in histogram.quantiles(LEVELS))
    histogram.add(0.25)
    assert histogram.quantiles(LEVELS) == [0.25] * len(LEVELS)


def test_memory_is_fixed_by_the_settings() -> None:
    histogram = LogHistogram(1e-3)
    before = histogram.nbytes
    histogram.add(np.random.default_rng(1).uniform(0.0, 10.0, 100_000))
    assert histogram.nbytes == before < 400_000  # documented: 0.39 MB per quantity


@pytest.mark.parametrize(('values', 'message'), [
    ([0.1, math.nan], 'finite'), ([math.inf], 'finite'), ([0.1, -1e-3], 'non-negative')])
def test_bad_samples_are_rejected(values: list[float], message: str) -> None:
    histogram = LogHistogram()
    with pytest.raises(DistributionError, match=message):
        histogram.add(values)
    assert histogram.count == 0


@pytest.mark.parametrize(('kwargs', 'message'), [
    ({'relative_resolution': 0.0}, 'relative_resolution'),
    ({'relative_resolution': math.nan}, 'relative_resolution'),
    ({'floor': 1.0, 'ceiling': 1.0}, 'floor'), ({'floor': -1.0}, 'floor')])
def test_bad_settings_are_rejected(kwargs: dict, message: str) -> None:
    with pytest.raises(DistributionError, match=message):
        LogHistogram(**kwargs)


def test_bad_levels_are_rejected() -> None:
    with pytest.raises(DistributionError, match='levels'):
        LogHistogram().quantiles([1.5])


def test_evaluator_quantiles_follow_the_per_sample_tvv() -> None:
    rng = np.random.default_rng(3)
    n = 30_000
    translational = rng.normal(0.0, 0.2, (n, 3)) + np.array([0.0, 0.0, 9.81])
    angular = np.cumsum(rng.normal(0.0, 1e-3, (n, 2)), axis=0)
    config = v.EvaluationConfig(quantiles=(0.1, 0.5, 0.9, 0.99, 1.0))
    result = v.evaluate_record(translational, angular, config)
    exact = np.quantile(result.running.total_vibration_value_mps2, config.quantiles)
    reported = np.array(list(result.statistics.tvv_quantiles.values()))
    np.testing.assert_array_less(np.abs(reported / exact - 1.0),
                                 _relative_bound(config.quantile_resolution) + 1e-12)
    assert reported[-1] == result.statistics.max_total_vibration_value_mps2
