"""Grasp synthesis and analysis (seed 3.2, 4.2): build every k-contact set of the sampled
points (or a uniform sample of them under a budget), keep the force-closure ones, rank them
by Ferrari-Canny epsilon.

Ranking is by epsilon, descending, ties broken by set id, ascending: the same inputs
always give the same order.  Hands on a :class:`Synthesis`.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np

from ..tolerances import TOL, Tolerances
from . import quality, sets
from .wrench import contact_wrenches

#: default largest number of sets evaluated; above it sets are sampled uniformly
DEFAULT_BUDGET = 20_000_000

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class RankedSet:
    rank: int
    set_id: int
    samples: tuple[int, ...]  # indices into the sampled points
    epsilon: float
    type: str


@dataclass(frozen=True)
class Synthesis:
    points: int
    k: int
    sets_total: int  # C(N, k)
    sets_considered: int
    sampled: bool
    budget: int
    force_closure_sets: int
    force_closure_by_type: dict
    grasp_filter: str
    ranked: tuple[RankedSet, ...]
    kernel: str
    hulls: int  # qhull calls made
    seconds: float
    stats: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["ranked"] = [asdict(r) for r in self.ranked]
        return d


def point_blocks(points: np.ndarray, inward: np.ndarray, com: np.ndarray, contact) -> np.ndarray:
    """(n, w, 6) wrench blocks of the sampled points for a ContactModel."""
    return contact_wrenches(points, inward, com, contact.model, mu=contact.mu,
                            torque_length=contact.torque_length_mm, cone_edges=contact.cone_edges,
                            torsion_lever=contact.torsion_lever_mm)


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


def order(eps: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """Indices sorting by epsilon descending, then set id ascending."""
    return np.lexsort((ids, -eps))


def synthesize(points: np.ndarray, inward: np.ndarray, com: np.ndarray, contact, *, top_k: int = 20,
               budget: int = DEFAULT_BUDGET, rng: np.random.Generator, grasp_filter: str = "auto",
               kernel: str = "fast", workers: int = 0, tol: Tolerances = TOL,
               progress: Progress | None = None, mask=None) -> Synthesis:
    """Rank the force-closure k-sets of the sampled points.

    points, inward : (n, 3) sampled points and inward unit normals; ``contact`` a ContactModel.
    ``mask(combos) -> bool array`` restricts the ranking (not the counts), e.g. to the sets
    the gripper can realise.
    """
    t0 = time.perf_counter()
    n, k = len(points), contact.min_contacts
    total = sets.total_sets(n, k)
    blocks = point_blocks(points, inward, com, contact)
    sampled = total > budget
    if kernel == "brute" or k != 2 and k != 3 or contact.model == "frictionless":
        combos = sets.sample_combinations(n, k, budget, rng) if sampled else sets.all_combinations(n, k)
        ids = sets.lex_rank(combos, n)
        eps = brute_force(blocks, combos, tol, progress)
        types = sets.grasp_types(points, inward, combos)
        fc = eps > 0
        by_type = {t: int(np.count_nonzero(fc & (types == t))) for t in ("external", "internal", "mixed")}
        keep = fc if grasp_filter == "auto" else fc & (types == grasp_filter)
        if mask is not None and keep.any():
            keep[keep] = mask(combos[keep])
        idx = np.nonzero(keep)[0]
        idx = idx[order(eps[idx], ids[idx])][:top_k]
        ranked = tuple(RankedSet(r + 1, int(ids[i]), tuple(int(x) for x in combos[i]), float(eps[i]), str(types[i]))
                       for r, i in enumerate(idx))
        return Synthesis(n, k, total, len(combos), sampled, budget, int(np.count_nonzero(fc)), by_type,
                         grasp_filter, ranked, "brute", len(combos), time.perf_counter() - t0)
    from . import kernel as fast

    return fast.synthesize(points, inward, blocks, contact, com=np.asarray(com, dtype=float), top_k=top_k, budget=budget, rng=rng,
                           grasp_filter=grasp_filter, workers=workers, tol=tol, progress=progress, t0=t0, mask=mask)
