"""Multidimensional lightcuts against gather points per pixel, beside lightcuts per gather point.

    .venv/bin/python bench/mdlc_scaling.py [--samples 1,8,32,256] [--lightcuts-up-to 32]

On a window of the bundled dof_motion scene (320×240, depth of field and a ball flying across
the shutter; the window holds the ball's streak and the focused ball), rendered through the
engine at the defaults (the automatic light budget, clamp and compensation): multidimensional
lightcuts with n gather samples per pixel, and lightcuts with the same n samples (n lightcuts
per pixel, averaged), one after the other in one process, with the reference's pixel filter. Each render's error against the
scene's committed converged Cycles reference (relative RMSE, the reference's noise subtracted;
HDR-FLIP), its time and its mean cut (pairs per pixel for mdlc, nodes per sample for
lightcuts). Lightcuts above --lightcuts-up-to samples is not rendered (its time grows as n).
Writes bench/results/mdlc_scaling.md and .csv.
"""
from __future__ import annotations

import argparse
import csv
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "blend_scenes"))
from chart import rel_rmse  # noqa: E402
from settings_chart import flip_error, load_reference  # noqa: E402

WINDOW = (0.3, 0.7, 0.45, 0.85)  # render border (min x, max x, min y, max y): the streak, the focused ball


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", default="1,8,32,256")
    p.add_argument("--lightcuts-up-to", type=int, default=32)
    a = p.parse_args(argv)
    import bpy
    import manylights_addon
    from manylights_addon import engine
    import cycles_reference as cr
    from settings_chart import RESET, film_as_reference
    manylights_addon.register()
    ref, meta = load_reference("dof_motion")
    noise = meta.get("noise_mse_luminance", 0.0)
    rows = []
    for n in map(int, a.samples.split(",")):
        for method in ("mdlc", "lightcuts"):
            if method == "lightcuts" and n > a.lightcuts_up_to:
                continue
            bpy.ops.wm.open_mainfile(filepath=os.path.join(ROOT, "blend_scenes", "dof_motion.blend"))
            scene = bpy.context.scene
            scene.render.engine = "MANYLIGHTS"
            s = scene.manylights
            for prop in RESET:
                s.property_unset(prop)
            s.method, s.use_auto_samples, s.samples = method, False, n
            film_as_reference(scene, meta)
            window = border_window(scene, ref)
            img = cr.render_to_array(scene)[..., :3].astype(np.float64)
            st = engine.Hooks.last_frame.stats
            row = {"method": method, "samples": n, "seconds": round(st["seconds"], 2),
                   "mean_cut": round(float(st["mean_cut_size"]), 1), "lights": st["lights"],
                   "rel_rmse": rel_rmse(img, window, noise), "flip": flip_error(window, img)}
            rows.append(row)
            print(row, flush=True)
    base = next(r["seconds"] for r in rows if r["method"] == "mdlc")
    md = [f"dof_motion (320×240), render border {WINDOW} (min x, max x, min y, max y), every other "
          f"setting at the defaults (automatic budget, clamp, compensation), {rows[0]['lights']:,} lights; "
          "this machine "
          f"({os.cpu_count()} cores), one run, one render after the other, times from the render's stats. "
          "Error against the committed Cycles reference's window. "
          "Command: `.venv/bin/python bench/mdlc_scaling.py`.", "",
          "| method | samples | s | over mdlc at 1 | mean cut | rel. RMSE | HDR-FLIP |",
          "|---|---|---|---|---|---|---|"]
    md += [f"| {r['method']} | {r['samples']} | {r['seconds']:.1f} | {r['seconds'] / base:.2f}× | "
           f"{r['mean_cut']:.0f} | {100 * r['rel_rmse']:.2f}% | {r['flip']:.4f} |" for r in rows]
    out = os.path.join(HERE, "results", "mdlc_scaling")
    with open(out + ".md", "w") as fh:
        fh.write("\n".join(md) + "\n")
    with open(out + ".csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print("\n".join(md))


def border_window(scene, ref):
    """Set the cropped render border WINDOW; the reference's pixels there (Blender's rounding)."""
    x0, x1, y0, y1 = WINDOW
    r = scene.render
    r.use_border, r.use_crop_to_border = True, True
    r.border_min_x, r.border_max_x, r.border_min_y, r.border_max_y = x0, x1, y0, y1
    h, w = ref.shape[:2]
    f = np.float32
    px0, px1, py0, py1 = (int(f(a) * f(b)) for a, b in ((x0, w), (x1, w), (y0, h), (y1, h)))
    return ref[h - py1:h - py0, px0:px1]


if __name__ == "__main__":
    sys.exit(main())
