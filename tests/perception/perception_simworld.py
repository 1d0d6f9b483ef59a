"""Render a simulator world, run the embedded pipeline on it and score it against the ground truth."""

from __future__ import annotations

from plantorv.evaluation.simscore import Score, score
from plantorv.model.frame import RGBDFrame
from plantorv.model.scene import Scene
from plantorv.perception.pipeline import perceive
from plantorv.sim.groundtruth import ground_truth
from plantorv.sim.render import RenderSettings, render
from plantorv.sim.rig import default_rig
from plantorv.sim.world import World


def perceive_world(world: World, scale: float, seed: int = 0) -> tuple[Score, Scene]:
    rig = default_rig(scale)
    settings = RenderSettings(seed=seed, aruco=False)
    res = render(world, rig, settings)
    truth = ground_truth(world, rig, res, settings)
    scene = perceive(RGBDFrame(rig=rig, rgb=res.rgb, depth=res.depth, name=world.name), labels=world.labels)
    return score(scene, truth), scene


def tags_by_object(sc: Score, scene: Scene) -> dict[str, str]:
    """Ground-truth id → the tag of the object matched to it ("" when none was)."""
    return {m.gt_id: (scene.get(m.pred_id).tag if m.pred_id else "") for m in sc.matches}
