"""Score a perceived scene against the synthetic world's ground truth (tests, benchmarks, reports).

Each ground-truth object is matched to the predicted mask with the highest IoU (≥ ``min_iou``), one to
one, largest ground-truth objects first. Errors are measured only for matched objects: grasp pixel vs
the projected top-face centre, grasp depth vs its axial depth (when the top-face centre is visible).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plantorv.model.frame import RGBDFrame
from plantorv.model.scene import Scene
from plantorv.sim.source import demo_source


@dataclass(frozen=True, slots=True)
class Match:
    gt_id: str
    gt_name: str
    pred_id: str | None
    iou: float
    tag_ok: bool
    grasp_px_err: float | None
    grasp_depth_err_mm: float | None


@dataclass(frozen=True, slots=True)
class Score:
    matches: tuple[Match, ...]

    @property
    def recall(self) -> float:
        return sum(m.pred_id is not None for m in self.matches) / max(len(self.matches), 1)

    @property
    def tag_accuracy(self) -> float:
        return sum(m.tag_ok for m in self.matches) / max(len(self.matches), 1)

    def errors(self, what: str) -> np.ndarray:
        vals = [getattr(m, what) for m in self.matches if getattr(m, what) is not None]
        return np.abs(np.asarray(vals, dtype=float))


def score(scene: Scene, truth: object, min_iou: float = 0.5) -> Score:
    """``truth``: a :class:`plantorv.sim.groundtruth.FrameTruth` (duck-typed to keep this module light)."""
    preds = [(o, o.mask.decode()) for o in scene.objects if o.mask is not None]
    used: set[str] = set()
    out: list[Match] = []
    gts = sorted(getattr(truth, "objects"), key=lambda g: -g.visible_px)  # noqa: B009
    for g in gts:
        if g.held or g.visible_px == 0:
            continue
        gm = g.mask.decode()
        best, best_iou = None, 0.0
        for o, pm in preds:
            if o.id in used:
                continue
            inter = int(np.logical_and(gm, pm).sum())
            if inter == 0:
                continue
            iou = inter / int(np.logical_or(gm, pm).sum())
            if iou > best_iou:
                best, best_iou = o, iou
        if best is None or best_iou < min_iou:
            out.append(Match(g.id, g.name, None, best_iou, False, None, None))
            continue
        used.add(best.id)
        px_err = depth_err = None
        if best.grasp_px is not None and g.top_center_px is not None:
            px_err = float(np.hypot(best.grasp_px[0] - g.top_center_px[0], best.grasp_px[1] - g.top_center_px[1]))
        if best.grasp_depth_mm is not None and g.top_depth_mm is not None:
            depth_err = float(best.grasp_depth_mm - g.top_depth_mm)
        out.append(Match(g.id, g.name, best.id, best_iou, best.tag.strip() == g.name.strip(), px_err, depth_err))
    return Score(tuple(out))


def render_demo(name: str, scale: float = 1.0, seed: int = 0) -> tuple[RGBDFrame, object, list[str], str]:
    """Render a sim demo: (frame, ground truth, labels, source string)."""
    from plantorv.sim.groundtruth import ground_truth
    from plantorv.sim.render import RenderSettings, render
    from plantorv.sim.rig import default_rig
    from plantorv.sim.scenes import demo_world

    world = demo_world(name)
    rig = default_rig(scale)
    settings = RenderSettings(seed=seed, aruco=False)
    result = render(world, rig, settings)
    source = demo_source(name)
    truth = ground_truth(world, rig, result, settings, frame=1, source=source)
    frame = RGBDFrame(rig=rig, rgb=result.rgb, depth=result.depth, name=f"demo-{name}")
    return frame, truth, world.labels, source
