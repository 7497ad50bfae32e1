"""Lightcuts against brute force as the light count grows, and cut-size heat maps.

    .venv/bin/python bench/lightcuts_scaling.py [--resolution 256] [--counts 1000,10000,100000,1000000]

The Cornell box (blend_scenes/cornell_box.blend) at its own 256² by default, direct light: its
area light as N oriented lights. The light tree is built once per frame, so at small resolutions
its build weighs on the speed-up (100K lights: 256² 67×; 96² 41× when last measured, in an
earlier session). For each N, lightcuts (ε = 2%, max cut 1000; --repeat runs, the first cold —
fresh memory for that light count — and their median) and brute force run side by side in this
process: wall time, mean cut size, shadow rays per pixel, and lightcuts' relative error against
brute force. Brute force above --brute-full lights renders only a centred border region of
--subset pixels and is extrapolated by pixel count (said so in the table). Writes
bench/results/lightcuts_scaling.{csv,md} and, for every bundled scene, a CutSize heat map
bench/results/cutsize_<scene>.png.
"""
from __future__ import annotations

import argparse
import csv
import glob
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)


def export(path, resolution):
    import bpy
    from manylights_addon import export as ex, motion_export
    bpy.ops.wm.open_mainfile(filepath=path)
    scene = bpy.context.scene
    if resolution:
        aspect = scene.render.resolution_y / scene.render.resolution_x
        scene.render.resolution_x = resolution
        scene.render.resolution_y = max(1, int(round(resolution * aspect)))
        scene.render.resolution_percentage = 100
    return ex.export(bpy.context.evaluated_depsgraph_get(), motion_export.SceneFrames(scene))


def heat_maps(resolution, out_dir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import manylights as ml
    for path in sorted(glob.glob(os.path.join(ROOT, "blend_scenes", "*.blend"))):
        name = os.path.splitext(os.path.basename(path))[0]
        scene = export(path, resolution)
        f = ml.render(scene, ml.Settings(method="lightcuts", lights=100000, bounces=0))
        fig, ax = plt.subplots(1, 2, figsize=(9, 3.6))
        ax[0].imshow(np.clip(f.rgb / max(np.percentile(f.rgb, 99), 1e-6), 0, 1) ** (1 / 2.2))
        ax[0].set_title(f"{name}: lightcuts, 100K lights")
        im = ax[1].imshow(f.cut_size, cmap="inferno")
        ax[1].set_title(f"CutSize (mean {f.cut_size.mean():.0f})")
        fig.colorbar(im, ax=ax[1])
        for a in ax:
            a.axis("off")
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, f"cutsize_{name}.png"), dpi=100)
        plt.close(fig)
        print(f"heat map {name}: mean cut {f.cut_size.mean():.0f}, max {f.cut_size.max():.0f}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--resolution", type=int, default=256)
    p.add_argument("--counts", default="1000,10000,100000,1000000")
    p.add_argument("--brute-full", type=int, default=100000, help="above this, brute force renders a subset")
    p.add_argument("--subset", type=int, default=48, help="side of the centred square brute force renders")
    p.add_argument("--repeat", type=int, default=3,
                   help="lightcuts runs per light count (first and median shown)")
    p.add_argument("--no-maps", action="store_true")
    a = p.parse_args(argv)
    import manylights_addon
    manylights_addon.register()
    import manylights as ml
    from manylights.lighttree import LUMA
    scene = export(os.path.join(ROOT, "blend_scenes", "cornell_box.blend"), a.resolution)
    out_dir = os.path.join(HERE, "results")
    os.makedirs(out_dir, exist_ok=True)
    rows = []
    for n in (int(c) for c in a.counts.split(",")):
        scene.border = None
        times = []
        for _ in range(a.repeat):  # the first is cold (fresh memory for this light count)
            t0 = time.perf_counter()
            lc = ml.render(scene, ml.Settings(method="lightcuts", lights=n, bounces=0))
            times.append(time.perf_counter() - t0)
        t_lc = times[0]
        px = lc.width * lc.height
        subset = n > a.brute_full
        if subset:
            h = a.subset // 2
            cx, cy = scene.width // 2, scene.height // 2
            scene.border = (cx - h, cy - h, cx + h, cy + h)
        t0 = time.perf_counter()
        br = ml.render(scene, ml.Settings(method="brute", lights=n, bounces=0))
        t_br = (time.perf_counter() - t0) * (px / (br.width * br.height))
        x0, y0 = br.offset
        ref = br.rgb @ LUMA
        est = lc.rgb[y0:y0 + br.height, x0:x0 + br.width] @ LUMA
        lit = ref > 1e-8
        rel = np.abs(est - ref)[lit] / ref[lit]
        row = {"lights": lc.stats["lights"], "lightcuts_s": round(t_lc, 2),
               "lightcuts_median_s": round(float(np.median(times)), 2), "brute_s": round(t_br, 2),
               "brute_extrapolated": subset, "speedup": round(t_br / t_lc, 1),
               "mean_cut": round(float(lc.cut_size[lc.cut_size > 0].mean()), 1),
               "lc_rays_per_px": round(lc.stats["shadow_rays"] / px, 1),
               "brute_rays_per_px": round(br.stats["shadow_rays"] / (br.width * br.height), 1),
               "tree_s": lc.stats.get("forest_seconds", 0), "rel_err_p50": round(float(np.median(rel)), 4),
               "rel_err_p95": round(float(np.percentile(rel, 95)), 4)}
        rows.append(row)
        print(row, flush=True)
    with open(os.path.join(out_dir, "lightcuts_scaling.csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    lines = [f"Cornell box {scene.width}x{scene.height}, direct light, ε = 2% (lightcuts: the first run, cold, and the "
             f"median of {a.repeat}; speed-up from the first; tree s: the last run's build)", "",
             "| lights | lightcuts s | median s | brute s | speed-up | mean cut | rays/px (lc) | rays/px (brute) | tree s "
             "| rel err p50 / p95 |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        star = " (extrapolated)" if r["brute_extrapolated"] else ""
        lines.append(f"| {r['lights']} | {r['lightcuts_s']} | {r['lightcuts_median_s']} | {r['brute_s']}{star} | "
                     f"{r['speedup']}× | {r['mean_cut']} | {r['lc_rays_per_px']} | {r['brute_rays_per_px']} | "
                     f"{r['tree_s']} | {r['rel_err_p50']} / {r['rel_err_p95']} |")
    lines.append("")
    for r0, r1 in zip(rows, rows[1:]):
        lines.append(f"- {r0['lights']} → {r1['lights']} lights: {r1['lightcuts_s'] / r0['lightcuts_s']:.2f}× the time "
                     f"(medians: {r1['lightcuts_median_s'] / r0['lightcuts_median_s']:.2f}×)")
    print("\n" + "\n".join(lines))
    with open(os.path.join(out_dir, "lightcuts_scaling.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    if not a.no_maps:
        heat_maps(160, out_dir)


if __name__ == "__main__":
    sys.exit(main())
