"""Indirect light: instant-radiosity VPLs, their energy, determinism and clamping."""
import numpy as np
import pytest

import manylights as ml
from manylights import vpl
from manylights.lights import source_key
from manylights.materials import MaterialTable
from manylights.tracer import Tracer
from scenes import cornell_scene, quad


def furnace(albedo=0.5, emission=1.0, width=24, height=24):
    """The inside of a closed 2 m cube whose walls all emit `emission` and reflect `albedo`."""
    v = []
    c = [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1), (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)]
    for f in [(0, 1, 2, 3), (4, 7, 6, 5), (0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 4, 0)]:
        v += quad(*(c[i] for i in f))
    mats = ml.Materials.make([{"base_color": (albedo,) * 3, "emission": (emission,) * 3}])
    cam = np.eye(4)
    cam[:3, 3] = [0.1, 0.2, 0.3]
    return ml.Scene(np.array(v, float), None, np.zeros(12), mats, ml.Camera(matrix=cam, lens=20), width,
                    height)


def test_furnace_converges_to_the_geometric_series():
    s = furnace()
    B = 4
    f = ml.render(s, ml.Settings(method="brute", lights=20000, bounces=B, indirect_fraction=0.75))
    # Seen: emission (1) + direct reflection (ρ) + B bounces of VPL light: Σ_{k=0}^{B+1} ρ^k.
    want = sum(0.5 ** k for k in range(B + 2))
    got = f.rgb.mean()
    assert abs(got / want - 1) <= 0.02, (got, want)
    assert f.stats["vpls"] > 10000


def test_no_bounces_no_vpls():
    f = ml.render(cornell_scene(8, 8), ml.Settings(method="brute", lights=500, bounces=0))
    assert f.stats["vpls"] == 0 and f.stats["lights"] == 500


def test_vpl_count_follows_the_budget_split():
    f = ml.render(cornell_scene(8, 8),
                  ml.Settings(method="brute", lights=4000, bounces=3, indirect_fraction=0.5))
    assert abs(f.stats["vpls"] - 2000) < 200
    assert f.stats["lights_by_kind"]["oriented"] == f.stats["lights"]


def test_vpls_carry_flux_times_albedo_over_pi():
    s = cornell_scene(8, 8)
    tracer = Tracer(s.vertices, s.size)
    table = MaterialTable(s.materials)
    ls = vpl.trace(s, tracer, table, 20000, 1, 0)
    # One bounce: every path from the 40 W light hits the box, so Σ I·π = Σ Φ ⊙ kd ≈ 40 W × mean kd
    total = ls.ori_I.astype(np.float64).sum(0) * np.pi
    assert np.all(total > 40 * 0.05) and np.all(total < 40 * 0.73 + 1e-6)
    assert np.allclose(np.linalg.norm(ls.ori_normal, axis=1), 1, atol=1e-5)


def test_same_vpls_whatever_tiles_threads_or_frame():
    s = cornell_scene(40, 30)
    a = ml.render(s, ml.Settings(method="brute", lights=800, bounces=2, tile_size=64, threads=2))
    b = ml.render(s, ml.Settings(method="brute", lights=800, bounces=2, tile_size=9, threads=1))
    assert np.array_equal(a.rgb, b.rgb)
    s.frame = 7  # a still scene on another frame (a camera move) keeps its lights
    c = ml.render(s, ml.Settings(method="brute", lights=800, bounces=2))
    assert np.array_equal(a.rgb, c.rgb)
    key = source_key(s, "area", s.areas[0])
    s.areas[0].power = s.areas[0].power * 2  # the light changed: new samples
    assert source_key(s, "area", s.areas[0]) != key


def test_clamping_removes_energy_and_compensation_restores_it():
    s = cornell_scene(32, 32)
    base = dict(lights=3000, bounces=2)
    plain = ml.render(s, ml.Settings(method="brute", **base)).rgb.mean()
    clamped = ml.render(s, ml.Settings(method="brute", clamp=1.0, compensation=0, **base)).rgb.mean()
    restored = ml.render(s, ml.Settings(method="brute", clamp=1.0, compensation=8, **base)).rgb.mean()
    assert clamped < plain * 0.98
    assert abs(restored - plain) < abs(clamped - plain) / 2


@pytest.mark.parametrize("bad", [{"indirect_fraction": 1.0}, {"clamp": -1}, {"compensation": -2}])
def test_indirect_settings_are_validated(bad):
    with pytest.raises(ml.RenderError):
        ml.render(cornell_scene(4, 4), ml.Settings(method="brute", **bad))
