"""ConfigSpace loaded on first use: unified-planning's engines import it for parameter tuning only.

``unified_planning.engines.engine`` and ``up_tamer.engine`` import ``ConfigSpace.ConfigurationSpace`` at
module level, for ``Engine.get_configuration_space`` (what tuning tools call). Importing ConfigSpace pulls
in ``scipy.stats`` and costs ~0.5 s in every process that plans — a tenth of the 5 s a ``solve`` may take.
:func:`install` registers a stand-in module: its ``ConfigurationSpace`` imports the real package when it
is first instantiated, and any other attribute asked of it (``from ConfigSpace import Float``) replaces the
stand-in with the real package and returns the real attribute. Nothing changes for code that uses it.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types
from typing import Any

NAME = "ConfigSpace"


def _real() -> types.ModuleType:
    if isinstance(sys.modules.get(NAME), _LazyModule):
        del sys.modules[NAME]
    return importlib.import_module(NAME)


class _LazyModule(types.ModuleType):
    def __getattr__(self, attr: str) -> Any:
        if attr.startswith("__"):
            raise AttributeError(attr)
        return getattr(_real(), attr)


class ConfigurationSpace:
    """Stands in for ``ConfigSpace.ConfigurationSpace`` until one is made."""

    def __new__(cls, *args: Any, **kwargs: Any) -> Any:
        return _real().ConfigurationSpace(*args, **kwargs)


def install() -> None:
    """Register the stand-in, unless ConfigSpace is loaded already or not installed."""
    if NAME in sys.modules or importlib.util.find_spec(NAME) is None:
        return
    module = _LazyModule(NAME, __doc__)
    module.ConfigurationSpace = ConfigurationSpace  # type: ignore[attr-defined]
    sys.modules[NAME] = module
