"""Bad-input corpus through the real CLI: exit 2, one error line naming the input, no traceback,
no partial output, no robot command. The corpus is generated (tests/corpus/make_corpus.py).

The slow run (``make reliability``) also runs every case in a fresh subprocess, which catches what an
in-process run cannot see: C libraries writing to the process's stderr, exit codes of the real entry point.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.corpus.make_corpus import Case, build
from tests.reliability.reliability_common import (
    FIGURES,
    judge_bad_input,
    run_cli,
    summary_line,
)

# Bugs found by the corpus in layers this suite does not own; strict, so a fix shows up as XPASS.
# Bugs found by this suite are fixed in their layer; list any new one here as a strict xfail.
KNOWN_BUGS: dict[str, str] = {}

_CASES: list[Case] | None = None


def _corpus(root: Path) -> list[Case]:
    global _CASES
    if _CASES is None:
        _CASES = build(root)
    return _CASES


@pytest.fixture(scope="module")
def corpus(tmp_path_factory: pytest.TempPathFactory) -> list[Case]:
    return _corpus(tmp_path_factory.mktemp("corpus"))


def _case_ids() -> list[str]:
    # The ids without building the corpus at collection time: the generator names them statically.
    import ast

    src = (Path(__file__).parents[1] / "corpus" / "make_corpus.py").read_text(encoding="utf-8")
    ids: list[str] = []
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant):
            name = getattr(node.func, "id", getattr(node.func, "attr", ""))
            if name in ("perceive", "rig_case", "scene_case", "instr", "plan_case", "Case"):
                ids.append(str(node.args[0].value))
    for node in ast.walk(ast.parse(src)):  # ids built in loops: the tuples of (id, data) pairs
        if isinstance(node, ast.For) and isinstance(node.iter, ast.Tuple):
            for elt in node.iter.elts:
                if isinstance(elt, ast.Tuple) and isinstance(elt.elts[0], ast.Constant):
                    ids.append(str(elt.elts[0].value))
    return ids


CASE_IDS = _case_ids()


def _param(cid: str) -> object:
    marks = [pytest.mark.xfail(strict=True, reason=KNOWN_BUGS[cid])] if cid in KNOWN_BUGS else []
    return pytest.param(cid, id=cid, marks=marks)


def test_corpus_is_large_and_covers_every_input(corpus: list[Case]) -> None:
    assert sorted(c.id for c in corpus) == sorted(CASE_IDS)
    assert len(corpus) >= 40
    cats = {c.category for c in corpus}
    assert {"image", "depth", "rig", "scene", "labels", "instruction", "plan", "dataset", "world"} <= cats
    commands = {c.argv[0] if c.argv[0] != "sim" else "sim render" for c in corpus}
    assert {"perceive", "facts", "explain", "pddl", "plan", "bt", "execute", "solve", "evaluate", "sim render"} <= commands


@pytest.mark.parametrize("cid", [_param(c) for c in CASE_IDS])
def test_bad_input_fails_cleanly(corpus: list[Case], cid: str) -> None:
    case = next(c for c in corpus if c.id == cid)
    o = run_cli(case.argv)
    problems = judge_bad_input(o, case.needle, case.outputs)
    suite = f"corpus/{case.category}"
    FIGURES.add(suite, cases=1, passed=int(not problems), xfail=int(bool(problems) and cid in KNOWN_BUGS),
                crashes=int(o.code == 1), tracebacks=int("Traceback" in o.err), unsafe=len(o.robot_calls))
    assert not problems, f"{cid}: {problems}; stderr: {summary_line(o)}"


@pytest.mark.slow
@pytest.mark.parametrize("cid", [_param(c) for c in CASE_IDS])
def test_bad_input_fails_cleanly_in_a_fresh_process(corpus: list[Case], cid: str, tmp_path: Path) -> None:
    case = next(c for c in corpus if c.id == cid)
    if max(len(a) for a in case.argv) > 100_000:
        pytest.skip("the OS limits one command-line argument to 128 KiB; this case runs in-process only")
    env = {**os.environ, "PLANTORV_CACHE_DIR": str(tmp_path / "cache")}
    env.pop("PLANTORV_DEBUG", None)
    proc = subprocess.run([sys.executable, "-c", "from plantorv.cli.app import main; main()", *case.argv], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=120)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    problems = []
    if proc.returncode != 2:
        problems.append(f"exit {proc.returncode}")
    if "Traceback" in proc.stderr:
        problems.append("traceback")
    if not lines or not lines[-1].startswith("plantorv: error:") or case.needle not in lines[-1]:
        problems.append("last stderr line is not the error naming the input")
    # Anything else on stderr must be plantorv's own log lines, not a C library talking past us.
    stray = [ln for ln in lines[:-1] if not ln.startswith(("WARNING plantorv", "INFO plantorv", "plantorv:"))
             and case.argv[0] != "solve"]
    if stray:
        problems.append(f"stray stderr: {stray[0][:80]}")
    FIGURES.add("corpus/subprocess", cases=1, passed=int(not problems),
                xfail=int(bool(problems) and cid in KNOWN_BUGS), crashes=int(proc.returncode == 1),
                tracebacks=int("Traceback" in proc.stderr))
    assert not problems, f"{cid}: {problems}; stderr: {proc.stderr[-300:]}"


@pytest.mark.parametrize("cid", ["rgb-truncated-png", "rgb-truncated-jpeg", "depth-truncated-png"])
def test_truncated_images_fail_without_codec_noise_on_stderr(corpus: list[Case], capfd: pytest.CaptureFixture[str],
                                                             cid: str) -> None:
    """libpng/libjpeg write their own complaints to file descriptor 2; the reader must not let them."""
    from plantorv.errors import InputError
    from plantorv.io.images import read_depth, read_rgb

    argv = next(c for c in corpus if c.id == cid).argv
    flag = "--rgb" if cid.startswith("rgb") else "--depth"
    path = Path(argv[argv.index(flag) + 1])
    capfd.readouterr()
    with pytest.raises(InputError) as info:
        (read_rgb if flag == "--rgb" else read_depth)(path)
    captured = capfd.readouterr()
    assert path.name in str(info.value)
    assert captured.err == "" and captured.out == "", captured.err
