"""The fast grasp kernel: exact force-closure counts and the exact top-k by epsilon, without one
convex hull per set.

One filter pass (:mod:`.closure`, on the process pool) decides force closure for every set
and bounds each force-closure set's epsilon from above (:mod:`.bounds`).  The top k is then
found best-first: the bounds order the sets, ray bounds refine them block by block, and qhull
runs only until the next bound falls below the k-th best epsilon found (widened by the tie
rule of :mod:`.ranking`).  The same pass serves two rankings: every set of the requested type,
and the sets the gripper can realise (``mask``); the second search reuses every epsilon the
first one computed.  The epsilons are qhull's, on the same wrench matrices as
:func:`~gafd_cad.grasp.synthesis.brute_force`, so the rankings are identical to it.
"""

from __future__ import annotations

import heapq
import time
from math import comb

import numpy as np

from ..kinds import GraspChoice
from ..tolerances import TOL, Tolerances
from . import sets
from .bounds import RAY_BLOCK, RAY_CHUNK, directions
from .pool import TASK, KernelPool
from .ranking import Synthesis, TopK, ranked_sets
from .wrench import friction_cone, tangents


class _Candidates:
    """The force-closure sets the filter kept, with their cheap bounds, and every epsilon qhull
    has computed so far (by set id)."""

    def __init__(self, n: int, C: np.ndarray, UB: np.ndarray, TY: np.ndarray):
        self.C, self.UB, self.TY = C, UB, TY
        self.ids = sets.lex_rank(C, n)
        self.RB = np.full(len(C), -np.inf)  # ray bounds, once computed
        self.refined = np.zeros(len(C), dtype=bool)
        self.eps = np.full(len(C), np.nan)  # qhull's epsilon, once computed


def best_first(cand: _Candidates, rows: np.ndarray, top: TopK, pool: KernelPool) -> dict:
    """Evaluate, best bound first, every set of ``rows`` that can enter ``top``; returns counts.

    Two tiers: the cheap bounds order the sets; ray bounds are computed block by block down that
    order; qhull runs on the ray-bounded sets whose bound is above both the threshold and every
    cheap bound not yet refined.
    """
    batch = max(2 * TASK * pool.workers, 64)
    ids, UB = cand.ids, cand.UB
    o = rows[np.lexsort((ids[rows], -UB[rows]))]
    pending: list[tuple[float, int, int]] = []  # max-heap of (-ray bound, id, row)
    pos, hulled, refined = 0, 0, 0
    while True:
        nxt = UB[o[pos]] if pos < len(o) else -np.inf
        take = []
        while pending and -pending[0][0] >= max(nxt, top.threshold()) and len(take) < batch:
            take.append(heapq.heappop(pending)[2])
        if take:
            take = np.array(take)
            new = take[np.isnan(cand.eps[take])]
            if len(new):
                cand.eps[new] = pool.eps(cand.C[new])
                hulled += len(new)
            for r in take:
                if cand.eps[r] > 0:
                    top.push(float(cand.eps[r]), int(ids[r]))
            continue
        if pos >= len(o) or nxt < top.threshold():
            if not pending or -pending[0][0] < top.threshold():
                break
            continue  # pending sets above the threshold remain: evaluate them
        block = o[pos:pos + RAY_BLOCK]
        pos += len(block)
        todo = block[~cand.refined[block]]
        if len(todo):
            cand.RB[todo] = pool.rays(cand.C[todo], UB[todo], RAY_CHUNK)
            cand.refined[todo] = True
            refined += len(todo)
        for r in block:
            heapq.heappush(pending, (-cand.RB[r], int(ids[r]), int(r)))
    return {"ray_bounds": refined, "best_first_hulls": hulled}


def synthesize(points, inward, blocks, contact, *, com, top_k, budget, rng, grasp_filter, workers,
               tol: Tolerances = TOL, progress=None, t0=None, mask=None, mask_top_k: int | None = None) -> Synthesis:
    t0 = time.perf_counter() if t0 is None else t0
    n, k = len(points), contact.min_contacts
    total = comb(n, k)
    T1, T2 = tangents(inward)
    E = friction_cone(inward, T1, T2, contact.mu, contact.cone_edges) if k == 3 else None
    U = directions()
    support = np.max(np.einsum("nwk,dk->nwd", blocks, U), axis=1)
    state = dict(n=n, k=k, points=points, inward=inward, T1=T1, T2=T2, E=E, blocks=blocks, support=support, U=U,
                 contact=contact, com=com, grasp_filter=grasp_filter, tol=tol)
    considered = 0
    fc_combos, fc_ub, fc_types, band_combos = [], [], [], []
    by_type = {"external": 0, "internal": 0, "mixed": 0}
    stats = {"decided_exactly": 0, "band_to_qhull": 0}
    t_filter = time.perf_counter()
    specs = sets.chunk_specs(n, k, budget, rng)
    with KernelPool(state, workers) as pool:
        for ci, out in enumerate(pool.filter(specs)):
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
        # the sets the filter could not decide: qhull decides, and they join the ranking directly
        band = np.vstack(band_combos) if band_combos else np.empty((0, k), dtype=np.int64)
        eps_b = pool.eps(band) if len(band) else np.empty(0)
        stats["band_to_qhull"] = len(band)
        types_b = sets.grasp_types(points, inward, band)
        fcb = eps_b > 0
        for t in by_type:
            by_type[t] += int(np.count_nonzero(fcb & (types_b == t)))
        keep_b = fcb & ((types_b == grasp_filter) if grasp_filter != GraspChoice.AUTO else True)
        band, eps_b, types_b = band[keep_b], eps_b[keep_b], types_b[keep_b]
        ids_b = sets.lex_rank(band, n)
        t_best = time.perf_counter()
        cand = _Candidates(n, np.vstack(fc_combos), np.concatenate(fc_ub), np.concatenate(fc_types)) \
            if fc_combos else None
        views = [(top_k, None)] if mask is None else [(top_k, None), (mask_top_k or top_k, mask)]
        rankings = []
        for view, (kk, m) in enumerate(views):
            top = TopK(kk, tol.epsilon_tie_rel)
            in_b = np.ones(len(band), dtype=bool) if m is None else m(band)
            for e, sid in zip(eps_b[in_b], ids_b[in_b]):
                top.push(float(e), int(sid))
            if cand is not None:
                rows = np.arange(len(cand.C)) if m is None else np.nonzero(m(cand.C))[0]
                counts = best_first(cand, rows, top, pool)
                if view == 0:
                    stats.update(counts, fc_candidates=int(len(cand.C)))
                done = rows[~np.isnan(cand.eps[rows])]
                done = done[cand.eps[done] > 0]
                C_all = np.vstack([band[in_b], cand.C[done]])
                E_all = np.concatenate([eps_b[in_b], cand.eps[done]])
                I_all = np.concatenate([ids_b[in_b], cand.ids[done]])
                T_all = np.concatenate([types_b[in_b], cand.TY[done]])
            else:
                C_all, E_all, I_all, T_all = band[in_b], eps_b[in_b], ids_b[in_b], types_b[in_b]
            rankings.append(ranked_sets(E_all, I_all, C_all, T_all, kk, tol.epsilon_tie_rel))
            if view == 0:
                stats["best_first_s"] = round(time.perf_counter() - t_best, 4)
                hulls = pool.count
    if progress:
        progress(len(specs) + 1, len(specs) + 1)
    fc_total = sum(by_type.values())
    return Synthesis(n, k, total, considered, total > budget, budget, fc_total, by_type, str(grasp_filter),
                     rankings[0], "fast", hulls, time.perf_counter() - t0, stats,
                     feasible=rankings[1] if len(rankings) > 1 else ())
