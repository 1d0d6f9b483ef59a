"""Human-readable explanations: why each goal atom is in the goal, what holds now, what was left out."""

from __future__ import annotations

from plantorv.knowledge.checks import check_goal
from plantorv.knowledge.facts import KnowledgeBase
from plantorv.model.symbolic import Atom, Goal

_NOW = ("in", "on", "on_table", "at_region")


def _where(kb: KnowledgeBase, symbol: str) -> str:
    atoms = [a for a in kb.state.atoms if a.predicate in _NOW and a.args and a.args[0] == symbol]
    return ", ".join(str(a) for a in atoms) or "no support found (see inconsistent/2)"


def _geometry(kb: KnowledgeBase, symbol: str) -> str:
    try:
        o = kb.object_facts(symbol)
    except KeyError:
        return ""
    if o.center_mm is None or o.size_mm is None:
        return "no 3-D position"
    x, y, z = o.center_mm
    sx, sy, sz = o.size_mm
    frame = "base frame" if kb.frame.name == "base" else "table frame from the support plane"
    return f"centre ({x}, {y}, {z}) mm, size {sx}x{sy}x{sz} mm, bottom {z - sz // 2} mm ({frame})"


def grasp_reason(kb: KnowledgeBase, symbol: str) -> str:
    """Why an object is or is not graspable, in terms of the relations.lp tolerances."""
    d = set(kb.state.derived)
    if Atom(predicate="graspable", args=(symbol,)) in d:
        return "graspable"
    why = []
    c = kb.consts
    if Atom(predicate="fits_gripper", args=(symbol,)) not in d:
        o = kb.object_facts(symbol)
        fp = o.obj.footprint_m
        w = round(min(fp) * 1000) if fp else (min(o.size_mm[:2]) if o.size_mm else None)
        why.append(f"narrower side {w} mm > {c['gripper_open_mm'] - c['grip_margin_mm']} mm (2F-85 opening minus margin)")
    if Atom(predicate="depth_confident", args=(symbol,)) not in d:
        o = kb.object_facts(symbol)
        why.append(f"depth not confident (spread {o.obj.depth_spread_mm} mm > {c['max_spread_mm']} mm "
                   f"or confidence {o.obj.confidence:.2f} < {c['min_confidence_pct'] / 100:.2f})")
    if not any(a.predicate == "reachable" and a.args[0] == symbol for a in d):
        why.append("outside the arm's reach annulus")
    return "not graspable: " + "; ".join(why) if why else "not graspable"


def _room_line(kb: KnowledgeBase, tray: str) -> str:
    fp = kb.room_sizes.get(tray, kb.room_footprint_m)
    size = f"a {round(fp[0] * 1000)}x{round(fp[1] * 1000)} mm object" if fp else "one more object"
    if kb.rooms.get(tray):
        return f"{tray} has a free spot for {size} and the fingers (room)"
    inside = [x.args[0] for x in kb.state.atoms if x.predicate == "in" and x.args[1] == tray]
    held = f"; in it: {', '.join(inside)}, which must come out first" if inside else ""
    return f"{tray} has no free spot for {size} and the fingers{held}"


def _support_line(kb: KnowledgeBase, atom: Atom) -> str:
    if atom.predicate == "matching":
        o, t = atom.args
        co = kb.state.object(o).color
        return f"{atom} ← color({o},{co}), color({t},{co}) [relations.lp matching/2]"
    return str(atom)


def explain(kb: KnowledgeBase, goal: Goal) -> str:
    lines = [f"instruction: {goal.instruction}", f"parser: {goal.parser}"]
    if kb.state.frame == "camera":
        lines.append("frame: camera (table frame from the support plane; reach not checked)")
    if goal.resolved:
        lines.append("noun phrases:")
        for phrase, syms in goal.resolved.items():
            descr = []
            for s in syms.split(","):
                try:
                    o = kb.state.object(s)
                    descr.append(f"{s} (tag {o.tag!r}, {o.type}{', ' + o.color if o.color else ''})")
                except KeyError:
                    descr.append(s)
            lines.append(f"  {phrase!r} → {', '.join(descr)}")
    holds = set(kb.state.atoms)
    by_atom = {d.atom: d for d in goal.derivations}
    lines.append("goal atoms:")
    for a in goal.atoms:
        lines.append(f"  {a}   [{'already holds' if a in holds else 'to achieve'}]")
        d = by_atom.get(a)
        if d is not None:
            src = f" from {', '.join(repr(p) for p in d.phrases)}" if d.phrases else ""
            lines.append(f"    rule: {d.rule}{src}")
            for sup in d.support:
                lines.append(f"    because: {_support_line(kb, sup)}")
        subj = a.args[0] if a.args else ""
        if subj and subj in kb.table:
            lines.append(f"    now: {_where(kb, subj)}; {grasp_reason(kb, subj)}")
            lines.append(f"    geometry: {_geometry(kb, subj)}")
        if a.predicate == "in" and len(a.args) == 2 and a.args[1] in kb.rooms:
            lines.append(f"    tray: {_room_line(kb, a.args[1])}")
        if a.predicate == "at_region":
            try:
                r = kb.state.region(a.args[1])
                cx, cy, _ = r.center_m
                lines.append(f"    region: {r.symbol} centre ({cx:.3f}, {cy:.3f}) m, radius {r.radius_m * 1000:.0f} mm")
            except KeyError:
                pass
    if goal.left_out:
        lines.append("left out:")
        lines += [f"  {x}" for x in goal.left_out]
    issues = [i for i in check_goal(goal, kb.state) if i.kind != "satisfied"]
    other_notes = [n for n in goal.notes if n not in goal.left_out and not n.endswith("already holds")
                   and not any(n == i.message for i in issues)]
    if issues or other_notes:
        lines.append("notes:")
        lines += [f"  {i}" for i in issues]
        lines += [f"  {n}" for n in other_notes]
    bad = kb.derived("inconsistent")
    if bad:
        lines.append("scene integrity:")
        lines += [f"  {x}" for x in bad]
    return "\n".join(lines) + "\n"
