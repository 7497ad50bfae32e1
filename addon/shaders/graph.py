"""A shader input's node tree → an expression of the core's nodes (manylights.shader_nodes).

Followed from the input back through the nodes ordinary materials put between textures and
shaders (Mix, Math, Invert, ColorRamp, RGB Curves, Hue/Saturation/Value, Brightness/Contrast,
Gamma, Separate/Combine Color in RGB, RGB and Value, Color Attribute), down to Image Textures.
ColorRamp and RGB Curves are baked into 256-entry tables by Blender's own evaluation, as
Cycles does. A node that is not modelled makes the whole input None, with the reason.
"""
from __future__ import annotations

import numpy as np

from manylights import shader_nodes as sn

from .textures import _source, image_node

TABLE = 256  # Cycles' RAMP_TABLE_SIZE


def _const(sock, why):
    v = sock.default_value
    try:
        t = tuple(v)
    except TypeError:
        return sn.Const(float(v))
    if getattr(sock, "type", "RGBA") != "RGBA":
        why(f"a vector value into '{sock.name}'")
        return None
    return sn.Const(t[:3])


def expression(socket, why, _depth=0):
    """The core expression feeding `socket`, or None (with `why(reason)`)."""
    if _depth > 64:
        why("a node tree deeper than 64 nodes")
        return None
    out, node = _source(socket)
    if node is None:
        return _const(socket, why)
    if node.mute:
        why(f"the muted node '{node.name}'")
        return None
    fn = NODES.get(node.bl_idname)
    if fn is None:
        why(f"'{node.name}' ({node.bl_idname})")
        return None

    def sub(sock):
        return expression(sock, why, _depth + 1)
    return fn(node, out, sub, why)


def _inputs(node, sub, *names):
    vals = [sub(node.inputs[n]) for n in names]
    return None if any(v is None for v in vals) else vals


def _image(node, out, sub, why):
    return image_node(out, node, why)


def _rgb(node, out, sub, why):
    return sn.Const(tuple(out.default_value)[:3])


def _value(node, out, sub, why):
    return sn.Const(float(out.default_value))


def _output(out):
    return "alpha" if out.identifier == "Alpha" else "color"


def _color_attribute(node, out, sub, why):
    return sn.Attribute(index=("COLOR", node.layer_name), output=_output(out))


def _attribute(node, out, sub, why):
    if node.attribute_type != "GEOMETRY" or out.identifier not in {"Color", "Alpha"}:
        why(f"'{node.name}': a {node.attribute_type.lower()} attribute's {out.identifier}")
        return None
    return sn.Attribute(index=("COLOR", node.attribute_name), output=_output(out))


def _rgb_mode(node, why):
    mode = getattr(node, "mode", "RGB")
    if mode != "RGB":
        why(f"'{node.name}' in {mode} mode")
        return False
    return True


def _separate(node, out, sub, why):
    if not _rgb_mode(node, why):
        return None
    src = sub(node.inputs[0])
    ch = {"Red": 0, "Green": 1, "Blue": 2, "R": 0, "G": 1, "B": 2}.get(out.identifier)
    return None if src is None or ch is None else sn.Separate(src, ch)


def _combine(node, out, sub, why):
    if not _rgb_mode(node, why):
        return None
    v = _inputs(node, sub, 0, 1, 2)
    return None if v is None else sn.Combine(*v)


def _mix(node, out, sub, why):
    kind = node.data_type
    if kind not in {"RGBA", "FLOAT"}:
        why(f"'{node.name}': a {kind.lower()} Mix")
        return None
    if kind == "RGBA" and node.blend_type not in sn.BLENDS:
        why(f"'{node.name}': the {node.blend_type.lower()} blend")
        return None
    by_id = {s.identifier: s for s in node.inputs}
    suffix = "Color" if kind == "RGBA" else "Float"
    v = [sub(by_id[i]) for i in ("Factor_Float", f"A_{suffix}", f"B_{suffix}")]
    if any(x is None for x in v):
        return None
    return sn.Mix(node.blend_type, *v, clamp_factor=bool(node.clamp_factor),
                  clamp_result=bool(node.clamp_result) and kind == "RGBA", float_mode=kind == "FLOAT")


def _mix_rgb(node, out, sub, why):
    if node.blend_type not in sn.BLENDS:
        why(f"'{node.name}': the {node.blend_type.lower()} blend")
        return None
    v = _inputs(node, sub, "Fac", "Color1", "Color2")
    return None if v is None else sn.Mix(node.blend_type, *v, clamp_result=bool(node.use_clamp))


def _math(node, out, sub, why):
    if node.operation not in sn.MATH:
        why(f"'{node.name}': the {node.operation.lower()} operation")
        return None
    v = _inputs(node, sub, 0, 1, 2)
    return None if v is None else sn.Math(node.operation, *v, clamp=bool(node.use_clamp))


def _invert(node, out, sub, why):
    v = _inputs(node, sub, "Fac", "Color")
    return None if v is None else sn.Invert(*v)


def _ramp(node, out, sub, why):
    ramp = node.color_ramp
    if ramp.color_mode != "RGB":
        why(f"'{node.name}': a colour ramp in {ramp.color_mode} mode")
        return None
    fac = sub(node.inputs["Fac"])
    if fac is None:
        return None
    table = np.array([tuple(ramp.evaluate(i / (TABLE - 1))) for i in range(TABLE)], np.float64)
    return sn.Table(table, fac, interpolate=ramp.interpolation != "CONSTANT",
                    output="alpha" if out.identifier == "Alpha" else "color")


def _curves(node, out, sub, why):
    m = node.mapping
    m.initialize()
    if abs(m.clip_min_x) > 1e-6 or abs(m.clip_max_x - 1) > 1e-6:
        why(f"'{node.name}': curves beyond 0–1")
    v = _inputs(node, sub, "Fac", "Color")
    if v is None:
        return None
    xs = [i / (TABLE - 1) for i in range(TABLE)]
    table = np.ones((TABLE, 4))
    for c in range(3):  # the combined curve first, then the channel's, as Blender bakes them
        table[:, c] = [m.evaluate(m.curves[c], m.evaluate(m.curves[3], x)) for x in xs]
    return sn.Table(table, v[1], per_channel=True, fac=v[0])


def _hue_sat(node, out, sub, why):
    v = _inputs(node, sub, "Hue", "Saturation", "Value", "Fac", "Color")
    return None if v is None else sn.HueSat(*v)


def _bright(node, out, sub, why):
    v = _inputs(node, sub, "Color", "Bright", "Contrast")
    return None if v is None else sn.BrightContrast(*v)


def _gamma(node, out, sub, why):
    v = _inputs(node, sub, "Color", "Gamma")
    return None if v is None else sn.Gamma(*v)


NODES = {
    "ShaderNodeTexImage": _image, "ShaderNodeRGB": _rgb, "ShaderNodeValue": _value,
    "ShaderNodeVertexColor": _color_attribute, "ShaderNodeAttribute": _attribute,
    "ShaderNodeSeparateColor": _separate, "ShaderNodeSeparateRGB": _separate,
    "ShaderNodeCombineColor": _combine, "ShaderNodeCombineRGB": _combine,
    "ShaderNodeMix": _mix, "ShaderNodeMixRGB": _mix_rgb, "ShaderNodeMath": _math, "ShaderNodeInvert": _invert,
    "ShaderNodeValToRGB": _ramp, "ShaderNodeRGBCurve": _curves, "ShaderNodeHueSaturation": _hue_sat,
    "ShaderNodeBrightContrast": _bright, "ShaderNodeGamma": _gamma,
}


def constant(expr):
    """The expression's value when no image or attribute feeds it (a number or an RGB), else
    None."""
    if any(isinstance(n, (sn.Image, sn.Attribute)) for n in sn.leaves(expr)):
        return None
    at = sn.At(np.zeros(1, np.int64), np.zeros((1, 2)), [], [], [])
    v = np.asarray(expr.eval(at), np.float64)
    return float(v[0]) if v.ndim == 1 else tuple(float(x) for x in v[0])
