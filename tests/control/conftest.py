"""Fixtures of the controller tests: the synthesis and its designs, computed once a session."""

from __future__ import annotations

import pytest
from wmds_control.core.synthesis import SynthesisConfig, design_dof


@pytest.fixture(scope='session')
def synthesis() -> SynthesisConfig:
    return SynthesisConfig()


@pytest.fixture(scope='session')
def solid_designs(synthesis: SynthesisConfig) -> dict:
    """The tyre-sprung, solid-tyre designs of heave, roll and pitch (Table 7-1)."""
    return {dof: design_dof(synthesis, dof) for dof in ('heave', 'roll', 'pitch')}
