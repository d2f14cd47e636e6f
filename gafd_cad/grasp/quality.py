"""Force closure and the Ferrari-Canny epsilon of one wrench set (qhull, no joggle).

With qhull facets a_k . x + b_k <= 0 (|a_k| = 1), epsilon = min_k (-b_k).  A set is force
closure iff its wrench matrix has rank 6 and epsilon > tol (``epsilon_rel`` times the largest
wrench norm).  The rank is checked before qhull: a flat set is not force closure, and qhull
without joggle would raise on it (QH6154), while with joggle it returns a tiny false positive.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ..tolerances import TOL, Tolerances

#: qhull options, tried in order.  "Q0" (no pre-merging) is three times faster than scipy's
#: default "Qx" for these 6-D hulls but fails (QhullError) on some inputs, which then get
#: "Qx" (exact pre-merges), then "Qx Q12" (wide facets allowed).  Every epsilon in gafd-cad,
#: brute force and fast kernel alike, comes from this one function, so they agree to the bit.
QHULL_OPTIONS = ("Q0", "Qx", "Qx Q12")

NOT_FC = -np.inf


def rank6(W: np.ndarray, tol: Tolerances = TOL) -> bool:
    """The wrenches span R^6 linearly and their points span it affinely (a hull with volume)."""
    W = np.asarray(W, dtype=float)
    s = np.linalg.svd(W, compute_uv=False)
    if s.size < 6 or s[5] <= tol.rank_rel * s[0]:
        return False
    a = np.linalg.svd(W[1:] - W[0], compute_uv=False)
    return bool(a.size >= 6 and a[5] > tol.rank_rel * a[0])


def hull_epsilon(W: np.ndarray, tol: Tolerances = TOL, options: tuple[str, ...] = QHULL_OPTIONS) -> float:
    """Ferrari-Canny epsilon (L1 grasp wrench space) of the wrench points ``W`` (k, 6).

    Returns the epsilon (> 0) for a force-closure set and :data:`NOT_FC` otherwise.  Points
    spanning R^6 linearly but lying on one hyperplane (affinely flat) miss the origin: not FC.
    """
    W = np.asarray(W, dtype=float)
    if W.shape[0] < 7 or not rank6(W, tol):
        return NOT_FC
    eq = None
    for opt in options:
        try:
            eq = ConvexHull(W, qhull_options=opt).equations
            break
        except QhullError:
            continue
    if eq is None:
        raise RuntimeError("qhull failed on a rank-6 wrench set with every option tried")
    eps = float(np.min(-eq[:, 6]))
    scale = float(np.max(np.linalg.norm(W, axis=1)))
    return eps if eps > tol.epsilon_rel * scale else NOT_FC


def linf_epsilon(blocks: list[np.ndarray], tol: Tolerances = TOL) -> float:
    """Epsilon of the L-infinity grasp wrench space: the hull of the Minkowski sum of
    ({0} union W_i) over the contacts (every contact may push with unit force at once)."""
    sets = [np.vstack([np.zeros((1, 6)), np.asarray(b, dtype=float)]) for b in blocks]
    pts = np.array([np.sum(c, axis=0) for c in itertools.product(*sets)])
    pts = np.unique(np.round(pts, 14), axis=0)
    return hull_epsilon(pts, tol)

