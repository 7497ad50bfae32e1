"""Worker processes: tiles rendered on every core.

NumPy holds the GIL through most of a lightcut's bookkeeping (bincount, ufunc.at, fancy indexing),
so threads gave lightcuts almost nothing. A render therefore runs its tiles in worker processes,
one per thread it may use, each single-threaded: a fresh interpreter started with this Python
(`sys.executable`, Blender's own inside Blender) and the parent's `sys.path`, so it imports the
same `manylights`. Nothing of the caller's `__main__` is imported again (as multiprocessing's
spawn would: a Blender script would run twice), and no process is forked from one whose Embree
and TBB threads are running.

The parent makes the lights (and, for MRCS, its clusters) once and sends them, with the scene
and the settings, to every worker; each builds its own Embree scene and light trees (the same
arrays from the same seeds), then renders the tiles it is given, one at a time, and sends back
the pixels. A tile depends only on the context and its rectangle (`render.render_tile`), so the
image does not depend on which worker renders what. Messages are pickles over the workers' stdin
and stdout; one thread per worker waits on its pipe, so the parent's thread stays free for
progress, tiles as they land, and cancellation (the workers are killed: a cancel is immediate).
"""
from __future__ import annotations

import os
import pickle
import queue
import subprocess
import sys
import threading

import numpy as np

from . import handoff

# below this much `work`, starting interpreters costs more than it gains (the Cornell box, 10K
# lights: a 128² border on threads 3.3 s, on two processes 4.0 s)
MIN_PIXELS = 128 * 128
MIN_TILE = 16  # the smallest edge `tile_size` gives a tile
# Light trees the parent already built (the automatic method's pilot) are handed to the workers
# (handoff.py) rather than built again in each, up to this size (the Cornell box, 300K lights:
# 149 MB, written in ~0.1 s against a 0.86 s build); larger ones are built there, so the render
# never holds a second copy of more than this
SEND_TREES = 1 << 30
START = "import manylights.workers as w; w.serve()"


def work(settings, pixels: int) -> float:
    """A render's work in pixels of one sample: the other methods render each gather sample as a
    pass; multidimensional lightcuts' cut grows with their logarithm (dof_motion, a 128 × 96
    border, one core: 256 samples cost 6.6× one — 1 + log2 256 = 9)."""
    n = max(1, settings.samples or 1)
    return pixels * (1 + np.log2(n) if settings.method == "mdlc" else n)


def wanted(settings, threads: int, tiles: int, work: float) -> bool:
    """Whether tiles go to worker processes: `work` as `work` counts it."""
    if settings.processes is not None:
        return bool(settings.processes) and threads > 1 and tiles > 1
    return threads > 1 and tiles > 1 and work >= MIN_PIXELS


def tile_size(settings, threads: int, width: int, height: int, work: float) -> int:
    """The tiles' edge for a region of width × height pixels: Settings.tile_size, halved (down to
    MIN_TILE) while workers would get fewer than two tiles each — a small border with many gather
    samples a pixel is work for every core (a 40 × 40 border is one tile of 64: one core). A
    pixel does not depend on its tile."""
    size = settings.tile_size
    if not wanted(settings, threads, 2, work):
        return size
    while size > MIN_TILE and -(-width // size) * -(-height // size) < 2 * threads:
        size //= 2
    return size


class WorkerError(RuntimeError):
    """A worker failed; `startup`: before any worker was ready (the render can go on in-process)."""

    def __init__(self, message, startup=False):
        super().__init__(message)
        self.startup = startup


class Pool:
    """`n` worker processes; `start` them early (interpreters load while the parent makes the
    lights), `init` them with the render's context, `run` the tiles."""

    def __init__(self, n: int):
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
        env["OMP_NUM_THREADS"] = "1"  # one core each: the pool is the parallelism
        self.procs = [subprocess.Popen([sys.executable, "-c", START], stdin=subprocess.PIPE,
                                       stdout=subprocess.PIPE, env=env) for _ in range(n)]
        self.inbox = queue.Queue()
        self.readers = []
        self.stats = {}
        self.started = False  # a worker said it was ready
        self.idle = []  # workers ready and waiting for a tile, between runs
        self.ready = 0
        self.shared = None  # the file the context was handed over in (handoff.py), None: the pipes
        handoff.sweep()

    def _send(self, k, msg):
        try:
            self.procs[k].stdin.write(msg if isinstance(msg, bytes) else pickle.dumps(msg, protocol=5))
            self.procs[k].stdin.flush()
        except (BrokenPipeError, OSError) as exc:
            raise WorkerError(f"a render worker stopped unexpectedly ({exc})",
                              startup=not self.started) from None

    def _read(self, k):
        out = self.procs[k].stdout
        try:
            while True:
                self.inbox.put((k, pickle.load(out)))
        except Exception:  # EOF, a killed worker, or its pipe closed under us by close()
            self.inbox.put((k, ("gone",)))

    def init(self, payload: dict):
        blob, self.shared = handoff.write("init", payload)
        for k in range(len(self.procs)):
            self._send(k, blob)
            t = threading.Thread(target=self._read, args=(k,), daemon=True)
            t.start()
            self.readers.append(t)

    def _next(self, cancelled):
        while True:
            if cancelled():
                from .brute import Cancelled
                raise Cancelled()
            try:
                return self.inbox.get(timeout=0.05)
            except queue.Empty:
                continue

    def run(self, tiles, land, cancelled):
        """Render `tiles`, calling land(tile, result) in this thread as each arrives; each worker
        gets its first tile when it is ready (or at once, when it waits from a run before), and its
        next when it returns one."""
        todo = list(range(len(tiles)))[::-1]
        busy = {}
        while self.idle and todo:
            k = self.idle.pop()
            busy[k] = todo.pop()
            self._send(k, ("tile", tiles[busy[k]]))
        while todo or busy:
            k, msg = self._next(cancelled)
            if msg[0] == "ready":
                self.started = True
                if not self.stats:
                    self.stats = msg[1]
                self.ready += 1
                if self.ready == len(self.procs):  # every worker has the context mapped
                    handoff.remove(self.shared)
            elif msg[0] == "done" and k in busy:
                land(tiles[busy.pop(k)], msg[1])
            else:
                self._fail(msg)
            if todo:
                busy[k] = todo.pop()
                self._send(k, ("tile", tiles[busy[k]]))
            else:
                self.idle.append(k)

    def _fail(self, msg):
        if msg[0] == "error":
            if msg[1] == "RenderError":
                from .render import RenderError
                raise RenderError(msg[2])
            raise WorkerError(f"a render worker failed: {msg[2]}", startup=not self.started)
        raise WorkerError("a render worker stopped unexpectedly (out of memory?)", startup=not self.started)

    def close(self):
        handoff.remove(self.shared)
        for p in self.procs:
            if p.poll() is None:
                p.kill()
        for p in self.procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass
        for t in self.readers:  # a dead worker's pipe ends in EOF: let its reader see it first
            t.join(timeout=1)
        for p in self.procs:
            for f in (p.stdin, p.stdout):
                try:
                    f.close()
                except OSError:
                    pass


def serve():
    """A worker's life: build the context from the parent's message, then render tiles until
    the pipe closes, or stop in the middle of one when the parent has died (killed, or Blender
    gone): an orphan must not go on using a core for nobody."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle: it stops us
    inp, out = sys.stdin.buffer, sys.stdout.buffer
    sys.stdout = sys.stderr  # anything printed must not mix with the replies
    parent = os.getppid()

    def orphaned():
        return os.getppid() != parent

    def reply(msg):
        out.write(pickle.dumps(msg, protocol=5))
        out.flush()
    try:
        import importlib
        R = importlib.import_module(__package__ + ".render")  # the module (the package exports its function)
        from .materials import MaterialTable
        from .tracer import Tracer
        kind, p = handoff.read(pickle.load(inp))
        scene, settings, lights = p["scene"], p["settings"], p["lights"]
        from . import cutout
        tracer = Tracer(scene.vertices, scene.size, 1, cutout.of_scene(scene), scene.motion)
        table = MaterialTable(scene.materials, scene.tex_coords, scene.colors)
        ctx = R.Context(scene, settings, tracer, lights, table, far=4 * scene.size,
                        cancelled=orphaned, pool=None, threads=1, n_vpl=p["n_vpl"])
        ctx._cache.update(p["cache"])
        if p["forest"]:  # the light trees lightcuts would build on first use, built now
            importlib.import_module(__package__ + ".lightcuts").forest(ctx)
        reply(("ready", dict(ctx.stats)))
        while True:
            try:
                kind, tile = pickle.load(inp)
            except EOFError:
                return
            reply(("done", R.render_tile(ctx, tile)))
    except Exception as exc:  # noqa: BLE001 - said to the parent, which reports it
        if orphaned():
            return  # nobody to tell
        import traceback
        name = type(exc).__name__
        reply(("error", name, str(exc) if name == "RenderError" else traceback.format_exc(limit=6)))
