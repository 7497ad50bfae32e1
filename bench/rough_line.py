"""Where VPLs can light a glossy lobe instead of eye paths: error by roughness, against Cycles.

    .venv/bin/python bench/rough_line.py [--roughness 0.3,0.4,0.5,0.6,0.8] [--spp 1024]

A closed room lit only indirectly (an area light facing the ceiling), a row of metal spheres and
a row of white plastic spheres (Principled BSDF, one roughness per column), seen by an
orthographic camera. Cycles at 2 × spp samples (2 diffuse bounces, 4 glossy) is the reference.
Many Lights renders it at the defaults (lightcuts) twice: every glossy lobe taking eye paths
(rough_alpha 2: none is rough), and at the defaults, where dielectric lobes from the automatic
rough_alpha (auto.ROUGH_ALPHA) are lit by the VPLs through their glossy part, without paths.
Per sphere: relative RMSE (the reference's noise taken out) and mean ratio; per render: its
time. The line is the roughness from which the VPLs' error is no worse than the paths'. Writes
bench/results/rough_line.md.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, "blend_scenes"))

W, H, SCALE = 200, 80, 5.0  # pixels; the ortho camera's width in metres
RADIUS = 0.42


def build(roughness):
    import bpy
    import kit
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    kit.world((0, 0, 0), 1.0)
    white = kit.diffuse("White", (0.8, 0.8, 0.8))
    warm = kit.diffuse("Warm", (0.8, 0.5, 0.3))
    cool = kit.diffuse("Cool", (0.3, 0.5, 0.8))
    kit.box("Floor", (-4, -4, -1.2), (4, 4, -1.0), white)
    kit.box("Ceiling", (-4, -4, 2.0), (4, 4, 2.2), white)
    kit.box("Back", (-4, 1.5, -1.0), (4, 1.7, 2.0), warm)
    kit.box("Front", (-4, -4.2, -1.0), (4, -4.0, 2.0), white)
    kit.box("Left", (-4.2, -4, -1.0), (-4.0, 1.5, 2.0), cool)
    kit.box("Right", (4.0, -4, -1.0), (4.2, 1.5, 2.0), warm)
    n = len(roughness)
    centres = []
    for i, r in enumerate(roughness):
        x = (i - (n - 1) / 2) * SCALE / n
        for row, (z, metallic) in enumerate(((0.5, 1.0), (-0.5, 0.0))):
            mat = kit.principled(f"R{r}_{metallic}", (0.9, 0.9, 0.9), r, metallic)
            kit.sphere(f"S{i}_{row}", (x, 0, z), RADIUS, mat, segments=48, rings=24)
            centres.append((x, z, r, metallic))
    kit.area("Lamp", 400.0, 1.0, (0, -2.0, 1.0), (np.pi, 0, 0))  # faces +Z: the ceiling
    cam = kit.camera((0, -3.8, 0), (90, 0, 0))
    cam.data.type, cam.data.ortho_scale = "ORTHO", SCALE
    cam.data.clip_start = 0.05
    kit.render_settings(scene, W, H, 2, glossy=4)
    return scene, centres


def masks(centres):
    """Per sphere, its pixels (well inside its silhouette)."""
    xs = ((np.arange(W) + 0.5) / W - 0.5) * SCALE
    zs = (0.5 - (np.arange(H) + 0.5) / H) * SCALE * H / W
    X, Z = np.meshgrid(xs, zs)
    return [((X - x) ** 2 + (Z - z) ** 2) < (0.9 * RADIUS) ** 2 for x, z, _, _ in centres]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--roughness", default="0.3,0.4,0.5,0.6,0.8")
    p.add_argument("--spp", type=int, default=1024)
    p.add_argument("--set", default="", help="core settings over the defaults, k=v,… (e.g. clamp=0)")
    p.add_argument("--out", default=os.path.join(HERE, "results", "rough_line.md"))
    a = p.parse_args(argv)
    rough = [float(x) for x in a.roughness.split(",")]
    import bpy
    import cycles_reference as cr
    import manylights as ml
    import manylights_addon
    from manylights_addon import export, properties
    scene, centres = build(rough)
    manylights_addon.register()
    ref = [cr.render_cycles(scene, a.spp, seed, 2, 4)[0][..., :3].astype(np.float64).mean(-1)
           for seed in (0, 1)]
    mean_ref = (ref[0] + ref[1]) / 2
    noise = (ref[0] - ref[1]) ** 2 / 4
    core_scene = export.export(bpy.context.evaluated_depsgraph_get())
    base = replace(properties.core_settings(scene), method="lightcuts", bounces=2, glossy_bounces=4)
    for kv in filter(None, a.set.split(",")):
        k, v = kv.split("=")
        base = replace(base, **{k: None if v == "None" else int(v) if v.isdigit() else
                                 float(v) if v.replace(".", "", 1).isdigit() else v})
    from manylights.auto import ROUGH_ALPHA
    rows, times = {}, {}
    for label, alpha in (("paths", 2.0), ("vpls", None)):
        t = time.perf_counter()
        f = ml.render(core_scene, replace(base, rough_alpha=alpha))
        times[label] = time.perf_counter() - t
        y = f.rgb.astype(np.float64).mean(-1)
        for (x, z, r, m), mk in zip(centres, masks(centres)):
            mse = np.mean((y[mk] - mean_ref[mk]) ** 2) - np.mean(noise[mk])
            rows.setdefault((r, m), {})[label] = (np.sqrt(max(mse, 0)) / mean_ref[mk].mean(),
                                                  y[mk].mean() / mean_ref[mk].mean())
        print(label, f"{times[label]:.1f} s", flush=True)
    lines = [f"Roughness line (`bench/rough_line.py --roughness {a.roughness} --spp {a.spp}`): "
             "a room lit only "
             f"indirectly, {W}×{H}, lightcuts at the defaults (2 diffuse, 4 glossy bounces) against Cycles "
             f"2 × {a.spp} spp. Paths: every glossy lobe takes eye paths ({times['paths']:.1f} s); VPLs: "
             f"the defaults: dielectric lobes from GGX α {ROUGH_ALPHA:g} lit by the VPLs, no paths "
             f"({times['vpls']:.1f} s). "
             "One run.", "",
             "| roughness | metallic | paths rel. RMSE | paths mean | VPLs rel. RMSE | VPLs mean |",
             "|---|---|---|---|---|---|"]
    for (r, m), d in sorted(rows.items()):
        (pe, pm), (ve, vm) = d["paths"], d["vpls"]
        lines.append(f"| {r:g} | {m:g} | {100 * pe:.2f}% | {pm:.4f} | {100 * ve:.2f}% | {vm:.4f} |")
    text = "\n".join(lines) + "\n"
    print(text)
    with open(a.out, "w") as fh:
        fh.write(text)


if __name__ == "__main__":
    main()
