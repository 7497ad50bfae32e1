"""Image Texture and Normal Map nodes → the core's nodes (manylights.shader_nodes), with what
the exporter resolves later (texture_export.py).

An Image Texture reads Flat projection through an optional Mapping (Point, Texture or Vector,
its inputs unlinked) from a Texture Coordinate node's UV, Generated or Object output, a UV Map
node, or nothing (the active render UV map, as Cycles does). Anything else returns None and the
caller says what is not modelled.
"""
from __future__ import annotations

import math

import numpy as np

from manylights import shader_nodes as sn


def euler_matrix(rot) -> np.ndarray:
    """Blender's XYZ Euler rotation as a matrix: R = Rz · Ry · Rx."""
    x, y, z = (float(a) for a in rot)
    cx, sx, cy, sy, cz, sz = math.cos(x), math.sin(x), math.cos(y), math.sin(y), math.cos(z), math.sin(z)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _source(socket):
    """(link's from_socket, from_node) through reroutes, or (None, None)."""
    while socket is not None and socket.is_linked:
        link = socket.links[0]
        if link.is_muted:
            return None, None
        node = link.from_node
        if node.bl_idname == "NodeReroute":
            socket = node.inputs[0]
            continue
        return link.from_socket, node
    return None, None


def mapping_affine(node, why) -> np.ndarray | None:
    """A Mapping node as a (3, 4) affine map, or None (with `why(reason)`)."""
    if node.vector_type not in {"POINT", "TEXTURE", "VECTOR"}:
        why(f"a {node.vector_type.lower()} Mapping")
        return None
    if any(s.is_linked for s in node.inputs if s.identifier != "Vector"):
        why("a Mapping with linked location, rotation or scale")
        return None
    sock = node.inputs.get("Location")
    loc = np.array(sock.default_value[:3] if sock is not None else (0, 0, 0), np.float64)
    rot = euler_matrix(node.inputs["Rotation"].default_value)
    scale = np.array(node.inputs["Scale"].default_value[:3], np.float64)
    a = np.zeros((3, 4))
    if node.vector_type == "TEXTURE":  # the inverse: (Rᵀ (v − L)) / S, Blender's safe divide
        inv = np.divide(1.0, scale, out=np.zeros(3), where=scale != 0)
        a[:, :3] = inv[:, None] * rot.T
        a[:, 3] = -a[:, :3] @ loc
    else:
        a[:, :3] = rot * scale[None, :]
        a[:, 3] = loc if node.vector_type == "POINT" else 0
    return a


def coordinates(socket, why):
    """(coordinate key, affine (3, 4)) for an Image Texture's Vector input, or None. Keys:
    ("UV", name) ("" = the active render map), ("GENERATED",), ("OBJECT",)."""
    affine = np.eye(3, 4)
    out, node = _source(socket)
    if node is not None and node.bl_idname == "ShaderNodeMapping":
        affine = mapping_affine(node, why)
        if affine is None:
            return None
        out, node = _source(node.inputs["Vector"])
    if node is None:
        return ("UV", ""), affine
    if node.bl_idname == "ShaderNodeUVMap":
        return ("UV", node.uv_map), affine
    if node.bl_idname == "ShaderNodeTexCoord":
        kind = out.identifier
        if kind == "Object" and node.object is not None:
            why(f"Object coordinates of another object ('{node.object.name}')")
            return None
        if kind in {"UV", "Generated", "Object"}:
            return (("UV", "") if kind == "UV" else (kind.upper(),)), affine
        why(f"{kind} coordinates")
        return None
    why(f"coordinates from '{node.name}' ({node.bl_idname})")
    return None


def image_node(out, node, why):
    """An Image Texture node's output as the core's shader_nodes.Image, its `texture` still the
    export's description (a dict: image, node name, extension, interpolation, whether the Alpha
    output is used) and its `coords` the coordinate key, both resolved by the exporter
    (texture_export.py); None (with `why(reason)`) when not modelled."""
    if node.projection != "FLAT":
        why(f"'{node.name}': {node.projection.lower()} projection")
        return None
    coords = coordinates(node.inputs["Vector"], why)
    if coords is None:
        return None
    interp = node.interpolation if node.interpolation in {"Linear", "Closest"} else "Linear"
    if interp != node.interpolation:
        why(f"'{node.name}': {node.interpolation} interpolation (read as Linear)")  # a note, not a refusal
    spec = {"image": node.image, "node": node.name, "extension": node.extension, "interpolation": interp,
            "alpha_used": node.outputs["Alpha"].is_linked}
    return sn.Image(texture=spec, coords=coords[0], affine=coords[1],
                    output="alpha" if out.identifier == "Alpha" else "color")


def normal_input(socket, why):
    """A Normal Map node (tangent or world space, its Color an expression of nodes) behind a
    shader's Normal input, as a dict: target 'normal', expr, strength, space and the UV map key
    of its tangents; None (with `why(reason)`) for anything else."""
    out, node = _source(socket)
    if node is None:
        return None
    if node.bl_idname == "ShaderNodeBump":
        why("a Bump node")
        return None
    if node.bl_idname != "ShaderNodeNormalMap":
        why(f"'{node.name}' ({node.bl_idname}) into a Normal input")
        return None
    if node.space not in {"TANGENT", "WORLD"}:
        why(f"'{node.name}': a normal map in {node.space.lower().replace('_', ' ')} space")
        return None
    if node.inputs["Strength"].is_linked:
        why(f"'{node.name}': a linked Strength")
        return None
    from .graph import expression
    expr = expression(node.inputs["Color"], why)
    if expr is None:
        return None
    return {"target": "normal", "expr": expr, "strength": float(node.inputs["Strength"].default_value),
            "space": node.space, "tangent_key": ("TANGENT", node.uv_map)}
