"""Motion blur: the transforms Blender gives at Cycles' motion steps, and the core's Motion.

With Motion Blur on, the engine evaluates the scene at each motion step over the shutter
(`RenderEngine.frame_set`, as Cycles does), keeps every object instance's and the camera's
world matrix there, and returns to the frame. The exporter then places each moving instance's
triangles at the core's instants (`manylights.motion`) by Cycles' interpolation between the steps.
What moves by deformation (armatures, shape keys, simulations) is blurred only as far as its
transform moves: named in a warning.
"""
from __future__ import annotations

import math

import numpy as np

from manylights import motion

DEFORMING = {"ARMATURE", "CLOTH", "SOFT_BODY", "MESH_CACHE", "MESH_SEQUENCE_CACHE", "WAVE", "OCEAN",
             "DYNAMIC_PAINT", "FLUID", "HOOK", "SIMPLE_DEFORM", "LATTICE", "CURVE", "NODES"}


def instance_key(inst) -> tuple:
    """What names an object instance at every step of one frame."""
    parent = inst.parent.original.name_full if inst.is_instance and inst.parent is not None else ""
    return inst.object.original.name_full, parent, tuple(inst.persistent_id)


def _matrix(m) -> np.ndarray:
    return np.array([list(row) for row in m], np.float64)


class Steps:
    """World matrices at the motion steps: `offsets` (S,) from the frame in frames; `instances`
    key → (S, 4, 4); `camera` (S, 4, 4) or None; the shutter (frames) and its position."""

    def __init__(self, offsets, instances, camera, shutter, position, steps_of, held):
        self.offsets, self.instances, self.camera = offsets, instances, camera
        self.shutter, self.position = shutter, position
        self.steps_of = steps_of  # object name → its own Steps setting (a subset of the offsets)
        self.held = held  # names of objects whose Motion Blur is off: held where they are at the frame

    def of(self, key):
        """(offsets, matrices) of an instance's own steps, or None if it was not seen at every step."""
        mats = self.instances.get(key)
        if mats is None or len(mats) != len(self.offsets):
            return None
        stride = 2 ** (self.finest - self.steps_of.get(key[0], 1))
        return self.offsets[::stride], mats[::stride]

    @property
    def finest(self) -> int:
        return max(self.steps_of.values(), default=1)


def collect(engine, depsgraph, warn) -> Steps | None:
    """Evaluate the scene at the motion steps (None without motion blur, or when the engine
    cannot change frames): every instance's and the camera's matrices there."""
    scene = depsgraph.scene
    r = scene.render
    if not r.use_motion_blur or r.motion_blur_shutter <= 0 or not hasattr(engine, "frame_set"):
        return None
    cyc = getattr(scene, "cycles", None)
    position = getattr(cyc, "motion_blur_position", "CENTER")
    if getattr(cyc, "rolling_shutter_type", "NONE") != "NONE":
        warn("rolling shutter is not modelled; the whole frame is exposed at once")
    curve = getattr(r, "motion_blur_shutter_curve", None)
    if curve is not None and _curve_not_flat(curve):
        warn("a shaped shutter curve is not modelled; the shutter is open evenly")
    steps_of, held = {}, set()
    for ob in scene.objects:
        c = getattr(ob, "cycles", None)
        if c is not None and not getattr(c, "use_motion_blur", True):
            held.add(ob.name_full)
        else:
            steps_of[ob.name_full] = max(1, int(getattr(c, "motion_steps", 1)))
    finest = max(steps_of.values(), default=1)
    offsets = motion.step_times(float(r.motion_blur_shutter), position, finest)
    frame, sub = scene.frame_current, scene.frame_subframe
    instances: dict = {}
    cams = []
    try:
        for off in offsets:
            t = frame + sub + off
            engine.frame_set(int(math.floor(t)), t - math.floor(t))
            for inst in depsgraph.object_instances:
                if inst.object.type in {"CAMERA"}:
                    continue
                instances.setdefault(instance_key(inst), []).append(_matrix(inst.matrix_world))
            cam = scene.camera
            cams.append(_matrix(cam.evaluated_get(depsgraph).matrix_world) if cam is not None else np.eye(4))
    finally:
        engine.frame_set(frame, sub)
    instances = {k: np.array(v) for k, v in instances.items()}
    return Steps(offsets, instances, np.array(cams), float(r.motion_blur_shutter), position, steps_of, held)


def _curve_not_flat(mapping) -> bool:
    try:
        pts = mapping.curves[0].points
        return any(abs(p.location[1] - pts[0].location[1]) > 1e-4 for p in pts)
    except (AttributeError, IndexError):
        return False


def moving(steps: Steps, key) -> bool:
    """Whether an instance moves over the shutter (and its Motion Blur is on)."""
    if key[0] in steps.held:
        return False
    own = steps.of(key)
    return own is not None and motion.moves(own[1])


def deltas(steps: Steps, key, matrix, times) -> np.ndarray | None:
    """(T, 4, 4) transforms taking an instance from `matrix` (where it is at the frame) to where
    it is at each of `times` (offsets from the frame), or None if it does not move."""
    if not moving(steps, key):
        return None
    own = steps.of(key)
    at = motion.interpolate_transforms(own[0], own[1], times)
    return at @ np.linalg.inv(matrix)


def camera_matrices(steps: Steps, camera_name: str, times) -> np.ndarray | None:
    """(T, 4, 4) camera-to-world at `times` (scale removed, as Blender's projection ignores
    it), or None if the camera does not move."""
    if steps.camera is None or camera_name in steps.held or not motion.moves(steps.camera):
        return None
    stride = 2 ** (steps.finest - steps.steps_of.get(camera_name, 1))
    at = motion.interpolate_transforms(steps.offsets[::stride], steps.camera[::stride], times)
    at[:, :3, :3] /= np.maximum(np.linalg.norm(at[:, :3, :3], axis=1, keepdims=True), 1e-30)
    return at


def deformation_warning(ob, warn):
    """Name an object whose shape may change over the shutter: only its transform is blurred."""
    original = ob.original
    c = getattr(original, "cycles", None)
    if c is not None and not getattr(c, "use_deform_motion", True):
        return
    shape_keys = getattr(getattr(original, "data", None), "shape_keys", None)
    kinds = {m.type for m in getattr(original, "modifiers", ())}
    if (kinds & DEFORMING) or (shape_keys is not None and shape_keys.animation_data is not None) or \
            (original.parent is not None and original.parent.type == "ARMATURE"):
        warn(f"object '{original.name}': deformation motion blur is not modelled; it is blurred only as "
             "its transform moves")


class SceneFrames:
    """A stand-in for the RenderEngine outside a render (scripts, benchmarks): `frame_set`
    through the scene itself, so `export.export(depsgraph, SceneFrames(scene))` sees the motion
    steps as a render does."""

    def __init__(self, scene):
        self.scene = scene

    def frame_set(self, frame: int, subframe: float):
        self.scene.frame_set(frame, subframe=subframe)


TRACK_POINTS = 1 << 16  # triangle corners whose travel on the frame is measured (a stride over them)


def instants(steps: Steps, scene, groups, camera_name, warn) -> int:
    """How many instants the render takes (`manylights.motion.instant_count`): from the travel on
    the frame, over the motion steps, of the moving triangles' corners — `groups` (triangle
    indices into `scene`, instance key, its matrix at the frame) — and, when the camera moves,
    of every triangle's."""
    tracks = []
    for tris, key, matrix in groups:
        d = deltas(steps, key, matrix, steps.offsets)  # (S, 4, 4): the frame → each step
        pick = tris[::max(1, 3 * len(tris) // TRACK_POINTS)]
        v = scene.vertices[pick].reshape(-1, 3).astype(np.float64)
        tracks.append(np.einsum("sij,pj->spi", d[:, :3, :3], v) + d[:, None, :3, 3])
    cams = camera_matrices(steps, camera_name, steps.offsets) if camera_name is not None else None
    if cams is not None:  # a moving camera: everything travels on the frame
        n = len(scene.vertices)
        v = scene.vertices[::max(1, 3 * n // TRACK_POINTS)].reshape(-1, 3).astype(np.float64)
        tracks.append(np.broadcast_to(v, (len(steps.offsets),) + v.shape))
    if not tracks:
        return motion.MIN_INSTANTS
    px = motion.travel(scene.camera, scene.width, scene.height, np.concatenate(tracks, axis=1), cams)
    count, want = motion.instant_count(px, sum(len(t) for t, _, _ in groups))
    if count < want:
        warn(f"motion blur: {count} instants where what moves travels {px:.0f} pixels and asks for {want} "
             "(memory: many moving triangles); a fast streak may show as separate copies")
    return count
