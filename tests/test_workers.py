"""Worker processes (core/workers.py): the same image as one process, a clean fallback when they
cannot start, a cancel that stops them, a worker's error said in one line."""
import importlib
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import manylights as ml

from scenes import cornell_scene

workers = importlib.import_module("manylights.workers")


@pytest.mark.parametrize("method", ["brute", "lightcuts", "mrcs", "auto"])
def test_workers_render_the_same_image_as_one_process(method):
    """Also through the automatic method, whose pilot's light trees are sent to the workers."""
    s = cornell_scene(48, 40)
    kw = dict(method=method, lights=3000, bounces=1, tile_size=16, rows=40, columns=80)
    one = ml.render(s, ml.Settings(threads=1, **kw))
    many = ml.render(s, ml.Settings(threads=2, processes=True, **kw))
    assert one.stats["processes"] == 0 and many.stats["processes"] == 2
    if method == "auto":  # the pilot's trees for 3 000 lights and more: over handoff.MIN_BYTES
        assert many.stats["workers_context"] == "file"
    for a, b in ((one.rgb, many.rgb), (one.cut_size, many.cut_size), (one.error, many.error)):
        assert np.array_equal(a, b)
    assert one.stats["shadow_rays"] == many.stats["shadow_rays"]
    from manylights import handoff  # the context's file (handoff.py) is gone once the workers have it
    assert not [p for d in handoff._dirs() for p in os.listdir(d)
                if p.startswith(f"{handoff.PREFIX}{os.getpid()}-")]


def test_a_small_border_with_many_samples_is_split_for_every_worker():
    """Many gather samples on few pixels is work enough for processes, and its tiles are made
    small enough for two per worker; few samples on the same pixels stay in one process, their
    tiles as set. The image does not depend on it (test_mdlc: tiles)."""
    s = ml.Settings(method="mdlc", samples=256)
    work = workers.work(s, 128 * 96)
    assert work == 128 * 96 * 9 and workers.work(ml.Settings(method="lightcuts", samples=8), 10) == 80
    assert workers.wanted(s, 2, 8, work)
    assert workers.tile_size(s, 2, 128, 96, work) == 64  # four tiles: two each
    assert workers.tile_size(s, 2, 40, 40, work) == 32  # one tile of 64, four of 32
    assert workers.tile_size(s, 8, 40, 40, work) == workers.MIN_TILE
    one = ml.Settings(method="mdlc", samples=1)
    assert workers.work(one, 128 * 96) == 128 * 96
    assert not workers.wanted(one, 2, 2, 128 * 96) and workers.tile_size(one, 2, 128, 96, 128 * 96) == 64
    assert workers.tile_size(ml.Settings(samples=256, processes=False), 2, 128, 96, work) == 64
    f = ml.render(cornell_scene(48, 48), ml.Settings(method="mdlc", lights=300, samples=128, threads=2))
    assert f.stats["processes"] == 2


def test_workers_that_cannot_start_leave_the_render_on_threads(monkeypatch):
    monkeypatch.setattr(workers, "START", "import sys; sys.exit(3)")
    s = cornell_scene(32, 32)
    f = ml.render(s, ml.Settings(method="lightcuts", lights=500, threads=2, processes=True, tile_size=16))
    ref = ml.render(s, ml.Settings(method="lightcuts", lights=500, threads=1, tile_size=16))
    assert f.stats["processes"] == 0 and any("worker processes did not start" in w for w in f.stats["warnings"])
    assert np.array_equal(f.rgb, ref.rgb)


def test_cancel_stops_the_workers_at_once():
    s = cornell_scene(96, 96)
    t0 = time.perf_counter()
    with pytest.raises(ml.Cancelled):
        ml.render(s, ml.Settings(method="brute", lights=200_000, threads=2, processes=True, tile_size=16),
                  cancelled=lambda: time.perf_counter() - t0 > 1.5)
    assert time.perf_counter() - t0 < 6  # a full render here takes minutes


LONG_RENDER = """
import sys
sys.path.insert(0, sys.argv[1])
import manylights as ml
from scenes import cornell_scene
ml.render(cornell_scene(96, 96), ml.Settings(method="brute", lights=200_000, threads=2, processes=True,
                                             tile_size=16))
"""


def _children(pid):
    """Process ids whose parent is pid (Linux /proc)."""
    out = []
    for d in os.listdir("/proc"):
        try:
            with open(f"/proc/{d}/stat") as f:
                if d.isdigit() and int(f.read().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(d))
        except OSError:
            pass
    return out


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="reads /proc")
def test_workers_stop_when_the_render_process_is_killed():
    """A render killed outright (SIGKILL: Blender crashing, a pipeline's timeout) leaves no
    worker using a core for nobody: each notices its parent is gone at its next cancel check."""
    here = os.path.dirname(os.path.abspath(__file__))
    p = subprocess.Popen([sys.executable, "-c", LONG_RENDER, here])
    try:
        t0 = time.monotonic()
        while len(_children(p.pid)) < 2 and time.monotonic() - t0 < 60:
            time.sleep(0.2)
        kids = _children(p.pid)
        assert len(kids) == 2, "the render did not start its two workers"
        time.sleep(2)  # into their first tiles (a tile takes tens of seconds here)
    finally:
        p.kill()
        p.wait()
    t0 = time.monotonic()
    while any(os.path.exists(f"/proc/{k}") for k in kids) and time.monotonic() - t0 < 15:
        time.sleep(0.2)
    left = [k for k in kids if os.path.exists(f"/proc/{k}")]
    for k in left:
        os.kill(k, signal.SIGKILL)
    assert not left, "workers outlived their render by 15 s"


DIES_ON_SECOND_TILE = """
import importlib, os
R = importlib.import_module("manylights.render")
first, calls = R.render_tile, []
def tile(ctx, t):
    calls.append(t)
    if len(calls) > 1:
        os._exit(7)
    return first(ctx, t)
R.render_tile = tile
import manylights.workers as w
w.serve()
"""


def test_a_worker_that_dies_mid_render_is_one_clear_error(monkeypatch):
    monkeypatch.setattr(workers, "START", DIES_ON_SECOND_TILE)
    s = cornell_scene(64, 64)
    with pytest.raises(ml.RenderError, match="a render worker stopped unexpectedly"):
        ml.render(s, ml.Settings(method="brute", lights=200, threads=2, processes=True, tile_size=16))
