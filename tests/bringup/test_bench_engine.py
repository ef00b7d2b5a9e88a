"""The engine benchmark (wmds_bringup/bench_engine.py) and the target table of ``wmds bench``."""

from __future__ import annotations

import importlib

import pytest

from wmds_bringup.bench_engine import _solve_ivp_comparison
from wmds_bringup.cli_bench import TARGETS


def test_every_benchmark_target_names_a_suite_that_exists():
    for target in TARGETS:
        module, _, function = target.suite.partition(':')
        assert callable(getattr(importlib.import_module(module), function)), target.suite


@pytest.mark.slow
def test_the_road_response_agrees_with_solve_ivp_of_the_same_linear_model():
    result = _solve_ivp_comparison(4.0)
    # RK45 at rtol 1e-8 against the exact ZOH discretisation: the difference is the solver's
    # error (1e-5 relative measured over 10 s); 1e-3 would mean a different model
    assert result['relative_difference'] < 1e-3
    assert result['solve_ivp_evaluations'] > 4000     # the solver resolved every input step
    assert result['speed_ratio'] > 0.0
