"""Ray queries over one Embree scene (embreex), in large batches split across a thread pool.

embreex releases the GIL inside `run`, so a batch split into one chunk per worker runs on all
cores. Results do not depend on the split: each ray's answer is its own.
"""
from __future__ import annotations

import copy
import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

try:
    from embreex import rtcore_scene as _rtcs
    from embreex.mesh_construction import TriangleMesh as _TriangleMesh
except ImportError as exc:  # pragma: no cover - a broken install, reported clearly
    raise ImportError("manylights needs embreex (pip install embreex): " + str(exc)) from exc

# Rays per Embree call per worker: big enough that Python overhead vanishes, small enough that
# memory stays bounded (a chunk costs ~60 bytes per ray in and out).
CHUNK = 1 << 18
# Layers of cut-outs a ray passes at most (Cycles' Transparent bounces default to 8; more here,
# so a ray through foliage is not stopped where Cycles would go on).
CUTOUT_LAYERS = 32


def default_threads() -> int:
    return max(1, os.cpu_count() or 1)


class Tracer:
    """Closest-hit and occlusion queries. `epsilon` is the ray offset, scaled to the scene size."""

    def __init__(self, vertices: np.ndarray, scene_size: float, threads: int | None = None, cutout=None,
                 motion=None):
        """`cutout`: None, or (transparent(prim, u, v) → bool per hit, (T,) bool of the triangles
        that may be cut out): rays pass through such hits (alpha cut-outs, cutout.py).
        `motion` (motion.Motion or None): its moving triangles get a small Embree scene of their
        own at the frame and at each instant; `at(j)` traces the world at instant j."""
        self.triangle_count = int(len(vertices))
        self.cutout = cutout
        self.epsilon = float(max(scene_size, 1e-3) * 1e-5)
        self.threads = max(1, int(threads or default_threads()))
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None
        self._owner = True
        self._scene = None
        self._moving = None  # the moving triangles' scene at the current instant
        self._moving_ids = None  # (K,) their indices among all triangles
        self._instants = {}  # instant (None: the frame) → Embree scene of the moving triangles
        v = np.ascontiguousarray(vertices, np.float32).reshape(-1, 3, 3)
        if motion is not None and len(motion.triangles):
            ids = motion.triangles
            self._moving_ids = ids.astype(np.int32)
            self._instants[None] = _embree(v[ids])
            for j in range(motion.count):
                self._instants[j] = _embree(motion.vertices[j])
            self._moving = self._instants[None]
            v = v.copy()
            v[ids] = 0.0  # degenerate where the moving scenes hold them: never hit, ids kept
        if self.triangle_count:
            self._scene = _embree(v)

    def at(self, j: int | None) -> "Tracer":
        """This tracer in the world at motion instant j (None: at the frame). Shares the pool
        and the Embree scenes; itself when nothing moves."""
        if self._moving_ids is None:
            return self
        view = copy.copy(self)
        view._owner = False
        view._moving = self._instants[j]
        return view

    def close(self):
        if self._owner and self._pool is not None:
            self._pool.shutdown(wait=False)
            self._pool = None

    def __del__(self):
        self.close()

    def _map(self, fn, n: int, parallel: bool = True):
        """Run fn(slice) over [0, n) in chunks, on the pool; results in slice order.

        parallel=False runs on the calling thread: for callers that already spread their own
        work across the cores (a nested submit to the same pool could starve it)."""
        step = min(CHUNK, max(1, -(-n // self.threads)))
        slices = [slice(i, min(i + step, n)) for i in range(0, n, step)]
        if self._pool is None or len(slices) == 1 or not parallel:
            return [fn(s) for s in slices]
        return list(self._pool.map(fn, slices))

    def occluded(self, origins: np.ndarray, directions: np.ndarray, tmax: np.ndarray,
                 parallel: bool = True) -> np.ndarray:
        """True where something lies on the segment origin + t·dir, 0 < t < tmax (dir unit)."""
        n = len(origins)
        if n == 0 or self._scene is None:
            return np.zeros(n, bool)
        o = np.ascontiguousarray(origins, np.float32)
        d = np.ascontiguousarray(directions, np.float32)
        t = np.ascontiguousarray(tmax, np.float32)
        out = np.empty(n, bool)

        def run(s):
            # embreex overwrites the distance buffer it is given, so pass a copy.
            out[s] = self._scene.run(o[s], d[s], dists=t[s].copy(), query="OCCLUDED") != -1
            if self._moving is not None:
                out[s] |= self._moving.run(o[s], d[s], dists=t[s].copy(), query="OCCLUDED") != -1

        self._map(run, n, parallel)
        if self.cutout is not None and np.any(out):  # a blocker may be cut out: look closer
            idx = np.nonzero(out)[0]
            prim = self.intersect(o[idx], d[idx], t[idx], parallel)[0]
            out[idx] = prim >= 0
        return out

    def occluded_at(self, instants: np.ndarray, origins: np.ndarray, directions: np.ndarray,
                    tmax: np.ndarray, parallel: bool = True) -> np.ndarray:
        """`occluded` with each ray in the world at its own motion instant (n,): the still
        triangles traced once for every ray, the moving ones per instant for the rays they left
        open (through cut-outs: every instant's world whole, as `at(j).occluded`)."""
        out = np.zeros(len(origins), bool)
        if self._moving_ids is None or self.cutout is not None:
            for j in np.unique(instants):  # a loop over the instants present, each a batch of rays
                sel = np.nonzero(instants == j)[0]
                out[sel] = self.at(int(j)).occluded(origins[sel], directions[sel], tmax[sel], parallel)
            return out
        still = copy.copy(self)
        still._owner, still._moving = False, None
        out[:] = still.occluded(origins, directions, tmax, parallel)
        open_ = np.nonzero(~out)[0]
        inst = instants[open_]
        for j in np.unique(inst):
            sel = open_[inst == j]
            moving = copy.copy(still)
            moving._scene = self._instants[int(j)]
            out[sel] = moving.occluded(origins[sel], directions[sel], tmax[sel], parallel)
        return out

    def intersect(self, origins: np.ndarray, directions: np.ndarray, tmax: np.ndarray | float = 1e30,
                  parallel: bool = True):
        """Closest hits: (triangle index or -1, distance, barycentric u, v); through cut-outs."""
        prim, dist, u, v = self._closest(origins, directions, tmax, parallel)
        if self.cutout is None:
            return prim, dist, u, v
        transparent, may = self.cutout
        o = np.asarray(origins, np.float64)
        d = np.asarray(directions, np.float64)
        t = np.broadcast_to(np.asarray(tmax, np.float64), (len(o),))
        for _ in range(CUTOUT_LAYERS):  # a loop over layers of cut-outs, vectorised over the rays
            cand = np.nonzero(prim >= 0)[0]
            cand = cand[may[prim[cand]]]
            if len(cand):
                cand = cand[transparent(prim[cand], u[cand], v[cand])]
            if not len(cand):
                break
            start = dist[cand].astype(np.float64) + self.epsilon
            p2, d2, u2, v2 = self._closest((o[cand] + d[cand] * start[:, None]).astype(np.float32),
                                           d[cand].astype(np.float32), (t[cand] - start).astype(np.float32),
                                           parallel)
            prim[cand], u[cand], v[cand] = p2, u2, v2
            dist[cand] = np.where(p2 >= 0, start + d2, np.inf)
        return prim, dist, u, v

    def _closest(self, origins, directions, tmax, parallel=True):
        n = len(origins)
        prim = np.full(n, -1, np.int32)
        dist = np.full(n, np.inf, np.float32)
        u = np.zeros(n, np.float32)
        v = np.zeros(n, np.float32)
        if n == 0 or self._scene is None:
            return prim, dist, u, v
        o = np.ascontiguousarray(origins, np.float32)
        d = np.ascontiguousarray(directions, np.float32)
        t = np.broadcast_to(np.asarray(tmax, np.float32), (n,))

        def run(s):
            r = self._scene.run(o[s], d[s], dists=np.array(t[s], np.float32), query="INTERSECT", output=1)
            p = r["primID"]
            prim[s] = p
            hit = p >= 0
            dist[s] = np.where(hit, r["tfar"], np.inf)
            u[s] = r["u"]
            v[s] = r["v"]
            if self._moving is not None:  # the moving triangles, where they are nearer
                m = self._moving.run(o[s], d[s], dists=np.array(t[s], np.float32), query="INTERSECT",
                                     output=1)
                near = (m["primID"] >= 0) & (m["tfar"] < dist[s])
                if np.any(near):
                    i = np.nonzero(near)[0] + s.start
                    prim[i] = self._moving_ids[m["primID"][near]]
                    dist[i] = m["tfar"][near]
                    u[i], v[i] = m["u"][near], m["v"][near]

        self._map(run, n, parallel)
        return prim, dist, u, v


def _embree(vertices: np.ndarray):
    """An Embree scene of triangles (T, 3, 3), committed now (the first run commits), so a
    first query on two threads cannot race."""
    scene = _rtcs.EmbreeScene()
    _TriangleMesh(scene, np.ascontiguousarray(vertices, np.float32).reshape(-1, 3, 3))
    z = np.zeros((1, 3), np.float32)
    scene.run(z, np.array([[0, 0, 1]], np.float32), dists=np.ones(1, np.float32), query="OCCLUDED")
    return scene
