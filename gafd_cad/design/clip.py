"""Exact window queries on the workpiece's mesh in the grasp frame C: the range a coordinate
takes over the triangles clipped to a slab, the part's top over a footprint, which points lie
in its material, and the first free offset next to a set of intervals.  The layout finds the
room for the fingers with them."""

from __future__ import annotations

import numpy as np

BIG = 1e6  # stands in for an unbounded side of a slab (mm)


def clip_range(tri: np.ndarray, a: int, ab: tuple, b: int, bb: tuple, o: int):
    """Range of coordinate ``o`` over each triangle clipped to the slab ab[0] <= p_a <= ab[1],
    bb[0] <= p_b <= bb[1] (exact: vertices, edge/plane crossings and the slab's corner lines).

    tri : (m, 3, 3).  Returns lo, hi (m,) and valid (m,) (False: the triangle misses the slab).
    """
    with np.errstate(all="ignore"):
        return _clip_range(tri, a, ab, b, bb, o)


def _clip_range(tri, a, ab, b, bb, o):
    a0, a1 = (np.clip(v, -BIG, BIG) for v in ab)
    b0, b1 = (np.clip(v, -BIG, BIG) for v in bb)
    eps = 1e-9
    vals, oks = [], []

    def inside(pa, pb):
        return (pa >= a0 - eps) & (pa <= a1 + eps) & (pb >= b0 - eps) & (pb <= b1 + eps)

    for k in range(3):
        v = tri[:, k]
        vals.append(v[:, o])
        oks.append(inside(v[:, a], v[:, b]))
    for k in range(3):
        p, q = tri[:, k], tri[:, (k + 1) % 3]
        d = q - p
        for ax, level in ((a, a0), (a, a1), (b, b0), (b, b1)):
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (level - p[:, ax]) / d[:, ax]
            ok = np.isfinite(t) & (t >= -eps) & (t <= 1 + eps)
            pt = p + np.clip(np.nan_to_num(t), 0, 1)[:, None] * d
            vals.append(pt[:, o])
            oks.append(ok & inside(pt[:, a], pt[:, b]))
    # the slab's corner lines (parallel to o) through the triangle
    P0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    det = e1[:, a] * e2[:, b] - e1[:, b] * e2[:, a]
    for la in (a0, a1):
        for lb in (b0, b1):
            ra, rb = la - P0[:, a], lb - P0[:, b]
            with np.errstate(divide="ignore", invalid="ignore"):
                u = (ra * e2[:, b] - rb * e2[:, a]) / det
                w = (e1[:, a] * rb - e1[:, b] * ra) / det
            ok = (np.abs(det) > 1e-12) & (u >= -eps) & (w >= -eps) & (u + w <= 1 + eps)
            vals.append(P0[:, o] + np.nan_to_num(u) * e1[:, o] + np.nan_to_num(w) * e2[:, o])
            oks.append(ok)
    V = np.column_stack(vals)
    K = np.column_stack(oks)
    valid = K.any(axis=1)
    lo = np.where(K, V, np.inf).min(axis=1)
    hi = np.where(K, V, -np.inf).max(axis=1)
    return lo, hi, valid


class PartMesh:
    """The workpiece's triangles (and solid) in C, with exact window queries."""

    def __init__(self, nodes_C: np.ndarray, triangles: np.ndarray, solid_C=None):
        self.tri = nodes_C[triangles]
        self.lo = self.tri.min(axis=1)
        self.hi = self.tri.max(axis=1)
        self.nodes = nodes_C
        self.solid = solid_C

    def _near(self, ax, rng, bx, brng):
        return (self.hi[:, ax] >= rng[0]) & (self.lo[:, ax] <= rng[1]) & (self.hi[:, bx] >= brng[0]) \
            & (self.lo[:, bx] <= brng[1])

    def x_intervals(self, y, z) -> np.ndarray:
        """x-ranges of the part's surface inside the band y0..y1, z0..z1."""
        m = self._near(1, y, 2, z)
        lo, hi, ok = clip_range(self.tri[m], 1, y, 2, z, 0)
        return np.column_stack([lo[ok], hi[ok]])

    def top_z(self, x: tuple[float, float], y: tuple[float, float]) -> float:
        """Highest point (smallest z) of the part over the footprint, +inf if none."""
        m = self._near(0, x, 1, y)
        if not m.any():
            return np.inf
        lo, hi, ok = clip_range(self.tri[m], 0, x, 1, y, 2)
        return float(lo[ok].min()) if ok.any() else np.inf

    def inside(self, pts: np.ndarray) -> np.ndarray:
        """Points in the part's material (exact classification when the solid is known)."""
        if self.solid is None:
            return np.zeros(len(pts), dtype=bool)
        from ..occ import topo

        return topo.classify(self.solid, pts) >= 0


def free_offset(intervals_xi: np.ndarray, start: float, length: float, gap: float) -> float:
    """Smallest a >= start with [a, a + length] at least ``gap`` away from every interval."""
    if len(intervals_xi) == 0:
        return start
    iv = intervals_xi[np.argsort(intervals_xi[:, 0])]
    a = start
    for _ in range(len(iv) + 1):
        hit = (iv[:, 0] - gap < a + length) & (iv[:, 1] + gap > a)
        if not hit.any():
            return a
        a = float(iv[hit, 1].max() + gap)
    return a
