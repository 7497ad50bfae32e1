"""Stability where the methods fail: every method on every hard case, one table.

    .venv/bin/python bench/stability.py [--quick]

Scenes from tests/hard_scenes.py (built in the core's data model). Per scene × method: NaN/Inf
pixels, time, mean/max cut, relative RMSE against brute force over the same lights (clamp 0, the
same budget), the Error AOV against the actual error (lightcuts: share of pixels where the
certificate holds; MRCS: predicted RMSE / actual RMSE), and the warnings the render gave. Then the
automatic mode on each scene, degenerate input, a scene of two million triangles, and flicker
over 8 frames of three animations. Written to bench/results/stability.md.
"""
import argparse
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests"))

import manylights as ml  # noqa: E402
from manylights.lighttree import LUMA  # noqa: E402

import hard_scenes as hs  # noqa: E402

W, H = 64, 48
REF_SPP = 4096  # Cycles' converged reference: two halves of 2048 samples, their difference the noise


def cycles_reference(scene, bounces):
    """Cycles' image of the scene (rebuilt in Blender, bench/core_to_blender.py, round trip
    checked), luminance, and the mean squared noise left in it. Light paths as the core models
    them: diffuse bounces as rendered, glossy bounces 0 (reflections: issue 17)."""
    sys.path.insert(0, os.path.join(ROOT, "blend_scenes"))
    sys.path.insert(0, os.path.join(ROOT, "bench"))
    import core_to_blender as cb
    import cycles_reference as cr
    sc = cb.build(scene)
    cb.check(scene, sc)
    a, b = (cr.render_cycles(sc, REF_SPP // 2, seed, bounces)[0][..., :3].astype(np.float64) @ LUMA
            for seed in (1, 2))
    return (a + b) / 2, float(np.mean((a - b) ** 2)) / 4


def vs_cycles(y, ref, noise):
    return f"{100 * np.sqrt(max(np.mean((y - ref) ** 2) - noise, 0)) / ref.mean():.2f}%"


def lum(f):
    return f.rgb.astype(np.float64) @ LUMA


def nonfinite(f):
    return int(sum(np.sum(~np.isfinite(a)) for a in (f.rgb, f.error, f.cut_size))) + sum(
        1 for w in f.stats["warnings"] if "NaN" in w)


def short(warnings):
    keep = [w for w in warnings if "maximum" in w or "own error" in w or "NaN" in w]
    return "; ".join(w.split(":")[0] for w in keep) or "—"


def accuracy_rows(quick):
    cases = [("slats (area light, grating)", hs.slats, dict(lights=20000)),
             ("pillars (3000 points)", hs.pillars, dict(lights=3000)),
             ("corners and contact (GI)", hs.room, dict(lights=20000, bounces=2)),
             ("gloss (mirror-like floor)", hs.gloss, dict(lights=20000, bounces=1)),
             ("high rank (400 lights, posts)", hs.high_rank, dict(lights=400)),
             ("room at 1e-3 units (GI)", lambda w, h: hs.room(w, h, scale=1e-3),
              dict(lights=20000, bounces=2)),
             ("room at 1e4 units (GI)", lambda w, h: hs.room(w, h, scale=1e4), dict(lights=20000, bounces=2))]
    if quick:
        cases = cases[:2]
    rows = []
    for name, make, kw in cases:
        scene = make(W, H)
        kw = dict(kw, clamp=0.0, compensation=0)
        t0 = time.perf_counter()
        b = ml.render(scene, ml.Settings(method="brute", **kw))
        tb = time.perf_counter() - t0
        ref = lum(b)
        cyc, noise = cycles_reference(scene, kw.get("bounces", 0))
        rows.append(dict(scene=name, method="brute", nan=nonfinite(b), seconds=tb, mean_cut="", max_cut="",
                         rmse="0 (reference)", aov="", warnings=short(b.stats["warnings"]), mean=ref.mean(),
                         cycles=vs_cycles(ref, cyc, noise)))
        for method in ("lightcuts", "mrcs"):
            t0 = time.perf_counter()
            f = ml.render(scene, ml.Settings(method=method, **kw))
            t = time.perf_counter() - t0
            y = lum(f)
            rmse = np.sqrt(np.mean((y - ref) ** 2)) / max(ref.mean(), 1e-30)
            lit = ref > 1e-8
            if method == "lightcuts":
                actual = np.abs(y - ref)[lit] / np.maximum(y[lit], 1e-30)
                aov = f"certificate holds at {100 * np.mean(f.error[lit] >= actual * (1 - 1e-3) - 1e-6):.2f}%"
            else:
                pred = np.sqrt(np.mean((f.error * y) ** 2)) / max(ref.mean(), 1e-30)
                aov = (f"predicted / actual RMSE {pred / rmse:.2f}" if rmse > 1e-6
                       else "exact: every light is a column")
            rows.append(dict(scene=name, method=method, nan=nonfinite(f), seconds=t,
                             mean_cut=f"{f.cut_size.mean():.0f}", max_cut=f"{f.cut_size.max():.0f}",
                             rmse=f"{100 * rmse:.2f}%", aov=aov, warnings=short(f.stats["warnings"]),
                             mean=y.mean(),
                             cycles=vs_cycles(y, cyc, noise)))
        t0 = time.perf_counter()
        f = ml.render(scene, ml.Settings(bounces=kw.get("bounces", 0)))
        rows.append(dict(scene=name, method=f"auto → {f.stats['method']}", nan=nonfinite(f),
                         seconds=time.perf_counter() - t0, mean_cut=f"{f.cut_size.mean():.0f}",
                         max_cut=f"{f.cut_size.max():.0f}", rmse="(other lights)", aov="",
                         warnings=short(f.stats["warnings"]), mean=lum(f).mean(),
                         cycles=vs_cycles(lum(f), cyc, noise)))
        for r in rows[-4:]:
            print(r, flush=True)
    return rows


def degenerate_rows():
    rows = []
    cases = dict(hs.DEGENERATE)
    cases["two million triangles"] = hs.many_triangles
    for name, make in cases.items():
        scene = make()
        for method in ("brute", "lightcuts", "mrcs", "auto"):
            t0 = time.perf_counter()
            try:
                f = ml.render(scene, ml.Settings(method=method, lights=5000, bounces=1))
                out = f"renders, mean {lum(f).mean():.4g}, NaN/Inf {nonfinite(f)}"
            except ml.RenderError as exc:
                out = f"refuses: {exc}"
            except Exception as exc:  # a crash: the table shows it rather than stopping
                out = f"CRASH {type(exc).__name__}: {exc}"
            rows.append(dict(scene=name, method=method, seconds=time.perf_counter() - t0, result=out))
            print(rows[-1], flush=True)
    return rows


def flicker_rows(frames):
    """Flicker per animation × method. A moving light changes every pixel's true value, so it is
    measured twice: hidden in the closed cube (nothing visible changes: the flicker of every
    pixel), and in view (the frame-to-frame change of the method's error against brute force over
    the same lights: its own flicker, on top of the VPLs', which brute force shares)."""
    rows = []
    kw = dict(lights=20000, bounces=2)
    for name, make in (("still scene", hs.still), ("moving object", hs.moving_object),
                       ("moving light, inside the closed cube", hs.moving_light_boxed),
                       ("moving light, in view", hs.moving_light), ("moving camera", hs.moving_camera)):
        scenes = [make(t) for t in range(frames)]
        st = hs.untouched_pixels(scenes) if make is hs.moving_object else np.ones((H, W), bool)
        refs = None
        for method in ("brute", "lightcuts", "mrcs"):
            if make is hs.moving_camera:
                out = ("every pixel's true value changes: not measured (the lights are the same on every "
                       "frame: tests/test_stability.py)")
            elif make is hs.moving_light:
                imgs = [lum(ml.render(s, ml.Settings(method=method, **kw))) for s in scenes]
                if method == "brute":
                    refs = imgs
                    out = "the reference for the other methods' error"
                else:
                    err = [im - r for im, r in zip(imgs, refs)]
                    fl = [float(np.mean(np.abs(b - a) / np.maximum(r, 1e-9)))
                          for a, b, r in zip(err, err[1:], refs[1:])]
                    out = (f"{100 * np.mean(fl):.3f}% mean, {100 * np.max(fl):.3f}% worst pair "
                           "(change of the error against brute force)")
            else:
                imgs = [lum(ml.render(s, ml.Settings(method=method, **kw))) for s in scenes]
                fl = hs.flicker(imgs, st)
                same = all(np.array_equal(imgs[0], im) for im in imgs[1:])
                out = f"{100 * np.mean(fl):.3f}% mean, {100 * np.max(fl):.3f}% worst pair" + (
                    ", frames bit-identical" if same else "") + f" ({100 * st.mean():.0f}% of pixels untouched)"
            rows.append(dict(animation=name, method=method, flicker=out))
            print(rows[-1], flush=True)
    return rows


def write(acc, deg, fl, path, cmd):
    L = ["# Stability where the methods fail", "", f"`{cmd}` — {W}×{H}, this 2-core machine; scenes in "
         "tests/hard_scenes.py. Relative RMSE (luminance) against brute force over the same lights (20K, "
         f"clamp 0: the method's own error) and against Cycles at {REF_SPP} samples, the reference's noise "
         "subtracted (what the user sees; includes the VPLs' own error). Cycles renders the scenes rebuilt "
         "in Blender (bench/core_to_blender.py, round trip checked), glossy bounces 0 like the core.", "",
         "| scene | method | NaN/Inf | time | mean / max cut | rel. RMSE vs brute | vs Cycles | Error AOV | "
         "warnings |", "|---|---|---|---|---|---|---|---|---|"]
    for r in acc:
        L.append(f"| {r['scene']} | {r['method']} | {r['nan']} | {r['seconds']:.1f} s | {r['mean_cut']} / "
                 f"{r['max_cut']} | {r['rmse']} | {r.get('cycles', '')} | {r['aov']} | {r['warnings']} |")
    L += ["", "## Degenerate input", "", "| scene | method | time | result |", "|---|---|---|---|"]
    for r in deg:
        L.append(f"| {r['scene']} | {r['method']} | {r['seconds']:.1f} s | {r['result']} |")
    L += ["", "## Flicker (20K lights, 2 bounces)", "", "Mean frame-to-frame relative change of pixels "
          "whose true value does not change: those the moving object never covers or shadows; every pixel "
          "with the light moving inside the closed cube. With the light in view, the change of the error "
          "against brute force.",
          "", "| animation | method | flicker |", "|---|---|---|"]
    for r in fl:
        L.append(f"| {r['animation']} | {r['method']} | {r['flicker']} |")
    with open(path, "w") as fh:
        fh.write("\n".join(L) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two accuracy scenes, 3 frames")
    a = ap.parse_args(argv)
    acc = accuracy_rows(a.quick)
    deg = degenerate_rows()
    fl = flicker_rows(3 if a.quick else 8)
    out = os.path.join(ROOT, "bench", "results", "stability.md")
    write(acc, deg, fl, out, "bench/stability.py" + (" --quick" if a.quick else ""))
    print("wrote", out)


if __name__ == "__main__":
    main()
