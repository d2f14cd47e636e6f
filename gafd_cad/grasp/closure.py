"""Exact force-closure decisions for millions of grasp sets, in batched numpy, without one
convex hull per set.

A grasp is force closure iff its grasp map is onto and some internal force (a combination of
contact forces in equilibrium) lies strictly inside every contact's polyhedral cone (Murray,
Li & Sastry, Prop. 5.4), the same cones whose generators are the hull's wrenches.

- 2 soft contacts: internal forces are the squeeze along the contact line plus one twist
  (torsions balanced by a small off-line force pair): a 2-D homogeneous system of strict
  inequalities, one per facet of the soft-finger limit polytope and contact.
- 3 hard contacts: internal forces are the three pairwise squeezes and lie in the contacts'
  plane, where each polyhedral cone is a wedge: 6 strict inequalities in 3 unknowns.

Each system is solved by the smallest spherical cap holding the constraint normals
(candidates: midpoints of pairs, circumcentres of triples), which gives the exact margin;
sets within ``BAND`` of the boundary go to qhull, as does everything the filters cannot
certify.  A necessary test first drops most sets (Nguyen's cone test, widened by a proven
bound on the twist's off-line force for soft contacts; for hard contacts, every cone must
cross the contacts' plane).
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
from scipy.spatial import ConvexHull

from ..vec import unit
from .sets import CHUNK
from .wrench import SOFT_LATITUDES, soft_samples

#: margin (cosine of the spherical cap radius) below which a decision goes to qhull
BAND = 1e-6


def cap_margin(g: np.ndarray) -> np.ndarray:
    """Exact max over unit z of min_k <g_k/|g_k|, z>, for each row of constraint vectors.

    g : (s, K, d) with d in (2, 3); the system g_k . z > 0 is strictly feasible iff the
    result is > 0.  A zero vector makes its system infeasible (result -1).
    d = 2: the unit vectors fit an open half-plane iff the largest circular gap G between
    their angles exceeds pi; the optimum is the gap's bisector, value -cos(G / 2).
    d = 3: the optimum is the centre of the smallest spherical cap holding the unit vectors,
    the normalised midpoint of two of them or the circumcentre of three.
    """
    s, K, d = g.shape
    norm = np.linalg.norm(g, axis=2)
    zero = np.any(norm < 1e-300, axis=1)
    u = g / np.where(norm > 1e-300, norm, 1.0)[:, :, None]
    if d == 2:
        th = np.sort(np.arctan2(u[..., 1], u[..., 0]), axis=1)
        gaps = np.diff(th, axis=1, append=(th[:, :1] + 2.0 * np.pi))
        best = -np.cos(gaps.max(axis=1) / 2.0)
    else:
        ii, jj = np.triu_indices(K, 1)
        tri = np.array(list(combinations(range(K), 3)))
        a, b, c = u[:, tri[:, 0]], u[:, tri[:, 1]], u[:, tri[:, 2]]
        z = unit(np.cross(b - a, c - a))
        C = np.concatenate([u, unit(u[:, ii] + u[:, jj]), z, -z], axis=1)  # (s, M, 3)
        best = np.einsum("skd,smd->smk", u, C).min(axis=2).max(axis=1)
    return np.where(zero, -1.0, best)


# --------------------------------------------------------------------------- soft, 2 contacts
def _soft_polytope() -> tuple[np.ndarray, np.ndarray]:
    """Facets A q + b <= 0 of the hull of the 20 (a, b, c) limit-surface samples."""
    h = ConvexHull(soft_samples())
    return h.equations[:, :3], h.equations[:, 3]


def soft_pair_fc(P: np.ndarray, N: np.ndarray, T1: np.ndarray, T2: np.ndarray, i: np.ndarray, j: np.ndarray,
                 mu: float, gamma: float, band: float = BAND) -> tuple[np.ndarray, np.ndarray]:
    """Force closure of 2-soft-contact sets (i, j).

    P, N, T1, T2 : (n, 3) points, inward normals and tangents of the sampled points.
    Returns (decided, fc): ``decided`` False where qhull must decide.
    """
    d = P[j] - P[i]
    dist = np.linalg.norm(d, axis=1)
    ok = dist > 1e-9
    dh = d / np.where(ok, dist, 1.0)[:, None]
    c1 = np.einsum("sk,sk->s", N[i], dh)
    c2 = -np.einsum("sk,sk->s", N[j], dh)
    # necessary: the internal force at each contact lies within asin(2 mu gamma / dist) of the
    # contact line (|off-line part| <= (|tau_1| + |tau_2|) / dist) and inside the exact cone
    alpha = np.arctan(mu) + np.arcsin(np.minimum(1.0, 2.0 * mu * gamma / np.maximum(dist, 1e-300)))
    cmin = np.cos(np.minimum(alpha, np.pi / 2)) - 1e-9  # conservative: never drop a possible set
    possible = ok & ((alpha >= np.pi / 2) | ((c1 >= cmin) & (c2 >= cmin)) | ((c1 <= -cmin) & (c2 <= -cmin)))
    decided = ~possible
    fc = np.zeros(len(i), dtype=bool)
    # sufficient: the pure squeeze along the contact line lies strictly inside both cones (the
    # limit polytope's section at zero torsion is the regular polygon of the equator samples)
    # the octagon holds the disc of radius cos(pi/8): |q| = tan(angle to the normal) / mu
    r_in = np.cos(np.pi / EQUATOR_SIDES) - SQUEEZE_MARGIN
    c_disc = 1.0 / np.sqrt(1.0 + (mu * r_in) ** 2)
    sq = possible & (np.minimum(np.abs(c1), np.abs(c2)) > c_disc) & (np.sign(c1) == np.sign(c2))
    rest = np.nonzero(possible & ~sq)[0]
    if len(rest):
        sq[rest] = _squeeze_inside(N, T1, T2, i[rest], j[rest], dh[rest], c1[rest], c2[rest], mu, r_in)
    fc[sq] = True
    decided[sq] = True
    idx = np.nonzero(possible & ~sq)[0]
    if len(idx) == 0:
        return decided, fc
    A, b = _soft_polytope()
    for lo in range(0, len(idx), CHUNK // 4):
        sl = idx[lo:lo + CHUNK // 4]
        g = _soft_constraints(P, N, T1, T2, i[sl], j[sl], dh[sl], dist[sl], mu, gamma, A, b)
        m = cap_margin(g)
        fc[sl] = m > band
        decided[sl] = np.abs(m) > band
    return decided, fc


#: how far inside the octagon the squeeze must be for the shortcut (the rest is decided exactly)
SQUEEZE_MARGIN = 1e-4
#: the equator of the soft limit surface's samples (wrench.soft_samples: longitudes 2 pi k / n)
EQUATOR_SIDES = dict(SOFT_LATITUDES)[0.0]


def _squeeze_inside(N, T1, T2, i, j, dh, c1, c2, mu, limit: float) -> np.ndarray:
    """The squeeze inside both octagons' facets (normals between the equator samples), by ``limit``."""
    sgn = np.sign(c1)
    ok = (c1 * sgn > 0) & (c2 * sgn > 0)
    k = np.arange(EQUATOR_SIDES)
    th = 2 * np.pi * (k + 0.5) / EQUATOR_SIDES
    nu = np.column_stack([np.cos(th), np.sin(th)])
    for n_idx, f_sign, cn in ((i, 1.0, c1), (j, -1.0, c2)):
        f = (f_sign * sgn)[:, None] * dh  # the squeeze force at this contact
        xn = np.abs(cn)
        q = np.column_stack([np.einsum("sk,sk->s", f, T1[n_idx]), np.einsum("sk,sk->s", f, T2[n_idx])])
        q /= (mu * np.maximum(xn, 1e-300))[:, None]
        ok &= (q @ nu.T).max(axis=1) < limit
    return ok


def _soft_constraints(P, N, T1, T2, i, j, dh, dist, mu, gamma, A, b) -> np.ndarray:
    """Rows g (s, K, 2) with g . z > 0 <=> internal force z = (squeeze, twist) strictly inside both cones."""
    n1, n2 = N[i], N[j]
    tw1 = np.einsum("sk,sk->s", n2, dh)  # torsion at contact 1 per unit twist
    tw2 = -np.einsum("sk,sk->s", n1, dh)
    ftw = np.cross(tw1[:, None] * n1 + tw2[:, None] * n2, dh) / dist[:, None]
    rows = []
    for F_sq, F_tw, tors, n, t1, t2 in ((dh, ftw, tw1, n1, T1[i], T2[i]), (-dh, -ftw, tw2, n2, T1[j], T2[j])):
        # contact coordinates (x_n, x_t1, x_t2, x_tau) as 2-vectors over z = (squeeze, twist)
        xn = np.stack([np.einsum("sk,sk->s", F_sq, n), np.einsum("sk,sk->s", F_tw, n)], axis=1)
        xt1 = np.stack([np.einsum("sk,sk->s", F_sq, t1), np.einsum("sk,sk->s", F_tw, t1)], axis=1)
        xt2 = np.stack([np.einsum("sk,sk->s", F_sq, t2), np.einsum("sk,sk->s", F_tw, t2)], axis=1)
        xtau = np.stack([np.zeros_like(tors), tors], axis=1)
        q = np.stack([xt1 / mu, xt2 / mu, xtau / (mu * gamma)], axis=1)  # (s, 3, 2)
        # interior of the cone: x_n > 0 and A q + b x_n < 0  ->  g = -(A q + b x_n) > 0
        facet = -(np.einsum("fk,skz->sfz", A, q) + b[None, :, None] * xn[:, None, :])
        rows.extend([xn[:, None, :], facet])
    return np.concatenate(rows, axis=1)


# --------------------------------------------------------------------------- hard, 3 contacts
def hard_triple_fc(P: np.ndarray, N: np.ndarray, E: np.ndarray, tri: np.ndarray, mu: float,
                   band: float = BAND) -> tuple[np.ndarray, np.ndarray]:
    """Force closure of 3-hard-contact sets ``tri`` (s, 3); E (n, m, 3) the cone edges."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    nu = np.cross(P[b] - P[a], P[c] - P[a])
    scale = np.maximum.reduce([np.linalg.norm(P[b] - P[a], axis=1), np.linalg.norm(P[c] - P[a], axis=1), np.ones(len(a)) * 1e-300])
    nun = np.linalg.norm(nu, axis=1)
    flat = nun <= 1e-9 * scale**2
    nu = nu / np.where(flat, 1.0, nun)[:, None]
    sin_a = np.sin(np.arctan(mu))
    possible = ~flat
    for v in (a, b, c):
        possible &= np.abs(np.einsum("sk,sk->s", N[v], nu)) < sin_a
    decided = ~possible & ~((nun > 0) & (nun <= 1e-6 * scale**2))  # nearly collinear: let qhull judge
    fc = np.zeros(len(a), dtype=bool)
    idx = np.nonzero(possible)[0]
    for lo in range(0, len(idx), CHUNK // 8):
        sl = idx[lo:lo + CHUNK // 8]
        g, valid = _hard_constraints(P, E, tri[sl], nu[sl])
        # a cheap witness first: equal squeezes, or the mean of the constraint normals
        m = np.full(len(sl), -np.inf)
        u = g / np.maximum(np.linalg.norm(g, axis=2, keepdims=True), 1e-300)
        for z in (np.ones((len(sl), 3)), u.sum(axis=1)):
            z = unit(z)
            m = np.maximum(m, np.einsum("skd,sd->sk", u, z).min(axis=1))
        m = np.where(valid, m, -1.0)
        hard = valid & ~(m > band)
        if hard.any():
            m[hard] = cap_margin(g[hard])
        fc[sl] = m > band
        decided[sl] = np.abs(m) > band
    return decided, fc


def _hard_constraints(P, E, tri, nu):
    """Rows g (s, 6, 3): lambda = (l_ab, l_ac, l_bc) makes every contact force strictly
    inside its cone's wedge in the contacts' plane iff g . lambda > 0."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    dab = unit(P[b] - P[a])
    dac = unit(P[c] - P[a])
    dbc = unit(P[c] - P[b])
    zero = np.zeros_like(dab)
    # forces as 3x3 maps of lambda: columns are the force per unit l_ab, l_ac, l_bc
    forces = [np.stack([dab, dac, zero], axis=2), np.stack([-dab, zero, dbc], axis=2),
              np.stack([zero, -dac, -dbc], axis=2)]
    valid = np.ones(len(a), dtype=bool)
    rows = []
    for v, F in zip((a, b, c), forces):
        e = E[v]  # (s, m, 3)
        s_ = np.einsum("smk,sk->sm", e, nu)
        nxt = np.roll(np.arange(e.shape[1]), -1)
        s_n = s_[:, nxt]
        out_ = (s_ > 0) & (s_n <= 0)
        in_ = (s_ <= 0) & (s_n > 0)
        valid &= (out_.sum(axis=1) == 1) & (in_.sum(axis=1) == 1)
        ko = np.argmax(out_, axis=1)
        ki = np.argmax(in_, axis=1)
        rr = np.arange(len(a))

        def ray(k):
            sa, sb = s_[rr, k], s_n[rr, k]
            ea, eb = e[rr, k], e[rr, nxt[k]]
            # the point of edge segment [ea, eb] on the plane, as a positive combination
            return np.abs(sb)[:, None] * ea + np.abs(sa)[:, None] * eb

        r1, r2 = ray(ko), ray(ki)
        # the wedge is cone{r1, r2}; f = alpha r1 + beta r2 with alpha, beta > 0
        den = np.einsum("sk,sk->s", np.cross(r1, r2), nu)
        sign = np.sign(den)[:, None]
        # alpha ~ (f x r2) . nu = f . (r2 x nu); beta ~ (r1 x f) . nu = f . (nu x r1)
        ga = sign * np.cross(r2, nu)
        gb = sign * np.cross(nu, r1)
        rows.append(np.einsum("sk,skl->sl", ga, F))
        rows.append(np.einsum("sk,skl->sl", gb, F))
        valid &= np.abs(den) > 1e-12
    return np.stack(rows, axis=1), valid
