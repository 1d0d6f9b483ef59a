"""Depth sensor effects: statistics within bounds, each switch works, determinism per seed."""

from __future__ import annotations

import numpy as np
import pytest

from plantorv.sim.objects import PALETTE, SimObject
from plantorv.sim.render import RenderSettings, render
from plantorv.sim.rig import default_rig
from plantorv.sim.scenes import demo_world
from plantorv.sim.sensor import DepthEffects, apply_effects, flying_pixels, to_units
from plantorv.sim.world import World

ONLY = DepthEffects(noise=False, quantize=False, silhouettes=False, dropout=0.0, dark=False, grazing_loss=0.0)


def run(z: np.ndarray, effects: DepthEffects, refl: float = 0.6, seed: int = 0) -> np.ndarray:
    return apply_effects(z, np.full(z.shape, refl), np.ones(z.shape), effects, np.random.default_rng(seed))


@pytest.mark.parametrize("z0", [1.0, 2.0])
def test_noise_std_grows_with_distance_squared(z0: float) -> None:
    z = np.full((300, 300), z0)
    out = run(z, ONLY.model_copy(update={"noise": True}))
    expected = 1.5e-3 * z0**2
    assert out.std() == pytest.approx(expected, rel=0.05)
    assert abs(out.mean() - z0) < 1e-4


def test_quantisation_is_one_millimetre() -> None:
    out = run(np.full((50, 50), 1.0), ONLY.model_copy(update={"noise": True, "quantize": True}))
    mm = out * 1000
    assert np.allclose(mm, np.rint(mm), atol=1e-6)
    assert len(np.unique(np.rint(mm))) > 3  # noise survives rounding
    assert to_units(np.array([0.0, 0.8764, 1.2])).tolist() == [0, 876, 1200]


def test_dropout_fraction() -> None:
    out = run(np.full((400, 400), 1.0), ONLY.model_copy(update={"dropout": 0.05}))
    assert (out == 0).mean() == pytest.approx(0.05, abs=0.005)


def test_dark_surfaces_lose_many_but_not_all_pixels() -> None:
    fx = DepthEffects(noise=False, silhouettes=False, dropout=0.0, grazing_loss=0.0)
    z = np.full((300, 300), 1.0)
    black = (run(z, fx, refl=0.04) == 0).mean()
    assert 0.35 < black < 0.75  # 0.75 * (1 - 0.04/0.15) = 0.55 expected
    assert (run(z, fx, refl=0.6) == 0).mean() == 0.0
    assert (run(z, fx.model_copy(update={"dark": False}), refl=0.04) == 0).mean() == 0.0


def test_silhouettes_invalidate_both_sides_of_a_jump() -> None:
    z = np.full((10, 10), 1.0)
    z[:, 5:] = 0.9
    edge = flying_pixels(z, 0.012, 0.02)
    assert edge[:, 4].all() and edge[:, 5].all() and not edge[:, :4].any() and not edge[:, 6:].any()
    out = run(z, ONLY.model_copy(update={"silhouettes": True}))
    assert (out[:, 4:6] == 0).all() and (out[:, :4] > 0).all()
    smooth = np.tile(np.linspace(0.90, 0.95, 10), (10, 1))  # a tilted plane is not an edge
    assert not flying_pixels(smooth, 0.012, 0.02).any()


def test_out_of_range_and_no_surface_are_invalid() -> None:
    z = np.array([[np.inf, np.nan, 0.1, 1.0, 5.0]])
    out = run(z, ONLY)
    assert out.tolist() == [[0.0, 0.0, 0.0, 1.0, 0.0]]


def test_render_black_object_keeps_some_depth_and_seed_determinism() -> None:
    rig = default_rig(scale=0.3)
    w = World()
    w.add(SimObject(id="k", name="black box", kind="box", color="black", rgb=PALETTE["black"], size_m=(0.1, 0.08, 0.05)), 0.3, 0.0)
    s = RenderSettings(seed=5, aruco=False)
    a, b = render(w, rig, s), render(w, rig, s)
    assert np.array_equal(a.depth, b.depth) and np.array_equal(a.rgb, b.rgb)
    c = render(w, rig, s.model_copy(update={"seed": 6}))
    assert not np.array_equal(a.depth, c.depth)
    on_box = a.depth_hits.owner == 0
    valid = (a.depth[on_box] > 0).mean()
    assert 0.1 < valid < 0.8
    table = a.depth_hits.owner < 0
    assert (a.depth[table] > 0).mean() > 0.85


def test_noisy_render_stays_close_to_truth() -> None:
    rig = default_rig(scale=0.25)
    r = render(demo_world("trays"), rig, RenderSettings(seed=1, aruco=False))
    valid = r.depth > 0
    err = r.depth[valid] / 1000.0 - r.depth_true_m[valid]
    assert 0.8 < valid.mean() < 0.99
    z = r.depth_true_m[valid]
    normalised = err / np.hypot(1.5e-3 * z**2, 0.0005 / np.sqrt(3))  # noise model plus rounding
    assert np.abs(normalised).max() < 6.0
    assert np.std(normalised) == pytest.approx(1.0, abs=0.1)
