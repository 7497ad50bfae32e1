"""Indirect and environment light against converged Cycles renders.

Tolerances from the issue: the best configuration reaches relative RMSE ≤ 5% with its mean
within 2%, the reference's own noise subtracted (blender_scenes.compare; the committed
references record theirs in their JSON).
"""
import json
import os

import numpy as np
import pytest

import blender_scenes as bs
from manylights import exr

pytestmark = pytest.mark.blender
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENES = os.path.join(ROOT, "blend_scenes")


def test_cornell_box_full_diffuse_gi(bpy):
    """Against references/cornell_box_gi.exr (Cycles, 8192 spp, 4 diffuse bounces, 128×128).
    Best configuration measured: 10K lights (80% VPLs), clamp 4 /m², 16 compensation rays: mean
    −0.2%, relative RMSE 4.3% (against the reference before it kept Cycles' 8 transparent bounces,
    0.8% darker: −0.4%, 4.1%; 100K lights gave 4.1% too: compensation noise dominates)."""
    ref_path = os.path.join(SCENES, "references", "cornell_box_gi.exr")
    meta = json.load(open(ref_path[:-4] + ".json"))
    ref = exr.read_pass(ref_path, "Combined")[..., :3].astype(np.float64).mean(-1)
    bpy.ops.wm.open_mainfile(filepath=os.path.join(SCENES, "cornell_box.blend"))
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = meta["width"], meta["height"]
    s = scene.manylights
    s.indirect_fraction, s.clamp, s.compensation = 0.8, 4.0, 16
    ours = bs.render_manylights(scene, lights=10000, bounces=meta["diffuse_bounces"])["Combined"]
    x = ours[..., :3].astype(np.float64).mean(-1)
    rel_rmse = np.sqrt(max(np.mean((x - ref) ** 2) - meta["noise_mse_luminance"], 0)) / ref.mean()
    print("cornell gi", x.mean() / ref.mean(), rel_rmse)
    assert abs(x.mean() / ref.mean() - 1) <= 0.02 and rel_rmse <= 0.05


@pytest.mark.parametrize("bounces,lights", [(0, 8192), (2, 30000)])
def test_environment_lit_tableau(bpy, bounces, lights):
    """tableau.blend: Blender's forest.exr packed, rotated by a Mapping node; direct light, then
    the scene's 2 diffuse bounces. Measured: direct mean −0.1%, RMSE 1.4%; with 2 bounces (30K
    lights, no clamp) mean −0.4%, RMSE 2.7%. Glossy transport of indirect light is not modelled
    (vpl.py), as Cycles with Glossy bounces 0 renders it."""
    bpy.ops.wm.open_mainfile(filepath=os.path.join(SCENES, "tableau.blend"))
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 80, 60
    a, b = bs.cycles_pair(scene, 1024, bounces=bounces)
    ours = bs.render_manylights(scene, lights=lights, bounces=bounces)["Combined"]
    c = bs.compare(ours, a, b)
    print("tableau", bounces, c)
    assert abs(c["mean_ratio"] - 1) <= 0.02 and c["rel_rmse"] <= 0.05
