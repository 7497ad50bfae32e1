"""Let Blender evaluate a material input the core does not model (procedural textures, node
groups, …) into a texture on the object's UV map, which the core then reads like any image.

As for worlds (world_bake.py), a render engine cannot bake from inside its own render, so the
objects are written to a scratch .blend and a second Blender process bakes them with Cycles'
Emit bake: the input's node is wired into an Emission shader (a Normal input as the world-space
normal N/2 + ½, which the core reads as a world-space normal map), one sample per texel, a float
image of SIZE² texels on the active render UV map with a margin of MARGIN texels (so bilinear
lookups at island edges read the island's colour). One child bakes every input of a render.
Baked maps are cached per process by the material's node-tree fingerprint, the object and
its mesh, the input and the size: an animation bakes once.

This file is also the child's script: `python material_bake.py BLEND JOBS_JSON`.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

import numpy as np

SIZE = 1024  # texels a side: 8 MiB in half floats (RGBA)
MAX_JOBS = 64  # bakes per render at most (512 MiB of maps); the rest keep their inputs' own values
MARGIN = 8
TIMEOUT = 600
_cache: dict[str, np.ndarray] = {}


def _key(job, ob, mat) -> str:
    from .world_bake import fingerprint
    me = ob.data
    mesh = (me.name, len(me.vertices), len(me.polygons), len(me.uv_layers)) if hasattr(me, "vertices") else ()
    return json.dumps([fingerprint(mat.node_tree), ob.name, mesh, job["node"], job["socket"], job["size"],
                       job.get("encode", ""), [list(r) for r in ob.matrix_world]])


def bake(jobs: list[dict]) -> list[np.ndarray | str]:
    """For each job {object (bpy Object), material, node, socket, size}: (size, size, 4) float32
    texels (row 0 at v = 0), or a one-line reason it could not be baked."""
    todo = [j for j in jobs if _key(j, j["object"], j["material"]) not in _cache]
    failed = {}
    if todo:
        for j, res in zip(todo, _run(todo)):
            if isinstance(res, str):
                failed[id(j)] = res
            else:
                _cache[_key(j, j["object"], j["material"])] = res
    return [failed.get(id(j)) or _cache[_key(j, j["object"], j["material"])] for j in jobs]


def _run(jobs):
    import bpy
    from .world_bake import _command
    with tempfile.TemporaryDirectory(prefix="manylights-bake-") as tmp:
        blend = os.path.join(tmp, "bake.blend")
        objects = {j["object"] for j in jobs}
        bpy.data.libraries.write(blend, objects, path_remap="ABSOLUTE", fake_user=True)
        spec = [{"object": j["object"].name, "material": j["material"].name, "node": j["node"],
                 "socket": j["socket"], "size": j["size"], "encode": j.get("encode", ""),
                 "out": os.path.join(tmp, f"bake{i}.npy")}
                for i, j in enumerate(jobs)]
        spec_path = os.path.join(tmp, "jobs.json")
        with open(spec_path, "w") as f:
            json.dump(spec, f)
        cmd = _command(os.path.abspath(__file__), [blend, spec_path])
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT,
                                  env={**os.environ, "PYTHONNOUSERSITE": "1"})
        except subprocess.TimeoutExpired:
            return [f"baking took longer than {TIMEOUT} s"] * len(jobs)
        except OSError as e:
            return [f"could not start Blender to bake: {e}"] * len(jobs)
        lines = [ln for ln in (proc.stderr + proc.stdout).splitlines() if ln.strip()]
        reasons = {ln.split("\t")[1]: ln.split("\t")[2] for ln in lines if ln.startswith("BAKE-FAILED\t")}
        out = []
        for i, s in enumerate(spec):
            if os.path.exists(s["out"]):
                img = np.load(s["out"])
                out.append(np.nan_to_num(img, nan=0.0, posinf=0.0, neginf=0.0).astype(np.float32))
            else:
                last = lines[-1] if lines else f"exit {proc.returncode}"
                out.append(reasons.get(str(i)) or "baking failed: " + last)
        return out


def _child(argv):
    import bpy
    blend, spec_path = argv
    with open(spec_path) as f:
        jobs = json.load(f)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    with bpy.data.libraries.load(blend) as (_src, dst):
        dst.objects = sorted({j["object"] for j in jobs})
    scene = bpy.context.scene
    for ob in dst.objects:
        scene.collection.objects.link(ob)
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device, c.samples, c.use_denoising = "CPU", 1, False
    if hasattr(c, "bake_type"):
        c.bake_type = "EMIT"
    for i, job in enumerate(jobs):
        try:
            _bake_one(bpy, scene, job)
        except Exception as e:  # reported to the parent, one line per job
            print(f"BAKE-FAILED\t{i}\t{type(e).__name__}: {e}".replace("\n", " "), file=sys.stderr)


def _bake_one(bpy, scene, job):
    ob = bpy.data.objects[job["object"]]
    src_mat = bpy.data.materials[job["material"]]
    img = bpy.data.images.new("ManyLightsBake", job["size"], job["size"], alpha=True, float_buffer=True)
    img.colorspace_settings.name = "Non-Color"
    # The baked material: a copy whose output shows the input as emission; every other material
    # of the object gets an active image node too (Cycles bakes every face of the object).
    target = None
    for slot in ob.material_slots:
        m = slot.material
        if m is None or m.node_tree is None:
            continue
        is_target = m.name == src_mat.name
        m = m.copy()
        slot.material = m
        tree = m.node_tree
        node = tree.nodes.new("ShaderNodeTexImage")
        node.image = img
        for n in tree.nodes:
            n.select = False
        node.select = True
        tree.nodes.active = node
        if is_target:
            target = m
    if target is None:
        raise RuntimeError(f"material '{src_mat.name}' is not on object '{ob.name}'")
    tree = target.node_tree
    sock = next(s for s in tree.nodes[job["node"]].inputs if s.identifier == job["socket"])
    if not sock.is_linked:
        raise RuntimeError(f"input '{sock.name}' is not linked")
    from_socket = sock.links[0].from_socket
    emit = tree.nodes.new("ShaderNodeEmission")
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    for n in tree.nodes:
        if n.bl_idname == "ShaderNodeOutputMaterial":
            n.is_active_output = False
    out.is_active_output, out.target = True, "ALL"
    if job.get("encode") == "normal":  # a world-space normal, as a colour: N/2 + ½
        enc = tree.nodes.new("ShaderNodeVectorMath")
        enc.operation = "MULTIPLY_ADD"
        enc.inputs[1].default_value = (0.5, 0.5, 0.5)
        enc.inputs[2].default_value = (0.5, 0.5, 0.5)
        tree.links.new(from_socket, enc.inputs[0])
        from_socket = enc.outputs["Vector"]
    tree.links.new(from_socket, emit.inputs["Color"])
    emit.inputs["Strength"].default_value = 1.0
    tree.links.new(emit.outputs["Emission"], out.inputs["Surface"])
    for o in scene.objects:
        o.select_set(o == ob)
    bpy.context.view_layer.objects.active = ob
    uv = next((u.name for u in ob.data.uv_layers if u.active_render), None)
    if uv is None:
        raise RuntimeError(f"object '{ob.name}' has no UV map to bake onto")
    bpy.ops.object.bake(type="EMIT", margin=MARGIN, use_clear=True, uv_layer=uv, target="IMAGE_TEXTURES")
    n = job["size"]
    px = np.empty(n * n * 4, np.float32)
    img.pixels.foreach_get(px)
    np.save(job["out"], px.reshape(n, n, 4))  # row 0 at v = 0, as the core keeps textures


if __name__ == "__main__":
    _child(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:])
    sys.stdout.flush()
    os._exit(0)
