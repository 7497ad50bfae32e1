"""Principled BSDF → the core's layered model (metal, dielectric specular, Lambert diffuse) and
emission, as Cycles builds it (see manylights.materials).

The dielectric layer's reflectance at normal incidence is F0 = ((IOR − 1)/(IOR + 1))² scaled by
2 × Specular IOR Level (0.5 leaves it unchanged, as in Cycles; the core derives the layer's IOR
back from F0, as Cycles does); Specular Tint colours the dielectric's F0 and the metal's F82 edge;
the node's distribution chooses Multiscatter GGX (energy compensation) or GGX.
"""
from . import converter, emission_value, input_value, normal_value

# Inputs whose effect is not modelled, with the value at which they do nothing.
_UNMODELLED = {"Subsurface Weight": 0.0, "Transmission Weight": 0.0, "Coat Weight": 0.0,
               "Sheen Weight": 0.0, "Alpha": 1.0, "Anisotropic": 0.0, "Thin Film Thickness": 0.0,
               "Diffuse Roughness": 0.0}


@converter("ShaderNodeBsdfPrincipled")
def convert(node, warn):
    found = []  # node trees behind the inputs (graph.py)
    base = input_value(node, "Base Color", warn, (0.8, 0.8, 0.8, 1.0), "base_color", found)
    metallic = input_value(node, "Metallic", warn, 0.0, "metallic", found)
    roughness = input_value(node, "Roughness", warn, 0.5, "roughness", found)
    ior = input_value(node, "IOR", warn, 1.5)
    level = input_value(node, "Specular IOR Level", warn, 0.5)
    tint = input_value(node, "Specular Tint", warn, (1.0, 1.0, 1.0, 1.0))
    if isinstance(tint, float):  # Blender 3.x: a factor towards the base colour; not modelled
        tint = (1.0, 1.0, 1.0)
    emission = emission_value(node, warn, found, "Emission Color", "Emission Strength", (1.0, 1.0, 1.0, 1.0),
                              0.0)
    n_before = len(found)
    alpha = input_value(node, "Alpha", warn, 1.0, "alpha", found)  # a cut-out texture (manylights.cutout)
    cut_out = len(found) > n_before
    if not cut_out and node.inputs["Alpha"].is_linked and alpha < 1 - 1e-6:
        warn(f"'{node.name}': 'Alpha' is not modelled")
    for name, neutral in _UNMODELLED.items():
        if name == "Alpha" and (cut_out or node.inputs["Alpha"].is_linked):  # said once, above
            continue
        sock = node.inputs.get(name)
        if sock is not None and (sock.is_linked or abs(float(sock.default_value) - neutral) > 1e-6):
            warn(f"'{node.name}': '{name}' is not modelled")
    normal_value(node, warn, found)
    distribution = getattr(node, "distribution", "MULTI_GGX")
    if distribution not in {"GGX", "MULTI_GGX"}:
        warn(f"'{node.name}': distribution '{distribution}' is not modelled; using Multiscatter GGX")
    ior = max(float(ior), 1e-5)
    if ior < 1:
        warn(f"'{node.name}': an IOR below 1 is not modelled; using {1 / ior:.3g}")
        ior = 1 / ior
    f0 = ((ior - 1) / (ior + 1)) ** 2 * 2 * max(float(level), 0.0)
    return {"base_color": tuple(max(float(c), 0.0) for c in base[:3]),
            "metallic": float(min(max(metallic, 0), 1)),
            "roughness": float(min(max(roughness, 0), 1)), "specular": float(min(max(f0, 0), 1)),
            "specular_tint": tuple(max(float(c), 0.0) for c in tint[:3]),
            "multiscatter": distribution != "GGX", "textures": found,
            "emission": emission}
