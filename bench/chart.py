"""Error versus time of every method against Cycles, per bundled scene, in one run.

    .venv/bin/python bench/chart.py [--scenes cornell_box,kitchen,...] [--width W] [--reference-samples 2048]

For each scene (blend_scenes/*.blend, at its own resolution — 320×240, the Cornell box 256² —
or at --width with its aspect): the converged Cycles reference committed in
blend_scenes/references/<scene>.exr when it has that size (else one is rendered here with
--reference-samples, two seeds, the scene's own diffuse bounces, settings of
blend_scenes/cycles_reference.py), then Cycles at 4…1024 samples, brute force, lightcuts at
ε = 0.5, 1, 2, 5, 10%, and MRCS at 100, 300, 900, 3000 columns — all in this process, one after
the other. Relative RMSE (RGB mean, reference noise subtracted) against the Cycles reference
versus wall time on a log–log chart, and a second panel of the many-light methods' error against
brute force over the same lights. Writes bench/results/chart_<scene>.png, chart.csv and
chart.md, with the equal-quality speed-up: the time Cycles needs to reach lightcuts' (ε = 2%)
error, interpolated log–log, over lightcuts' time.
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
sys.path.insert(0, os.path.join(ROOT, "blend_scenes"))
# Errors are on the RGB mean, as in the tests and the references' noise estimate (their JSON).
GREY = np.full(3, 1 / 3)
CYCLES_SAMPLES = (4, 16, 64, 256, 1024)
THRESHOLDS = (0.005, 0.01, 0.02, 0.05, 0.1)
COLUMNS = (100, 300, 900, 3000)


def write_csv(rows, path):
    """Rows (dicts with the same keys) as a CSV file, a header from the first."""
    import csv
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def rel_rmse(x, ref, noise=0.0):
    return float(np.sqrt(max(np.mean((x - ref) ** 2) - noise, 0.0)) / ref.mean())


def reference(scene, name, ref_spp, bounces):
    """(RGB mean of the converged Cycles image, its own noise as an MSE) at the scene's size."""
    import json
    import cycles_reference as cr
    from manylights import exr
    path = os.path.join(ROOT, "blend_scenes", "references", f"{name}.exr")
    w, h = scene.render.resolution_x, scene.render.resolution_y
    if os.path.exists(path):
        meta = json.load(open(path[:-4] + ".json"))
        same = (w, h, bounces, cr.scene_glossy_bounces(scene))
        if (meta["width"], meta["height"], meta["diffuse_bounces"], meta.get("glossy_bounces", 0)) == same:
            img = exr.read_pass(path, "Combined")[..., :3].astype(np.float64)
            print(f"{name}: committed reference {path} ({meta['samples']} spp)", flush=True)
            return img @ GREY, meta["noise_mse_luminance"]
    glossy = cr.scene_glossy_bounces(scene)
    a, _ = cr.render_cycles(scene, ref_spp // 2, 0, bounces, glossy)
    b, _ = cr.render_cycles(scene, ref_spp // 2, 1, bounces, glossy)
    la, lb = a[..., :3] @ GREY, b[..., :3] @ GREY
    return (la + lb) / 2, float(np.mean((la - lb) ** 2) / 4)


def run_scene(name, width, ref_spp, methods=None, kept=()):
    """Rows for one scene. `methods` limits what is rendered again (brute force always runs:
    the right panel needs it); rows of other methods come from `kept` (an earlier chart.csv)."""
    import bpy
    import cycles_reference as cr
    bpy.ops.wm.open_mainfile(filepath=os.path.join(ROOT, "blend_scenes", f"{name}.blend"))
    scene = bpy.context.scene
    if width:
        aspect = scene.render.resolution_y / scene.render.resolution_x
        scene.render.resolution_x, scene.render.resolution_y = width, max(1, int(round(width * aspect)))
    scene.render.resolution_percentage = 100
    ml_settings = scene.manylights
    bounces = cr.scene_bounces(scene)
    rows = []
    ref, noise = reference(scene, name, ref_spp, bounces)
    size = f"{scene.render.resolution_x}x{scene.render.resolution_y}"
    for spp in CYCLES_SAMPLES if methods is None or "cycles" in methods else ():
        t0 = time.perf_counter()
        img, _ = cr.render_cycles(scene, spp, 7, bounces, cr.scene_glossy_bounces(scene))
        t = time.perf_counter() - t0
        rows.append({"scene": name, "size": size, "method": "cycles", "param": spp, "seconds": round(t, 3),
                     "rel_rmse_cycles": rel_rmse(img[..., :3] @ GREY, ref, noise), "rel_rmse_brute": None})
    scene.render.engine = "MANYLIGHTS"
    runs = [("brute", None)] + [("lightcuts", e) for e in THRESHOLDS] + [("mrcs", c) for c in COLUMNS]
    if methods is not None:
        runs = [(m, q) for m, q in runs if m in methods or m == "brute"]
        rows += [r for r in kept if r["scene"] == name and r["method"] not in methods and r["method"] != "brute"]
    brute = None
    for method, param in runs:
        ml_settings.method = method
        if method == "lightcuts":
            ml_settings.threshold = param
        if method == "mrcs":
            ml_settings.columns = param
        t0 = time.perf_counter()
        img = cr.render_to_array(scene)
        t = time.perf_counter() - t0
        y = img[..., :3] @ GREY
        if method == "brute":
            brute = y
        rows.append({"scene": name, "size": size, "method": method, "param": param, "seconds": round(t, 3),
                     "rel_rmse_cycles": rel_rmse(y, ref, noise),
                     "rel_rmse_brute": None if method == "brute" else rel_rmse(y, brute)})
        print(rows[-1], flush=True)
    return rows


def speedup(rows, method="lightcuts", param=0.02):
    """Cycles' time to reach a method's error (lightcuts at ε = 2% by default), interpolated
    log–log between Cycles' sample counts, over that method's time."""
    cyc = sorted((r["rel_rmse_cycles"], r["seconds"]) for r in rows if r["method"] == "cycles")
    lc = next(r for r in rows if r["method"] == method and r["param"] == param)
    target = lc["rel_rmse_cycles"]
    errs = np.array([e for e, _ in cyc])
    times = np.array([t for _, t in cyc])
    if target <= errs.min():
        return None, lc  # Cycles never got that close in the samples rendered
    if target >= errs.max():
        return times.min() / lc["seconds"], lc
    order = np.argsort(errs)
    t = np.exp(np.interp(np.log(target), np.log(errs[order]), np.log(times[order])))
    return float(t / lc["seconds"]), lc


def plot(name, rows, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    styles = {"cycles": "k-o", "brute": "rs", "lightcuts": "b-^", "mrcs": "g-d"}
    for method, style in styles.items():
        rs = [r for r in rows if r["method"] == method]
        if not rs:
            continue
        t = [r["seconds"] for r in rs]
        ax[0].loglog(t, [max(r["rel_rmse_cycles"], 1e-5) for r in rs], style, label=method)
        if method not in ("cycles", "brute"):
            ax[1].loglog(t, [max(r["rel_rmse_brute"], 1e-5) for r in rs], style, label=method)
        for r in rs:
            if r["param"] is not None:
                ax[0].annotate(str(r["param"]), (r["seconds"], max(r["rel_rmse_cycles"], 1e-5)), fontsize=6)
    ax[0].set_title(f"{name}: error against converged Cycles")
    ax[1].set_title("many-light methods against brute force")
    for a in ax:
        a.set_xlabel("wall time (s)")
        a.set_ylabel("relative RMSE")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--width", type=int, default=0, help="render width (default: each scene's own resolution)")
    p.add_argument("--reference-samples", type=int, default=2048)
    p.add_argument("--scenes", default="cornell_box,kitchen,tableau,hall,glossy,dof_motion")
    p.add_argument("--methods", default=None,
                   help="render only these again (comma-separated: cycles, lightcuts, mrcs; brute force "
                        "always), keeping the other rows of bench/results/chart.csv")
    a = p.parse_args(argv)
    methods = None if a.methods is None else set(a.methods.split(","))
    kept = []
    if methods is not None:
        with open(os.path.join(HERE, "results", "chart.csv")) as fh:
            for r in csv.DictReader(fh):
                for k in ("seconds", "rel_rmse_cycles", "rel_rmse_brute"):
                    r[k] = float(r[k]) if r[k] not in ("", "None") else None
                r["param"] = None if r["param"] in ("", "None") else (
                    int(r["param"]) if r["method"] in ("cycles", "mrcs") else float(r["param"]))
                kept.append(r)
    import manylights_addon
    manylights_addon.register()
    out_dir = os.path.join(HERE, "results")
    os.makedirs(out_dir, exist_ok=True)
    all_rows, lines = [], []
    for name in a.scenes.split(","):
        rows = run_scene(name, a.width, a.reference_samples, methods, kept)
        order = {"cycles": 0, "brute": 1, "lightcuts": 2, "mrcs": 3}
        rows.sort(key=lambda r: (order[r["method"]], r["param"] or 0))
        all_rows += rows
        plot(name, rows, os.path.join(out_dir, f"chart_{name}.png"))
        cells = []
        for method, param in (("lightcuts", 0.02), ("mrcs", 900)):
            sp, r = speedup(rows, method, param)
            cells.append(f"{100 * r['rel_rmse_cycles']:.2f}% | {r['seconds']:.2f} | "
                         + (f"{sp:.2f}×" if sp is not None else "Cycles did not reach it"))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
        write(all_rows, lines, a, out_dir)  # after every scene: a stopped run keeps what it measured


def write(all_rows, lines, a, out_dir):
    with open(os.path.join(out_dir, "chart.csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(all_rows[0]))
        w.writeheader()
        w.writerows(all_rows)
    size = f"width {a.width} px" if a.width else "each scene at its own resolution"
    md = [f"{size}; committed Cycles references (or {a.reference_samples} spp); one run, this machine.", "",
          "| scene | size | method | parameter | seconds | rel. RMSE vs Cycles | rel. RMSE vs brute |",
          "|---|---|---|---|---|---|---|"]
    for r in all_rows:
        vb = "" if r["rel_rmse_brute"] is None else f"{100 * r['rel_rmse_brute']:.2f}%"
        md.append(f"| {r['scene']} | {r['size']} | {r['method']} | {r['param'] if r['param'] is not None else ''} | "
                  f"{r['seconds']} | {100 * r['rel_rmse_cycles']:.2f}% | {vb} |")
    md += ["", "Equal-quality speed-up: the time Cycles needs to reach a method's error (log–log between its "
           "sample counts) over the method's time; above 1 we win.", "",
           "| scene | lightcuts ε=2%: error | s | speed-up | MRCS 900 columns: error | s | speed-up |",
           "|---|---|---|---|---|---|---|"] + lines
    with open(os.path.join(out_dir, "chart.md"), "w") as fh:
        fh.write("\n".join(md) + "\n")
    print("\n".join(md), flush=True)

if __name__ == "__main__":
    sys.exit(main())
