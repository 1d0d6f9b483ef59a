"""Backend registry: (kind, name) → (module path, class name), imported only when used.

The table below is the single place where a backend is made known. Importing this module imports no
backend; :func:`load` imports one, and :func:`availability` says why one cannot load (missing package,
missing file, no endpoint) instead of dropping it silently. ``plantorv backends`` prints the table.

A backend class may define a classmethod ``check_available() -> str | None`` that returns a reason when
it cannot run here (e.g. an environment variable or a model file is missing); ``None`` means ready.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

from plantorv.errors import BackendUnavailableError, UnknownBackendError

KINDS = ("segmenter", "annotator", "depth", "goal-parser", "planner", "robot")


# What a backend declares it does and needs, shown by `plantorv backends` and checked by the tests:
# needs — "embedded" (nothing beyond the package), "network" (an HTTP endpoint), "api-key", "model-files"
# (--model-dir), "hardware" (moves a real robot), "optional-package"; gives — "masks", "tags", "boxes",
# "metric-depth", "temporal-plans", "multi-arm", "simulated-clock", "faults" (scripted failures).
CAPABILITIES = frozenset({"embedded", "network", "api-key", "model-files", "hardware", "optional-package", "masks",
                          "tags", "boxes", "metric-depth", "temporal-plans", "multi-arm", "simulated-clock", "faults"})


@dataclass(frozen=True, slots=True)
class BackendSpec:
    kind: str
    name: str
    module: str
    cls: str
    summary: str
    default: bool = False
    capabilities: tuple[str, ...] = ()


# kind, name, module, class, summary, default, capabilities. Later layers add their rows here.
_TABLE: tuple[BackendSpec, ...] = (
    BackendSpec("segmenter", "geometric", "plantorv.perception.segmenters.geometric", "GeometricSegmenter",
                "support plane + depth/colour edges; finds trays, blocks in trays, stacks (embedded)", True,
                capabilities=("embedded", "masks")),
    BackendSpec("annotator", "heuristic", "plantorv.perception.annotators.heuristic", "HeuristicAnnotator",
                "colour (CIELAB), shape and size from the mask and metric points; closed-list tags (embedded)", True,
                capabilities=("embedded", "tags")),
    BackendSpec("depth", "sensor", "plantorv.perception.depth_sensor", "SensorDepth",
                "the frame's depth registered into the colour image (embedded)", True,
                capabilities=("embedded", "metric-depth")),
    BackendSpec("planner", "auto", "plantorv.planning.backends", "AutoPlanner", "portfolio: LPG first, Tamer joins after 1 s (at once on tiny problems); first validated plan wins", True,
                capabilities=("embedded", "temporal-plans", "multi-arm")),
    BackendSpec("planner", "lpg", "plantorv.planning.backends", "LpgPlanner", "LPG-td via up-lpg (temporal plan parse fixed)",
                capabilities=("embedded", "temporal-plans", "multi-arm")),
    BackendSpec("planner", "lpg-quality", "plantorv.planning.backends", "LpgQualityPlanner", "LPG-td -quality: slower, shorter plans",
                capabilities=("embedded", "temporal-plans", "multi-arm")),
    BackendSpec("planner", "tamer", "plantorv.planning.backends", "TamerPlanner", "Tamer via up-tamer, bounded by a killable process",
                capabilities=("embedded", "temporal-plans", "multi-arm")),
    BackendSpec("planner", "aries", "plantorv.planning.backends", "AriesPlanner", "Aries via up-aries (optional, 85 MB)",
                capabilities=("optional-package", "temporal-plans")),
    BackendSpec("segmenter", "sam-onnx", "plantorv.perception.segmenters.sam_onnx", "SamOnnxSegmenter",
                "SAM-family automatic masks from user ONNX encoder+decoder files (--model-dir)",
                capabilities=("model-files", "masks")),
    BackendSpec("segmenter", "concept-http", "plantorv.perception.segmenters.concept_http", "ConceptHttpSegmenter",
                "VLM scene inventory, then a text-promptable segmentation server (e.g. SAM 3) over HTTP",
                capabilities=("network", "api-key", "masks", "tags")),
    BackendSpec("annotator", "openai", "plantorv.perception.vlm.annotators", "OpenAIAnnotator",
                "OpenAI-compatible chat completions (OpenAI, Azure, vLLM, Ollama) tags each mask",
                capabilities=("network", "api-key", "tags")),
    BackendSpec("annotator", "anthropic", "plantorv.perception.vlm.annotators", "AnthropicAnnotator",
                "Anthropic Messages API tags each mask",
                capabilities=("network", "api-key", "tags")),
    BackendSpec("annotator", "vlm-only", "plantorv.perception.vlm.vlm_only", "VlmOnlyAnnotator",
                "baseline: one VLM call gives tags, boxes and depths (replaces segmentation)",
                capabilities=("network", "api-key", "tags", "boxes", "metric-depth")),
    BackendSpec("depth", "onnx-mono", "plantorv.perception.depth_onnx", "OnnxMonoDepth",
                "metric monocular depth from a user ONNX model (Depth-Anything-style)",
                capabilities=("model-files", "metric-depth")),
    BackendSpec("goal-parser", "grammar", "plantorv.knowledge.grammar", "GrammarParser",
                "deterministic instruction grammar over the scene's symbols (embedded)", True,
                capabilities=("embedded",)),
    BackendSpec("goal-parser", "llm", "plantorv.knowledge.llm", "LLMGoalParser",
                "OpenAI-compatible or Anthropic LLM; answer schema-bound, clingo-checked, repaired",
                capabilities=("network", "api-key")),
    BackendSpec("robot", "sim", "plantorv.execution.sim_robot", "SimRobot",
                "kinematic UR3 + 2F-85 acting on the synthetic world (simulated clock)", True,
                capabilities=("embedded", "simulated-clock", "multi-arm")),
    BackendSpec("robot", "mock", "plantorv.execution.mock", "MockRobot",
                "the ur3 driver against fake ur_rtde modules and a fake 63352 gripper server (scripted faults)",
                capabilities=("embedded", "simulated-clock", "faults")),
    BackendSpec("robot", "ur3", "plantorv.execution.ur3", "UR3Robot",
                "real UR3 via ur_rtde + Robotiq 2F-85 on port 63352 (--robot ur3://HOST)",
                capabilities=("hardware", "network")),
)

_EXTRA: dict[tuple[str, str], BackendSpec] = {}


def register(spec: BackendSpec) -> None:
    """Add a backend at run time (plugins, tests). Replaces one of the same kind and name."""
    if spec.kind not in KINDS:
        raise UnknownBackendError(f"unknown backend kind {spec.kind!r}; kinds: {', '.join(KINDS)}")
    unknown = sorted(set(spec.capabilities) - CAPABILITIES)
    if unknown:
        raise UnknownBackendError(f"backend {spec.kind} {spec.name!r} declares unknown capabilities {', '.join(unknown)}; "
                                  f"known: {', '.join(sorted(CAPABILITIES))}")
    _EXTRA[(spec.kind, spec.name)] = spec


def specs(kind: str | None = None) -> list[BackendSpec]:
    """Every registered backend (of one kind), table order, run-time additions last."""
    merged: dict[tuple[str, str], BackendSpec] = {(s.kind, s.name): s for s in _TABLE}
    merged.update(_EXTRA)
    out = list(merged.values())
    return [s for s in out if kind is None or s.kind == kind]


def names(kind: str) -> list[str]:
    return [s.name for s in specs(kind)]


def default_name(kind: str) -> str:
    for s in specs(kind):
        if s.default:
            return s.name
    raise UnknownBackendError(f"no default {kind} backend is registered")


def get_spec(kind: str, name: str) -> BackendSpec:
    if kind not in KINDS:
        raise UnknownBackendError(f"unknown backend kind {kind!r}; kinds: {', '.join(KINDS)}")
    for s in specs(kind):
        if s.name == name:
            return s
    known = ", ".join(names(kind)) or "none"
    raise UnknownBackendError(f"unknown {kind} backend {name!r}; choose one of: {known}")


def load(kind: str, name: str) -> Any:
    """Import and return the backend class; a missing dependency becomes a one-line error."""
    spec = get_spec(kind, name)
    try:
        module = importlib.import_module(spec.module)
    except ImportError as exc:
        raise BackendUnavailableError(
            f"{kind} backend {name!r} cannot load: {exc}; install the missing package"
        ) from exc
    try:
        return getattr(module, spec.cls)
    except AttributeError as exc:
        raise BackendUnavailableError(
            f"{kind} backend {name!r}: module {spec.module} has no class {spec.cls}"
        ) from exc


def availability(spec: BackendSpec, options: Any = None) -> str | None:
    """``None`` when the backend can be used here, else the reason it cannot. A check that takes the run's
    options (``check_available(cls, options)``) sees them (``--model-dir``, ``--endpoint``); without
    options it looks at what the environment gives."""
    try:
        cls = load(spec.kind, spec.name)
    except BackendUnavailableError as exc:
        return str(exc)
    check = getattr(cls, "check_available", None)
    if callable(check):
        try:
            reason = check(options) if options is not None and takes_options(check) else check()
        except Exception as exc:  # a broken check must not break the listing
            return f"availability check failed: {exc}"
        return str(reason) if reason else None
    return None


def takes_options(check: Any) -> bool:
    """Does an availability check accept the run's options?"""
    import inspect

    try:
        return bool(inspect.signature(check).parameters)
    except (TypeError, ValueError):
        return False
