"""Brute force against converged Cycles renders of the same scenes (direct light only).

Tolerances (from the issue): mean within 2% and relative RMSE within 5% once the reference's
own noise is subtracted (see blender_scenes.compare). The scenes are small (64×48) so Cycles
converges in seconds; each light type gets a scene of diffuse surfaces lit only by it.
"""
import math

import numpy as np
import pytest

import blender_scenes as bs

pytestmark = pytest.mark.blender


def _point(**kw):
    bs.light("POINT", location=(0.6, -0.6, 1.6), energy=150.0, **kw)


LIGHTS = {
    "point": lambda: _point(shadow_soft_size=0.0),
    "point_soft_radius": lambda: _point(shadow_soft_size=0.3),
    "point_sphere": lambda: _point(shadow_soft_size=0.3, use_soft_falloff=False),
    "spot": lambda: bs.light("SPOT", location=(0.8, -1.2, 2.4), rotation_deg=(30, 0, 20), energy=400.0,
                             spot_size=math.radians(50), spot_blend=0.3, shadow_soft_size=0.05),
    "area_square": lambda: bs.light("AREA", location=(0.3, -0.5, 2.0), rotation_deg=(15, 0, 0), energy=120.0,
                                    shape="SQUARE", size=0.8),
    "area_rectangle": lambda: bs.light("AREA", location=(0.3, -0.5, 2.0), rotation_deg=(0, -20, 30),
                                       energy=120.0, shape="RECTANGLE", size=1.2, size_y=0.3),
    "area_disk": lambda: bs.light("AREA", location=(0.3, -0.5, 2.0), energy=120.0, shape="DISK", size=0.9),
    "area_ellipse": lambda: bs.light("AREA", location=(0.3, -0.5, 2.0), rotation_deg=(10, 10, 0), energy=120.0,
                                     shape="ELLIPSE", size=1.2, size_y=0.5),
    "sun": lambda: bs.light("SUN", rotation_deg=(35, 10, 30), energy=3.0, angle=0.0),
    "sun_angle": lambda: bs.light("SUN", rotation_deg=(35, 10, 30), energy=3.0, angle=math.radians(12)),
    "emissive_mesh": lambda: bs.mesh(
        "Emitter", [(-0.3, -0.3, 0), (0.3, -0.3, 0), (0.3, 0.3, 0), (-0.3, 0.3, 0)], [(0, 1, 2, 3)],
        bs.shader_material("Glow", "ShaderNodeEmission", Strength=20.0), location=(0.6, -0.8, 1.5)),
    "world": lambda: bs.black_world((0.4, 0.5, 0.6), 1.5),
}
SAMPLES = {"world": 2048, "emissive_mesh": 2048}


@pytest.mark.parametrize("kind", list(LIGHTS))
def test_brute_force_agrees_with_cycles(bpy, kind):
    scene = bs.stage()
    LIGHTS[kind]()
    a, b = bs.cycles_pair(scene, SAMPLES.get(kind, 1024))
    ours = bs.render_manylights(scene, lights=8192)["Combined"]
    assert np.all(np.isfinite(ours))
    c = bs.compare(ours, a, b)
    print(kind, {k: round(float(v), 4) for k, v in c.items()})
    assert abs(c["mean_ratio"] - 1) <= 0.02, c
    assert c["rel_rmse"] <= 0.05, c
