"""The simulated picks on a process pool: each worker compiles the scene once and runs trials (a
pick under a pose error) and ramps (a break-away force or torque); results kept in a
:class:`memo.Store` are taken from it instead."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np

from ..errors import GeometryError
from ..options import die_with_parent
from .scene import SimSettings
from .trial import Pick, PickSpec

_WORK: dict = {}


def _init(xml: str, assets: dict, spec: PickSpec, settings: SimSettings, force: float) -> None:
    import mujoco

    die_with_parent()
    _WORK["pick"] = Pick(mujoco.MjModel.from_xml_string(xml, assets), spec, settings, force)


def _job(job):
    kind, args = job
    if kind == "trial":
        i, err = args
        return _WORK["pick"].run(i, err)
    direction, torque, cap = args
    return _WORK["pick"].breakaway(np.asarray(direction), torque, cap)


def _pool(sc, spec, settings, force, workers):
    import multiprocessing as mp

    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    return ProcessPoolExecutor(workers, mp_context=ctx, initializer=_init, initargs=(sc.xml, sc.assets, spec, settings,
                                                                                     force))


def simulate(sc, spec, settings, force, workers, trials, ramps, store, progress=None, stop=None):
    """The trial and ramp jobs' results in order, each taken from ``store`` when it holds it and
    run on a process pool otherwise; and how many of them were simulated.  ``stop(trial_result)``
    True: the jobs not yet started are dropped and their results are None (the running ones
    finish, their results thrown away); the results come in order, so every trial before the one
    that stopped it has its result (a cached trial stops it as soon as every trial before it is
    in, simulated or cached)."""
    jobs = [("trial", j) for j in trials] + [("ramp", j) for j in ramps]
    got = [store.get(kind, j) for kind, j in jobs]
    known = [0]  # the leading trials whose results are in and do not stop it

    def stopped() -> bool:  # the first trial in order that stops it, once every trial before it is in
        while stop is not None and known[0] < len(trials) and got[known[0]] is not None:
            if stop(got[known[0]]):
                return True
            known[0] += 1
        return False

    if stopped():  # a cached result stops it as a simulated one would
        return got[:len(trials)], got[len(trials):], 0
    todo = [i for i, g in enumerate(got) if g is None]
    done = len(jobs) - len(todo)
    if progress and done:
        progress(done, len(jobs))
    if todo:
        from concurrent.futures.process import BrokenProcessPool

        import mujoco

        try:
            with _pool(sc, spec, settings, force, max(1, min(workers, len(todo)))) as pool:
                for i, r in zip(todo, pool.map(_job, [jobs[i] for i in todo])):
                    got[i] = r
                    store.put(*jobs[i], r)
                    done += 1
                    if progress:
                        progress(done, len(jobs))
                    if stopped():  # this result, or a cached one after it, before the next to simulate
                        pool.shutdown(wait=True, cancel_futures=True)
                        break
        except (BrokenProcessPool, mujoco.FatalError) as e:  # a segfault, or MuJoCo's own stop (its stack in the arena)
            store.save()  # the picks that finished are kept
            how = "segfaults" if isinstance(e, BrokenProcessPool) else f"stops ({str(e).strip().splitlines()[0]})"
            raise GeometryError(
                f"MuJoCo crashed in a simulated pick of this design ({done} of {len(jobs)} runs finished; MuJoCo "
                f"{mujoco.__version__} {how} once a scene's contacts overflow its {settings.arena_mb:g} MB arena, as "
                f"fingertips that wrap the part can make them): run with --no-verify, and report the part") from None
    return got[:len(trials)], got[len(trials):], sum(got[i] is not None for i in todo)  # the runs whose results came


__all__ = ["simulate"]
