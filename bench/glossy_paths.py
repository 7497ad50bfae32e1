"""What glossy eye paths cost and buy: lightcuts at the defaults with glossy bounces 0 (no
reflections of indirect light), and with the scene's glossy bounces at 4, 8 and 16 paths per
glossy point (set by hand: no second round), and "auto" — the defaults, 8 paths and the second
round where pixels are noisy (core/adaptive.py) —, against the scene's committed converged
Cycles reference. A count may repeat (8,auto,8,auto: the two side by side, twice).

    .venv/bin/python bench/glossy_paths.py [--scenes reflections,glossy] [--samples 4,8,16,auto]
                                           [--out glossy_paths]

Writes bench/results/OUT.csv and .md: seconds, shadow rays, mean cut (the path vertices' cuts
included), relative RMSE (the reference's noise subtracted), HDR-FLIP, and the pixels the second
round gave more paths and sight rays.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, "blend_scenes"))
from chart import GREY, rel_rmse, write_csv  # noqa: E402
from settings_chart import RESET, flip_error, load_reference, splotches  # noqa: E402


def run(name, counts, method):
    import bpy
    import cycles_reference as cr
    from manylights_addon import engine
    ref, meta = load_reference(name)
    rows = []
    for count in [0] + counts:
        bpy.ops.wm.open_mainfile(filepath=os.path.join(ROOT, "blend_scenes", f"{name}.blend"))
        scene = bpy.context.scene
        scene.render.resolution_percentage = 100
        scene.render.engine = "MANYLIGHTS"
        s = scene.manylights
        for prop in RESET:
            s.property_unset(prop)
        s.method = method
        if count == 0:
            s.glossy_bounces = 0
        elif count != "auto":
            s.use_auto_glossy_samples, s.glossy_samples = False, count
        t0 = time.perf_counter()
        img = cr.render_to_array(scene)[..., :3].astype(np.float64)
        seconds = time.perf_counter() - t0
        st = engine.Hooks.last_frame.stats
        row = {"scene": name, "method": method, "glossy_samples": count, "seconds": round(seconds, 2),
               "shadow_rays": st["shadow_rays"], "mean_cut": round(st["mean_cut_size"], 1),
               "rel_rmse": rel_rmse(img @ GREY, ref @ GREY, meta["noise_mse_luminance"]),
               "flip": flip_error(ref, img), "splotches": splotches(img, ref),
               "more_paths_pixels": st.get("glossy_more_paths_pixels", 0),
               "more_sight_pixels": st.get("glossy_more_sight_pixels", 0)}
        rows.append(row)
        print(row, flush=True)
    return rows


def write(rows, name="glossy_paths"):
    out = os.path.join(HERE, "results", name)
    write_csv(rows, out + ".csv")
    md = ["Lightcuts at the defaults; glossy samples 0 = glossy bounces 0 (no eye paths). One run, this "
          "machine (2 cores).", "",
          "| scene | glossy samples | s | shadow rays | mean cut | rel. RMSE | HDR-FLIP | splotch px "
          "| more paths / sight rays (px) |",
          "|---|---|---|---|---|---|---|---|---|"]
    md += [f"| {r['scene']} | {r['glossy_samples']} | {r['seconds']:.1f} | {r['shadow_rays'] / 1e6:.1f}M | "
           f"{r['mean_cut']} | {100 * r['rel_rmse']:.2f}% | {r['flip']:.4f} | {100 * r['splotches']:.3f}% | "
           f"{r['more_paths_pixels']} / {r['more_sight_pixels']} |" for r in rows]
    with open(out + ".md", "w") as fh:
        fh.write("\n".join(md) + "\n")
    print("\n".join(md))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenes", default="reflections,glossy")
    p.add_argument("--samples", default="4,8,16,auto")
    p.add_argument("--out", default="glossy_paths", help="results file name in bench/results (no suffix)")
    p.add_argument("--method", default="lightcuts")
    a = p.parse_args(argv)
    import manylights_addon
    manylights_addon.register()
    rows = []
    for name in a.scenes.split(","):
        rows += run(name, [x if x == "auto" else int(x) for x in a.samples.split(",")], a.method)
        write(rows, a.out)


if __name__ == "__main__":
    sys.exit(main())
