"""Grasp sets: enumeration, uniform sampling under a budget, stable ids, grasp types.

A set is k sample indices i_0 < ... < i_{k-1} into the N sampled points.  Its id is its
1-based rank in the lexicographic enumeration of all C(N, k) sets (``GS-n`` in the
reports), so a set keeps its id whether the sets were enumerated or sampled.
"""

from __future__ import annotations

from itertools import combinations
from math import comb

import numpy as np


def lex_rank(combos: np.ndarray, n: int) -> np.ndarray:
    """1-based lexicographic rank of each sorted combination (rows of ``combos``) of range(n)."""
    combos = np.asarray(combos, dtype=np.int64)
    k = combos.shape[1]
    total = comb(n, k)
    acc = np.zeros(len(combos), dtype=object if total >= 2**62 else np.int64)
    for j in range(k):
        rem = n - 1 - combos[:, j]
        acc = acc + _comb_vec(rem, k - j)
    return total - acc  # total - 1 - sum + 1


def _comb_vec(a: np.ndarray, b: int) -> np.ndarray:
    """C(a, b) elementwise for an integer array a >= 0 (exact for the sizes used here)."""
    a = np.asarray(a, dtype=np.int64)
    out = np.ones_like(a)
    for i in range(b):
        out = out * (a - i) // (i + 1)
    return np.where(a >= b, out, 0)


def all_combinations(n: int, k: int) -> np.ndarray:
    """Every k-subset of range(n) in lexicographic order, (C(n, k), k) int64."""
    if k == 2:
        i, j = np.triu_indices(n, 1)
        return np.column_stack([i, j]).astype(np.int64)
    return np.array(list(combinations(range(n), k)), dtype=np.int64).reshape(-1, k)


def sample_combinations(n: int, k: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` distinct k-subsets drawn uniformly, sorted by their lexicographic rank."""
    total = comb(n, k)
    if count >= total:
        return all_combinations(n, k)
    rows = np.empty((0, k), dtype=np.int64)
    ranks = np.empty(0, dtype=np.int64 if total < 2**62 else object)
    while len(rows) < count:
        m = int((count - len(rows)) * 1.3) + 64
        draw = np.sort(rng.integers(0, n, size=(m, k)), axis=1)
        draw = draw[np.all(np.diff(draw, axis=1) > 0, axis=1)]  # refusing repeats leaves a uniform k-subset
        rows = np.vstack([rows, draw])
        ranks = np.concatenate([ranks, lex_rank(draw, n)])
        _, first = np.unique(ranks, return_index=True)  # keep the first draw of every set
        keep = np.sort(first)[:count]
        rows, ranks = rows[keep], ranks[keep]
    o = np.argsort(ranks, kind="stable")
    return rows[o]


def grasp_types(points: np.ndarray, inward: np.ndarray, combos: np.ndarray) -> np.ndarray:
    """``external`` (the contact forces point at each other / at the contacts' centroid),
    ``internal`` (they point apart, as when fingers open inside a cavity) or ``mixed``.

    For two contacts this is the sign of n_1 . (p_2 - p_1) and n_2 . (p_1 - p_2).
    """
    P = points[combos]  # (s, k, 3)
    N = inward[combos]
    centroid = P.mean(axis=1, keepdims=True)
    s = np.einsum("skj,skj->sk", N, centroid - P)
    ext = np.all(s > 0, axis=1)
    inn = np.all(s < 0, axis=1)
    return np.where(ext, "external", np.where(inn, "internal", "mixed"))


def total_sets(n: int, k: int) -> int:
    return comb(n, k)


#: pairs or triples processed per numpy batch
CHUNK = 100_000


def chunk_specs(n: int, k: int, budget: int, rng) -> list:
    """Chunks of sets in lexicographic order, about CHUNK each: ranges of the first index (all
    sets) or slices of a uniform sample (more than ``budget`` sets)."""
    total = comb(n, k)
    if total > budget:
        combos = sample_combinations(n, k, budget, rng)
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


def combos_of(spec, n: int, k: int) -> np.ndarray:
    """The sets of one chunk (see :func:`chunk_specs`), (s, k) int64."""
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
