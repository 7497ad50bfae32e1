"""Multidimensional lightcuts against gather points per pixel, beside lightcuts per gather point.

    .venv/bin/python bench/mdlc_scaling.py [--samples 1,8,32,256] [--lightcuts-up-to 32]

On a window of the bundled dof_motion scene (320×240, depth of field and a ball flying across
the shutter; the window holds the ball's streak, the focused ball and the blurred foreground),
at the defaults (the automatic light budget, clamp and compensation): multidimensional
lightcuts with n gather samples per pixel, and lightcuts with the same n samples (n lightcuts
per pixel, averaged), one after the other in one process. Each render's error against the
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
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "blend_scenes"))
from chart import rel_rmse  # noqa: E402
from lightcuts_scaling import export  # noqa: E402
from settings_chart import flip_error, load_reference  # noqa: E402

WINDOW = (96, 40, 224, 136)  # x0, y0, x1, y1 of the full frame, row 0 at the top: 128 × 96


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", default="1,8,32,256")
    p.add_argument("--lightcuts-up-to", type=int, default=32)
    a = p.parse_args(argv)
    import manylights as ml
    scene = export(os.path.join(ROOT, "blend_scenes", "dof_motion.blend"), None)
    scene.border = WINDOW
    ref, meta = load_reference("dof_motion")
    x0, y0, x1, y1 = WINDOW
    ref = ref[y0:y1, x0:x1]
    noise = meta.get("noise_mse_luminance", 0.0)
    rows = []
    for n in map(int, a.samples.split(",")):
        for method in ("mdlc", "lightcuts"):
            if method == "lightcuts" and n > a.lightcuts_up_to:
                continue
            st = ml.Settings(method=method, samples=n)
            t0 = time.perf_counter()
            f = ml.render(scene, st)
            t = time.perf_counter() - t0
            img = f.rgb.astype(np.float64)
            row = {"method": method, "samples": f.stats["settings"]["samples"], "seconds": round(t, 2),
                   "mean_cut": round(float(f.cut_size.mean()), 1), "lights": f.stats["lights"],
                   "rel_rmse": rel_rmse(img, ref, noise), "flip": flip_error(ref, img)}
            rows.append(row)
            print(row, flush=True)
    base = next(r["seconds"] for r in rows if r["method"] == "mdlc" and r["samples"] == rows[0]["samples"])
    md = [f"dof_motion, window {WINDOW} (x0, y0, x1, y1) of 320×240, defaults (automatic budget, clamp, "
          f"compensation), {rows[0]['lights']:,} lights; this machine ({os.cpu_count()} cores), one run, "
          "one render after the other. Command: `.venv/bin/python bench/mdlc_scaling.py`.", "",
          "| method | samples | s | cost over mdlc at the first count | mean cut | rel. RMSE | HDR-FLIP |",
          "|---|---|---|---|---|---|---|"]
    md += [f"| {r['method']} | {r['samples']} | {r['seconds']:.1f} | {r['seconds'] / base:.2f}× | {r['mean_cut']:.0f} | "
           f"{100 * r['rel_rmse']:.2f}% | {r['flip']:.4f} |" for r in rows]
    out = os.path.join(HERE, "results", "mdlc_scaling")
    with open(out + ".md", "w") as fh:
        fh.write("\n".join(md) + "\n")
    with open(out + ".csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print("\n".join(md))


if __name__ == "__main__":
    sys.exit(main())
