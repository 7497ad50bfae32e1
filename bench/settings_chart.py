"""Every method at the settings a user gets, against Cycles at equal quality, in one run.

    .venv/bin/python bench/settings_chart.py [--scenes cornell_box,...] [--settings defaults,stored]

For each scene (blend_scenes/*.blend at its own resolution, against its committed converged
Cycles reference): Cycles at 4…256 spp (and 1024 when a method gets closer than 256 did), then
lightcuts and MRCS (--methods: also mdlc) once each
- at the **defaults**: every Many Lights setting reset to what a new user gets (automatic method
  parameters, budget, indirect share, clamp and compensation; ε 2%, max cut 1000, 300 rows,
  900 columns, one sample), only the method chosen;
- at the file's **stored** settings (what its make_*.py script tuned), only the method chosen.
Two error measures beside each other: relative RMSE (RGB mean, the reference's noise
subtracted), which punishes bias, and mean HDR-FLIP (flip-evaluator), which sees noise the way
a viewer does; the equal-quality speed-up under each is the time Cycles needs to reach the
method's error (log–log between its sample counts) over the method's time; above 1 we win.
Also the splotch share: pixels differing from the reference by more than half the image's mean.
Writes bench/results/settings_chart.csv and .md (after every scene, so a stopped run keeps what
it measured).
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, "blend_scenes"))
from chart import GREY, rel_rmse  # noqa: E402

CYCLES_SAMPLES = (4, 16, 64, 256)
SCENES = "cornell_box,kitchen,tableau,hall,glossy,dof_motion,uplit_room,window_room,hdri_objects"
RESET = ("method", "threshold", "max_cut", "light_budget", "use_auto_lights", "indirect_fraction",
         "use_auto_indirect_fraction", "clamp", "use_auto_clamp", "compensation", "use_auto_compensation",
         "rows", "columns", "samples", "seed", "bounces", "glossy_bounces", "glossy_samples",
         "use_auto_glossy_samples", "glossy_max_samples", "use_auto_glossy_max_samples", "use_auto_samples")


def flip_error(ref_rgb, img_rgb):
    import flip_evaluator as flip
    _, mean, _ = flip.evaluate(np.ascontiguousarray(ref_rgb, np.float32),
                               np.ascontiguousarray(np.maximum(img_rgb, 0), np.float32), "HDR",
                               applyMagma=False)
    return float(mean)


def splotches(img_rgb, ref_rgb):
    """Share of pixels whose RGB mean differs from the reference's by more than half its mean."""
    y, r = img_rgb @ GREY, ref_rgb @ GREY
    return float(np.mean(np.abs(y - r) > 0.5 * r.mean()))


def load_reference(name):
    from manylights import exr
    path = os.path.join(ROOT, "blend_scenes", "references", f"{name}.exr")
    meta = json.load(open(path[:-4] + ".json"))
    return exr.read_pass(path, "Combined")[..., :3].astype(np.float64), meta


def film_as_reference(scene, meta):
    """The Film panel's pixel filter as the reference was rendered with (its JSON): gather
    samples are spread by it, and a file's own (Blender's default Blackman-Harris 1.5) would
    blur what the reference renders at pixel centres (dof_motion, mdlc at the defaults: 3.2%
    relative RMSE with the file's filter, 2.0% with the reference's)."""
    if "pixel_filter" in meta:
        scene.cycles.pixel_filter_type = meta["pixel_filter"]
        scene.cycles.filter_width = meta["filter_width"]


def equal_quality(rows, row, key):
    """Cycles' time to reach row's error under `key`, log–log between its samples, over row's time."""
    cyc = sorted((r[key], r["seconds"]) for r in rows if r["method"] == "cycles")
    errs, times = np.array([e for e, _ in cyc]), np.array([t for _, t in cyc])
    target = row[key]
    if target <= errs.min():
        return None  # Cycles did not get that close in the samples rendered
    if target >= errs.max():
        return float(times.min() / row["seconds"])
    order = np.argsort(errs)
    return float(np.exp(np.interp(np.log(target), np.log(errs[order]),
                                  np.log(times[order]))) / row["seconds"])


def run_scene(name, modes, methods=("lightcuts", "mrcs")):
    import bpy
    import cycles_reference as cr
    ref, meta = load_reference(name)
    noise = meta["noise_mse_luminance"]
    rows = []

    def measure(method, mode, img, seconds, stats=None):
        rgb = img[..., :3].astype(np.float64)
        row = {"scene": name, "method": method, "settings": mode, "seconds": round(seconds, 3),
               "rel_rmse": rel_rmse(rgb @ GREY, ref @ GREY, noise), "flip": flip_error(ref, rgb),
               "splotches": splotches(rgb, ref)}
        if stats:
            row.update(lights=stats["lights"], mean_cut=round(stats["mean_cut_size"], 1),
                       automatic=json.dumps(stats.get("automatic", {})))
        rows.append(row)
        print(row, flush=True)

    def open_scene():
        bpy.ops.wm.open_mainfile(filepath=os.path.join(ROOT, "blend_scenes", f"{name}.blend"))
        sc = bpy.context.scene
        sc.render.resolution_percentage = 100
        return sc

    scene = open_scene()
    bounces, glossy = cr.scene_bounces(scene), cr.scene_glossy_bounces(scene)
    for spp in CYCLES_SAMPLES:
        t0 = time.perf_counter()
        img, _ = cr.render_cycles(scene, spp, 7, bounces, glossy)
        measure("cycles", "", img, time.perf_counter() - t0)
        rows[-1]["spp"] = spp
    from manylights_addon import engine
    for mode in modes:
        for method in methods:
            scene = open_scene()
            scene.render.engine = "MANYLIGHTS"
            film_as_reference(scene, meta)
            s = scene.manylights
            if mode == "defaults":
                for prop in RESET:
                    s.property_unset(prop)
            s.method = method
            t0 = time.perf_counter()
            img = cr.render_to_array(scene)
            measure(method, mode, img, time.perf_counter() - t0, engine.Hooks.last_frame.stats)
    best = min(r["rel_rmse"] for r in rows if r["method"] != "cycles")
    if best < min(r["rel_rmse"] for r in rows if r["method"] == "cycles"):
        scene = open_scene()
        t0 = time.perf_counter()
        img, _ = cr.render_cycles(scene, 1024, 7, bounces, glossy)
        measure("cycles", "", img, time.perf_counter() - t0)
        rows[-1]["spp"] = 1024
    for r in rows:
        if r["method"] != "cycles":
            r["speedup_rmse"] = equal_quality(rows, r, "rel_rmse")
            r["speedup_flip"] = equal_quality(rows, r, "flip")
    return rows


def fmt(x, pct=False):
    if x is None:
        return "Cycles did not reach it"
    return f"{100 * x:.2f}%" if pct else f"{x:.2f}×"


def write(rows, out_dir, name="settings_chart"):
    keys = sorted({k for r in rows for k in r}, key=lambda k: list(rows[0]).index(k) if k in rows[0] else 99)
    with open(os.path.join(out_dir, f"{name}.csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    md = ["Each scene at its own resolution against its committed converged Cycles reference; one run, "
          "this machine (2 cores). Speed-up: Cycles' time to the same error over ours (above 1 we win).", ""]
    for mode in ("defaults", "stored"):
        sel = [r for r in rows if r.get("settings") == mode]
        if not sel:
            continue
        md += [f"### {mode}", "",
               "| scene | method | lights | mean cut | s | rel. RMSE | speed-up (RMSE) | HDR-FLIP | speed-up (FLIP) "
               "| splotch px |", "|---|---|---|---|---|---|---|---|---|---|"]
        for r in sel:
            md.append(f"| {r['scene']} | {r['method']} | {r.get('lights', '')} | {r.get('mean_cut', '')} | "
                      f"{r['seconds']:.1f} | {fmt(r['rel_rmse'], True)} | {fmt(r['speedup_rmse'])} | "
                      f"{r['flip']:.4f} | {fmt(r['speedup_flip'])} | {100 * r['splotches']:.3f}% |")
        md.append("")
    md += ["### Cycles", "", "| scene | spp | s | rel. RMSE | HDR-FLIP |", "|---|---|---|---|---|"]
    md += [f"| {r['scene']} | {r['spp']} | {r['seconds']:.1f} | {fmt(r['rel_rmse'], True)} | {r['flip']:.4f} |"
           for r in rows if r["method"] == "cycles"]
    with open(os.path.join(out_dir, f"{name}.md"), "w") as fh:
        fh.write("\n".join(md) + "\n")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenes", default=SCENES)
    p.add_argument("--settings", default="defaults,stored")
    p.add_argument("--out", default="settings_chart", help="results file name in bench/results (no suffix)")
    p.add_argument("--methods", default="lightcuts,mrcs", help="e.g. lightcuts,mrcs,mdlc")
    a = p.parse_args(argv)
    import manylights_addon
    manylights_addon.register()
    out_dir = os.path.join(HERE, "results")
    rows = []
    for name in a.scenes.split(","):
        rows += run_scene(name, a.settings.split(","), a.methods.split(","))
        write(rows, out_dir, a.out)
    print(open(os.path.join(out_dir, f"{a.out}.md")).read())


if __name__ == "__main__":
    sys.exit(main())
