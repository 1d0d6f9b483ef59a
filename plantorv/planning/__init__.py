"""Planning layer: facts + goal → PDDL 2.1 durative problem → validated temporal plan."""

import warnings

# up-lpg imports pkg_resources (setuptools < 81 is declared for it), which warns on import on every run.
warnings.filterwarnings("ignore", message="pkg_resources is deprecated", category=UserWarning)

from plantorv.planning import lazy_configspace  # noqa: E402

lazy_configspace.install()  # unified-planning's tuning stack (SciPy's stats): ~0.5 s of every planning process
