"""One backend lifecycle (issue #16): the embedded defaults build on plantorv.backend.Backend, so
construct ≠ connect, setup()/close() are idempotent and `with` works, without no-op copies of their own."""

from __future__ import annotations

import pytest

from plantorv import registry
from plantorv.backend import Backend


@pytest.mark.parametrize("kind", ["segmenter", "annotator", "depth", "goal-parser"])
def test_the_embedded_default_of_each_kind_has_the_one_lifecycle(kind: str) -> None:
    cls = registry.load(kind, registry.default_name(kind))
    assert issubclass(cls, Backend)
    assert "setup" not in vars(cls) and "close" not in vars(cls)  # the base's, not a copied no-op
    assert cls.check_available() is None
    with cls() as backend:
        backend.setup()  # idempotent
    backend.close()


def test_robots_share_the_lifecycle_and_stop_when_a_with_block_raises() -> None:
    """Robots are Backends too: setup() connects (once), close() releases, `with` does both and stops the
    arm when the block raises."""
    from plantorv.execution.mock import MockRobot

    robot = MockRobot()
    assert isinstance(robot, Backend) and not robot.connected
    with pytest.raises(RuntimeError), robot:
        assert robot.connected
        robot.setup()  # idempotent: still one connection
        raise RuntimeError("boom")
    assert not robot.connected
    assert robot.commands and robot.commands[-1].startswith("stop")
    robot.close()  # idempotent


def test_no_class_speaks_another_lifecycle_word() -> None:
    """No public ``connect()`` / ``open()`` methods left beside setup()/close() (the house's one vocabulary)."""
    import ast
    from pathlib import Path

    root = Path(registry.__file__).parent
    offenders = [f"{p.relative_to(root)}:{f.lineno} {c.name}.{f.name}"
                 for p in root.rglob("*.py") for c in ast.walk(ast.parse(p.read_text(encoding="utf-8")))
                 if isinstance(c, ast.ClassDef)
                 for f in c.body if isinstance(f, ast.FunctionDef) and f.name in ("connect", "open", "teardown")]
    assert not offenders, offenders


def test_vlm_annotators_judge_availability_by_the_options_given(monkeypatch: pytest.MonkeyPatch) -> None:
    """No key in the environment: the public endpoint is unavailable (naming the variable), a local
    endpoint needs none, and --api-key-env names the variable that is looked at."""
    from plantorv.perception.base import BackendOptions

    for var in ("OPENAI_API_KEY", "ANTHROPIC_API_KEY", "MY_KEY"):
        monkeypatch.delenv(var, raising=False)
    local = BackendOptions(endpoint="http://127.0.0.1:9/v1")
    for name, var in (("openai", "OPENAI_API_KEY"), ("anthropic", "ANTHROPIC_API_KEY"), ("vlm-only", "OPENAI_API_KEY")):
        spec = registry.get_spec("annotator", name)
        assert var in (registry.availability(spec) or ""), name
        assert registry.availability(spec, local) is None, name
        named = BackendOptions(endpoint="http://127.0.0.1:9/v1", api_key_env="MY_KEY")
        assert "MY_KEY" in (registry.availability(spec, named) or ""), name
        monkeypatch.setenv("MY_KEY", "k")
        assert registry.availability(spec, named) is None, name
        monkeypatch.delenv("MY_KEY")


def test_every_backend_declares_what_it_needs_and_gives(monkeypatch: pytest.MonkeyPatch) -> None:
    """Capabilities come from one vocabulary; an embedded backend runs with no options, one that needs a
    network endpoint, a key or model files does not (in an environment without them)."""
    from plantorv.errors import UnknownBackendError

    for var in ("OPENAI_API_KEY", "ANTHROPIC_API_KEY", "PLANTORV_SAM_MODEL_DIR", "PLANTORV_DEPTH_MODEL_DIR",
                "PLANTORV_SEGMENTATION_ENDPOINT"):
        monkeypatch.delenv(var, raising=False)
    for spec in registry.specs():
        caps = set(spec.capabilities)
        assert caps and caps <= registry.CAPABILITIES, spec
        if spec.default:
            assert "embedded" in caps, spec
        if "embedded" in caps:
            assert registry.availability(spec) is None, spec
        if caps & {"model-files", "api-key"} and spec.kind != "robot":
            assert registry.availability(spec) is not None, spec
    with pytest.raises(UnknownBackendError, match="unknown capabilities teleport"):
        registry.register(registry.BackendSpec("robot", "x", "m", "C", "s", capabilities=("teleport",)))


def test_every_registered_backend_builds_on_the_one_base() -> None:
    """Segmenters, annotators, depth sources, planners, goal parsers and robots alike: one base class, so
    setup()/close() and `with` mean the same everywhere."""
    for spec in registry.specs():
        try:
            cls = registry.load(spec.kind, spec.name)
        except Exception:  # an optional engine not installed here: its listing says why
            continue
        assert issubclass(cls, Backend), spec


def test_concept_http_and_the_llm_parser_judge_availability_by_the_options_given(monkeypatch: pytest.MonkeyPatch) -> None:
    from plantorv.perception.base import BackendOptions

    for var in ("OPENAI_API_KEY", "ANTHROPIC_API_KEY", "PLANTORV_SEG_ENDPOINT", "PLANTORV_LLM_ENDPOINT",
                "PLANTORV_LLM_API_KEY", "MY_KEY"):
        monkeypatch.delenv(var, raising=False)
    seg = registry.get_spec("segmenter", "concept-http")
    assert "segmentation server" in (registry.availability(seg, BackendOptions()) or "")
    fixed = BackendOptions(extra={"seg_endpoint": "http://127.0.0.1:9", "concepts": "red block;tray"})
    assert registry.availability(seg, fixed) is None  # no inventory VLM to ask: no key needed
    inventory = BackendOptions(extra={"seg_endpoint": "http://127.0.0.1:9"})
    assert "OPENAI_API_KEY" in (registry.availability(seg, inventory) or "")  # the public VLM needs its key
    local_vlm = BackendOptions(endpoint="http://127.0.0.1:8/v1", extra={"seg_endpoint": "http://127.0.0.1:9"})
    assert registry.availability(seg, local_vlm) is None
    llm = registry.get_spec("goal-parser", "llm")
    assert "no endpoint or API key" in (registry.availability(llm, {}) or "")
    assert registry.availability(llm, {"endpoint": "http://127.0.0.1:9/v1"}) is None
    assert "MY_KEY" in (registry.availability(llm, {"endpoint": "http://127.0.0.1:9/v1", "api_key_env": "MY_KEY"}) or "")
