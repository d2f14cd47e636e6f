"""The fast kernel's work on several processes: chunks of the force-closure filter, batches of
ray bounds and of qhull epsilons.  The state every task needs (points, wrench blocks, the
contact model, tolerances) reaches the workers once, through the pool's initializer; the tasks
are plain functions of picklable arguments, so any start method works."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np

from ..kinds import GraspChoice
from ..options import die_with_parent
from . import quality, sets
from .bounds import ray_refine, upper_bounds
from .closure import hard_triple_fc, soft_pair_fc

#: hulls per task sent to a worker process
TASK = 48

_STATE: dict = {}


def _init_worker(state: dict) -> None:
    global _STATE
    die_with_parent()
    _STATE = state


def _hull_task(combos: np.ndarray) -> np.ndarray:
    blocks, tol = _STATE["blocks"], _STATE["tol"]
    out = np.empty(len(combos))
    for s, c in enumerate(combos):
        out[s] = quality.hull_epsilon(blocks[c].reshape(-1, 6), tol)
    return out


def _filter_task(spec) -> dict:
    """Force closure (exact where decided), types and cheap bounds for one chunk of sets."""
    st = _STATE
    combos = sets.combos_of(spec, st["n"], st["k"])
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
        keep = np.ones(len(sel), dtype=bool) if st["grasp_filter"] == GraspChoice.AUTO else types == st["grasp_filter"]
        if keep.any():
            out["sel"], out["types"] = sel[keep], types[keep]
            out["ub"] = upper_bounds(st["blocks"], sel[keep], st["U"], P, st["com"], contact.torque_length_mm,
                                     st["support"], contact, N, T1, T2)
    return out


def _ray_task(args) -> np.ndarray:
    combos, ub0 = args
    st = _STATE
    return ray_refine(st["blocks"], combos, ub0, st["U"], st["points"], st["com"], st["contact"].torque_length_mm,
                      st["support"])


class KernelPool:
    """The kernel's work on ``workers`` processes (inline when 1)."""

    def __init__(self, state: dict, workers: int):
        self.state = state
        self.workers = max(1, int(workers))
        self.pool = None
        self.count = 0  # qhull calls made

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

    def filter(self, specs):
        return self.map(_filter_task, specs)

    def rays(self, combos: np.ndarray, ub0: np.ndarray, chunk: int) -> np.ndarray:
        parts = [(combos[lo:lo + chunk], ub0[lo:lo + chunk]) for lo in range(0, len(combos), chunk)]
        return np.concatenate(list(self.map(_ray_task, parts))) if parts else np.empty(0)

    def eps(self, combos: np.ndarray) -> np.ndarray:
        self.count += len(combos)
        if self.pool is None or len(combos) <= TASK:
            return _hull_task(combos)
        parts = [combos[k:k + TASK] for k in range(0, len(combos), TASK)]
        return np.concatenate(list(self.pool.map(_hull_task, parts)))


def _blocks_task(args) -> np.ndarray:
    blocks, tol = args
    return np.array([quality.hull_epsilon(b.reshape(-1, 6), tol) for b in blocks])


def hull_epsilons(blocks: np.ndarray, workers: int, tol) -> np.ndarray:
    """Epsilon (``-inf``: not force closure) of each wrench set of ``blocks`` (s, k, w, 6) on
    ``workers`` processes (inline for 1, or for few sets)."""
    blocks = np.asarray(blocks, dtype=float)
    if workers <= 1 or len(blocks) <= 4 * TASK:
        return _blocks_task((blocks, tol)) if len(blocks) else np.empty(0)
    import multiprocessing as mp

    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    parts = [(blocks[k:k + 4 * TASK], tol) for k in range(0, len(blocks), 4 * TASK)]
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=die_with_parent) as pool:
        return np.concatenate(list(pool.map(_blocks_task, parts)))
