"""The shader nodes found between textures and a material's inputs, evaluated per point.

An expression is a small tree of these nodes, leaves first: an image (textures.Texture through
its coordinates and Mapping), a colour attribute (vertex colours), constants. Each node yields
a colour (K, 3) or a number (K,) at K points, with Blender's implicit conversions (a colour read
as a number is its luminance, a number read as a colour is grey). The formulas are Cycles'
(`kernel/svm/`): Mix (colour blends and float), Math, Invert, ColorRamp and RGB Curves (as the
lookup tables Cycles bakes them into, 256 entries), Hue/Saturation/Value, Brightness/Contrast,
Gamma, Separate and Combine Color (RGB).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .textures import LUMA, interpolate

COLOR, FLOAT = "color", "float"


class At:
    """The K points an expression is evaluated at: their triangles and barycentrics, and the
    scene's per-corner data (texture coordinates, colour attributes) and textures."""

    def __init__(self, prim, bary, coords, colors, textures):
        self.prim, self.bary, self.n = prim, bary, len(prim)
        self._coords, self._colors, self.textures = coords, colors, textures
        self._cache = {}

    def coords(self, i):
        if ("co", i) not in self._cache:
            self._cache[("co", i)] = interpolate(self._coords[i], self.prim, self.bary)
        return self._cache[("co", i)]

    def color(self, i):
        if ("col", i) not in self._cache:
            self._cache[("col", i)] = interpolate(self._colors[i], self.prim, self.bary)
        return self._cache[("col", i)]


def as_color(x):
    return np.repeat(x[:, None], 3, axis=1) if x.ndim == 1 else x


def as_float(x):
    return x if x.ndim == 1 else x[:, :3] @ LUMA.astype(np.float64)


class Node:
    kind = COLOR

    def eval(self, at: At) -> np.ndarray:  # pragma: no cover - every node defines it
        raise NotImplementedError

    def color(self, at):
        return as_color(np.asarray(self.eval(at), np.float64))

    def value(self, at):
        return as_float(np.asarray(self.eval(at), np.float64))


@dataclass
class Const(Node):
    v: object  # a number or an RGB triple

    def __post_init__(self):
        self.v = np.asarray(self.v, np.float64).reshape(-1)[:3]
        self.kind = FLOAT if self.v.size == 1 else COLOR

    def eval(self, at):
        if self.kind == FLOAT:
            return np.full(at.n, self.v[0])
        return np.tile(self.v, (at.n, 1))


@dataclass
class Image(Node):
    """An Image Texture node's Color or Alpha output."""

    texture: int
    coords: int = 0
    affine: np.ndarray = field(default_factory=lambda: np.eye(3, 4))
    output: str = COLOR  # or "alpha"
    unassociate: bool = False

    def __post_init__(self):
        self.affine = np.asarray(self.affine, np.float64).reshape(3, 4)
        self.kind = FLOAT if self.output == "alpha" else COLOR

    def eval(self, at):
        if self.texture < 0:  # a missing image: Cycles' magenta, opaque
            return np.ones(at.n) if self.output == "alpha" else np.tile([1.0, 0.0, 1.0], (at.n, 1))
        co = at.coords(self.coords)
        xy = co @ self.affine[:2, :3].T + self.affine[:2, 3]
        rgba = at.textures[self.texture].sample(xy, self.unassociate).astype(np.float64)
        return rgba[:, 3] if self.output == "alpha" else rgba[:, :3]


@dataclass
class Attribute(Node):
    """A Color Attribute (vertex colours): index into Scene.colors; its Color or Alpha."""

    index: int
    output: str = COLOR

    def __post_init__(self):
        self.kind = FLOAT if self.output == "alpha" else COLOR

    def eval(self, at):
        c = at.color(self.index)
        return c[:, 3] if self.output == "alpha" else c[:, :3]


@dataclass
class Separate(Node):
    src: Node
    channel: int
    kind = FLOAT

    def eval(self, at):
        return self.src.color(at)[:, self.channel]


@dataclass
class Combine(Node):
    r: Node
    g: Node
    b: Node

    def eval(self, at):
        return np.stack([self.r.value(at), self.g.value(at), self.b.value(at)], 1)


def _lerp(a, b, t):
    return a + (b - a) * t


def _overlay(a, b, t):
    return np.where(a < 0.5, a * (1 - t + 2 * t * b), 1 - (1 - t + 2 * t * (1 - b)) * (1 - a))


BLENDS = {
    "MIX": lambda a, b, t: _lerp(a, b, t),
    "ADD": lambda a, b, t: a + t * b,
    "MULTIPLY": lambda a, b, t: a * (1 - t + t * b),
    "SUBTRACT": lambda a, b, t: a - t * b,
    "SCREEN": lambda a, b, t: 1 - (1 - t + t * (1 - b)) * (1 - a),
    "DIVIDE": lambda a, b, t: np.where(b != 0, (1 - t) * a + t * a / np.where(b != 0, b, 1), a),
    "DIFFERENCE": lambda a, b, t: _lerp(a, np.abs(a - b), t),
    "EXCLUSION": lambda a, b, t: np.maximum(_lerp(a, a + b - 2 * a * b, t), 0),
    "DARKEN": lambda a, b, t: _lerp(a, np.minimum(a, b), t),
    "LIGHTEN": lambda a, b, t: _lerp(a, np.maximum(a, b), t),
    "OVERLAY": _overlay,
}


@dataclass
class Mix(Node):
    """The Mix node (colour: one of BLENDS; float: a lerp) and the legacy MixRGB."""

    blend: str
    fac: Node
    a: Node
    b: Node
    clamp_factor: bool = True
    clamp_result: bool = False
    float_mode: bool = False

    def __post_init__(self):
        self.kind = FLOAT if self.float_mode else COLOR

    def eval(self, at):
        t = self.fac.value(at)
        if self.clamp_factor:
            t = np.clip(t, 0, 1)
        if self.float_mode:
            out = _lerp(self.a.value(at), self.b.value(at), t)
        else:
            out = BLENDS[self.blend](self.a.color(at), self.b.color(at), t[:, None])
        return np.clip(out, 0, 1) if self.clamp_result else out


def _safe_pow(a, b):
    ok = (a >= 0) | (np.floor(b) == b)
    with np.errstate(all="ignore"):
        return np.where(ok, np.power(np.where(ok, a, 1), b), 0.0)


def _safe_div(a, b):
    return np.where(b != 0, a / np.where(b != 0, b, 1), 0.0)


MATH = {
    "ADD": lambda a, b, c: a + b, "SUBTRACT": lambda a, b, c: a - b, "MULTIPLY": lambda a, b, c: a * b,
    "DIVIDE": lambda a, b, c: _safe_div(a, b), "MULTIPLY_ADD": lambda a, b, c: a * b + c,
    "POWER": lambda a, b, c: _safe_pow(a, b), "MINIMUM": lambda a, b, c: np.minimum(a, b),
    "MAXIMUM": lambda a, b, c: np.maximum(a, b), "LESS_THAN": lambda a, b, c: (a < b).astype(float),
    "GREATER_THAN": lambda a, b, c: (a > b).astype(float), "ABSOLUTE": lambda a, b, c: np.abs(a),
    "SQRT": lambda a, b, c: np.sqrt(np.maximum(a, 0)), "ROUND": lambda a, b, c: np.floor(a + 0.5),
    "FLOOR": lambda a, b, c: np.floor(a), "CEIL": lambda a, b, c: np.ceil(a),
    "FRACT": lambda a, b, c: a - np.floor(a), "TRUNC": lambda a, b, c: np.trunc(a),
    "MODULO": lambda a, b, c: np.where(b != 0, np.fmod(a, np.where(b != 0, b, 1)), 0.0),
    "SINE": lambda a, b, c: np.sin(a), "COSINE": lambda a, b, c: np.cos(a),
    "SIGN": lambda a, b, c: np.sign(a), "SNAP": lambda a, b, c: np.floor(_safe_div(a, b)) * b,
}


@dataclass
class Math(Node):
    op: str
    a: Node
    b: Node
    c: Node | None = None
    clamp: bool = False
    kind = FLOAT

    def eval(self, at):
        c = self.c.value(at) if self.c is not None else 0.0
        out = MATH[self.op](self.a.value(at), self.b.value(at), c)
        return np.clip(out, 0, 1) if self.clamp else out


@dataclass
class Scale(Node):
    """A colour times a number (an emission's colour × strength)."""

    src: Node
    k: Node

    def eval(self, at):
        return self.src.color(at) * self.k.value(at)[:, None]


@dataclass
class Invert(Node):
    fac: Node
    src: Node

    def eval(self, at):
        t = self.fac.value(at)[:, None]
        c = self.src.color(at)
        return t * (1 - c) + (1 - t) * c


@dataclass
class Table(Node):
    """A lookup table over [0, 1] (ColorRamp, RGB Curves), as Cycles bakes them: (N, 4) RGBA;
    a ColorRamp reads its factor, RGB Curves each channel of its colour (then mixed by fac)."""

    table: np.ndarray
    src: Node
    per_channel: bool = False  # RGB Curves
    interpolate: bool = True  # False: ColorRamp's Constant
    fac: Node | None = None
    output: str = COLOR

    def __post_init__(self):
        self.table = np.asarray(self.table, np.float64).reshape(-1, 4)
        self.kind = FLOAT if self.output == "alpha" else COLOR

    def _read(self, x, ch):
        n = len(self.table)
        f = np.clip(x, 0, 1) * (n - 1)
        if not self.interpolate:
            return self.table[np.clip(f.astype(np.int64), 0, n - 1), ch]
        i = np.clip(np.floor(f).astype(np.int64), 0, n - 1)
        j = np.minimum(i + 1, n - 1)
        t = f - i
        return self.table[i, ch] * (1 - t) + self.table[j, ch] * t

    def eval(self, at):
        if not self.per_channel:
            x = self.src.value(at)
            if self.output == "alpha":
                return self._read(x, 3)
            return np.stack([self._read(x, c) for c in range(3)], 1)
        col = self.src.color(at)
        out = np.stack([self._read(col[:, c], c) for c in range(3)], 1)
        t = np.clip(self.fac.value(at), 0, 1)[:, None] if self.fac is not None else 1.0
        return col + (out - col) * t


def rgb_to_hsv(c):
    mx, mn = c.max(1), c.min(1)
    d = mx - mn
    s = np.where(mx > 0, d / np.where(mx > 0, mx, 1), 0)
    dd = np.where(d > 0, d, 1)
    r, g, b = ((mx[:, None] - c) / dd[:, None]).T
    h = np.where(c[:, 0] == mx, b - g, np.where(c[:, 1] == mx, 2 + r - b, 4 + g - r)) / 6
    h = np.where(d > 0, np.mod(h, 1), 0)
    return np.stack([h, s, mx], 1)


def hsv_to_rgb(hsv):
    h, s, v = hsv.T
    h6 = np.mod(h, 1) * 6
    i = np.floor(h6)
    f = h6 - i
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    i = i.astype(int) % 6
    sel = [np.stack(x, 1) for x in ((v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q))]
    out = np.choose(i[:, None], sel)
    return np.where((s == 0)[:, None], v[:, None], out)


@dataclass
class HueSat(Node):
    hue: Node
    sat: Node
    val: Node
    fac: Node
    src: Node

    def eval(self, at):
        c = self.src.color(at)
        hsv = rgb_to_hsv(c)
        hsv[:, 0] = np.mod(hsv[:, 0] + self.hue.value(at) + 0.5, 1)
        hsv[:, 1] = np.clip(hsv[:, 1] * self.sat.value(at), 0, 1)
        hsv[:, 2] = hsv[:, 2] * self.val.value(at)
        t = self.fac.value(at)[:, None]
        return np.maximum(t * hsv_to_rgb(hsv) + (1 - t) * c, 0)


@dataclass
class BrightContrast(Node):
    src: Node
    bright: Node
    contrast: Node

    def eval(self, at):
        k = self.contrast.value(at)[:, None]
        return np.maximum((1 + k) * self.src.color(at) + self.bright.value(at)[:, None] - k * 0.5, 0)


@dataclass
class Gamma(Node):
    src: Node
    gamma: Node

    def eval(self, at):
        c = self.src.color(at)
        g = self.gamma.value(at)[:, None]
        return np.where(c > 0, np.power(np.maximum(c, 1e-30), g), c)


def clone(node):
    """A copy of an expression whose nodes are new (dict leaves copied, other values shared)."""
    new = object.__new__(type(node))
    new.__dict__.update({k: clone(v) if isinstance(v, Node) else (dict(v) if isinstance(v, dict) else v)
                         for k, v in vars(node).items()})
    return new


def leaves(node):
    """Every node of an expression, depth first."""
    yield node
    for v in vars(node).values():
        if isinstance(v, Node):
            yield from leaves(v)


def value_range(node, textures) -> tuple[float, float]:
    """Bounds on a number the expression yields: an image or constant read directly, else the
    unit interval (where a material input is clamped anyway)."""
    if isinstance(node, Const) and node.kind == FLOAT:
        return float(node.v[0]), float(node.v[0])
    if isinstance(node, Image) and node.texture < 0:
        return (1.0, 1.0) if node.output == "alpha" else (float(LUMA[0] + LUMA[2]),) * 2
    if isinstance(node, Separate) and isinstance(node.src, Image) and node.src.texture < 0:
        v = (1.0, 0.0, 1.0)[node.channel]
        return v, v
    if isinstance(node, Image) and node.output == "alpha":
        return textures[node.texture].value_range("alpha", -1)
    if isinstance(node, Separate) and isinstance(node.src, Image):
        return textures[node.src.texture].value_range("color", node.channel)
    if isinstance(node, Image):
        return textures[node.texture].value_range("color", -1)
    return 0.0, 1.0
