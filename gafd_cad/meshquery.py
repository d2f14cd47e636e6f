"""Queries on triangle meshes, shared by the data arrangement (probe balls on the cloud), the
design metrics (contact patches) and the clash check (mesh against mesh).

- Mesh against mesh: python-fcl, a BVH of each mesh's triangles (collision and distance).
  fcl sees surfaces only: a body wholly inside another touches none of its triangles, hence
- containment: the generalised winding number (robust on meshes with small gaps), and
- points against a mesh: exact point-to-triangle distances, vectorised in numpy over every
  pair for a few points on a small mesh, else over the triangles a KD-tree of points spread
  over them puts within reach.

Arrays: vertices (n, 3) float64 mm, triangles (m, 3) int, counter-clockwise seen from outside.
"""

from __future__ import annotations

from itertools import chain

import numpy as np
from scipy.spatial import cKDTree

#: the KD-tree's points lie this many to the mesh's diagonal apart on each triangle
SPACING_DIVISIONS = 200
#: up to this many point-triangle pairs, :meth:`MeshQuery.distances` measures every pair: the
#: tree of a small mesh of large triangles (a cell of the collision geometry) holds up to
#: SPACING_DIVISIONS ** 2 / 2 points a triangle, far more work than the pairs themselves
BRUTE_PAIRS = 400_000


class MeshQuery:
    """One triangle mesh and the structures its queries need, built on first use."""

    def __init__(self, vertices: np.ndarray, triangles: np.ndarray):
        self.vertices = np.asarray(vertices, dtype=np.float64)
        self.triangles = np.asarray(triangles, dtype=np.int64)
        self._tree = None
        self._fcl = None

    # ------------------------------------------------------------------ points
    def _kd(self):
        """A KD-tree of points spread over every triangle, each triangle's points no farther than
        ``self._spacing`` from any point of it: a point within d of the surface has a tree point
        within d + spacing, whatever the triangles' sizes."""
        if self._tree is None:
            corners = self.vertices[self.triangles]
            size = float(np.linalg.norm(np.ptp(self.vertices, axis=0))) if len(self.vertices) else 1.0
            self._spacing = max(size / SPACING_DIVISIONS, 1e-6)
            edges = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max(axis=1)
            n = np.maximum(1, np.ceil(edges / self._spacing).astype(np.int64))
            pts, owner = [corners.mean(axis=1)], [np.arange(len(corners))]
            for k in np.unique(n[n > 1]):  # a barycentric grid of k divisions on each such triangle
                tri = np.nonzero(n == k)[0]
                i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
                keep = (i + j) <= k
                w = np.column_stack([i[keep], j[keep]]) / k
                bary = np.column_stack([1.0 - w.sum(axis=1), w])  # (g, 3)
                pts.append(np.einsum("gk,tkd->tgd", bary, corners[tri]).reshape(-1, 3))
                owner.append(np.repeat(tri, len(bary)))
            self._owner = np.concatenate(owner)
            self._tree = cKDTree(np.vstack(pts))
            self._corners = corners
        return self._tree

    def distances(self, points: np.ndarray, upper: float) -> np.ndarray:
        """Exact distance (mm) from each point to the surface where it is below ``upper``;
        ``inf`` elsewhere.  points : (p, 3) -> (p,)."""
        points = np.atleast_2d(np.asarray(points, dtype=np.float64))
        out = np.full(len(points), np.inf)
        if len(points) == 0 or len(self.triangles) == 0:
            return out
        m = len(self.triangles)
        if self._tree is None and len(points) * m <= BRUTE_PAIRS:
            corners = self.vertices[self.triangles]
            d = point_triangle_distance(np.repeat(points, m, axis=0), np.tile(corners, (len(points), 1, 1)))
            out = d.reshape(len(points), m).min(axis=1)
            out[out >= upper] = np.inf
            return out
        tree = self._kd()
        # the surface's nearest point is within spacing of a tree point: the nearest tree point
        # bounds the distance, and no triangle nearer than that has its points farther away
        near, _ = tree.query(points, k=1, distance_upper_bound=float(upper) + self._spacing)
        reach = np.minimum(near + self._spacing, float(upper) + self._spacing)
        far = ~np.isfinite(near)
        reach[far] = 0.0
        lists = tree.query_ball_point(points, r=reach)
        counts = np.fromiter(map(len, lists), dtype=np.int64, count=len(lists))
        if counts.sum() == 0:
            return out
        hits = np.fromiter(chain.from_iterable(lists), dtype=np.int64, count=int(counts.sum()))
        key = np.unique(np.repeat(np.arange(len(points), dtype=np.int64), counts) * m + self._owner[hits])
        pi, ti = key // m, key % m
        d = point_triangle_distance(points[pi], self._corners[ti])
        np.minimum.at(out, pi, d)
        out[out >= upper] = np.inf
        return out

    def balls_clear(self, centres: np.ndarray, radius: float) -> np.ndarray:
        """True where a ball of ``radius`` at each centre meets no triangle."""
        return ~(self.distances(centres, radius) <= radius)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Points inside the closed, outward-oriented mesh (generalised winding number > 1/2)."""
        return winding_numbers(np.atleast_2d(points), self.vertices, self.triangles) > 0.5

    # ------------------------------------------------------------------ meshes (fcl)
    def fcl_object(self):
        """A python-fcl collision object of the mesh (a BVH of its triangles), cached."""
        if self._fcl is None:
            import fcl

            model = fcl.BVHModel()
            model.beginModel(len(self.vertices), len(self.triangles))
            model.addSubModel(self.vertices, self.triangles.astype(np.int32))
            model.endModel()
            self._fcl = fcl.CollisionObject(model, fcl.Transform())
        return self._fcl


def winding_numbers(points: np.ndarray, V: np.ndarray, F: np.ndarray, chunk: int = 64) -> np.ndarray:
    """Generalised winding number of each point with respect to the mesh (V, F): 1 inside a
    closed outward-oriented mesh, 0 outside (Jacobson et al. 2013, the solid-angle sum)."""
    out = np.zeros(len(points))
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    for s in range(0, len(points), chunk):
        p = points[s:s + chunk]
        a, b, c = A[None] - p[:, None], B[None] - p[:, None], C[None] - p[:, None]
        la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
        det = np.einsum("pij,pij->pi", a, np.cross(b, c))
        den = la * lb * lc + np.einsum("pij,pij->pi", a, b) * lc + np.einsum("pij,pij->pi", b, c) * la \
            + np.einsum("pij,pij->pi", c, a) * lb
        out[s:s + chunk] = np.arctan2(det, den).sum(axis=1) / (2 * np.pi)
    return out


def point_triangle_distance(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Exact distance from points to triangles, pairwise: p (s, 3), tri (s, 3, 3) -> (s,).

    The closest point by the Voronoi regions of the triangle (Ericson, Real-Time Collision
    Detection, 5.1.5), all regions evaluated at once."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = _dot(ab, ap), _dot(ac, ap)
    bp, cp = p - b, p - c
    d3, d4 = _dot(ab, bp), _dot(ac, bp)
    d5, d6 = _dot(ab, cp), _dot(ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    q = np.empty_like(p)
    done = np.zeros(len(p), dtype=bool)

    def put(mask, value):
        m = mask & ~done
        q[m] = value[m] if value.ndim == 2 else value
        done[:] |= m

    with np.errstate(divide="ignore", invalid="ignore"):
        put((d1 <= 0) & (d2 <= 0), a)  # vertex a
        put((d3 >= 0) & (d4 <= d3), b)  # vertex b
        put((d6 >= 0) & (d5 <= d6), c)  # vertex c
        put((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + (d1 / (d1 - d3))[:, None] * ab)  # edge ab
        put((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + (d2 / (d2 - d6))[:, None] * ac)  # edge ac
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        put((va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0), b + w[:, None] * (c - b))  # edge bc
        den = va + vb + vc
        v, w2 = vb / den, vc / den
        put(np.ones(len(p), dtype=bool), a + v[:, None] * ab + w2[:, None] * ac)  # the face
    bad = ~np.isfinite(q).all(axis=1)  # a degenerate triangle: its nearest vertex
    if bad.any():
        q[bad] = tri[bad][np.arange(bad.sum()), np.argmin(np.linalg.norm(tri[bad] - p[bad, None], axis=2), axis=1)]
    return np.linalg.norm(p - q, axis=1)


def _dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", x, y)
