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
from .wrench import soft_samples, tangents

#: margin (cosine of the spherical cap radius) below which a decision goes to qhull
BAND = 1e-6
#: pairs or triples processed per numpy batch
CHUNK = 400_000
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
    idx = np.nonzero(possible)[0]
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
    for lo in range(0, len(idx), CHUNK // 32):
        sl = idx[lo:lo + CHUNK // 32]
        g, valid = _hard_constraints(P, E, tri[sl], nu[sl])
        m = np.where(valid, cap_margin(g), -1.0)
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
                 L: float) -> np.ndarray:
    """Upper bounds of epsilon: min over directions u of max over the set's wrenches of u . w.

    Besides the fixed directions ``U``, pairs use the twist about their contact line (power
    f . (d x (c - p_1)) + d . tau): contact forces on the line do no work in it, only the
    torsions do, which makes it the weak direction of two soft contacts.
    """
    h = np.max(np.einsum("nwk,dk->nwd", blocks, U), axis=1)  # (n, D) support per point
    ub = np.max(h[combos], axis=1).min(axis=1)
    if combos.shape[1] == 2:
        i, j = combos[:, 0], combos[:, 1]
        d = _unit(P[j] - P[i])
        u = _unit(np.concatenate([np.cross(d, com[None, :] - P[i]), L * d], axis=1))
        for sgn in (1.0, -1.0):
            sup = np.maximum(np.einsum("swk,sk->sw", blocks[i], sgn * u).max(axis=1),
                             np.einsum("swk,sk->sw", blocks[j], sgn * u).max(axis=1))
            ub = np.minimum(ub, sup)
    return ub


_W_BLOCKS: np.ndarray | None = None


def _init_worker(blocks: np.ndarray) -> None:
    global _W_BLOCKS
    _W_BLOCKS = blocks


def _hull_task(combos: np.ndarray) -> np.ndarray:
    out = np.empty(len(combos))
    for s, c in enumerate(combos):
        out[s] = quality.hull_epsilon(_W_BLOCKS[c].reshape(-1, 6))
    return out


class HullPool:
    """qhull epsilons of sets, on ``workers`` processes (inline when 1)."""

    def __init__(self, blocks: np.ndarray, workers: int):
        self.blocks = blocks
        self.workers = max(1, int(workers))
        self.pool = None
        self.count = 0

    def __enter__(self):
        if self.workers > 1:
            import multiprocessing as mp

            ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
            self.pool = ProcessPoolExecutor(self.workers, mp_context=ctx, initializer=_init_worker,
                                            initargs=(self.blocks,))
        else:
            _init_worker(self.blocks)
        return self

    def __exit__(self, *exc):
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)

    def eps(self, combos: np.ndarray) -> np.ndarray:
        self.count += len(combos)
        if self.pool is None or len(combos) <= TASK:
            _init_worker(self.blocks)
            return _hull_task(combos)
        parts = [combos[k:k + TASK] for k in range(0, len(combos), TASK)]
        return np.concatenate(list(self.pool.map(_hull_task, parts)))


# --------------------------------------------------------------------------- the kernel
def _set_source(n: int, k: int, budget: int, rng):
    """Chunks of sets, in lexicographic order (all of them, or a uniform sample)."""
    total = comb(n, k)
    if total > budget:
        combos = sets.sample_combinations(n, k, budget, rng)
        for lo in range(0, len(combos), CHUNK):
            yield combos[lo:lo + CHUNK]
        return
    if k == 2:
        rows, size = [], 0
        for a in range(n - 1):
            j = np.arange(a + 1, n, dtype=np.int64)
            rows.append(np.column_stack([np.full(len(j), a, dtype=np.int64), j]))
            size += len(j)
            if size >= CHUNK:
                yield np.vstack(rows)
                rows, size = [], 0
        if rows:
            yield np.vstack(rows)
        return
    if k == 3:
        rows, size = [], 0
        for a in range(n - 2):
            jj, ll = np.triu_indices(n - a - 1, 1)
            block = np.column_stack([np.full(len(jj), a, dtype=np.int64), jj + a + 1, ll + a + 1])
            rows.append(block)
            size += len(block)
            if size >= CHUNK:
                yield np.vstack(rows)
                rows, size = [], 0
        if rows:
            yield np.vstack(rows)
        return
    raise ValueError(f"the fast kernel handles 2 or 3 contacts, not {k}")


def synthesize(points, inward, blocks, contact, *, com, top_k, budget, rng, grasp_filter, workers, tol: Tolerances = TOL,
               progress=None, t0=None, mask=None):
    from .synthesis import RankedSet, Synthesis, order

    t0 = time.perf_counter() if t0 is None else t0
    n, k = len(points), contact.min_contacts
    total = comb(n, k)
    T1, T2 = tangents(inward)
    E = _cone_edges(inward, T1, T2, contact.mu, contact.cone_edges) if k == 3 else None
    U = _directions()
    considered = 0
    fc_combos, fc_ub, fc_types, band_combos = [], [], [], []
    by_type = {"external": 0, "internal": 0, "mixed": 0}
    stats = {"necessary_rejected": 0, "decided_exactly": 0, "band_to_qhull": 0}
    t_filter = time.perf_counter()
    n_chunks_est = max(1, -(-min(total, budget) // CHUNK))
    for ci, combos in enumerate(_set_source(n, k, budget, rng)):
        considered += len(combos)
        if k == 2:
            decided, fc = soft_pair_fc(points, inward, T1, T2, combos[:, 0], combos[:, 1], contact.mu,
                                       contact.torsion_lever_mm)
        else:
            decided, fc = hard_triple_fc(points, inward, E, combos, contact.mu)
        stats["decided_exactly"] += int(np.count_nonzero(decided))
        band = combos[~decided]
        if len(band):
            band_combos.append(band)
        sel = combos[decided & fc]
        if len(sel):
            types = sets.grasp_types(points, inward, sel)
            for t in by_type:
                by_type[t] += int(np.count_nonzero(types == t))
            keep = np.ones(len(sel), dtype=bool) if grasp_filter == "auto" else types == grasp_filter
            if mask is not None and keep.any():
                keep[keep] = mask(sel[keep])
            if keep.any():
                fc_combos.append(sel[keep])
                fc_types.append(types[keep])
                fc_ub.append(upper_bounds(blocks, sel[keep], U, points, com, contact.torque_length_mm))
        if progress:
            progress(ci + 1, n_chunks_est + 1)
    stats["filter_s"] = round(time.perf_counter() - t_filter, 4)
    with HullPool(blocks, workers) as pool:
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
            # best-first: highest bound first, ties by set id
            o = np.lexsort((ids, -UB))
            heap: list[tuple[float, int]] = []  # min-heap of (eps, -id) for the current top k
            for sid, e in exact.items():
                _push(heap, top_k, e, sid)
            pos = 0
            batch = max(2 * TASK * pool.workers, 64)
            while pos < len(o):
                if len(heap) >= top_k and UB[o[pos]] < heap[0][0]:
                    break
                take = o[pos:pos + batch]
                pos += len(take)
                eps = pool.eps(C[take])
                for s, e in zip(take, eps):
                    sid = int(ids[s])
                    exact[sid] = float(e)
                    combos_by_id[sid] = C[s]
                    types_by_id[sid] = str(TY[s])
                    if e > 0:
                        _push(heap, top_k, float(e), sid)
            stats["best_first_hulls"] = pos
            stats["fc_candidates"] = int(len(o))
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
