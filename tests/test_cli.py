"""`manylights render …` as a user runs it: a subprocess, its output, its exit code."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from manylights import exr

pytestmark = pytest.mark.blender
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CORNELL = os.path.join(ROOT, "blend_scenes", "cornell_box.blend")
CLI = [sys.executable, "-m", "manylights_addon.cli"]


def run(*args, timeout=120):
    return subprocess.run(CLI + list(args), capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def test_render_writes_exr_stats_and_one_summary_line(tmp_path, cornell_blend):
    out, stats, png = tmp_path / "cb.exr", tmp_path / "st.json", tmp_path / "cb.png"
    r = run("render", cornell_blend, "-o", str(out), "--resolution", "40x30", "--lights", "100", "--bounces",
            "0",
            "--stats", str(stats), "--preview", str(png), "--seed", "3")
    assert r.returncode == 0, r.stderr
    # the method is automatic (the file never set one), and the summary line says so
    assert len(r.stdout.strip().splitlines()) == 1 and "cornell_box.blend 40x30 lightcuts" in r.stdout
    assert "automatic: method lightcuts" in r.stdout and "lights 100" not in r.stdout.split("automatic")[1]
    assert "Traceback" not in r.stderr
    st = json.loads(stats.read_text())
    for key in ("method", "width", "height", "seconds", "lights", "shadow_rays", "mean_cut_size",
                "max_cut_size"):
        assert key in st
    assert (st["width"], st["height"], st["lights"], st["settings"]["seed"]) == (40, 30, 100, 3)
    img = exr.read_pass(out, "Combined")
    assert img.shape == (30, 40, 4) and np.all(np.isfinite(img)) and img[..., :3].max() > 0
    assert exr.read_pass(out, "CutSize").max() == 100
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args,message", [
    (["render", "/no/such/file.blend"], "no such file"),
    (["render", CORNELL, "--method", "nope"], "not available"),
    (["render", CORNELL, "--resolution", "12"], "WIDTHxHEIGHT"),
    (["render", CORNELL, "--lights", "0"], "must be positive"),
    (["render", CORNELL, "--bounces", "-1"], "must be 0 or more"),
    (["render", CORNELL, "-o", "/no/such/dir/x.exr"], "does not exist"),
    (["render", __file__], "not a .blend file"),
    (["render", CORNELL, "--clamp", "-1"], "must be 0 or more"),
    (["render", CORNELL, "--indirect-share", "1.5"], "must be in [0, 1)"),
    (["render", CORNELL, "--compensation", "lots"], "expected a whole number"),
    (["render", CORNELL, "--glossy-max-samples", "0"], "must be positive"),
    (["render", CORNELL, "-o", "/proc/x.exr"], "not writable"),
])
def test_bad_input_is_one_line_and_exit_code_2(args, message):
    r = run(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and lines[0].startswith("manylights: error:"), r.stderr


def test_a_full_disk_loses_nothing(cornell_blend):
    """/dev/full: every write fails with ENOSPC (OpenEXR itself does not notice). Where the
    folder check lets it through (as root), the render must be kept and the message say where."""
    r = run("render", cornell_blend, "-o", "/dev/full", "--resolution", "16x16", "--lights", "50",
            "--bounces", "0")
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("manylights: error:"), r.stderr
    if "not writable" in last:
        return
    assert "No space left on device" in last and "the render was kept in " in last, last
    kept = last.split("the render was kept in ")[1].strip()
    try:
        assert exr.read(kept)["ViewLayer.Combined.R"].shape == (16, 16)
    finally:
        os.unlink(kept)


def test_help_names_only_methods_that_exist():
    import manylights
    r = run("render", "--help")
    assert r.returncode == 0 and "one of: auto, " + ", ".join(manylights.METHODS) in " ".join(r.stdout.split())
    assert "mdlc" not in r.stdout or "mdlc" in manylights.METHODS


def test_explicit_flags_win_over_the_automatic_mode(tmp_path, cornell_blend):
    stats = tmp_path / "st.json"
    r = run("render", cornell_blend, "-o", str(tmp_path / "x.exr"), "--resolution", "24x24", "--method",
            "mrcs",
            "--lights", "2000", "--clamp", "4", "--compensation", "0", "--indirect-share", "0.5",
            "--bounces", "1", "--glossy-bounces", "1", "--glossy-samples", "4", "--glossy-max-samples", "16",
            "--stats", str(stats))
    assert r.returncode == 0, r.stderr
    st = json.loads(stats.read_text())
    assert st["automatic"] == {} and st["method"] == "mrcs" and "automatic" not in r.stdout
    assert (st["settings"]["clamp"], st["settings"]["compensation"],
            st["settings"]["indirect_fraction"]) == (4, 0, 0.5)
    assert (st["settings"]["glossy_samples"], st["settings"]["glossy_max_samples"]) == (4, 16)
    r = run("render", cornell_blend, "-o", str(tmp_path / "x.exr"), "--resolution", "24x24", "--lights",
            "auto",
            "--clamp", "auto", "--bounces", "1", "--stats", str(stats))
    st = json.loads(stats.read_text())
    assert {"method", "lights", "clamp"} <= set(st["automatic"]), st["automatic"]
    assert "automatic: method lightcuts" in r.stdout


def test_a_budget_that_cannot_fit_is_refused_before_rendering(tmp_path, cornell_blend):
    t0 = time.perf_counter()
    r = run("render", cornell_blend, "-o", str(tmp_path / "x.exr"), "--resolution", "8x8", "--lights",
            "100000000")
    assert r.returncode == 2 and "GiB of memory" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.startswith("manylights: error: lightcuts with 100,000,000 lights")
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "x.exr").exists()
    assert time.perf_counter() - t0 < 60  # refused up front, not after allocating


def test_scene_without_camera_is_refused(tmp_path, bpy):
    blend = tmp_path / "nocam.blend"
    bpy.ops.mesh.primitive_cube_add()
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    r = run("render", str(blend), "-o", str(tmp_path / "x.exr"))
    assert r.returncode == 2 and "no camera" in r.stderr and "Traceback" not in r.stderr


def test_ctrl_c_cancels_cleanly(tmp_path, cornell_blend):
    p = subprocess.Popen(CLI + ["render", cornell_blend, "-o", str(tmp_path / "x.exr"), "--lights", "100000",
                                "--bounces", "0", "--method", "brute"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE,
                         text=True,
                         cwd=ROOT)
    time.sleep(6)  # Blender loaded, render under way (it would take minutes)
    t0 = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    assert time.perf_counter() - t0 < 3
    assert p.returncode == 130 and "cancelled" in err and "Traceback" not in err, err
    assert not (tmp_path / "x.exr").exists()
