"""Exports of a compiled tree: unicode/ascii (with live status), Graphviz dot (PNG/SVG when graphviz
is installed) and BehaviorTree.CPP v4 XML that Groot opens."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from xml.etree import ElementTree as ET

import py_trees

from plantorv.errors import BackendUnavailableError, ExecutionError
from plantorv.execution.leaves import (
    ApplyEffects,
    CheckAtoms,
    ClockTimeout,
    MarkDone,
    RunMotion,
    WaitForAction,
    atoms_text,
)

FORMATS = ("unicode", "ascii", "dot", "xml", "png", "svg")


# py_trees' unicode symbols differ from its ascii ones only in the status marks, so an unticked tree printed
# the same either way; these use the behaviour-tree notation (→ sequence, ? fallback, ⇉ parallel).
UNICODE_SYMBOLS = {
    **py_trees.display.unicode_symbols,
    "sequence_with_memory": "Ⓜ→", "sequence_without_memory": "→", "selector_with_memory": "Ⓜ?",
    "selector_without_memory": "?", "parallel": "⇉", "decorator": "◇", "behaviour": "•",
}


def text_tree(root: py_trees.behaviour.Behaviour, *, ascii_only: bool = False, status: bool = True) -> str:
    # py_trees picks its symbols from sys.stdout's encoding as it was at import (ascii under a pipe or
    # pytest), so they are passed explicitly.
    symbols = py_trees.display.ascii_symbols if ascii_only else UNICODE_SYMBOLS
    return str(py_trees.display._generate_text_tree(root, show_status=status, symbols=symbols))


def dot_text(root: py_trees.behaviour.Behaviour) -> str:
    graph = py_trees.display.dot_tree(root)
    graph.set_name(_dot_id(root.name))  # py_trees names every graph "pastafarianism"
    return str(graph.to_string())


def _dot_id(name: str) -> str:
    ident = "".join(c if c.isalnum() else "_" for c in name).strip("_")
    return ident if ident and not ident[0].isdigit() else f"tree_{ident}"


def render_image(root: py_trees.behaviour.Behaviour, fmt: str) -> bytes:
    """PNG or SVG through graphviz's ``dot``; a clear error when it is not installed."""
    exe = shutil.which("dot")
    if exe is None:
        raise BackendUnavailableError(
            f"--format {fmt} needs graphviz's 'dot' program, which is not installed; "
            "install graphviz (apt-get install graphviz) or use --format dot and render elsewhere"
        )
    proc = subprocess.run([exe, f"-T{fmt}"], input=dot_text(root).encode(), capture_output=True, timeout=60, check=False)
    if proc.returncode != 0:
        raise ExecutionError(f"graphviz dot failed: {proc.stderr.decode(errors='replace').strip()[:200]}")
    return proc.stdout


# -- BehaviorTree.CPP v4 XML ------------------------------------------------------------------------
_CUSTOM_MODEL = {
    "CheckAtoms": ("Condition", ("atoms", "phase")),
    "ApplyEffects": ("Action", ("add", "delete")),
    "RunMotion": ("Action", ("action", "steps", "arm", "start", "duration")),
    "MarkDone": ("Action", ("action",)),
    "WaitForAction": ("Condition", ("action",)),
    "OverAll": ("Condition", ("atoms",)),
}


def _xml_node(b: py_trees.behaviour.Behaviour, parent: ET.Element) -> None:
    if isinstance(b, ClockTimeout):
        el = ET.SubElement(parent, "Timeout", name=b.name, msec=str(round(b.duration_s * 1000)))
        _xml_node(b.decorated, el)
    elif isinstance(b, py_trees.decorators.EternalGuard):
        # BT.CPP's idiom for a guard: a ReactiveSequence re-checks the condition before each tick.
        el = ET.SubElement(parent, "ReactiveSequence", name=b.name)
        ET.SubElement(el, "OverAll", name=f"{b.name} check", atoms=atoms_text(getattr(b, "over_all", ())))
        _xml_node(b.decorated, el)
    elif isinstance(b, py_trees.composites.Parallel):
        el = ET.SubElement(parent, "Parallel", name=b.name, success_count="-1", failure_count="1")
        for c in b.children:
            _xml_node(c, el)
    elif isinstance(b, py_trees.composites.Sequence):
        # Built-in nodes get only their own ports: BehaviorTree.CPP rejects undeclared attributes.
        el = ET.SubElement(parent, "SequenceWithMemory" if b.memory else "Sequence", name=b.name)
        for c in b.children:
            _xml_node(c, el)
    elif isinstance(b, py_trees.composites.Selector):
        el = ET.SubElement(parent, "Fallback", name=b.name)
        for c in b.children:
            _xml_node(c, el)
    elif isinstance(b, CheckAtoms):
        ET.SubElement(parent, "CheckAtoms", name=b.name, atoms=atoms_text(b.atoms), phase=b.phase)
    elif isinstance(b, ApplyEffects):
        ET.SubElement(parent, "ApplyEffects", name=b.name, add=atoms_text(b.add), delete=atoms_text(b.delete))
    elif isinstance(b, RunMotion):
        steps = "; ".join(f"{s.kind} {s.object}" + (f" {s.target_kind} {s.target}" if s.target else "") for s in b.action.steps)
        ET.SubElement(parent, "RunMotion", name=b.name, action=b.action.label(), steps=steps, arm=b.record.arm,
                      start=f"{b.action.start:g}", duration=f"{b.action.duration:g}")
    elif isinstance(b, MarkDone):
        ET.SubElement(parent, "MarkDone", name=b.name, action=str(b.record.index if b.record else ""))
    elif isinstance(b, WaitForAction):
        ET.SubElement(parent, "WaitForAction", name=b.name, action=str(b.index))
    else:
        ET.SubElement(parent, "AlwaysSuccess" if not b.children else "Sequence", name=b.name)


def bt_xml(root: py_trees.behaviour.Behaviour, tree_id: str = "Plan") -> str:
    """BehaviorTree.CPP v4 XML: the tree plus a TreeNodesModel declaring plantorv's leaves for Groot."""
    doc = ET.Element("root", BTCPP_format="4", main_tree_to_execute=tree_id)
    bt = ET.SubElement(doc, "BehaviorTree", ID=tree_id)
    _xml_node(root, bt)
    model = ET.SubElement(doc, "TreeNodesModel")
    for node_id, (kind, ports) in _CUSTOM_MODEL.items():
        el = ET.SubElement(model, kind, ID=node_id)
        for p in ports:
            ET.SubElement(el, "input_port", name=p)
    ET.indent(doc)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(doc, encoding="unicode") + "\n"


def export(root: py_trees.behaviour.Behaviour, fmt: str) -> str | bytes:
    if fmt == "unicode":
        return text_tree(root)
    if fmt == "ascii":
        return text_tree(root, ascii_only=True)
    if fmt == "dot":
        return dot_text(root)
    if fmt == "xml":
        return bt_xml(root)
    if fmt in ("png", "svg"):
        return render_image(root, fmt)
    raise ExecutionError(f"unknown tree format {fmt!r}; choose one of {', '.join(FORMATS)}")


def write_export(data: str | bytes, path: Path) -> None:
    from plantorv.io.atomic import write_bytes_atomic, write_text_atomic

    if isinstance(data, bytes):
        write_bytes_atomic(path, data)
    else:
        write_text_atomic(path, data)
