"""The ranked grasp sets: their types, the tie rule, the top-k, and the candidates the design
stage receives.

Ranking is by epsilon, descending.  Epsilons within ``Tolerances.epsilon_tie_rel`` of the
largest of their run are ties (qhull on a symmetric part gives equal sets epsilons that differ
in the last bits), broken by set id, ascending: the same inputs always give the same order,
whatever order the sets were evaluated in.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field

import numpy as np

from ..kinds import GraspType
from ..tolerances import TOL


@dataclass(frozen=True)
class RankedSet:
    rank: int
    set_id: int
    samples: tuple[int, ...]  # indices into the sampled points
    epsilon: float
    type: GraspType


@dataclass(frozen=True)
class Synthesis:
    """The grasp stage's result: counts, and two rankings from the same sets.

    ``ranked``: the best ``top_k`` force-closure sets of the requested grasp type (grasps.csv,
    the seed's Table 1); ``feasible``: the best sets among those the gripper can realise (the
    ``mask`` of :func:`~gafd_cad.grasp.synthesis.synthesize`), which the design loop tries.
    """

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
    hulls: int  # qhull calls made for ``ranked``
    seconds: float
    stats: dict = field(default_factory=dict)
    feasible: tuple[RankedSet, ...] = ()

    def kernel_stats(self) -> dict:
        """The kernel's counters, without its timings (those go to the report's timings)."""
        return {k: v for k, v in self.stats.items() if not k.endswith("_s")}


def order(eps: np.ndarray, ids: np.ndarray, tie_rel: float = TOL.epsilon_tie_rel) -> np.ndarray:
    """Indices sorting by epsilon descending, ties (see the module docstring) by set id ascending."""
    eps, ids = np.asarray(eps, dtype=float), np.asarray(ids)
    o = np.lexsort((ids, -eps))
    if tie_rel <= 0 or len(o) < 2:
        return o
    e = eps[o]
    run = np.zeros(len(e), dtype=np.int64)
    start = e[0]
    for i in range(1, len(e)):  # a run ends where an epsilon falls below its first by more than the tie
        if e[i] < start - tie_rel * abs(start):
            start = e[i]
            run[i] = run[i - 1] + 1
        else:
            run[i] = run[i - 1]
    return o[np.lexsort((ids[o], run))]


def ranked_sets(eps: np.ndarray, ids: np.ndarray, combos: np.ndarray, types: np.ndarray, top_k: int,
                tie_rel: float = TOL.epsilon_tie_rel) -> tuple[RankedSet, ...]:
    """The best ``top_k`` of the given force-closure sets, ranked."""
    sel = order(eps, ids, tie_rel)[:top_k]
    return tuple(RankedSet(r + 1, int(ids[i]), tuple(int(x) for x in combos[i]), float(eps[i]), GraspType(str(types[i])))
                 for r, i in enumerate(sel))


class TopK:
    """The running k-th best epsilon of a best-first search, widened by the tie tolerance: a set
    whose bound is below :meth:`threshold` cannot enter the top k under the tie rule."""

    def __init__(self, k: int, tie_rel: float = TOL.epsilon_tie_rel):
        self.k, self.tie_rel = k, tie_rel
        self.heap: list[tuple[float, int]] = []  # min-heap of (eps, -id)

    def push(self, eps: float, sid: int) -> None:
        item = (eps, -sid)  # smaller eps, then larger id, is worse
        if len(self.heap) < self.k:
            heapq.heappush(self.heap, item)
        elif item > self.heap[0]:
            heapq.heapreplace(self.heap, item)

    def threshold(self) -> float:
        if len(self.heap) < self.k:
            return -np.inf
        e = self.heap[0][0]
        return e - self.tie_rel * abs(e)


@dataclass(frozen=True, eq=False)
class GraspCandidate:
    """A ranked grasp set with its contacts, as the design stage receives it.

    points : (k, 3) float  contact points on the exact surface (mm, the part's frame)
    normals : (k, 3) float  outward unit normals there (the contact forces push along -normals)
    point_ids, face_ids : (k,) int  1-based ids of the cloud points (``P-n``) and faces (``S-n``);
    0 for the pseudo-contacts of the enveloping method
    """

    id: str
    set_id: int
    rank: int
    epsilon: float
    type: GraspType
    point_ids: tuple[int, ...]
    face_ids: tuple[int, ...]
    points: np.ndarray = field(repr=False)
    normals: np.ndarray = field(repr=False)
    width_mm: float | None = None  # the part's width along the closing axis (enveloping method)

    @property
    def inward(self) -> np.ndarray:
        return -self.normals

    def to_dict(self) -> dict:
        d = {"id": self.id, "set_id": self.set_id, "rank": self.rank, "epsilon": self.epsilon, "type": self.type,
             "contacts": [{"point_id": int(p), "face_id": int(f), "position_mm": x.tolist(), "normal": n.tolist()}
                          for p, f, x, n in zip(self.point_ids, self.face_ids, self.points, self.normals)]}
        if self.width_mm is not None:
            d["width_mm"] = self.width_mm
        return d


def candidates(ranked: tuple[RankedSet, ...], sample_idx: np.ndarray, cloud) -> tuple[GraspCandidate, ...]:
    """The contacts of ranked sets, from the cloud the samples were drawn from."""
    out = []
    for r in ranked:
        pid = np.asarray([int(sample_idx[s]) for s in r.samples])
        out.append(GraspCandidate(f"GS-{r.set_id}", r.set_id, r.rank, r.epsilon, r.type, tuple(int(p) + 1 for p in pid),
                                  tuple(int(f) for f in cloud.face_ids[pid]), cloud.points[pid], cloud.normals[pid]))
    return tuple(out)


__all__ = ["GraspCandidate", "RankedSet", "Synthesis", "TopK", "candidates", "order", "ranked_sets"]
