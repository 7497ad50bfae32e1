"""Emission shader → an emitting surface of radiance colour × strength (both faces), no reflection."""
from . import converter, input_value


@converter("ShaderNodeEmission")
def convert(node, warn):
    color = input_value(node, "Color", warn, (1.0, 1.0, 1.0, 1.0))
    strength = input_value(node, "Strength", warn, 1.0)
    return {"base_color": (0.0, 0.0, 0.0), "specular": 0.0,
            "emission": tuple(float(c) * strength for c in color[:3])}
