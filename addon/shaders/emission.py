"""Emission shader → an emitting surface of radiance colour × strength (both faces), no reflection;
either may be driven by nodes (graph.py)."""
from . import converter, emission_value


@converter("ShaderNodeEmission")
def convert(node, warn):
    found = []
    emission = emission_value(node, warn, found, "Color", "Strength", (1.0, 1.0, 1.0, 1.0), 1.0)
    return {"base_color": (0.0, 0.0, 0.0), "specular": 0.0, "emission": emission, "textures": found}
