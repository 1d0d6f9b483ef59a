"""unified-planning's tuning stack is not loaded by planning (:mod:`plantorv.planning.lazy_configspace`),
and works unchanged when something asks for it."""

from __future__ import annotations

import subprocess
import sys

SCRIPT = r"""
import sys
from plantorv.planning import engines
engines.preload(["lpg", "tamer"])
assert "scipy.stats" not in sys.modules, "ConfigSpace was imported"
from up_tamer.engine import EngineImpl
space = EngineImpl.get_configuration_space()
import ConfigSpace
assert type(space).__module__.startswith("ConfigSpace"), type(space)
assert isinstance(space, ConfigSpace.ConfigurationSpace)
from ConfigSpace import Float
assert callable(Float)
print("ok")
"""


def test_planning_imports_no_tuning_stack_and_the_stack_still_works() -> None:
    r = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stderr[-800:]
