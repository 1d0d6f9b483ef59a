"""Every third-party module the package imports is a declared dependency (issue #15: scipy was imported by
the default segmenter but not declared)."""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from importlib.metadata import packages_distributions
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# Optional backends (up-aries, onnx, ...) are imported through importlib by the registry and the engine
# table, which name their install command when missing; a plain import of one would need listing here.
OPTIONAL: set[str] = set()


def _imported_modules() -> set[str]:
    out: set[str] = set()
    for path in (ROOT / "plantorv").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                out |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                out.add(node.module.split(".")[0])
    return {m for m in out if m != "plantorv" and m not in sys.stdlib_module_names and m != "__future__"}


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def test_every_import_is_a_declared_dependency() -> None:
    declared = {_norm(re.split(r"[<>=!~;\[ ]", d, maxsplit=1)[0])
                for d in tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["dependencies"]}
    dists = packages_distributions()
    missing = []
    for module in sorted(_imported_modules() - OPTIONAL):
        names = {_norm(d) for d in dists.get(module, [])}
        if not names & declared:
            missing.append(f"{module} (from {', '.join(sorted(names)) or 'no installed distribution'})")
    assert not missing, f"imported but not declared in pyproject.toml: {missing}"
