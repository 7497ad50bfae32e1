"""Diffuse BSDF → Lambert."""
from . import converter, input_value, normal_value


@converter("ShaderNodeBsdfDiffuse")
def convert(node, warn):
    rough = input_value(node, "Roughness", warn, 0.0)
    if rough and rough > 0:
        warn(f"'{node.name}': Oren–Nayar roughness {rough:g} is not modelled; rendered as Lambert")
    found = []  # node trees behind the colour and the normal (graph.py)
    normal_value(node, warn, found)
    color = input_value(node, "Color", warn, (0.8, 0.8, 0.8, 1.0), "base_color", found)
    return {"base_color": tuple(color[:3]), "metallic": 0.0, "specular": 0.0, "roughness": 1.0,
            "textures": found}
