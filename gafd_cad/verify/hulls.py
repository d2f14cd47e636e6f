"""Convex hulls of collision pieces and how far they reach outside the solid they stand for."""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ..meshquery import MeshQuery


def clip_outside(P: np.ndarray, regions) -> list[np.ndarray]:
    """The convex hull of ``P`` less the region boxes, as convex pieces: for each box, the hull's
    parts beyond each of the box's six planes (overlapping, which collision does not mind)."""
    pieces = [P]
    for lo, hi in regions:
        nxt = []
        for Q in pieces:
            qlo, qhi = Q.min(axis=0), Q.max(axis=0)
            if np.any(qhi <= lo) or np.any(qlo >= hi):
                nxt.append(Q)  # misses the box
                continue
            for axis in range(3):
                for side, level in ((-1.0, lo[axis]), (1.0, hi[axis])):
                    R = halfspace(Q, axis, side, level)
                    if R is not None:
                        nxt.append(R)
        pieces = nxt
    return pieces


def halfspace(P: np.ndarray, axis: int, side: float, level: float) -> np.ndarray | None:
    """The hull of P cut to side * (x[axis] - level) >= 0: its vertices there and its edges' crossings."""
    s = side * (P[:, axis] - level)
    if np.all(s <= 1e-9):
        return None
    if np.all(s >= -1e-9):
        return P
    try:
        h = ConvexHull(P)
    except (QhullError, ValueError):
        return None
    edges = {tuple(sorted((a, b))) for t in h.simplices for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0]))}
    out = [P[s > 0]]
    for a, b in edges:
        if s[a] * s[b] < 0:
            w = s[a] / (s[a] - s[b])
            out.append((P[a] + w * (P[b] - P[a]))[None])
    Q = hull(np.vstack(out))
    return Q if len(Q) >= 4 else None


def hull(V: np.ndarray) -> np.ndarray:
    V = np.unique(np.round(np.asarray(V, float), 9), axis=0)
    try:
        return V[ConvexHull(V).vertices]
    except (QhullError, ValueError):
        return V  # flat or tiny: MuJoCo refuses fewer than 4 vertices, the caller drops it


def bulge_mm(pieces, body: MeshQuery, regions=None, samples: int = 0) -> float:
    """The farthest any piece's hull reaches outside the body (mm): hull facets' centres, edge
    midpoints and vertices outside the body (and ``samples`` random points on every facet), at
    their distance to its surface; with ``regions``, of the probes inside those boxes only."""
    worst = 0.0
    rng = np.random.default_rng(0)
    for P in pieces:
        try:
            h = ConvexHull(P)
        except (QhullError, ValueError):
            continue
        tri = P[h.simplices]
        probes = [tri.mean(axis=1), (tri[:, 0] + tri[:, 1]) / 2, (tri[:, 1] + tri[:, 2]) / 2,
                  (tri[:, 2] + tri[:, 0]) / 2, P]
        if samples:
            w = rng.dirichlet([1.0, 1.0, 1.0], size=(len(tri), samples))
            probes.append(np.einsum("tkj,tjd->tkd", w, tri).reshape(-1, 3))
        probes = np.vstack(probes)
        outside = ~body.contains(probes)
        if regions:
            outside &= np.any([np.all((probes >= lo) & (probes <= hi), axis=1) for lo, hi in regions], axis=0)
        if outside.any():
            d = body.distances(probes[outside], 50.0)
            worst = max(worst, float(np.max(np.where(np.isfinite(d), d, 50.0))))
    return worst


def dense_bulge_mm(solid, cells) -> float:
    """The largest bulge of the tips' cells over the finger (mm), probed densely: 40 random
    points on every hull facet besides its centre, edge midpoints and vertices."""
    from ..occ import mesh

    V, F = mesh.shape_mesh(solid, 0.01)
    return bulge_mm(cells, MeshQuery(V, F), samples=40)


def facet_depths(P: np.ndarray, V: np.ndarray, F: np.ndarray, spacing: float):
    """How deep the piece's tessellation (V, F) lies under each facet of the hull of ``P`` (mm),
    probed on a grid over every triangle no coarser than ``spacing`` (at most 16 steps an edge),
    each probe counted under the facet nearest it: a concavity the hull fills, which the probes of
    :func:`bulge_mm` (facets' centres and edge midpoints) miss where a hull facet spans it.
    Returns the hull's facet equations (n . x + c <= 0 inside, |n| = 1) and the depth under each."""
    try:
        eq = ConvexHull(P).equations
    except (QhullError, ValueError):
        return np.zeros((0, 4)), np.zeros(0)
    tri = V[F]
    edges = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1)
    n = np.clip(np.ceil(edges / spacing), 1, 16).astype(int)
    deep, rows = np.zeros(len(eq)), max(1, 2_000_000 // len(eq))  # a chunk's points x facets stays at 16 MB
    for k in np.unique(n):
        i, j = np.triu_indices(k + 1)
        w = np.column_stack([k - j, j - i, i]) / k
        pts = np.einsum("gk,tkd->tgd", w, tri[n == k]).reshape(-1, 3)
        for s0 in range(0, len(pts), rows):
            D = -(pts[s0:s0 + rows] @ eq[:, :3].T + eq[:, 3])  # depth under each facet's plane
            near = D.argmin(axis=1)
            np.maximum.at(deep, near, D[np.arange(len(D)), near])
    return eq, deep


#: a facet whose piece lies less than this under it (mm) stays where it is: the tessellation's own noise
SINK_TOL_MM = 1e-4


def sink(P: np.ndarray, eq: np.ndarray, deep: np.ndarray, tol: float = SINK_TOL_MM) -> np.ndarray | None:
    """The hull of ``P`` (its facets ``eq``) with each facet moved in by the depth of the piece under it
    (:func:`facet_depths`): where the hull spans a concavity, its facet down to the concavity's
    deepest probe, so the hull no longer fills it and lies within the piece there (the
    material beside the concavity, no more than that depth, is given up instead).  Two bodies
    whose surfaces conform with no clearance (an imprint and the part it was cut from) then nest,
    where two hulls each filling the other's concavities would overlap.  The new hull's
    vertices, or None where nothing is left.  A facet less than ``tol`` (mm) above the piece stays."""
    from scipy.optimize import linprog
    from scipy.spatial import HalfspaceIntersection

    moved = eq.copy()
    moved[:, 3] += np.where(deep > tol, deep, 0.0)
    # an interior point: the hull's vertices' mean where it is still inside (mostly), else the
    # centre of the largest ball inside (|n| = 1): max r, n . x + r <= -c
    x = P.mean(axis=0)
    if not np.all(moved[:, :3] @ x + moved[:, 3] < -1e-6):
        res = linprog([0, 0, 0, -1], A_ub=np.column_stack([moved[:, :3], np.ones(len(moved))]), b_ub=-moved[:, 3],
                      bounds=[(None, None)] * 3 + [(0, None)], method="highs")
        if res.status != 0 or res.x[3] < 1e-6:
            return None
        x = res.x[:3]
    try:
        Q = hull(HalfspaceIntersection(moved, x).intersections)
    except (QhullError, ValueError):
        return None
    return Q if len(Q) >= 4 else None
