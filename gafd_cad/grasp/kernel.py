"""The fast grasp kernel: exact force-closure counts and the exact top-k by epsilon, without
one convex hull per set.

Force closure is decided for every set exactly, in batched numpy, through internal forces
(Murray, Li & Sastry, Prop. 5.4): a grasp is force closure iff its grasp map is onto and some
internal force (a combination of contact forces in equilibrium) lies strictly inside every
contact's polyhedral cone, the same cones whose generators are the hull's wrenches.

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

The top k is then found best-first: upper bounds of epsilon (for any unit u, max_i u . w_i
>= epsilon) order the force-closure sets, and qhull runs, on both cores, only until the
next bound falls below the k-th best epsilon found.  The epsilons are qhull's, on the same
wrench matrices as :func:`synthesis.brute_force`, so the ranking is identical.
"""

from __future__ import annotations

import heapq
import os
import time
from concurrent.futures import ProcessPoolExecutor
from math import comb

import numpy as np
from scipy.spatial import ConvexHull

from ..tolerances import TOL, Tolerances
from . import quality, sets
from .wrench import SOFT_LATITUDES
from .wrench import soft_samples, tangents

#: margin (cosine of the spherical cap radius) below which a decision goes to qhull
BAND = 1e-6
#: pairs or triples processed per numpy batch
CHUNK = 100_000
#: hulls per task sent to a worker process
TASK = 48


# --------------------------------------------------------------------------- small geometry
def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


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
        from itertools import combinations

        ii, jj = np.triu_indices(K, 1)
        tri = np.array(list(combinations(range(K), 3)))
        a, b, c = u[:, tri[:, 0]], u[:, tri[:, 1]], u[:, tri[:, 2]]
        z = _unit(np.cross(b - a, c - a))
        C = np.concatenate([u, _unit(u[:, ii] + u[:, jj]), z, -z], axis=1)  # (s, M, 3)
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
def _cone_edges(N: np.ndarray, T1: np.ndarray, T2: np.ndarray, mu: float, m: int) -> np.ndarray:
    th = 2.0 * np.pi * np.arange(m) / m
    return N[:, None, :] + mu * (np.cos(th)[None, :, None] * T1[:, None, :] + np.sin(th)[None, :, None] * T2[:, None, :])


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
            z = _unit(z)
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
    dab = _unit(P[b] - P[a])
    dac = _unit(P[c] - P[a])
    dbc = _unit(P[c] - P[b])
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


# --------------------------------------------------------------------------- bounds and hulls
def _directions(seed: int = 12345, extra: int = 52) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r = rng.normal(size=(extra, 6))
    return np.vstack([np.eye(6), -np.eye(6), _unit(r)])


def upper_bounds(blocks: np.ndarray, combos: np.ndarray, U: np.ndarray, P: np.ndarray, com: np.ndarray,
                 L: float, support: np.ndarray | None = None, contact=None, N=None, T1=None, T2=None) -> np.ndarray:
    """Upper bounds of epsilon: min over directions u of max over the set's wrenches of u . w.

    ``support`` (n, D) holds each point's max over its wrenches for the fixed directions ``U``.
    Pairs also use the twist about their contact line (power f . (d x (c - p_1)) + d . tau):
    contact forces on the line do no work in it, only the torsions do, which makes it the weak
    direction of two soft contacts.  Its support is evaluated in each contact's frame:
    u . w = n . v + mu (a t1 . v + b t2 . v) + (mu gamma / L) c (beta . n), maximised over the
    20 limit-surface samples (a, b, c), with v = alpha + beta x r / L and u = (alpha, beta).
    """
    if support is None:
        support = np.max(np.einsum("nwk,dk->nwd", blocks, U), axis=1)
    ub = np.max(support[combos], axis=1).min(axis=1)
    if combos.shape[1] == 2 and contact is not None and contact.model == "soft_finger":
        i, j = combos[:, 0], combos[:, 1]
        d = _unit(P[j] - P[i])
        alpha = np.cross(d, com[None, :] - P[i])
        beta = L * d
        norm = np.sqrt(np.einsum("sk,sk->s", alpha, alpha) + L * L)
        S = soft_samples()
        mu, mg = contact.mu, contact.mu * contact.torsion_lever_mm / L
        for sgn in (1.0, -1.0):
            best = None
            for c in (i, j):
                r = P[c] - com[None, :]
                v = sgn * (alpha + np.cross(beta, r) / L)
                base = np.einsum("sk,sk->s", N[c], v)
                dirs = np.column_stack([mu * np.einsum("sk,sk->s", T1[c], v), mu * np.einsum("sk,sk->s", T2[c], v),
                                        sgn * mg * np.einsum("sk,sk->s", beta, N[c])])
                val = base + (dirs @ S.T).max(axis=1)
                best = val if best is None else np.maximum(best, val)
            ub = np.minimum(ub, best / norm)
    elif combos.shape[1] == 3:
        # three contacts: the friction-limited directions, a push along the normal of their plane
        # and the twist about it through the point their normals aim at (the centroid here)
        a, b, c = combos[:, 0], combos[:, 1], combos[:, 2]
        nu = _unit(np.cross(P[b] - P[a], P[c] - P[a]))
        q = (P[a] + P[b] + P[c]) / 3.0
        W = blocks[combos].reshape(len(combos), -1, 6)
        zero = np.zeros_like(nu)
        twist = _unit(np.concatenate([np.cross(nu, com[None, :] - q), L * nu], axis=1))
        for u in (np.concatenate([nu, zero], axis=1), twist):
            for sgn in (1.0, -1.0):
                ub = np.minimum(ub, np.einsum("swk,sk->sw", W, sgn * u).max(axis=1))
    return ub


#: sets whose ray bound fixes the first threshold, and sets per batch of ray bounds
RAY_BLOCK = 8_000
RAY_CHUNK = 4_000


def ray_refine(blocks, combos, ub0, U, P, com, L) -> np.ndarray:
    """Tighter bounds by ray shooting (:mod:`raylp`): two soft contacts along the twist about
    their line (both senses); three contacts along the best fixed direction, then along the
    facet normal found."""
    from .raylp import ray_bounds

    W = blocks[combos].reshape(len(combos), -1, 6)
    if combos.shape[1] == 2:
        i, j = combos[:, 0], combos[:, 1]
        d = _unit(P[j] - P[i])
        u = _unit(np.concatenate([np.cross(d, com[None, :] - P[i]), L * d], axis=1))
        rb = np.minimum(ray_bounds(W, u), ray_bounds(W, -u))
    else:
        h = np.max(np.einsum("snk,dk->snd", W, U), axis=1)
        u = U[np.argmin(h, axis=1)]
        rb = ray_bounds(W, u, iterations=2)
    return np.minimum(ub0, rb)


_STATE: dict = {}


def _init_worker(state: dict) -> None:
    global _STATE
    _STATE = state


def _hull_task(combos: np.ndarray) -> np.ndarray:
    blocks = _STATE["blocks"]
    out = np.empty(len(combos))
    for s, c in enumerate(combos):
        out[s] = quality.hull_epsilon(blocks[c].reshape(-1, 6))
    return out


def _filter_task(spec) -> dict:
    """Force closure (exact where decided), types and cheap bounds for one chunk of sets."""
    st = _STATE
    combos = _combos_of(spec, st["n"], st["k"])
    P, N, T1, T2, contact = st["points"], st["inward"], st["T1"], st["T2"], st["contact"]
    if st["k"] == 2:
        decided, fc = soft_pair_fc(P, N, T1, T2, combos[:, 0], combos[:, 1], contact.mu, contact.torsion_lever_mm)
    else:
        decided, fc = hard_triple_fc(P, N, st["E"], combos, contact.mu)
    out = {"considered": len(combos), "decided": int(np.count_nonzero(decided)), "band": combos[~decided],
           "by_type": {}, "sel": np.empty((0, st["k"]), dtype=np.int64), "ub": np.empty(0), "types": np.empty(0, "U8")}
    sel = combos[decided & fc]
    if len(sel):
        types = sets.grasp_types(P, N, sel)
        out["by_type"] = {t: int(np.count_nonzero(types == t)) for t in ("external", "internal", "mixed")}
        keep = np.ones(len(sel), dtype=bool) if st["grasp_filter"] == "auto" else types == st["grasp_filter"]
        if st["mask"] is not None and keep.any():
            keep[keep] = st["mask"](sel[keep])
        if keep.any():
            out["sel"], out["types"] = sel[keep], types[keep]
            out["ub"] = upper_bounds(st["blocks"], sel[keep], st["U"], P, st["com"], contact.torque_length_mm,
                                     st["support"], contact, N, T1, T2)
    return out


def _ray_task(args) -> np.ndarray:
    combos, ub0 = args
    st = _STATE
    return ray_refine(st["blocks"], combos, ub0, st["U"], st["points"], st["com"], st["contact"].torque_length_mm)


class KernelPool:
    """The kernel's work on ``workers`` processes (inline when 1): chunks of the filter, qhull."""

    def __init__(self, state: dict, workers: int):
        self.state = state
        self.workers = max(1, int(workers))
        self.pool = None
        self.count = 0

    def __enter__(self):
        _init_worker(self.state)
        if self.workers > 1:
            import multiprocessing as mp

            ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
            self.pool = ProcessPoolExecutor(self.workers, mp_context=ctx, initializer=_init_worker,
                                            initargs=(self.state,))
        return self

    def __exit__(self, *exc):
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)

    def map(self, fn, items):
        if self.pool is None:
            return map(fn, items)
        return self.pool.map(fn, items)

    def eps(self, combos: np.ndarray) -> np.ndarray:
        self.count += len(combos)
        if self.pool is None or len(combos) <= TASK:
            return _hull_task(combos)
        parts = [combos[k:k + TASK] for k in range(0, len(combos), TASK)]
        return np.concatenate(list(self.pool.map(_hull_task, parts)))


# --------------------------------------------------------------------------- the kernel
def _chunk_specs(n: int, k: int, budget: int, rng) -> list:
    """Chunks of sets in lexicographic order: ranges of the first index (all sets) or slices of
    a uniform sample."""
    total = comb(n, k)
    if total > budget:
        combos = sets.sample_combinations(n, k, budget, rng)
        return [("combos", combos[lo:lo + CHUNK]) for lo in range(0, len(combos), CHUNK)]
    if k not in (2, 3):
        raise ValueError(f"the fast kernel handles 2 or 3 contacts, not {k}")
    specs, a0, size = [], 0, 0
    for a in range(n - k + 1):
        size += comb(n - a - 1, k - 1)
        if size >= CHUNK:
            specs.append(("rows", a0, a + 1))
            a0, size = a + 1, 0
    if a0 < n - k + 1:
        specs.append(("rows", a0, n - k + 1))
    return specs


def _combos_of(spec, n: int, k: int) -> np.ndarray:
    if spec[0] == "combos":
        return spec[1]
    _, a0, a1 = spec
    rows = []
    for a in range(a0, a1):
        if k == 2:
            j = np.arange(a + 1, n, dtype=np.int64)
            rows.append(np.column_stack([np.full(len(j), a, dtype=np.int64), j]))
        else:
            jj, ll = np.triu_indices(n - a - 1, 1)
            rows.append(np.column_stack([np.full(len(jj), a, dtype=np.int64), jj + a + 1, ll + a + 1]))
    return np.vstack(rows) if rows else np.empty((0, k), dtype=np.int64)


def synthesize(points, inward, blocks, contact, *, com, top_k, budget, rng, grasp_filter, workers, tol: Tolerances = TOL,
               progress=None, t0=None, mask=None):
    from .synthesis import RankedSet, Synthesis, order

    t0 = time.perf_counter() if t0 is None else t0
    n, k = len(points), contact.min_contacts
    total = comb(n, k)
    T1, T2 = tangents(inward)
    E = _cone_edges(inward, T1, T2, contact.mu, contact.cone_edges) if k == 3 else None
    U = _directions()
    support = np.max(np.einsum("nwk,dk->nwd", blocks, U), axis=1)
    state = dict(n=n, k=k, points=points, inward=inward, T1=T1, T2=T2, E=E, blocks=blocks, support=support, U=U,
                 contact=contact, com=com, grasp_filter=grasp_filter, mask=mask)
    considered = 0
    fc_combos, fc_ub, fc_types, band_combos = [], [], [], []
    by_type = {"external": 0, "internal": 0, "mixed": 0}
    stats = {"decided_exactly": 0, "band_to_qhull": 0}
    t_filter = time.perf_counter()
    specs = _chunk_specs(n, k, budget, rng)
    with KernelPool(state, workers) as pool:
        for ci, out in enumerate(pool.map(_filter_task, specs)):
            considered += out["considered"]
            stats["decided_exactly"] += out["decided"]
            if len(out["band"]):
                band_combos.append(out["band"])
            for t, v in out["by_type"].items():
                by_type[t] += v
            if len(out["sel"]):
                fc_combos.append(out["sel"])
                fc_types.append(out["types"])
                fc_ub.append(out["ub"])
            if progress:
                progress(ci + 1, len(specs) + 1)
        stats["filter_s"] = round(time.perf_counter() - t_filter, 4)
        exact: dict[int, float] = {}  # set id -> epsilon, for every set qhull evaluated
        combos_by_id: dict[int, np.ndarray] = {}
        types_by_id: dict[int, str] = {}
        if band_combos:
            band = np.vstack(band_combos)
            stats["band_to_qhull"] = len(band)
            eps_b = pool.eps(band)
            ids_b = sets.lex_rank(band, n)
            fcb = eps_b > 0
            types_b = sets.grasp_types(points, inward, band)
            for t in by_type:
                by_type[t] += int(np.count_nonzero(fcb & (types_b == t)))
            ok_b = np.ones(len(band), dtype=bool) if mask is None else mask(band)
            for s in np.nonzero(fcb & ok_b)[0]:
                if grasp_filter == "auto" or types_b[s] == grasp_filter:
                    sid = int(ids_b[s])
                    exact[sid] = float(eps_b[s])
                    combos_by_id[sid] = band[s]
                    types_by_id[sid] = str(types_b[s])
        t_best = time.perf_counter()
        if fc_combos:
            C = np.vstack(fc_combos)
            UB = np.concatenate(fc_ub)
            TY = np.concatenate(fc_types)
            ids = sets.lex_rank(C, n)
            heap: list[tuple[float, int]] = []  # min-heap of (eps, -id) for the current top k
            for sid, e in exact.items():
                _push(heap, top_k, e, sid)
            batch = max(2 * TASK * pool.workers, 64)

            def evaluate(rows: np.ndarray) -> None:
                for s_, e in zip(rows, pool.eps(C[rows])):
                    sid = int(ids[s_])
                    exact[sid] = float(e)
                    combos_by_id[sid] = C[s_]
                    types_by_id[sid] = str(TY[s_])
                    if e > 0:
                        _push(heap, top_k, float(e), sid)

            def threshold() -> float:
                return heap[0][0] if len(heap) >= top_k else -np.inf

            def ray(rows: np.ndarray) -> np.ndarray:
                parts = [(C[rows[lo_:lo_ + RAY_CHUNK]], UB[rows[lo_:lo_ + RAY_CHUNK]])
                         for lo_ in range(0, len(rows), RAY_CHUNK)]
                return np.concatenate(list(pool.map(_ray_task, parts))) if parts else np.empty(0)

            # best-first in two tiers: the cheap bounds order the sets; ray bounds are computed
            # block by block down that order; qhull runs on the ray-bounded sets whose bound is
            # above both the k-th best epsilon so far and every cheap bound not yet refined
            o = np.lexsort((ids, -UB))
            RB = np.full(len(C), -np.inf)
            pending: list[tuple[float, int, int]] = []  # max-heap of (-ray bound, id, row)
            pos, hulled, refined = 0, 0, 0
            while True:
                nxt = UB[o[pos]] if pos < len(o) else -np.inf
                # evaluate pending sets that no unrefined set can beat
                take = []
                while pending and -pending[0][0] >= max(nxt, threshold()) and len(take) < batch:
                    take.append(heapq.heappop(pending)[2])
                if take:
                    evaluate(np.array(take))
                    hulled += len(take)
                    continue
                if pos >= len(o) or nxt < threshold():
                    if not pending or -pending[0][0] < threshold():
                        break
                    continue  # pending sets above the threshold remain: evaluate them
                block = o[pos:pos + RAY_BLOCK]
                pos += len(block)
                RB[block] = ray(block)
                refined += len(block)
                for r_ in block:
                    heapq.heappush(pending, (-RB[r_], int(ids[r_]), int(r_)))
            stats["ray_bounds"] = refined
            stats["best_first_hulls"] = hulled
            stats["fc_candidates"] = int(len(C))
        stats["best_first_s"] = round(time.perf_counter() - t_best, 4)
        hulls = pool.count
    cand = [(sid, e) for sid, e in exact.items() if e > 0]
    if cand:
        ids_a = np.array([c[0] for c in cand])
        eps_a = np.array([c[1] for c in cand])
        sel = order(eps_a, ids_a)[:top_k]
    else:
        sel = []
    ranked = tuple(RankedSet(r + 1, int(ids_a[s]), tuple(int(x) for x in combos_by_id[int(ids_a[s])]),
                             float(eps_a[s]), types_by_id[int(ids_a[s])]) for r, s in enumerate(sel))
    fc_total = sum(by_type.values())
    return Synthesis(n, k, total, considered, total > budget, budget, fc_total, by_type, grasp_filter, ranked,
                     "fast", hulls, time.perf_counter() - t0, stats)


def _push(heap, k, eps, sid):
    item = (eps, -sid)  # smaller eps, then larger id, is worse
    if len(heap) < k:
        heapq.heappush(heap, item)
    elif item > heap[0]:
        heapq.heapreplace(heap, item)


def default_workers() -> int:
    return os.cpu_count() or 1
