"""Blender materials → the core's material rows, one small converter per shader node type.

A converter takes the node that feeds the Material Output's Surface and a `warn(message)`
callback, and returns a dict of the core's material fields (see `manylights.Materials.make`).
A node type without a converter *is* the "not modelled" warning: the surface falls back to grey
diffuse. Adding a node type is adding one module here.
"""
from manylights.scene import default_material

from . import graph, textures

CONVERTERS = {}


def converter(bl_idname):
    def wrap(fn):
        CONVERTERS[bl_idname] = fn
        return fn
    return wrap


def input_value(node, name, warn, default=None, target=None, found=None):
    """An input's own value. A linked input is modelled when the caller names the core's
    `target` (base_color, roughness, metallic, alpha) and its nodes are (graph.py): a constant
    tree gives its value, else {target, expr} is appended to `found`; anything else linked is
    not modelled and the input's own value is used."""
    sock = node.inputs.get(name)
    if sock is None:
        return default
    value = sock.default_value
    try:
        value = tuple(value)
    except TypeError:
        value = float(value)
    if sock.is_linked:
        reasons = []
        expr = graph.expression(sock, reasons.append) if target is not None and found is not None else None
        notes = [r for r in reasons if r.endswith("(read as Linear)")]
        if expr is not None:
            for r in notes:
                warn(f"{r} is not modelled")
            const = graph.constant(expr)
            if const is None:
                found.append({"target": target, "expr": expr})
            else:
                return const if isinstance(const, float) else const + (1.0,)
        else:
            src = sock.links[0].from_node
            causes = [r for r in reasons if r not in notes]
            extra = f" ({'; '.join(causes)})" if causes else ""
            if target is not None and found is not None:  # Blender evaluates it (material_bake.py)
                from manylights import shader_nodes as sn
                bake = {"bake": {"node": node.name, "socket": sock.identifier, "input": name,
                                 "why": "; ".join(causes) or f"node '{src.name}' ({src.bl_idname})"}}
                found.append({"target": target, "expr": sn.Image(texture=bake, coords=("UV", ""))})
            else:
                warn(f"input '{name}' of '{node.name}' is driven by node '{src.name}' ({src.bl_idname})"
                     f"{extra}, which Many Lights does not model; using the input's own value")
    return value


def emission_value(node, warn, found, color_name, strength_name, color_default, strength_default):
    """An emission's radiance, colour × strength, as a constant RGB; where either is driven by
    nodes, {target emission, expr} goes to `found` and the constant is what the material's own
    values give (the core reads the expression at every point)."""
    parts = []
    values = []
    for name, default in ((color_name, color_default), (strength_name, strength_default)):
        sub = []
        v = input_value(node, name, warn, default, "emission", sub)
        values.append(v)
        parts.append(sub[0]["expr"] if sub else None)
    color, strength = values
    const = tuple(float(c) * float(strength) for c in color[:3])
    if parts[0] is None and parts[1] is None:
        return const
    from manylights import shader_nodes as sn
    c = parts[0] if parts[0] is not None else sn.Const(tuple(color[:3]))
    k = parts[1] if parts[1] is not None else sn.Const(float(strength))
    found.append({"target": "emission", "expr": sn.Scale(c, k)})
    return const


def normal_value(node, warn, found, name="Normal"):
    """A shader's Normal input: a Normal Map (tangent or world space) of modelled nodes, or else
    the normal Blender computes (Bump, …) baked in world space, is appended to `found`."""
    sock = node.inputs.get(name)
    if sock is None or not sock.is_linked:
        return
    reasons = []
    spec = textures.normal_input(sock, reasons.append)
    if spec is None:  # Blender bakes the normal it makes, in world space (material_bake.py)
        from manylights import shader_nodes as sn
        bake = {"bake": {"node": node.name, "socket": sock.identifier, "input": name, "encode": "normal",
                         "why": "; ".join(reasons) or "nodes"}}
        found.append({"target": "normal", "expr": sn.Image(texture=bake, coords=("UV", "")), "strength": 1.0,
                      "space": "WORLD", "tangent_key": None})
    else:
        found.append(spec)


def _follow(socket):
    """The node feeding a socket, through reroutes."""
    while socket is not None and socket.is_linked:
        node = socket.links[0].from_node
        if node.bl_idname == "NodeReroute":
            socket = node.inputs[0]
            continue
        return node
    return None


def _output_node(tree):
    outs = [n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial"]
    for n in outs:
        if n.is_active_output and n.target in {"ALL", "CYCLES"}:
            return n
    return outs[0] if outs else None


def convert_material(mat, warn):
    """The core's description of a Blender material; `warn(text)` names what is not modelled."""
    if mat is None:
        return default_material()
    name = mat.name
    def w(text):
        warn(f"material '{name}': {text}")
    tree = mat.node_tree
    if tree is None:
        row = dict(default_material(name))
        row["base_color"] = tuple(mat.diffuse_color[:3])
        return row
    out = _output_node(tree)
    node = _follow(out.inputs["Surface"]) if out is not None else None
    if node is None:
        # Cycles renders a material without a surface shader black.
        return {"name": name, "base_color": (0.0, 0.0, 0.0), "emission": (0.0, 0.0, 0.0)}
    fn = CONVERTERS.get(node.bl_idname)
    if fn is None:
        w(f"shader node '{node.name}' ({node.bl_idname}) is not modelled; rendered as grey diffuse")
        return default_material(name)
    row = dict(default_material(name))
    row.update(fn(node, w))
    row["name"] = name
    # How Cycles shadows bent normals (normal_map.shadowing): Bump Map Correction, on unless
    # switched off, is Conty Estevez's GGX term in Blender 5 and Chiang's in Blender 4
    import bpy
    correction = bool(getattr(getattr(mat, "cycles", None), "use_bump_map_correction", True))
    row["bump_model"] = (1 if bpy.app.version >= (5, 0, 0) else 2) if correction else 0
    return row


from . import diffuse, emission, principled  # noqa: E402,F401  (register the converters)
