"""Execution fixtures (helpers live in execfixtures.py, so the name cannot clash with other conftests)."""

from __future__ import annotations

import pytest

from plantorv.sim.world import World
from tests.execution.execfixtures import sort_world


@pytest.fixture
def world() -> World:
    return sort_world()
