"""Human views of a plan: standard PDDL plan text, a plain-text timeline and a Gantt chart PNG (OpenCV)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from plantorv.io.atomic import write_atomic
from plantorv.model.plan import Plan, PlanAction

_LANE_H = 46
_LEFT = 90
_TOP = 30
_BOTTOM = 40
_COLOURS = [(66, 135, 245), (245, 166, 66), (80, 190, 120), (200, 90, 200), (90, 200, 220), (220, 90, 90)]


def pddl_plan_text(plan: Plan) -> str:
    """``start: (action args) [duration]`` lines, as VAL and most temporal planners print them."""
    lines = [f"; plantorv plan: domain {plan.domain}, engine {plan.engine}, makespan {plan.makespan:.3f}"]
    if plan.classical:  # a sequential plan: the actions in order, as classical planners and VAL write them
        return "\n".join([*lines, *(f"({' '.join((a.name, *a.parameters))})" for a in plan.actions)]) + "\n"
    for a in plan.actions:
        params = (plan.pddl_names.get(x, x) for x in a.parameters)  # the names problem.pddl gives them
        lines.append(f"{a.start:.4f}: ({' '.join((a.name, *params))}) [{a.duration:.4f}]")
    return "\n".join(lines) + "\n"


def timeline_text(plan: Plan) -> str:
    if not plan.actions:
        return "plan is empty: the goal already holds\n"
    width = max(len(a.label()) for a in plan.actions)
    rows = [f"{'start':>8} {'end':>8}  {'arm':<6} {'action':<{width}}  after"]
    preds: dict[int, list[int]] = {}
    for o in plan.orderings:
        preds.setdefault(o.after, []).append(o.before)
    for a in plan.actions:
        after = ",".join(f"#{p}" for p in sorted(preds.get(a.index, []))) or "-"
        rows.append(f"{a.start:8.2f} {a.end:8.2f}  {a.arm or '-':<6} {a.label():<{width}}  {after}  #{a.index}")
    rows.append(f"makespan {plan.makespan:.2f} s, {len(plan.actions)} actions, engine {plan.engine}")
    return "\n".join(rows) + "\n"


def gantt_image(plan: Plan, width: int = 1000) -> np.ndarray:
    """BGR image: one lane per arm, one bar per action, labelled, with a time axis."""
    import cv2

    arms = sorted({_lane(a) for a in plan.actions}) or ["arm1"]
    height = _TOP + _LANE_H * len(arms) + _BOTTOM
    img = np.full((height, width, 3), 255, np.uint8)
    span = max(plan.makespan, 1e-6)
    scale = (width - _LEFT - 20) / span
    font = cv2.FONT_HERSHEY_SIMPLEX
    for k, arm in enumerate(arms):
        y0 = _TOP + k * _LANE_H
        cv2.putText(img, arm, (8, y0 + _LANE_H // 2 + 5), font, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        cv2.line(img, (_LEFT, y0 + _LANE_H), (width - 10, y0 + _LANE_H), (220, 220, 220), 1)
    for a in plan.actions:
        k = arms.index(_lane(a))
        x0 = _LEFT + int(round(a.start * scale))
        x1 = max(x0 + 2, _LEFT + int(round(a.end * scale)) - 1)
        y0 = _TOP + k * _LANE_H + 6
        y1 = y0 + _LANE_H - 12
        colour = _COLOURS[a.index % len(_COLOURS)]
        cv2.rectangle(img, (x0, y0), (x1, y1), colour, -1)
        cv2.rectangle(img, (x0, y0), (x1, y1), (40, 40, 40), 1)
        label = a.parameters[1] if a.arm and len(a.parameters) > 1 else a.name
        (tw, _), _ = cv2.getTextSize(label, font, 0.35, 1)
        if tw < x1 - x0 - 4:
            cv2.putText(img, label, (x0 + 3, y1 - 8), font, 0.35, (0, 0, 0), 1, cv2.LINE_AA)
    axis_y = _TOP + _LANE_H * len(arms) + 8
    step = _nice_step(span)
    t = 0.0
    while t <= span + 1e-9:
        x = _LEFT + int(round(t * scale))
        cv2.line(img, (x, axis_y - 4), (x, axis_y + 2), (0, 0, 0), 1)
        cv2.putText(img, f"{t:g}", (x - 8, axis_y + 16), font, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
        t += step
    cv2.putText(img, f"{plan.domain} / {plan.engine}: makespan {plan.makespan:.1f} s", (_LEFT, 18), font, 0.5,
                (0, 0, 0), 1, cv2.LINE_AA)
    return img


def _lane(a: PlanAction) -> str:
    """An action's Gantt lane: its arm; in a user's domain (no arms), its first parameter — the agent
    (satellite, truck, rover) in most domains."""
    return a.arm or (a.parameters[0] if a.parameters else "-")


def _nice_step(span: float) -> float:
    raw = span / 10
    for s in (0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000):
        if s >= raw:
            return float(s)
    return float(int(raw) + 1)


def write_gantt(plan: Plan, path: str | Path) -> Path:
    import cv2

    img = gantt_image(plan)

    def _write(tmp: Path) -> None:
        ok, buf = cv2.imencode(".png", img)
        if not ok:
            raise OSError("PNG encoding failed")
        tmp.write_bytes(buf.tobytes())

    return write_atomic(path, _write)
