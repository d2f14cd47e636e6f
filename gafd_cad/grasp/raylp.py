"""Tight upper bounds of epsilon from ray shooting, as a batched simplex.

For a force-closure set with wrenches w_k and a unit direction u, the ray LP

    min sum(mu)  s.t.  sum(mu_k w_k) = u,  mu >= 0

has the value 1 / t* where t* u is the point where the ray leaves the hull.  Its dual
solution pi satisfies pi . w_k <= 1 for every k, with equality on the facet the ray leaves
through; with a = pi / |pi|, max_k a . w_k is that facet's distance from the origin: an upper
bound of the Ferrari-Canny epsilon (the distance of the nearest facet), and equal to it when
the ray leaves through the nearest facet.  Shot along the twist about the contact line, the
weak direction of two soft contacts, it leaves through the nearest facet on every set we
checked.  Whatever the simplex reaches, the bound is recomputed as max_k a . w_k, which is
valid for any direction a.

The simplex runs for many sets at once in numpy: big-M artificial start, Dantzig pricing,
a perturbed right-hand side against cycling, a fixed iteration cap.
"""

from __future__ import annotations

import numpy as np

BIG_M = 1e6
MAX_ITER = 60


def ray_bounds(W: np.ndarray, u: np.ndarray, iterations: int = 1,
               rng: np.random.Generator | None = None) -> np.ndarray:
    """Upper bounds of epsilon for each set.

    W : (s, n, 6) wrenches of each set; u : (s, 6) unit ray directions; with ``iterations``
    > 1 the ray is shot again along the normal of the facet found (a descent towards the
    nearest facet).  Returns (s,).
    """
    best = np.full(len(W), np.inf)
    for _ in range(max(1, iterations)):
        bound, a = _ray_once(W, u, rng)
        best = np.minimum(best, bound)
        u = a
    return best


def _ray_once(W: np.ndarray, u: np.ndarray, rng):
    s, n, _ = W.shape
    rng = rng or np.random.default_rng(0)
    b = u + 1e-10 * rng.standard_normal(u.shape)  # against degenerate cycling
    sign = np.where(b >= 0, 1.0, -1.0)
    basis = np.tile(np.arange(n, n + 6), (s, 1))  # artificial columns n..n+5
    Binv = np.zeros((s, 6, 6))
    Binv[:, np.arange(6), np.arange(6)] = sign
    xB = np.abs(b)
    cB = np.full((s, 6), BIG_M)
    active = np.ones(s, dtype=bool)
    for _ in range(MAX_ITER):
        idx = np.nonzero(active)[0]
        if len(idx) == 0:
            break
        pi = np.einsum("si,sij->sj", cB[idx], Binv[idx])  # (a, 6)
        red = 1.0 - np.einsum("snk,sk->sn", W[idx], pi)  # reduced costs of the real columns
        q = np.argmin(red, axis=1)
        done = red[np.arange(len(idx)), q] > -1e-12
        active[idx[done]] = False
        idx, q = idx[~done], q[~done]
        if len(idx) == 0:
            break
        col = W[idx, q]  # (a, 6)
        d = np.einsum("sij,sj->si", Binv[idx], col)
        with np.errstate(divide="ignore", invalid="ignore"):
            theta = np.where(d > 1e-12, xB[idx] / d, np.inf)
        p = np.argmin(theta, axis=1)
        th = theta[np.arange(len(idx)), p]
        bad = ~np.isfinite(th)
        if bad.any():  # unbounded: cannot happen for a hull holding the origin; stop those
            active[idx[bad]] = False
            keep = ~bad
            idx, q, d, p, th = idx[keep], q[keep], d[keep], p[keep], th[keep]
        a = np.arange(len(idx))
        xB[idx] = xB[idx] - th[:, None] * d
        xB[idx, p] = th
        basis[idx, p] = q
        cB[idx, p] = 1.0
        piv = d[a, p]
        Bi = Binv[idx]
        rowp = Bi[a, p] / piv[:, None]
        Bi = Bi - d[:, :, None] * rowp[:, None, :]
        Bi[a, p] = rowp
        Binv[idx] = Bi
    pi = np.einsum("si,sij->sj", cB, Binv)
    norm = np.linalg.norm(pi, axis=1, keepdims=True)
    a = pi / np.where(norm > 0, norm, 1.0)
    bound = np.einsum("snk,sk->sn", W, a).max(axis=1)
    # a direction that is not a bound (a degenerate start, pi = 0) falls back to u's own
    fallback = np.einsum("snk,sk->sn", W, u).max(axis=1)
    ok = (norm[:, 0] > 0) & np.isfinite(bound) & (bound > 0)
    return np.where(ok, np.minimum(bound, fallback), fallback), np.where(ok[:, None], a, u)
