"""The embedded synthetic world: tabletop scenes, an RGB-D ray-caster, ground truth, demo scenes."""
