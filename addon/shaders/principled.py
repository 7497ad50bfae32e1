"""Principled BSDF → Lambert diffuse (base colour, metallic) + one glossy lobe, and emission.

The dielectric layer's reflectance at normal incidence is F0 = ((IOR − 1)/(IOR + 1))² scaled by
2 × Specular IOR Level (0.5 leaves it unchanged, as in Blender); a metal reflects its base colour.
See manylights.materials for the lobe and its roughness mapping.
"""
from . import converter, input_value

# Inputs whose effect is not modelled, with the value at which they do nothing.
_UNMODELLED = {"Subsurface Weight": 0.0, "Transmission Weight": 0.0, "Coat Weight": 0.0,
               "Sheen Weight": 0.0, "Alpha": 1.0, "Anisotropic": 0.0, "Thin Film Thickness": 0.0}


@converter("ShaderNodeBsdfPrincipled")
def convert(node, warn):
    base = input_value(node, "Base Color", warn, (0.8, 0.8, 0.8, 1.0))
    metallic = input_value(node, "Metallic", warn, 0.0)
    roughness = input_value(node, "Roughness", warn, 0.5)
    ior = input_value(node, "IOR", warn, 1.5)
    level = input_value(node, "Specular IOR Level", warn, 0.5)
    e_color = input_value(node, "Emission Color", warn, (1.0, 1.0, 1.0, 1.0))
    e_strength = input_value(node, "Emission Strength", warn, 0.0)
    for name, neutral in _UNMODELLED.items():
        sock = node.inputs.get(name)
        if sock is not None and (sock.is_linked or abs(float(sock.default_value) - neutral) > 1e-6):
            warn(f"'{node.name}': '{name}' is not modelled")
    if node.inputs.get("Normal") is not None and node.inputs["Normal"].is_linked:
        warn(f"'{node.name}': the Normal input (bump or normal map) is not modelled")
    f0 = ((ior - 1) / (ior + 1)) ** 2 * 2 * level if ior > 0 else 0.0
    return {"base_color": tuple(base[:3]), "metallic": float(min(max(metallic, 0), 1)),
            "roughness": float(min(max(roughness, 0), 1)), "specular": float(min(max(f0, 0), 1)),
            "emission": tuple(float(c) * e_strength for c in e_color[:3])}
