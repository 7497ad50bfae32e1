"""Light trees: binary trees of light clusters, one per light kind (Walter et al. 2005).

Build: top-down, level by level. Every node of a level is split at the median of its lights
along its bounding box's longest axis, all nodes of the level at once: the lights are sorted
once per key axis, and each level partitions those orders stably in O(n) (`_split_levels`), so
the tree costs O(n log n) in NumPy, without a Python loop over nodes (1M random lights, fresh
process, 2 threads: omni 1.8 s, oriented with varied normals — 6-D keys — 3.9 s; a sort per level
took 7.8 s for 1M area-light samples). Temporaries are kept to (n,) rows where they can be: on
this VM a fresh page costs ~3 ms/MB on first touch, so (m, 3) float64 scratch is slow twice.
Median splits keep the tree balanced (depth ⌈log₂ n⌉), which bounds the number of refinement
rounds of the cut. Oriented lights split in 6-D, position and normal, with normals scaled by
eight times the bounding box's size (as the paper does), so a cluster's normals stay close;
directional lights split by direction.

Each node stores its bounding box (position, or direction for directional lights), a normal or
direction cone (axis, cos of half-angle), its total RGB intensity and its luminance, a
representative light chosen among its children's with probability ∝ intensity, so refining a
node costs one new shadow ray: one child shares the parent's representative. The choice is
Efraimidis–Spirakis's: each light draws u from a hash of its own data, and a node's
representative is its light of largest u^(1/luminance) — chosen ∝ luminance, and the same light
on the next frame unless a light of its cluster changed (a light moving elsewhere in the scene
changed every representative when the draws were made per node: flicker) — and its
luminance-weighted centroid (mean position or direction; mean normal), where lightcuts
evaluates the cluster's material and geometric terms. Every node has REP_STREAMS such draws
(`reps`; one hash per light, mixed once per draw), each consistent down the
tree as above: lightcuts picks one per shading point (`lightcuts.rep_streams`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .sampling import content_random

LUMA = np.array([0.2126, 0.7152, 0.0722])
REP_STREAMS = 8  # independent draws of every node's representative (`reps`); lightcuts.rep_streams


@dataclass
class LightTree:
    kind: str
    lights: np.ndarray  # (n,) light index (into the LightSet's arrays of this kind), tree order
    start: np.ndarray  # (m,) first position in `lights` of each node's range
    end: np.ndarray  # (m,) one past the last
    left: np.ndarray  # (m,) child node ids, -1 for leaves
    right: np.ndarray
    lo: np.ndarray  # (m, 3) bounding box
    hi: np.ndarray
    axis: np.ndarray  # (m, 3) cone axis: mean normal (oriented), mean direction (directional)
    cos_cone: np.ndarray  # (m,) cos of the cone's half-angle (1 for a single light)
    intensity: np.ndarray  # (m, 3) total RGB intensity
    luminance: np.ndarray  # (m,) its luminance (Rec. 709 weights)
    reps: np.ndarray  # (m, REP_STREAMS) representative light indices (into the LightSet's arrays), per draw
    centre: np.ndarray  # (m, 3) luminance-weighted mean position (mean direction, not unit, for directional)
    mean_normal: np.ndarray | None  # (m, 3) oriented lights: luminance-weighted mean normal (not unit)
    soft2: np.ndarray  # (m,) least softening term of the omni lights (0 = a hard point)
    clamp: np.ndarray  # (m,) largest VPL clamp (inf: unclamped lights inside)
    all_indirect: np.ndarray  # (m,) bool: every light is a VPL (no glossy response)
    reach: np.ndarray  # (m,) omni: the widest spot half-angle about the axis cone (π: no cone)
    depth: int

    @property
    def size(self) -> int:
        return len(self.start)

    @property
    def rep(self) -> np.ndarray:
        """(m,) the first draw's representatives."""
        return self.reps[:, 0]

    @property
    def is_leaf(self) -> np.ndarray:
        return self.left < 0


def _spread_bits(q: np.ndarray) -> np.ndarray:
    """10-bit integers (uint32) with two zero bits inserted after each bit: bit b → bit 3b."""
    q = (q | (q << np.uint32(16))) & np.uint32(0x030000FF)
    q = (q | (q << np.uint32(8))) & np.uint32(0x0300F00F)
    q = (q | (q << np.uint32(4))) & np.uint32(0x030C30C3)
    return (q | (q << np.uint32(2))) & np.uint32(0x09249249)


def morton_code(p: np.ndarray) -> np.ndarray:
    """30-bit Morton codes (uint64) of points (n, 3), 10 bits per axis over their bounding box
    (bit b of axis a at bit 3b + a)."""
    lo, hi = p.min(0), p.max(0)
    ext = np.maximum(hi - lo, 1e-12)
    code = np.zeros(len(p), np.uint32)
    for a in range(3):  # a loop over the axes, vectorised over points ((n,) temporaries)
        q = ((p[:, a] - lo[a]) / ext[a] * 1023).astype(np.uint32)
        code |= _spread_bits(q) << np.uint32(a)
    return code.astype(np.uint64)


def _split_levels(key, pool=None):
    """Median splits, level by level: the final order of the lights and each level's ranges.

    One permutation per key axis holds the lights sorted by that axis inside each range, so a
    range's bounding box is its first and last entries, and its median along any axis is at its
    middle. Splitting a range keeps every permutation sorted: the lights going left (the first
    half along the chosen axis) are moved before the others, in order (a stable partition by
    a cumulative count), O(n) per axis and level — no sort after the first. The axes are
    independent, so with a thread pool they are partitioned in parallel (NumPy releases the GIL
    in these gathers, cumulative sums and scatters)."""
    # Ties along an axis (VPLs on a wall share a normal) are split by index: number the lights
    # in Morton order of their position first, so the lights a split sends left among equals are
    # a compact patch, not a scatter (measured: Cornell box 48² with VPLs, mean cut 157 → 98).
    morton = np.argsort(morton_code(key[:, :3]), kind="stable")
    spread = np.nonzero(np.ptp(key, axis=0) > 0)[0]  # axes without extent never split
    # one contiguous row per key axis, in Morton order
    key = np.stack([key[morton, d] for d in (spread if len(spread) else [0])])  # a loop over ≤ 6 axes
    dims, n = key.shape
    perm = np.argsort(key, axis=1, kind="stable").astype(np.int32)  # (dims, n)
    starts, ends = np.array([0], np.int32), np.array([n], np.int32)
    levels = [(starts, ends)]  # per depth: the ranges of the nodes at that depth
    pos = np.arange(n, dtype=np.int32)
    dim_ids = np.arange(dims)[:, None]
    left = np.empty(n, bool)
    while True:
        lens = ends - starts
        split = lens > 1
        if not np.any(split):
            break
        ext = key[dim_ids, perm[:, ends - 1]] - key[dim_ids, perm[:, starts]]
        ax = np.argmax(ext, axis=0).astype(np.int32)  # (ranges,) the longest axis of each range's box
        half = (lens + 1) // 2
        mid = starts + half
        mid_at = np.repeat(mid, lens)  # each position's range middle
        # the lights in the first half of their range along its axis go left
        src = np.repeat(ax * np.int32(n), lens)  # int32: dims · n < 2³¹
        src += pos
        left[perm.ravel()[src]] = pos < mid_at
        # a left light's destination is its range's start plus the lefts before it in its range,
        # a right one's the middle plus the rights before it; every range sends `half` left
        # (a single light: itself), so the lefts before a range's start are the same on every axis
        before = np.cumsum(half) - half  # lefts before each range
        base = np.repeat(starts - before, lens)  # start − lefts before the range
        right_base = pos + mid_at - base
        # two halves of the positions, cut at a range boundary, partition independently (so
        # both threads have work whatever the number of axes)
        cut = np.searchsorted(starts, n // 2)  # the first range starting at or after the middle
        segments = [(0, n, 0)]  # (first position, end, lefts before it)
        if pool is not None and 0 < cut < len(starts):
            segments = [(0, int(starts[cut]), 0), (int(starts[cut]), n, int(before[cut]))]

        def partition(job):
            a, (lo, hi, lefts) = job
            seg = perm[a, lo:hi]
            f = left[seg]
            cl = np.cumsum(f, dtype=np.int32)
            cl -= f  # lefts before each position in the segment …
            cl += np.int32(lefts)  # … and before the segment
            # left: start + (cl − lefts before the range) = cl + base; right: mid + (pos − start
            # − that) = right_base − cl
            dest = np.where(f, cl + base[lo:hi], right_base[lo:hi] - cl)
            out = np.empty(hi - lo, np.int32)
            out[dest - lo] = seg
            perm[a, lo:hi] = out

        jobs = [(a, sg) for a in range(dims) for sg in segments]
        if pool is None:
            for j in jobs:  # a loop over key axes (3 or 6), vectorised over lights
                partition(j)
        else:
            list(pool.map(partition, jobs))
        # the next level's ranges in order: each split range becomes (start, mid), (mid, end)
        s, e, m = starts[split], ends[split], mid[split]
        levels.append((np.column_stack([s, m]).ravel(), np.column_stack([m, e]).ravel()))
        count = 1 + split
        at = np.cumsum(count) - count
        ns, ne = np.empty(at[-1] + count[-1], np.int32), np.empty(at[-1] + count[-1], np.int32)
        ns[at], ne[at] = starts, np.where(split, mid, ends)
        ns[at[split] + 1], ne[at[split] + 1] = m, e
        starts, ends = ns, ne
    return morton[perm[0]], levels


def build(kind: str, points: np.ndarray, intensity: np.ndarray, normals: np.ndarray | None = None,
          soft2: np.ndarray | None = None, clamp: np.ndarray | None = None,
          indirect: np.ndarray | None = None,
          gen: np.random.Generator | None = None, pool=None, spot_axis: np.ndarray | None = None,
          spot_cos: np.ndarray | None = None) -> LightTree | None:
    """Build the tree of n lights of one kind. `points` are positions (or unit directions for
    directional lights); `normals` the oriented lights' normals. Omni lights with spot cones
    (`spot_axis`, `spot_cos` = cos of the half-angle, NO_CONE for none) get a cone of spot axes
    and the widest half-angle (`reach`), so a cluster's bound is 0 where no spot of it shines."""
    n = len(points)
    if n == 0:
        return None
    gen = gen or np.random.default_rng(0)
    pts = np.asarray(points, np.float64)
    key = pts
    nrm_in = None if normals is None else np.asarray(normals, np.float64)
    one_normal = nrm_in is not None and not np.any(np.ptp(nrm_in, axis=0) > 0)  # one area light: no cone
    if nrm_in is not None and not one_normal:
        size = float(np.linalg.norm(pts.max(0) - pts.min(0)))
        key = np.concatenate([pts, nrm_in * 8 * max(size, 1e-6)], axis=1)
    order, level_nodes = _split_levels(key, pool)
    # Number the nodes level by level, each level in order of its ranges. The children of a
    # level's inner nodes, taken in order, are the next level's nodes in order (left, right, left,
    # …), so the k-th inner node of level l has children first(l + 1) + 2k and + 1.
    all_s = np.concatenate([s for s, _ in level_nodes])
    all_e = np.concatenate([e for _, e in level_nodes])
    first = np.cumsum([0] + [len(s) for s, _ in level_nodes])
    m = len(all_s)
    left = np.full(m, -1, np.int32)
    right = np.full(m, -1, np.int32)
    inner = (all_e - all_s) > 1
    inner_at = []  # per level: ids of its inner nodes
    for lev in range(len(level_nodes)):  # a loop over tree levels, vectorised inside
        ids = first[lev] + np.nonzero(inner[first[lev]:first[lev + 1]])[0]
        inner_at.append(ids)
        left[ids] = first[lev + 1] + 2 * np.arange(len(ids))
        right[ids] = left[ids] + 1
    # Per-node data, from the leaves up: level by level, deepest first. Fields a kind does not
    # use (softening but for omni lights, clamps and VPL flags but for oriented ones, a cone for
    # one normal) are constant views, not arrays.
    li = np.nonzero(~inner)[0]
    lights_at = order[all_s[li]]  # each leaf's light
    P = pts[lights_at]  # the leaves' positions, intensities (and normals below)
    I = np.asarray(intensity)[lights_at].astype(np.float64)
    spots = spot_axis is not None and spot_cos is not None and np.any(np.asarray(spot_cos) > -1)
    reach = np.broadcast_to(np.pi, (m,))
    if spots:  # spot axes take the normals' part in the cone (not in the split key)
        sa = np.asarray(spot_axis, np.float64)
        Nrm = sa[lights_at]
        one_normal = not np.any(np.ptp(sa, axis=0) > 0)
        if one_normal:
            Nrm = sa[:1]
        reach = np.zeros(m)
        reach[li] = np.arccos(np.clip(np.asarray(spot_cos, np.float64)[lights_at], -1, 1))
    elif nrm_in is None:
        Nrm = P if kind == "directional" else None
        one_normal = kind == "directional" and not np.any(np.ptp(P, axis=0) > 0)
    else:
        Nrm = nrm_in[:1] if one_normal else nrm_in[lights_at]
    cone = Nrm is not None and not one_normal
    # boxes in float32, exact for float32 positions (min and max round nothing); other inputs
    # are rounded outwards at the leaves
    lo = np.zeros((m, 3), np.float32)
    hi = np.zeros((m, 3), np.float32)
    p32 = P.astype(np.float32)
    lo[li] = np.where(p32 > P, np.nextafter(p32, np.float32(-np.inf)), p32)
    hi[li] = np.where(p32 < P, np.nextafter(p32, np.float32(np.inf)), p32)
    inten = np.zeros((m, 3))
    inten[li] = I
    cen = np.zeros((m, 3))
    cen[li] = P
    half = np.zeros(m) if cone else None  # cone half-angle
    if cone:
        axis = np.zeros((m, 3))
        axis[li] = Nrm
    else:
        axis = np.broadcast_to(Nrm[0] if one_normal else np.zeros(3), (m, 3))
    nmean = None
    if kind == "oriented":
        nmean = axis.copy() if cone else axis  # leaves' normals; inner nodes below
    soft = np.broadcast_to(0.0, (m,))
    if soft2 is not None:
        soft = np.zeros(m)
        soft[li] = np.asarray(soft2, np.float64)[lights_at]
    clampn, allind = np.broadcast_to(np.inf, (m,)), np.broadcast_to(False, (m,))
    if clamp is not None:
        clampn = np.full(m, np.inf)
        clampn[li] = np.asarray(clamp, np.float64)[lights_at]
    if indirect is not None:
        allind = np.zeros(m, bool)
        allind[li] = np.asarray(indirect)[lights_at] > 0
    lum = np.zeros(m)
    lum[li] = I @ LUMA
    salt = int(gen.integers(1 << 62))
    extra = [] if nrm_in is None else [nrm_in]
    u = content_random(salt, pts, intensity, *extra, streams=REP_STREAMS)
    score = np.zeros((m, REP_STREAMS))  # log(u) / luminance: a node's representative has its largest
    with np.errstate(divide="ignore"):
        score[li] = np.where(lum[li, None] > 0, np.log(u[lights_at]) / np.maximum(lum[li, None], 1e-300),
                             -np.inf)
    del u  # (n, REP_STREAMS) float64: not kept through the levels below
    reps = np.zeros((m, REP_STREAMS), np.int32)
    reps[li] = lights_at[:, None]
    for lev in range(len(level_nodes) - 1, -1, -1):  # a loop over tree levels, vectorised inside
        nodes = inner_at[lev]
        if len(nodes) == 0:
            continue
        a = slice(first[lev + 1], first[lev + 1] + 2 * len(nodes), 2)
        b = slice(first[lev + 1] + 1, first[lev + 1] + 2 * len(nodes), 2)
        lo[nodes] = np.minimum(lo[a], lo[b])
        hi[nodes] = np.maximum(hi[a], hi[b])
        inten[nodes] = inten[a] + inten[b]
        wa, wb = lum[a], lum[b]
        lum[nodes] = wa + wb
        pick_a = score[a] >= score[b]
        score[nodes] = np.where(pick_a, score[a], score[b])
        reps[nodes] = np.where(pick_a, reps[a], reps[b])
        ta = np.where(wa + wb > 0, wa / np.maximum(wa + wb, 1e-300), 0.5)[:, None]
        cen[nodes] = cen[a] * ta + cen[b] * (1 - ta)
        if soft2 is not None:
            soft[nodes] = np.minimum(soft[a], soft[b])
        if clamp is not None:
            clampn[nodes] = np.maximum(clampn[a], clampn[b])
        if indirect is not None:
            allind[nodes] = allind[a] & allind[b]
        if spots:
            reach[nodes] = np.maximum(reach[a], reach[b])
        if cone:
            if nmean is not None:
                nmean[nodes] = nmean[a] * ta + nmean[b] * (1 - ta)
            # cone: axis = normalised sum of the children's axes; half-angle covers both cones
            ax = axis[a] * wa[:, None].clip(1e-12) + axis[b] * wb[:, None].clip(1e-12)
            ln = np.sqrt(np.einsum("nd,nd->n", ax, ax))[:, None]
            ax = np.where(ln > 1e-9, ax / np.maximum(ln, 1e-300), axis[a])
            ang_a = np.arccos(np.clip(np.einsum("nd,nd->n", ax, axis[a]), -1, 1)) + half[a]
            ang_b = np.arccos(np.clip(np.einsum("nd,nd->n", ax, axis[b]), -1, 1)) + half[b]
            axis[nodes] = ax
            half[nodes] = np.minimum(np.maximum(ang_a, ang_b), np.pi)
    cos_cone = np.cos(half) if cone else np.broadcast_to(1.0, (m,))
    return LightTree(kind=kind, lights=order, start=all_s, end=all_e, left=left, right=right, lo=lo, hi=hi,
                     axis=axis, cos_cone=cos_cone, intensity=inten, luminance=lum, reps=reps, centre=cen,
                     mean_normal=nmean, soft2=soft, clamp=clampn, all_indirect=allind, reach=reach,
                     depth=len(level_nodes))


def build_all(lights, seed: int = 0, pool=None) -> dict[str, LightTree]:
    """The trees of a LightSet, one per kind that has lights (pool: a thread pool to share)."""
    from .sampling import rng
    out = {}
    if lights.count("omni"):
        out["omni"] = build("omni", lights.omni_pos, lights.omni_I, soft2=lights.omni_soft2,
                            gen=rng(seed, 0, "tree/omni"), pool=pool, spot_axis=lights.omni_axis,
                            spot_cos=lights.omni_cos)
    if lights.count("oriented"):
        out["oriented"] = build("oriented", lights.ori_pos, lights.ori_I, normals=lights.ori_normal,
                                clamp=lights.ori_clamp, indirect=lights.ori_indirect,
                                gen=rng(seed, 0, "tree/oriented"), pool=pool)
    if lights.count("directional"):
        out["directional"] = build("directional", lights.dir_dir, lights.dir_E,
                                   gen=rng(seed, 0, "tree/directional"), pool=pool)
    return out
