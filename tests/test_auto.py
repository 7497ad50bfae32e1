"""The automatic settings (core/auto.py): deterministic, reported, overridden by any explicit
setting; the relative clamp; the memory guard."""
import math

import pytest

import manylights as ml
from manylights import auto, memory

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


def test_brute_force_is_never_clamped_automatically():
    st = ml.render(cornell_scene(12, 12), ml.Settings(method="brute", lights=1000, bounces=1)).stats
    assert st["automatic"]["clamp"] == 0.0 and st["automatic"]["compensation"] == 0


def test_relative_clamp_rises_with_the_budget_so_its_region_shrinks():
    """One VPL may give at most CLAMP_RATIO × the VPL set's mean irradiance: as a cos/d² bound
    that grows ∝ N, and the clamped radius falls as 1/√N."""
    scene = cornell_scene(8, 8)
    area = auto.surface_area(scene)
    assert area == pytest.approx(5 * 4 + 0.6 * 0.6)  # five walls of the box and the plate
    c1, c4 = auto.clamp_for(scene, 10_000), auto.clamp_for(scene, 40_000)
    assert c1 == pytest.approx(auto.CLAMP_RATIO * math.pi * 10_000 / area) and c4 == pytest.approx(4 * c1)
    assert auto.clamp_radius(scene, c4) == pytest.approx(auto.clamp_radius(scene, c1) / 2)
    assert auto.clamp_for(scene, 0) == 0.0


def test_compensation_only_where_the_clamped_region_is_wide():
    scene = cornell_scene(8, 8)
    s = ml.Settings(method="lightcuts", lights=1000, bounces=1, clamp=None, compensation=None)
    few = auto.resolve_clamp(scene, s, 20, {})  # 20 VPLs: a clamp radius of a large share of the box
    many = auto.resolve_clamp(scene, s, 300_000, {})
    assert few.compensation == auto.COMPENSATION_RAYS and many.compensation == 0


def test_memory_guard_refuses_an_absurd_budget_before_allocating():
    scene = cornell_scene(8, 8)
    with pytest.raises(ml.RenderError, match=r"GiB of memory.*lower the light budget"):
        ml.render(scene, ml.Settings(method="lightcuts", lights=10**10))
    need = memory.estimate(scene, ml.Settings(method="mrcs", lights=10**6, rows=300))
    assert need > 10**6 * 300 * 4  # MRCS keeps a rows × lights matrix
