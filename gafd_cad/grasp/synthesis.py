"""Grasp synthesis and analysis (seed 3.2, 4.2): build every k-contact set of the sampled
points (or a uniform sample of them under a budget), keep the force-closure ones, rank them
by Ferrari-Canny epsilon (ranking rule: :mod:`.ranking`).

Two kernels give identical rankings: ``brute``, one qhull per set as the seed does, and
``fast`` (:mod:`.search`), exact filters and a best-first search.  Hands on a
:class:`~gafd_cad.grasp.ranking.Synthesis`.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from ..kinds import ContactKind, GraspChoice, Kernel
from ..options import DEFAULT_BUDGET, resolve_workers
from ..tolerances import TOL, Tolerances
from . import quality, search, sets
from .ranking import Synthesis, ranked_sets
from .wrench import model_wrenches

Progress = Callable[[int, int], None]
#: ``mask(combos (s, k) int) -> (s,) bool``: the sets a gripper can realise
Mask = Callable[[np.ndarray], np.ndarray]


def point_blocks(points: np.ndarray, inward: np.ndarray, com: np.ndarray, contact) -> np.ndarray:
    """(n, w, 6) wrench blocks of the sampled points for a ContactModel."""
    return model_wrenches(contact, points, inward, com)


def brute_force(blocks: np.ndarray, combos: np.ndarray, tol: Tolerances = TOL,
                progress: Progress | None = None) -> np.ndarray:
    """Epsilon of every set by one qhull per set, as the seed does (``-inf``: not force closure)."""
    out = np.empty(len(combos))
    step = max(1, len(combos) // 200)
    for s, c in enumerate(combos):
        out[s] = quality.hull_epsilon(blocks[c].reshape(-1, 6), tol)
        if progress and (s % step == 0):
            progress(s, len(combos))
    if progress:
        progress(len(combos), len(combos))
    return out


def synthesize(points: np.ndarray, inward: np.ndarray, com: np.ndarray, contact, *, top_k: int = 20,
               budget: int = DEFAULT_BUDGET, rng: np.random.Generator, grasp_filter: str = GraspChoice.AUTO,
               kernel: str = Kernel.FAST, workers: int = 0, tol: Tolerances = TOL,
               progress: Progress | None = None, mask: Mask | None = None,
               mask_top_k: int | None = None) -> Synthesis:
    """Rank the force-closure k-sets of the sampled points.

    points, inward : (n, 3) sampled points and inward unit normals; ``contact`` a ContactModel.
    ``ranked`` holds the best ``top_k`` sets of the ``grasp_filter`` type; with ``mask``,
    ``feasible`` holds the best ``mask_top_k`` of those the mask keeps, from the same sets.
    """
    t0 = time.perf_counter()
    n, k = len(points), contact.min_contacts
    total = sets.total_sets(n, k)
    blocks = point_blocks(points, inward, com, contact)
    sampled = total > budget
    if kernel == Kernel.BRUTE or k not in (2, 3) or contact.model == ContactKind.FRICTIONLESS:
        combos = sets.sample_combinations(n, k, budget, rng) if sampled else sets.all_combinations(n, k)
        ids = sets.lex_rank(combos, n)
        eps = brute_force(blocks, combos, tol, progress)
        types = sets.grasp_types(points, inward, combos)
        fc = eps > 0
        by_type = {t: int(np.count_nonzero(fc & (types == t))) for t in ("external", "internal", "mixed")}
        keep = fc if grasp_filter == GraspChoice.AUTO else fc & (types == grasp_filter)
        idx = np.nonzero(keep)[0]
        ranked = ranked_sets(eps[idx], ids[idx], combos[idx], types[idx], top_k, tol.epsilon_tie_rel)
        feasible = ()
        if mask is not None:
            idx = idx[mask(combos[idx])]
            feasible = ranked_sets(eps[idx], ids[idx], combos[idx], types[idx], mask_top_k or top_k,
                                   tol.epsilon_tie_rel)
        return Synthesis(n, k, total, len(combos), sampled, budget, int(np.count_nonzero(fc)), by_type,
                         str(grasp_filter), ranked, str(Kernel.BRUTE), len(combos), time.perf_counter() - t0,
                         feasible=feasible)
    return search.synthesize(points, inward, blocks, contact, com=np.asarray(com, dtype=float), top_k=top_k,
                             budget=budget, rng=rng, grasp_filter=grasp_filter, workers=resolve_workers(workers),
                             tol=tol, progress=progress, t0=t0, mask=mask, mask_top_k=mask_top_k)
