"""The automatic settings (core/auto.py): deterministic, reported, overridden by any explicit
setting; the relative clamp; the memory guard."""
import dataclasses

import numpy as np
import pytest

import manylights as ml
from manylights import auto, memory

import hard_scenes
from scenes import cornell_scene


def test_defaults_are_automatic_deterministic_and_reported():
    scene = cornell_scene(16, 16)
    a = ml.render(scene, ml.Settings(bounces=2, lights=3000)).stats
    b = ml.render(scene, ml.Settings(bounces=2, lights=3000)).stats
    assert a["automatic"] == b["automatic"]
    assert a["automatic"]["method"] == a["method"] == "lightcuts"
    assert set(a["automatic"]) == {"method", "indirect_fraction", "clamp", "compensation"}
    assert a["settings"]["clamp"] == a["automatic"]["clamp"] > 0  # what was chosen is what ran
    full = ml.render(scene, ml.Settings()).stats  # nothing set: the budget is chosen too
    assert full["automatic"]["lights"] == auto.BUDGET["lightcuts"][1]  # bounces 0: direct light only
    assert full["automatic"]["indirect_fraction"] == 0.0


def test_an_explicit_setting_always_wins():
    scene = cornell_scene(16, 16)
    st = ml.render(scene, ml.Settings(method="mrcs", lights=2000, bounces=2, indirect_fraction=0.5, clamp=0.0,
                                      compensation=0, rows=30, columns=60)).stats
    assert st["automatic"] == {} and st["method"] == "mrcs"
    assert st["settings"]["clamp"] == 0.0 and st["settings"]["indirect_fraction"] == 0.5
    assert abs(st["vpls"] - 1000) < 150


def test_the_pilot_sends_a_room_lit_through_a_window_to_mrcs():
    """Sun and sky through a window: lightcuts' pilot cut runs to the maximum (measured 952 of
    1 000 at 20K lights, 91% of it occluded; auto.PILOT_FULL is 80%), so MRCS renders and says
    why; the Cornell box keeps lightcuts (test above)."""
    scene = hard_scenes.window_room(24, 18)
    a = ml.render(scene, ml.Settings(bounces=2, lights=20000)).stats
    assert a["method"] == a["automatic"]["method"] == "mrcs"
    assert "pilot pixels" in a["automatic"]["method_reason"] and "occluded" in a["automatic"]["method_reason"]
    assert a["automatic"] == ml.render(scene, ml.Settings(bounces=2, lights=20000)).stats["automatic"]
    pinned = ml.render(scene, ml.Settings(method="lightcuts", bounces=2, lights=20000)).stats
    assert pinned["method"] == "lightcuts" and "method" not in pinned["automatic"]

def test_brute_force_is_never_clamped_automatically():
    st = ml.render(cornell_scene(12, 12), ml.Settings(method="brute", lights=1000, bounces=1)).stats
    assert st["automatic"]["clamp"] == 0.0 and st["automatic"]["compensation"] == 0


def test_relative_clamp_follows_the_vpl_density_so_its_region_shrinks():
    """One VPL may give at most CLAMP_RATIO × the flux density of the VPLs near it: as a cos/d²
    bound that is ∝ the local VPL density, so it doubles when the VPLs do (the clamped radius
    falls as 1/√N) and is higher where VPLs crowd (a sunlit patch) than where they are sparse."""
    rng = np.random.default_rng(5)
    plane = lambda n, side: np.column_stack([rng.random(n) * side, rng.random(n) * side,
                                             np.zeros(n)])  # noqa: E731
    c1 = np.median(auto.local_clamp(plane(20_000, 2.0)))
    c2 = np.median(auto.local_clamp(plane(40_000, 2.0)))
    assert 1.7 < c2 / c1 < 2.3
    # the density of 20 000 VPLs on 4 m² is 5 000 per m²: the bound is π·β·density up to the
    # groups' boxes (a run of 16 in Morton order spans more than its share: measured 0.64×)
    assert 0.4 <= c1 / (auto.CLAMP_RATIO * np.pi * 5000) < 1.5
    mixed = np.concatenate([plane(10_000, 0.5), plane(10_000, 4.0) + [5, 0, 0]])
    c = auto.local_clamp(mixed)
    assert np.median(c[:10_000]) > 20 * np.median(c[10_000:])  # 64× denser there
    assert auto.local_clamp(np.zeros((0, 3))).shape == (0,)
    assert np.all(np.isfinite(auto.local_clamp(np.zeros((50, 3)))))  # coincident VPLs


def test_a_vpl_brighter_than_its_neighbours_is_bounded_by_their_mean_flux():
    """The irradiance one VPL may give is bounded by the flux density of the VPLs near it — their
    mean flux times their density. Bounded by its own flux instead, a VPL 3.7× brighter than its
    neighbours, 4 mm from the kitchen's wall, lit the wall under it 29× too bright (seed 2: one
    pixel 9.3 against 0.32, relative RMSE 5.35%; with the group's mean 4.6 and 3.41%). Here: VPLs
    on a plane, one in a hundred 4× as bright; I_j × clamp_j, the most each may give, is the
    group's mean flux times the density for every VPL (the bright ones' 0.30× what their own
    gave: (15 + 4) / 16 / 4), and the clamps without luminances are the density's as before."""
    rng = np.random.default_rng(3)
    n = 20_000
    pos = np.column_stack([rng.random(n) * 2, rng.random(n) * 2, np.zeros(n)])
    luma = np.ones(n)
    bright = rng.choice(n, n // 100, replace=False)
    luma[bright] = 4.0
    own = auto.local_clamp(pos)
    density, order, starts = auto.local_density(pos)
    assert np.allclose(own, auto.CLAMP_RATIO * np.pi * density, rtol=1e-6)
    mean = auto.local_clamp(pos, luma=luma)
    group = np.empty(n, np.int64)
    group[order] = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, n)))
    group_mean = np.bincount(group, luma) / np.bincount(group)
    assert np.allclose(luma * mean, own * group_mean[group], rtol=1e-5)
    assert np.median(mean[bright] / own[bright]) == pytest.approx(19 / 64, rel=0.02)
    # MRCS draws its representatives ∝ their light and bounds each by its cluster instead
    s = ml.Settings(method="mrcs", lights=1000, bounces=1, clamp=None, compensation=None)
    _, with_luma = auto.resolve_clamp(cornell_scene(8, 8), s, pos, {}, luma)
    assert np.array_equal(with_luma, auto.resolve_clamp(cornell_scene(8, 8), s, pos, {})[1])


def test_compensation_finds_the_clamp_a_vpl_would_have_had_where_its_ray_lands():
    """Compensation gives back what the clamp took at the surfaces its rays hit; with per-VPL
    clamps that is the clamp of the VPLs there (`auto.clamp_field`), not the scene's median: on
    uplit_room (8 compensation rays, seed 0) the median gave 7.20% relative RMSE and 0.109% of
    pixels off, the local clamp 7.07% and 0.103%. Here a dense and a sparse patch (64× apart):
    points on each get that patch's clamp."""
    rng = np.random.default_rng(2)
    dense = np.column_stack([rng.random(20_000) * 0.5, rng.random(20_000) * 0.5, np.zeros(20_000)])
    sparse = np.column_stack([rng.random(20_000) * 4 + 5, rng.random(20_000) * 4, np.zeros(20_000)])
    pos = np.concatenate([dense, sparse])
    own = auto.local_clamp(pos)
    at = auto.clamp_field(pos)
    probe_d = np.column_stack([rng.random(500) * 0.5, rng.random(500) * 0.5, np.zeros(500)])
    probe_s = np.column_stack([rng.random(500) * 4 + 5, rng.random(500) * 4, np.zeros(500)])
    assert np.median(at(probe_d)) == pytest.approx(np.median(own[:20_000]), rel=0.3)
    assert np.median(at(probe_s)) == pytest.approx(np.median(own[20_000:]), rel=0.3)
    assert np.all(np.isfinite(at(np.array([[100.0, 100, 100], [-100, -100, -100]]))))  # outside: clamped


def test_compensation_only_where_the_clamped_region_is_wide():
    scene = cornell_scene(8, 8)
    s = ml.Settings(method="lightcuts", lights=1000, bounces=1, clamp=None, compensation=None)
    rng = np.random.default_rng(1)
    wall = lambda n: np.column_stack([rng.random(n) * 2 - 1, np.ones(n), rng.random(n) * 2])  # noqa: E731
    few, _ = auto.resolve_clamp(scene, s, wall(40), {})  # a clamp radius of a large share of the box
    many, per_vpl = auto.resolve_clamp(scene, s, wall(300_000), {})
    assert few.compensation == auto.COMPENSATION_RAYS and many.compensation == 0
    assert many.clamp == pytest.approx(np.median(per_vpl), rel=1e-3)
    brute, none = auto.resolve_clamp(scene, dataclasses.replace(s, method="brute"), wall(100), {})
    assert brute.clamp == 0 and none is None


def test_memory_guard_refuses_an_absurd_budget_before_allocating():
    scene = cornell_scene(8, 8)
    with pytest.raises(ml.RenderError, match=r"GiB of memory.*lower the light budget"):
        ml.render(scene, ml.Settings(method="lightcuts", lights=10**10))
    need = memory.estimate(scene, ml.Settings(method="mrcs", lights=10**6, rows=300))
    assert need > 10**6 * 300 * 4  # MRCS keeps a rows × lights matrix


def test_a_border_gets_the_full_frames_choice_and_pixels():
    """The pilot samples the whole frame, so a render border chooses as the full frame does and
    its pixels are that region of the full frame."""
    s = cornell_scene(40, 32)
    full = ml.render(s, ml.Settings(lights=3000, bounces=1))
    s.border = (8, 6, 30, 22)
    part = ml.render(s, ml.Settings(lights=3000, bounces=1))
    assert part.stats["automatic"] == full.stats["automatic"]
    assert np.array_equal(part.rgb, full.rgb[6:22, 8:30])
