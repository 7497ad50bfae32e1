"""Motion blur: moving objects and a moving camera at discrete instants over the shutter.

Cycles draws each camera ray's time uniformly over the shutter and places an object there by
interpolating the transforms Blender gives at the object's motion steps (translation and scale
linearly, rotation by quaternion slerp; 3 steps by default: the shutter's start, middle and end).
Here time takes `count` instants, the centres of the shutter cut into equal parts; an eye sample
draws one (stratified, `render._eye_samples`), and everything its path does — hits, shadow rays
to every light, glossy bounces — happens in the world at that instant. Lights and VPLs are made
once, at the frame's own time, and stay there: a light's motion is not blurred (warned), and a
VPL on a moving object stays where it was at the frame (its light is a bounce off the object).

Only moving triangles are stored per instant (`Motion`); the tracer keeps one Embree scene of
everything else and one small scene per instant (`tracer.Tracer.at`), and `scene_at` gives the
scene at an instant without copying what does not move.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

INSTANTS = 16  # instants over the shutter where no travel is known (a Motion built by hand)
# How many instants a render takes (`instant_count`): one per pixel the fastest point of what
# moves travels on the frame over the shutter, so a streak is a blend of copies at most a pixel
# apart — inside Blender's default pixel filter (Blackman-Harris, 1.5 px), which blurs them into
# one streak; 16 fixed instants left a ball crossing 116 px of a 1080p frame as 16 copies 7 px
# apart. At least MIN_INSTANTS (a slow mover's shadow may move faster than the mover), at most
# MAX_INSTANTS, and at most TRIANGLE_INSTANTS moving triangles × instants (each instant stores
# its moving triangles and an Embree scene of them: ~100 bytes a triangle-instant).
PIXELS_PER_INSTANT = 1.0
MIN_INSTANTS, MAX_INSTANTS = 4, 64
TRIANGLE_INSTANTS = 1 << 24


@dataclass
class Motion:
    """What moves over the shutter. T instants, K moving triangles."""

    times: np.ndarray  # (T,) the instants' offsets from the frame, in frames
    triangles: np.ndarray  # (K,) int64 the moving triangles (indices into the Scene's)
    vertices: np.ndarray  # (T, K, 3, 3) float32 their corners at each instant
    normals: np.ndarray  # (T, K, 3, 3) float32 their shading normals at each instant
    tangents: list = field(default_factory=list)  # per Scene.tangents entry: (T, K, 3, 4)
    cameras: np.ndarray | None = None  # (T, 4, 4) camera-to-world at each instant; None: still

    def __post_init__(self):
        self.times = np.asarray(self.times, np.float64).reshape(-1)
        self.triangles = np.asarray(self.triangles, np.int64).reshape(-1)
        t, k = len(self.times), len(self.triangles)
        self.vertices = np.ascontiguousarray(self.vertices, np.float32).reshape(t, k, 3, 3)
        self.normals = np.ascontiguousarray(self.normals, np.float32).reshape(t, k, 3, 3)
        self.tangents = [np.ascontiguousarray(x, np.float32).reshape(t, k, 3, 4) for x in self.tangents]
        if self.cameras is not None:
            self.cameras = np.asarray(self.cameras, np.float64).reshape(t, 4, 4)

    @property
    def count(self) -> int:
        return len(self.times)


def instant_times(shutter: float, position: str = "CENTER", count: int = INSTANTS) -> np.ndarray:
    """(count,) offsets from the frame, in frames: the centres of `count` equal parts of a
    shutter of `shutter` frames opening at the frame (START), closing at it (END) or centred
    on it (CENTER), as Blender's Shutter and Position set it."""
    u = (np.arange(count) + 0.5) / count
    return shutter * (u - {"START": 0.0, "END": 1.0}.get(position, 0.5))


def travel(camera, width: int, height: int, tracks: np.ndarray, cameras: np.ndarray | None = None) -> float:
    """The longest path (pixels) on the frame of points at the motion steps: `tracks` (S, P, 3)
    world positions at the S steps, `cameras` (S, 4, 4) the camera-to-world there (None: still).
    Steps where a point is behind the camera do not count."""
    from .camera import project
    tracks = np.asarray(tracks, np.float64)
    if tracks.ndim != 3 or len(tracks) < 2 or tracks.shape[1] == 0:
        return 0.0
    pix = np.stack([project(camera, width, height, tracks[s], None if cameras is None else cameras[s])
                    for s in range(len(tracks))])  # a loop over the few motion steps
    seg = np.linalg.norm(np.diff(pix, axis=0), axis=2)
    total = np.nansum(seg, axis=0)
    return float(total.max()) if len(total) else 0.0


def instant_count(travel_px: float, moving_triangles: int) -> tuple[int, int]:
    """(instants, what the travel asked for): PIXELS_PER_INSTANT of travel per instant, within
    [MIN_INSTANTS, MAX_INSTANTS] and the TRIANGLE_INSTANTS memory budget."""
    want = int(np.clip(np.ceil(max(travel_px, 0.0) / PIXELS_PER_INSTANT), MIN_INSTANTS, MAX_INSTANTS))
    room = max(MIN_INSTANTS, TRIANGLE_INSTANTS // max(1, int(moving_triangles)))
    return min(want, room), want


def step_times(shutter: float, position: str = "CENTER", steps: int = 1) -> np.ndarray:
    """Offsets from the frame of Cycles' motion steps for an object's Steps setting:
    2^steps + 1 transforms evenly over the shutter (Steps 1: start, middle, end)."""
    n = (2 << (max(1, steps) - 1)) + 1
    return shutter * (np.linspace(0.0, 1.0, n) - {"START": 0.0, "END": 1.0}.get(position, 0.5))


def _quaternion(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    w = np.sqrt(max(0.0, 1 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    x = np.copysign(np.sqrt(max(0.0, 1 + r[0, 0] - r[1, 1] - r[2, 2])) / 2, r[2, 1] - r[1, 2])
    y = np.copysign(np.sqrt(max(0.0, 1 - r[0, 0] + r[1, 1] - r[2, 2])) / 2, r[0, 2] - r[2, 0])
    z = np.copysign(np.sqrt(max(0.0, 1 - r[0, 0] - r[1, 1] + r[2, 2])) / 2, r[1, 0] - r[0, 1])
    q = np.array([w, x, y, z])
    return q / np.linalg.norm(q)


def _rotation(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _slerp(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    if np.dot(a, b) < 0:
        b = -b  # the shorter way round
    c = float(np.clip(np.dot(a, b), -1, 1))
    if c > 0.9995:
        q = a + t * (b - a)
    else:
        th = np.arccos(c)
        q = (np.sin((1 - t) * th) * a + np.sin(t * th) * b) / np.sin(th)
    return q / np.linalg.norm(q)


def _decompose(m: np.ndarray):
    """(translation, rotation quaternion, stretch S) with m[:3, :3] = R S (polar decomposition;
    a mirroring transform keeps its flip in S)."""
    a = m[:3, :3]
    u, s, vt = np.linalg.svd(a)
    r = u @ vt
    if np.linalg.det(r) < 0:
        u[:, -1] *= -1
        r = u @ vt
    return m[:3, 3].copy(), _quaternion(r), r.T @ a


def interpolate_transforms(step_offsets, matrices, offsets) -> np.ndarray:
    """(len(offsets), 4, 4): transforms given at `step_offsets` (increasing) interpolated at
    `offsets` as Cycles does between motion steps — translation and stretch linearly, rotation
    by slerp — and held beyond the ends."""
    steps = np.asarray(step_offsets, np.float64)
    parts = [_decompose(np.asarray(m, np.float64)) for m in matrices]
    out = np.tile(np.eye(4), (len(offsets), 1, 1))
    for i, t in enumerate(np.asarray(offsets, np.float64)):  # a handful of instants, not pixels
        if len(steps) == 1:
            f, (ta, qa, sa), (tb, qb, sb) = 0.0, parts[0], parts[0]
        else:
            k = int(np.clip(np.searchsorted(steps, t, side="right") - 1, 0, len(steps) - 2))
            f = float(np.clip((t - steps[k]) / max(steps[k + 1] - steps[k], 1e-12), 0, 1))
            (ta, qa, sa), (tb, qb, sb) = parts[k], parts[k + 1]
        out[i, :3, :3] = _rotation(_slerp(qa, qb, f)) @ ((1 - f) * sa + f * sb)
        out[i, :3, 3] = (1 - f) * ta + f * tb
    return out


def moves(matrices, tolerance: float = 1e-7) -> bool:
    """Whether transforms at the motion steps differ (relative to the transform's size)."""
    m = np.asarray(matrices, np.float64)
    scale = max(1.0, float(np.max(np.abs(m))))
    return bool(np.max(np.abs(m - m[:1])) > tolerance * scale)


class Rows:
    """A per-triangle array with some rows replaced: indexing by triangle (an int array) gives
    the base rows, and the replacement where a triangle moves. Nothing is copied up front."""

    def __init__(self, base: np.ndarray, triangles: np.ndarray, values: np.ndarray):
        self.base, self.values = base, values
        self.slot = np.full(len(base), -1, np.int64)
        self.slot[triangles] = np.arange(len(triangles))
        self.shape, self.dtype = base.shape, base.dtype

    def __len__(self) -> int:
        return len(self.base)

    def __getitem__(self, t):
        out = np.array(self.base[t], copy=True)
        s = self.slot[t]
        moved = s >= 0
        if np.any(moved):
            out[moved] = self.values[s[moved]]
        return out


def scene_at(scene, j: int | None):
    """The scene at instant j (None: at the frame): moving triangles where they are then, the
    camera where it is then. A shallow copy: what does not move is shared."""
    m = scene.motion
    if m is None or j is None:
        return scene
    out = copy.copy(scene)
    out.motion = None
    k = m.triangles
    if len(k):
        out.vertices = Rows(scene.vertices, k, m.vertices[j])
        out.normals = Rows(scene.normals, k, m.normals[j])
        out.tangents = [Rows(base, k, per[j]) for base, per in zip(scene.tangents, m.tangents)]
    if m.cameras is not None and scene.camera is not None:
        out.camera = copy.copy(scene.camera)
        out.camera.matrix = m.cameras[j]
        out.world = copy.copy(scene.world)
        out.world.plate = None  # rendered from the camera at the frame
    return out


def rigid(scene, groups, times, cameras=None) -> Motion | None:
    """The Motion of rigidly moving triangle groups: `groups` is a list of (triangle indices
    (k,), (T, 4, 4) transforms taking each triangle from where it is in the scene to where it
    is at each instant); `cameras` (T, 4, 4) or None. None when nothing moves."""
    groups = [(np.asarray(t, np.int64), np.asarray(d, np.float64)) for t, d in groups if len(t)]
    if not groups and cameras is None:
        return None
    count = len(times)
    ids = np.concatenate([t for t, _ in groups]) if groups else np.zeros(0, np.int64)
    verts = np.zeros((count, len(ids), 3, 3), np.float32)
    norms = np.zeros((count, len(ids), 3, 3), np.float32)
    tangents = [np.zeros((count, len(ids), 3, 4), np.float32) for _ in scene.tangents]
    at = 0
    for tris, deltas in groups:
        k = slice(at, at + len(tris))
        v = scene.vertices[tris].astype(np.float64)
        n = scene.normals[tris].astype(np.float64)
        for j, d in enumerate(deltas):
            a = d[:3, :3]
            verts[j, k] = v @ a.T + d[:3, 3]
            inv_t = np.linalg.inv(a).T if abs(np.linalg.det(a)) > 1e-30 else a
            nj = n @ inv_t.T
            norms[j, k] = nj / np.maximum(np.linalg.norm(nj, axis=-1, keepdims=True), 1e-30)
            for out, base in zip(tangents, scene.tangents):
                t4 = base[tris].astype(np.float64)
                out[j, k, :, :3] = t4[..., :3] @ a.T
                out[j, k, :, 3] = t4[..., 3]
        at += len(tris)
    return Motion(times=times, triangles=ids, vertices=verts, normals=norms, tangents=tangents,
                  cameras=cameras)
