"""Blender images and texture coordinates → the core's `Texture`s, `TextureInput`s and
`Scene.tex_coords` (manylights.textures).

Each image is read once per (extension, interpolation) and kept as Blender stores it: 8-bit
images as bytes (sRGB ones linearised after lookup, as Cycles does), float images as half
floats where they fit. A missing image is Cycles' magenta, with a warning naming it.
"""
from __future__ import annotations

import numpy as np

from manylights import shader_nodes as sn
from manylights.textures import Texture

from . import material_bake


LINEAR_SPACES = {"Non-Color", "Linear", "Linear Rec.709", "Linear CIE-XYZ E", "Raw", "Utility - Raw"}
HALF_MAX = 65504.0


def image_texture(img, extension, interpolation, warn) -> Texture | None:
    """The core's texture of a Blender image, or None when it has no pixels."""
    w, h = img.size
    if w == 0 or h == 0:
        return None
    if img.source not in {"FILE", "GENERATED"}:
        warn(f"image '{img.name}': a {img.source.lower()} image is read at its current frame or first tile")
    c = img.channels
    buf = np.empty(w * h * c, np.float32)
    img.pixels.foreach_get(buf)
    px = buf.reshape(h, w, c)  # row 0 at the bottom, as the core keeps it
    space = img.colorspace_settings.name
    srgb = False
    if img.is_float:
        px = px.astype(np.float16) if np.all(np.abs(px) < HALF_MAX) else px
    else:
        srgb = space == "sRGB"
        if not srgb and space not in LINEAR_SPACES:
            warn(f"image '{img.name}': colour space '{space}' is not modelled; read as linear")
        px = np.round(np.clip(px, 0, 1) * 255).astype(np.uint8)
    if px.shape[2] == 4 and np.all(px[..., 3] == (255 if px.dtype == np.uint8 else 1)):
        px = px[..., :3]  # opaque: no alpha to keep
    elif px.shape[2] == 4 and associates_alpha(img):  # Cycles keeps colour times alpha, as stored
        a = px[..., 3:].astype(np.float32) / (255 if px.dtype == np.uint8 else 1)
        px = np.concatenate([np.floor(px[..., :3] * a + 1e-4).astype(px.dtype) if px.dtype == np.uint8
                             else (px[..., :3] * a).astype(px.dtype), px[..., 3:]], axis=2)
    ext = extension if extension in {"REPEAT", "EXTEND", "CLIP", "MIRROR"} else "REPEAT"
    return Texture(px, srgb=srgb, extension=ext, interpolation=interpolation, name=img.name)


def associates_alpha(img) -> bool:
    """Whether Cycles premultiplies the image's colour by its alpha when it loads it: straight
    or premultiplied colour images, not data (Non-Color) nor channel-packed ones. The Color
    output then stays premultiplied unless the node's Alpha output is used."""
    return (getattr(img, "alpha_mode", "STRAIGHT") not in {"CHANNEL_PACKED", "NONE"}
            and not img.colorspace_settings.is_data)


class TextureExport:
    """Collects textures and coordinate kinds over one export."""

    def __init__(self, warn):
        self.warn = warn
        self.textures: list[Texture] = []
        self._index: dict = {}
        self.keys: list[tuple] = []  # coordinate kinds, in the order of Scene.tex_coords
        self.tangent_keys: list[tuple] = []  # ("TANGENT", UV map), in the order of Scene.tangents
        self.color_keys: list[tuple] = []  # ("COLOR", attribute), in the order of Scene.colors
        self.jobs: list[dict] = []  # inputs Blender bakes (material_bake.py), with what to patch

    def _texture(self, spec, warn):
        img = spec["image"]
        if img is None:
            return None
        key = (img.name_full, spec["extension"], spec["interpolation"])
        if key not in self._index:
            tex = image_texture(img, spec["extension"], spec["interpolation"], warn)
            self._index[key] = None if tex is None else len(self.textures)
            if tex is not None:
                self.textures.append(tex)
        return self._index[key]

    @staticmethod
    def needs_object(row: dict) -> bool:
        """Whether a converted row has inputs Blender must bake per object."""
        return any(isinstance(n, sn.Image) and isinstance(n.texture, dict) and "bake" in n.texture
                   for spec in row.get("textures", ()) for n in sn.leaves(spec["expr"]))

    def bind(self, row: dict, ob=None, mat=None) -> dict:
        """A converted material row with its node trees resolved into the core's bindings: each
        image read once (a missing one: Cycles' magenta, with a warning), coordinate kinds,
        tangents and colour attributes numbered as the scene will hold them, and inputs to bake
        queued for object `ob` (its own row: `run_bakes` fills them in)."""
        row = dict(row)
        row["textures"] = [dict(spec, expr=sn.clone(spec["expr"])) for spec in row.get("textures", ())]
        name = row.get("name", "?")
        if ob is not None and self.needs_object(row):
            name += f"' on object '{ob.name}"

        def w(text):
            self.warn(f"material '{name}': {text}")
        bound, used = [], []
        for spec in row.pop("textures", None) or []:
            expr = spec["expr"]
            for node in sn.leaves(expr):
                if isinstance(node, sn.Image) and isinstance(node.texture, dict) and "bake" in node.texture:
                    what = node.texture["bake"]
                    self.jobs.append({"object": ob, "material": mat, "node": what["node"],
                                      "socket": what["socket"], "encode": what.get("encode", ""),
                                      "size": material_bake.SIZE,
                                      "what": what, "leaf": node, "row": row, "warn": w})
                    node.coords = self._number(self.keys, node.coords, used)
                elif isinstance(node, sn.Image) and isinstance(node.texture, dict):
                    tex = node.texture
                    t = self._texture(tex, w)
                    if t is None:
                        img = tex["image"]
                        what = (f"image '{img.name}' has no pixels (missing file?)" if img is not None
                                else "has no image")
                        w(f"'{tex['node']}' {what}; rendered magenta, as Blender does")
                        t = -1
                    node.unassociate = bool(t >= 0 and tex["alpha_used"] and associates_alpha(tex["image"]))
                    node.texture = t
                    node.coords = self._number(self.keys, node.coords, used)
                elif isinstance(node, sn.Attribute) and isinstance(node.index, tuple):
                    node.index = self._number(self.color_keys, node.index, used)
            b = {"target": spec["target"], "expr": expr}
            if spec["target"] == "alpha" and isinstance(expr, sn.Image) and expr.texture >= 0:
                self._check_cutout(self.textures[expr.texture], expr, w)
            if spec["target"] == "normal":
                b.update(strength=spec["strength"], space=spec["space"])
                if spec["space"] == "TANGENT":
                    b["tangents"] = self._number(self.tangent_keys, spec["tangent_key"], used)
            bound.append(b)
        row["textures"] = bound
        row["_coord_keys"] = used
        return row

    def run_bakes(self):
        """Bake every queued input (one Blender child for all) and bind the maps; an input that
        cannot be baked keeps the material's own value, with the reason."""
        if not self.jobs:
            return
        over = self.jobs[material_bake.MAX_JOBS:]
        for job in over:  # too many objects to bake for: said, and left at the input's own value
            job["warn"](f"input '{job['what']['input']}' is driven by {job['what']['why']}; more than "
                        f"{material_bake.MAX_JOBS} inputs would need baking, so this one keeps its own value")
            self._drop(job)
        self.jobs = self.jobs[:material_bake.MAX_JOBS]
        results = material_bake.bake(list(self.jobs))
        for job, res in zip(self.jobs, results):
            what = job["what"]
            if isinstance(res, str):
                job["warn"](f"input '{what['input']}' is driven by {what['why']}, which Blender could not "
                            f"bake for Many Lights ({res}); using the input's own value")
                self._drop(job)
                continue
            job["warn"](f"input '{what['input']}' is driven by {what['why']}, which Many Lights reads as "
                        f"Blender baked it: a {job['size']}² texture on the UV map")
            px = res.astype(np.float16) if np.all(np.abs(res) < HALF_MAX) else res
            job["leaf"].texture = len(self.textures)
            self.textures.append(Texture(px, extension="REPEAT", interpolation="Linear",
                                         name=f"{what['input']} baked"))
        self.jobs = []

    @staticmethod
    def _drop(job):
        """Unbind the input a bake job was for: its material keeps the input's own value."""
        job["row"]["textures"] = [b for b in job["row"]["textures"]
                                  if not any(n is job["leaf"] for n in sn.leaves(b["expr"]))]

    @staticmethod
    def _number(keys, key, used):
        if key not in keys:
            keys.append(key)
        used.append(key)
        return keys.index(key)

    @staticmethod
    def _check_cutout(tex, node, warn):
        """Warn when an alpha texture holds much fractional alpha, which cut-outs round."""
        from manylights.textures import scalar
        flat = tex.pixels.reshape(-1, tex.pixels.shape[2])[::max(1, tex.pixels.size // 4_000_000)]
        vals = flat.astype(np.float32) * (np.float32(1 / 255) if flat.dtype == np.uint8 else 1)
        if vals.shape[1] in (1, 3):
            vals = np.concatenate([vals, np.ones((len(vals), 1), np.float32)], axis=1)
        a = scalar(tex.rgba(vals), node.output, -1)
        share = float(np.mean((a > 0.05) & (a < 0.95)))
        if share > 0.02:
            warn(f"alpha of '{tex.name}' is between 0 and 1 on {100 * share:.0f}% of its texels; "
                 f"Many Lights renders alpha as a cut-out (transparent below 0.5), Cycles blends it")

    def keys_of(self, rows) -> list[tuple]:
        """The coordinate kinds (and tangents) the materials `rows` read."""
        need = {k for r in rows for k in r.get("_coord_keys", ())}
        return [k for k in self.keys + self.tangent_keys + self.color_keys if k in need]

    def channels(self, per_object: list[dict], counts: list[int]) -> tuple[list, list, list]:
        """(Scene.tex_coords, Scene.tangents, Scene.colors): per kind, every object's corners
        (zeros where it reads none)."""
        def stack(key, width):
            parts = [co[key] if key in co else np.zeros((n, 3, width), np.float32)
                     for co, n in zip(per_object, counts)]
            return np.concatenate(parts) if parts else np.zeros((0, 3, width), np.float32)
        return ([stack(k, 3) for k in self.keys], [stack(k, 4) for k in self.tangent_keys],
                [stack(k, 4) for k in self.color_keys])

    @property
    def nbytes(self) -> int:
        return sum(t.nbytes for t in self.textures)
