"""The house holds (issue #16): the package import graph stays inside the README's table, and no module of
plantorv imports back into a module that imports it (type-checking imports included)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "plantorv"
CORE = {"errors", "logs", "registry", "backend", "__init__", "__main__", "__version__"}


def _module(p: Path) -> str:
    parts = list(p.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(p: Path) -> set[str]:
    """Every plantorv module ``p`` names in an import, anywhere in the file."""
    out: set[str] = set()
    for n in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
        if isinstance(n, ast.Import):
            out |= {a.name for a in n.names}
        elif isinstance(n, ast.ImportFrom) and n.module and n.level == 0:
            out.add(n.module)
            out |= {f"{n.module}.{a.name}" for a in n.names}
    return {m for m in out if m.startswith("plantorv.")}


def _top_level_imports(p: Path) -> set[str]:
    """The plantorv modules ``p`` imports when it is imported (module body and TYPE_CHECKING blocks)."""
    out: set[str] = set()

    def visit(body: list[ast.stmt]) -> None:
        for n in body:
            if isinstance(n, ast.If) and "TYPE_CHECKING" in ast.unparse(n.test):
                visit(n.body)
            elif isinstance(n, ast.Import):
                out.update(a.name for a in n.names)
            elif isinstance(n, ast.ImportFrom) and n.module and n.level == 0:
                out.add(n.module)
                out.update(f"{n.module}.{a.name}" for a in n.names)

    visit(ast.parse(p.read_text(encoding="utf-8")).body)
    return {m for m in out if m.startswith("plantorv.")}


def _allowed() -> dict[str, set[str]]:
    text = (ROOT / "README.md").read_text(encoding="utf-8").split("## The house", 1)[1].split("\n## ", 1)[0]
    table: dict[str, set[str]] = {}
    for row in re.findall(r"^\| `(\w+)` \|[^|]*\| ([^|]*) \|$", text, flags=re.M):
        pkg, may = row
        table[pkg] = {"*"} if "every package" in may else {w.strip() for w in may.split(",") if w.strip() not in ("—", "")}
    return table


def test_the_package_graph_is_the_readmes() -> None:
    allowed = _allowed()
    assert {"model", "perception", "knowledge", "planning", "execution", "cli"} <= set(allowed), allowed
    wrong = []
    for p in PKG.rglob("*.py"):
        parts = p.relative_to(PKG).parts
        pkg = parts[0] if len(parts) > 1 else parts[0][:-3]
        if pkg in CORE:
            continue
        assert pkg in allowed, f"package {pkg} is not in the README's house table"
        for m in _imports(p):
            target = m.split(".")[1]
            if target != pkg and target not in CORE and "*" not in allowed[pkg] and target not in allowed[pkg]:
                wrong.append(f"{p.relative_to(ROOT)} imports {m} ({pkg} may import {sorted(allowed[pkg]) or 'nothing'})")
    assert not wrong, "\n".join(wrong)


def test_no_module_imports_back_into_its_importer() -> None:
    modules = {_module(p): p for p in PKG.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, p in modules.items():
        deps = set()
        for m in _top_level_imports(p):
            while m and m not in modules:
                m = m.rpartition(".")[0]
            if m and m != name and not name.startswith(f"{m}."):
                deps.add(m)
        graph[name] = deps
    # Tarjan's strongly connected components, iteratively
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    cycles: list[list[str]] = []
    counter = 0
    for start in graph:
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on.add(start)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    x = stack.pop()
                    on.discard(x)
                    comp.append(x)
                    if x == v:
                        break
                if len(comp) > 1:
                    cycles.append(sorted(comp))
    assert not cycles, f"import circles: {cycles}"


def test_no_package_reaches_into_another_ones_private_parts() -> None:
    """A module or name with a leading underscore is its package's own: no other package imports it."""
    wrong = []
    for p in PKG.rglob("*.py"):
        parts = p.relative_to(PKG).parts
        pkg = parts[0] if len(parts) > 1 else parts[0][:-3]
        for n in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if not (isinstance(n, ast.ImportFrom) and n.module and n.module.startswith("plantorv.") and n.level == 0):
                continue
            target = n.module.split(".")[1]
            if target == pkg or target in CORE:
                continue
            private = [seg for seg in n.module.split(".")[2:] if seg.startswith("_") and seg != "__init__"]
            private += [a.name for a in n.names if a.name.startswith("_")]
            if private:
                wrong.append(f"{p.relative_to(ROOT)}:{n.lineno} imports {', '.join(private)} from {n.module}")
    assert not wrong, "\n".join(wrong)
