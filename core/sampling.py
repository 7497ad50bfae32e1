"""Stratified point sets and the seeded random generators everything draws from.

Randomness comes only from `rng(seed, key, purpose)` and `pixel_random`: the same arguments give
the same numbers whatever the tile size or thread count. The frame number is never part of them
(as Cycles without Animated Seed): a still scene renders the same image on every frame, and a
scene where one object moves keeps the noise of everything else in place (tests/test_stability.py).
"""
from __future__ import annotations

import zlib

import numpy as np

_PLASTIC = 1.32471795724474602596  # the R2 sequence's generator (Roberts 2018)


def rng(seed: int, key: int, purpose: str) -> np.random.Generator:
    crc = zlib.crc32(purpose.encode("utf-8"))
    return np.random.Generator(np.random.PCG64([int(seed) & 0xFFFFFFFF, int(key) & 0xFFFFFFFF, crc]))


def content_random(salt: int, *arrays: np.ndarray, streams: int = 0) -> np.ndarray:
    """One uniform number in (0, 1) per row of the arrays (each (n,) or (n, k)), a hash of the
    rows' bits and `salt`: an item that is the same on two frames draws the same number, however
    the other items changed (lighttree.py's representatives). With `streams` s > 0: (n, s)
    numbers, independent draws of the same kind (one hash of the rows, mixed once per stream)."""
    n = len(arrays[0])
    h = np.full(n, np.uint64(salt & 0xFFFFFFFFFFFFFFFF), np.uint64)
    with np.errstate(over="ignore"):
        for a in arrays:
            bits = np.ascontiguousarray(a, np.float32).reshape(n, -1).view(np.uint32).astype(np.uint64)
            for col in bits.T:  # a loop over a row's words (3-7), vectorised over rows
                h = _mix(h ^ col)
        if streams:
            h = _mix(h[:, None] ^ (np.arange(streams, dtype=np.uint64) * np.uint64(0xD1B54A32D192ED03)))
    return ((h >> np.uint64(11)).astype(np.float64) + 0.5) / float(1 << 53)


def _mix(x: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser: every input bit flips each output bit with probability about 1/2."""
    x = (x + np.uint64(0x9E3779B97F4A7C15)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def r2(n: int, gen: np.random.Generator) -> np.ndarray:
    """n points of the R2 low-discrepancy sequence in [0,1)², with a random toroidal shift."""
    k = np.arange(1, n + 1, dtype=np.float64)[:, None]
    a = np.array([1 / _PLASTIC, 1 / _PLASTIC**2])
    x = k * a
    x += gen.random(2)[None, :]
    x -= np.floor(x)  # mod 1, exactly (x > 0), several times faster than np.mod
    return x


def halton3(n: int, gen: np.random.Generator) -> np.ndarray:
    """n points of the Halton sequence (bases 2, 3, 5) in [0,1)³, randomly shifted."""
    out = np.zeros((n, 3))
    idx = np.arange(1, n + 1, dtype=np.int64)
    for d, base in enumerate((2, 3, 5)):  # a loop over 3 dimensions, vectorised over points
        i = idx.copy()
        f, r = 1.0, np.zeros(n)
        while np.any(i > 0):
            f /= base
            r += f * (i % base)
            i //= base
        out[:, d] = r
    return np.mod(out + gen.random(3)[None, :], 1.0)


def square_to_disk(uv: np.ndarray) -> np.ndarray:
    """Shirley–Chiu concentric map of [0,1)² onto the unit disk (area preserving)."""
    a = 2 * uv[:, 0] - 1
    b = 2 * uv[:, 1] - 1
    use_a = np.abs(a) > np.abs(b)
    r = np.where(use_a, a, b)
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.where(use_a, np.pi / 4 * (b / a), np.pi / 2 - np.pi / 4 * (a / b))
    phi = np.where((a == 0) & (b == 0), 0.0, phi)
    return np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1)


def square_to_sphere(uv: np.ndarray) -> np.ndarray:
    z = 1 - 2 * uv[:, 0]
    s = np.sqrt(np.maximum(0, 1 - z * z))
    phi = 2 * np.pi * uv[:, 1]
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


def square_to_cone(uv: np.ndarray, cos_max: float) -> np.ndarray:
    """Uniform directions within angle acos(cos_max) of +Z."""
    z = 1 - uv[:, 0] * (1 - cos_max)
    s = np.sqrt(np.maximum(0, 1 - z * z))
    phi = 2 * np.pi * uv[:, 1]
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


def square_to_triangle(uv: np.ndarray) -> np.ndarray:
    """Uniform barycentric (b1, b2) on a triangle."""
    su = np.sqrt(uv[:, 0])
    return np.stack([su * (1 - uv[:, 1]), su * uv[:, 1]], axis=1)


def frame_from(z: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose third column is the unit vector z."""
    z = np.asarray(z, np.float64)
    z = z / np.linalg.norm(z)
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def stratified_choice(weights: np.ndarray, n: int, gen: np.random.Generator) -> np.ndarray:
    """n indices drawn ∝ weights, stratified: one draw per 1/n of the CDF."""
    cdf = np.cumsum(np.asarray(weights, np.float64))
    cdf /= cdf[-1]
    u = (np.arange(n) + gen.random(n)) / n
    return np.minimum(np.searchsorted(cdf, u, side="right"), len(cdf) - 1)


def _mix32(x: np.ndarray) -> np.ndarray:
    """A 32-bit integer hash (lowbias32), vectorised."""
    x = x.astype(np.uint32)
    x ^= x >> np.uint32(16)
    x *= np.uint32(0x7FEB352D)
    x ^= x >> np.uint32(15)
    x *= np.uint32(0x846CA68B)
    x ^= x >> np.uint32(16)
    return x


def pixel_random(seed: int, purpose: str, pixels: np.ndarray, n: int) -> np.ndarray:
    """(K, n) uniform numbers in [0, 1) for K pixel indices, a function of (seed, purpose, pixel)
    alone: the same for a pixel whatever tile, thread or frame renders it."""
    key = np.uint32(zlib.crc32(f"{seed}/{purpose}".encode()))
    with np.errstate(over="ignore"):
        base = _mix32(np.asarray(pixels, np.uint64).astype(np.uint32) ^ key)
        cols = [_mix32(base + np.uint32(0x9E3779B9) * np.uint32(j + 1)) for j in range(n)]
    return (np.stack(cols, axis=1) >> np.uint32(8)).astype(np.float64) / float(1 << 24)


def pixel_random_pair(seed: int, purpose: str, pixels: np.ndarray, j: np.ndarray) -> np.ndarray:
    """(K, 2): columns 2j and 2j + 1 of `pixel_random` for each of K pixels (j (K,) ints), without
    the other columns — the k-th of n samples in a pixel costs O(1), not O(n)."""
    key = np.uint32(zlib.crc32(f"{seed}/{purpose}".encode()))
    j = np.asarray(j, np.uint32)
    with np.errstate(over="ignore"):
        base = _mix32(np.asarray(pixels, np.uint64).astype(np.uint32) ^ key)
        cols = [_mix32(base + np.uint32(0x9E3779B9) * (2 * j + np.uint32(c + 1))) for c in (0, 1)]
    return (np.stack(cols, axis=1) >> np.uint32(8)).astype(np.float64) / float(1 << 24)


def content_key(*arrays) -> int:
    """A checksum of arrays: light generation keys on the scene's content, not the frame, so a
    still scene rendered over an animation (a moving camera) reuses the same lights."""
    c = 0
    for a in arrays:
        c = zlib.crc32(np.ascontiguousarray(a).view(np.uint8).reshape(-1), c)
    return c


def cosine_hemisphere(uv: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Cosine-distributed unit directions about per-row unit normals (K, 3)."""
    r = np.sqrt(uv[:, 0])
    phi = 2 * np.pi * uv[:, 1]
    x, y = r * np.cos(phi), r * np.sin(phi)
    z = np.sqrt(np.maximum(0, 1 - uv[:, 0]))
    n = np.asarray(normals, np.float64)
    t, b = tangent_frames(n)
    return x[:, None] * t + y[:, None] * b + z[:, None] * n


def tangent_frames(n: np.ndarray):
    """Orthonormal tangents (t, b) (K, 3) each about unit normals n (K, 3)."""
    helper = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    t = np.cross(helper, n)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    return t, np.cross(n, t)
