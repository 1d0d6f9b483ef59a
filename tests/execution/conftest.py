"""Execution fixtures (helpers live in execfixtures.py, so the name cannot clash with other conftests)."""

from __future__ import annotations

import pytest
from execfixtures import sort_world

from plantorv.sim.world import World


@pytest.fixture
def world() -> World:
    return sort_world()
