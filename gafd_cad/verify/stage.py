"""The verification stage: the nominal pick and N seeded picks under pose error on a process
pool, the break-away margins, the fidelity of the collision geometry, and the verdict.

The verdict is ``pass`` when the success rate reaches ``min_success``, ``fail`` below it, and
``inconclusive`` when the fidelity bounds are missed (the fingers stop more than 0.3 mm short
of the designed contacts at the nominal pose, or sink more than 0.2 mm into the part), when a
twice finer collision geometry or half the timestep moves the success rate by more than 10
points on the first trials, or when the part
does not stay where the design put it (it rolls or topples on the table before the hand touches
it: the grasp was never tried).
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from ..errors import GeometryError
from ..options import resolve_workers
from . import memo
from .collision import geometry
from .handcheck import grip_force
from .inputs import SimInputs
from .pool import simulate
from .scene import SimSettings, build
from .trial import Pick, PickSpec, PoseError, TrialResult
from .verdict import MAX_PENETRATION_MM, MAX_SHORTFALL_MM, reasons, wilson_lower, within_bounds

log = logging.getLogger(__name__)

#: where the tips are V-grooved, the part's cells are this many times finer (VerifyOptions.resolved)
GROOVE_PART_FINER = 4
FAILURES = ("not_lifted", "dropped", "slipped", "clash", "unstable")


@dataclass(frozen=True)
class VerifyOptions:
    trials: int = 50
    pose_error_mm: float | None = None  # None: twice the design's --position-error
    pose_error_deg: float = 5.0
    min_success: float = 0.95
    seed: int = 0
    #: None: the template's minimum force, or what the payload check asks (for the user's motion, or
    #: for this stage's shake) if more
    grip_force_n: float | None = None
    error_mm: float = 0.2  # the collision geometry's error where fingers and part meet
    coarse_error_mm: float = 0.5  # elsewhere
    #: the part's cells' error there (None: ``error_mm``, and a quarter of it for V-grooved tips: see :meth:`resolved`)
    part_error_mm: float | None = None
    refine_trials: int = 10  # trials rerun with a twice finer geometry
    margins: bool = True
    workers: int = 0
    reuse: bool = True  # results of the same model, pick and pose error kept from an earlier verify (memo)
    #: None: the design's contact friction (materials.yaml, or its --mu); a number simulates the fingers with it instead (a
    #: study: an oily part, or 0 for what the fingers' shape alone holds, which is what form closure claims)
    friction: float | None = None
    settings: SimSettings = field(default_factory=SimSettings)

    def resolved(self, grooved: bool) -> "VerifyOptions":
        """These options for a design (``grooved``: with V-grooved tips), every rule for grooves in
        one place: the settings' tips and timestep (:meth:`SimSettings.resolved`), and the part's
        cells ``GROOVE_PART_FINER`` times finer, since a groove holds a round part on lines of
        contact, where a facet of its cells as deep as their error is a flat it rolls onto (the
        cylinder in grooves turned 4 deg in 3 of 12 picks at 0.2 mm, in none at 0.05 mm)."""
        part = self.part_error_mm if self.part_error_mm is not None else \
            self.error_mm / (GROOVE_PART_FINER if grooved else 1)
        return replace(self, settings=self.settings.resolved(grooved), part_error_mm=part)


@dataclass(frozen=True)
class Verification:
    summary: dict  # the verification section of report.json
    trials: tuple[TrialResult, ...]
    scene: object = field(repr=False)  # scene.Scene: written as sim/scene.xml
    frame_png: bytes | None = field(repr=False, default=None)
    spec: PickSpec | None = None


def _counter(progress, total: int):
    """A step() that moves ``progress(done, total)`` on by one; None without a bar."""
    if progress is None:
        return None
    done = [0]
    progress(0, total)

    def step():
        done[0] += 1
        progress(done[0], total)
    return step


def _error_mm(opts: VerifyOptions, inp: SimInputs) -> float:
    return opts.pose_error_mm if opts.pose_error_mm is not None else 2 * inp.position_error_mm


def _errors(opts: VerifyOptions, inp: SimInputs) -> list[PoseError]:
    mm = _error_mm(opts, inp)
    rng = np.random.default_rng(opts.seed)
    return [PoseError(0.0, 0.0, 0.0)] + [PoseError.sample(rng, mm, opts.pose_error_deg) for _ in range(opts.trials)]


def verify(inp: SimInputs, opts: VerifyOptions = VerifyOptions(), progress=None, scene=None,
           geometry_progress=None) -> Verification:
    """Verify one design in simulation (``scene``: a model to run as it is, e.g. one a user edited;
    ``progress(done, total)`` over the picks, ``geometry_progress`` over the collision bodies)."""
    import mujoco

    t0 = time.perf_counter()
    design_mu = inp.mu
    if opts.friction is not None:
        inp = replace(inp, mu=float(opts.friction))
    auto_tips = opts.settings.tips_as == "auto"
    opts = opts.resolved(inp.grooved)
    if scene is not None:  # a given scene is run as it is: no switch of its tips, so no budget for one
        opts = _no_budget(opts)

    force, hand = grip_force(inp, opts)
    spec = PickSpec.of(inp)
    passes = 2 if min(opts.refine_trials, opts.trials) > 0 else 1  # the refine pass builds them again, twice finer
    steps = passes * (1 + len(inp.fingers))  # the collision bodies built, for the geometry's progress
    step = _counter(geometry_progress, steps) if scene is None else None
    sc, bodies, overlap = _scene(inp, opts, force, spec, step, scene)
    t_geom = time.perf_counter() - t0
    errors = _errors(opts, inp)
    workers = max(1, min(resolve_workers(opts.workers), len(errors)))
    ramps = []
    if opts.margins:
        # well past what friction holds (2 mu F), and past the grip force itself when friction is low: a part held
        # by its shape (form closure) must be pushed hard enough to force the jaws open
        cap_f = 4 * max(inp.mu, 0.25) * force + 5 * inp.weight_n
        cap_t = cap_f * inp.torque_length_mm * 1e-3
        for torque, cap in ((False, cap_f), (True, cap_t)):
            for axis in range(3):
                for sign in (1.0, -1.0):
                    u = np.zeros(3)
                    u[axis] = sign
                    ramps.append((tuple(u), torque, cap))
    t1 = time.perf_counter()
    store = memo.Store(memo.key(sc, spec, opts.settings, force) if opts.reuse else None)
    jobs = list(enumerate(errors))
    switched = None
    tips_may_switch = auto_tips and bool(bodies) and opts.settings.tips_as == "hfield"
    # where a pick's tips' height fields fill the arena, the picks not yet started are dropped and all run on cells
    results, breaks, ran = simulate(sc, spec, opts.settings, force, workers, jobs, ramps, store, progress,
                                    stop=(lambda r: r.overflow > 0) if tips_may_switch else None)
    kept = ran  # of the picks simulated, those whose results stand
    hfield = results  # the height fields' picks (None: dropped after the first overflowed)
    first = next((i for i, r in enumerate(results) if r is not None and r.overflow > 0), None)
    if tips_may_switch and first is not None:  # every pick before the first overflowed one has run (in order)
        switched, picked = _as_cells(inp, opts, force, spec, steps, jobs, ramps, workers, first, progress,
                                     geometry_progress)
        ran += switched["ran"]
        t_geom += switched["geometry_seconds"]
        if picked:
            opts, (sc, bodies, overlap, step, results, breaks) = picked
            kept = switched["ran"]
    if opts.settings.contact_budget is not None and any(_overflow(r) for r in results + breaks):
        store.save()  # the height fields stand (the cells overflowed too, or only a ramp passed it): the first
        # pass's picks kept for the next verify's, and those the budget may have stopped run to their end without it
        opts, store, results, breaks, dropped = _unbudgeted(opts, sc, spec, force, jobs, ramps, results, breaks)
        kept = max(0, kept - dropped)
        if switched:
            switched["rerun_without_budget"] = dropped
    if any(r is None for r in results + breaks):  # the height fields' picks stand: the dropped ones run now
        results, breaks, more = simulate(sc, spec, opts.settings, force, workers, jobs, ramps, store, progress)
        ran, kept, hfield = ran + more, kept + more, results
    if switched:  # of the height fields' picks: all of them where they were kept, else those that ran
        switched["arena_full"] = sum(r is not None and r.overflow > 0 for r in hfield)
    store.save()
    t_trials = time.perf_counter() - t1 - (switched or {}).get("geometry_seconds", 0.0)
    nominal, runs = results[0], results[1:]
    k = sum(r.outcome == "success" for r in runs)
    n = len(runs)
    rate = k / n if n else float(nominal.outcome == "success")
    refine = retime = None
    refine_crash = ""
    if min(opts.refine_trials, opts.trials) > 0 and bodies:
        try:
            fine = _no_budget(opts)  # no switch there: the arena's limit only
            refine = _refine(inp, fine, force, spec, errors, results, workers, step)
            retime = _refine(inp, fine, force, spec, errors, results, workers, base=(bodies[0], bodies[1:]))
        except GeometryError as e:  # MuJoCo crashed on the finer model: the base figures stand, unconfirmed
            refine_crash = str(e)
    fidelity = {
        "geometry_error_mm": max(b.error_mm for b in bodies) if bodies else None,
        "error_mm": opts.error_mm, "part_error_mm": opts.part_error_mm,  # the bounds asked of the cells (measured: bodies)
        "shortfall_mm": nominal.shortfall_mm, "penetration_mm": nominal.penetration_mm,
        "overlap_at_contacts_mm": overlap,  # each finger's geometry into the part's, the jaws at the contacts
        "max_shortfall_mm": MAX_SHORTFALL_MM, "max_penetration_mm": MAX_PENETRATION_MM,
        "bodies": [b.to_dict() for b in bodies], "refined": refine, "retimed": retime,
        "tips_switched": switched,  # the tips as cells after their height fields overflowed the arena (None: not)
    }
    if refine_crash:
        fidelity["refine_error"] = refine_crash
    fidelity["within_bounds"] = within_bounds(nominal)
    arena_full = sum(r.overflow > 0 for r in results)  # picks whose contacts overflowed MuJoCo's arena
    why = reasons(nominal, overlap, refine, retime, arena_full, refine_crash, opts.settings.arena_mb,
                  opts.settings.tips_as, switched, opts.settings.contact_budget)
    if why:
        verdict = "inconclusive"
    else:
        verdict = "pass" if rate >= opts.min_success else "fail"
    margins = _margins(ramps, breaks, inp, nominal.outcome in ("success", "slipped")) if ramps else None
    frame = _frame(sc, spec, opts.settings, force)
    summary = {
        "engine": "MuJoCo", "version": mujoco.__version__, "settings": opts.settings.to_dict(),
        "grip_force_n": force, "grip_force_template_min_n": inp.grip_force_min_n,
        "grip_force_payload_n": inp.payload_force_n, "grip_force_shake_n": hand,
        "grip_force_held_n": nominal.grip_force_n,
        "grip_force_spread": nominal.grip_force_spread,
        "friction": {"mu": inp.mu, "design_mu": design_mu,
                     "source": "design" if opts.friction is None else "gafd-cad verify --mu"},
        "pose_error": {"mm": _error_mm(opts, inp), "deg": opts.pose_error_deg, "seed": opts.seed},
        "trials": n, "successes": k, "success_rate": rate, "wilson_lower_95": wilson_lower(k, n),
        "min_success": opts.min_success, "nominal": nominal.outcome, "fixture": bool(spec.fixture),
        "failures": {kind: sum(r.outcome == kind for r in runs) for kind in FAILURES},
        "arena_full": arena_full,
        "margins": margins, "fidelity": fidelity, "verdict": verdict, "inconclusive_reason": "; ".join(why),
        "seconds": {"geometry": round(t_geom, 3), "trials": round(t_trials, 3),
                    "per_trial": round(t_trials / max(ran, 1) * workers, 3) if ran else None,
                    "total": round(time.perf_counter() - t0, 3)},
        "workers": workers, "simulated": ran, "reused": len(results) + len(breaks) - kept,
    }
    return Verification(summary, tuple(results), sc, frame, spec)


def _as_cells(inp, opts, force, spec, steps: int, jobs, ramps, workers, first: int, progress, geometry_progress):
    """The picks again with the tips as exact cells, after their height fields made more contacts
    than MuJoCo's arena holds, or than the settings' contact budget, in trial ``first`` (the first in
    order that did; up to 50 contacts a part cell where a flat face lies across a height field: the
    corpus machined block's 16,000).  The cells run without the budget.
    Returns the record of the switch and, when no pick up to ``first`` overflowed on the cells, the
    new (options, scene, bodies, overlap, geometry step, results, breaks); None: the height
    fields' picks stand (the cells overflowed by then too, or could not be simulated).  The rule
    looks only at the picks up to ``first``, which have run on both, so a later verify that
    finds every pick in the cache chooses the same."""
    t = time.perf_counter()
    log.info("the tips' height fields overflowed MuJoCo's arena (or made more than %s contacts) in trial %d: simulating "
             "with the tips as cells", opts.settings.contact_budget, first)
    out = {"from": "hfield", "to": "cells", "first_overflow": first, "contact_budget": opts.settings.contact_budget,
           "ran": 0, "geometry_seconds": 0.0}
    cells = _no_budget(opts, tips_as="cells")  # the arena's limit only
    step = _counter(geometry_progress, steps)  # as many collision bodies as the height fields' passes
    try:
        sc, bodies, overlap = _scene(inp, cells, force, spec, step)
        out["geometry_seconds"] = round(time.perf_counter() - t, 3)
        store = memo.Store(memo.key(sc, spec, cells.settings, force) if cells.reuse else None)
        res, breaks, out["ran"] = simulate(sc, spec, cells.settings, force, workers, jobs, ramps, store, progress)
        store.save()
    except GeometryError as e:  # MuJoCo stopped on the cells' contacts, or their scene failed: the height fields stand
        out.update(error=str(e), kept="hfield", seconds=round(time.perf_counter() - t, 3))
        return out, None
    out["cells_arena_full"] = sum(r.overflow > 0 for r in res)  # picks: "ran" counts the ramps too
    out["kept"] = "hfield" if any(r.overflow > 0 for r in res[:first + 1]) else "cells"
    out["seconds"] = round(time.perf_counter() - t, 3)
    return out, ((cells, (sc, bodies, overlap, step, res, breaks)) if out["kept"] == "cells" else None)


def _unbudgeted(opts, sc, spec, force, jobs, ramps, results, breaks):
    """The options without the contact budget, their store, and the picks with every overflowed one
    (stopped at the budget, or on a full arena: the result does not tell) dropped to run again; the
    others ran as they would have without it, and are kept in the store; and how many were dropped."""
    opts = _no_budget(opts)
    store = memo.Store(memo.key(sc, spec, opts.settings, force) if opts.reuse else None)
    dropped = 0
    for kind, got, todo in (("trial", results, jobs), ("ramp", breaks, ramps)):
        for i, r in enumerate(got):
            n = _overflow(r)
            if n == 0:
                store.put(kind, todo[i], r)
            elif n is not None:
                got[i], dropped = None, dropped + 1
    return opts, store, results, breaks, dropped


def _no_budget(opts: VerifyOptions, **settings) -> VerifyOptions:
    """The options with the settings' contact budget off (and any other ``settings`` changed)."""
    return replace(opts, settings=replace(opts.settings, contact_budget=None, **settings))


def _overflow(r) -> int | None:
    """A trial's (TrialResult) or a ramp's ((figure, steps)) overflowed steps; None: not run."""
    return None if r is None else r[1] if isinstance(r, tuple) else r.overflow


def stage_geometry(inp: SimInputs, opts: VerifyOptions, step=None, finer: float = 1):
    """The collision bodies (part, fingers) the stage builds for ``opts`` (resolved: see
    :meth:`VerifyOptions.resolved`), each error ``finer`` times finer (2: the refine pass)."""
    return geometry(inp, opts.error_mm / finer, opts.coarse_error_mm / finer, (_error_mm(opts, inp), opts.pose_error_deg),
                    step, tips_as=opts.settings.tips_as, part_error_mm=opts.part_error_mm / finer)


def _scene(inp, opts, force, spec, step, scene=None):
    """The scene (a given ``scene`` as it is, else built from the collision bodies), the bodies, and
    each finger's geometry's overlap with the part's at the contacts (mm); the model compiled once
    here, so an error is one line, not a worker's traceback."""
    from .overlap import at_contacts

    if scene is None:
        part, fingers = stage_geometry(inp, opts, step)
        sc, bodies = build(inp, part, fingers, opts.settings, force), [part] + fingers
    else:
        sc, bodies = scene, []
    try:
        model = sc.model()
    except ValueError as e:
        raise GeometryError(f"MuJoCo cannot compile the scene of this design ({str(e).strip().splitlines()[0]}); "
                            f"run with --no-verify, and report the part") from None
    return sc, bodies, at_contacts(Pick(model, spec, opts.settings, force))


def _refine(inp, opts, force, spec, errors, results, workers, step=None, base=None) -> dict:
    """The first ``refine_trials`` trials again with a twice finer collision geometry, or with the
    ``base`` geometry (part, fingers) and half the timestep and the contacts' time constant (which
    MuJoCo wants at 2 timesteps at least): the same model, integrated twice finer."""
    s, t0 = opts.settings, time.perf_counter()
    if base is None:
        part, fingers = stage_geometry(inp, opts, step, finer=2)
    else:
        (part, fingers), s = base, s.halved()
    sc = build(inp, part, fingers, s, force)
    jobs = list(enumerate(errors))[1:1 + min(opts.refine_trials, opts.trials)]
    store = memo.Store(memo.key(sc, spec, s, force) if opts.reuse else None)
    fine, _, _ = simulate(sc, spec, s, force, workers, jobs, [], store)
    store.save()
    was = [r.outcome == "success" for r in results[1:1 + len(fine)]]
    finer = [r.outcome == "success" for r in fine]
    n = max(len(fine), 1)
    return {"error_mm": opts.error_mm / (2 if base is None else 1), "timestep_s": s.timestep_s, "trials": len(fine),
            "success_rate": sum(finer) / n, "base_success_rate": sum(was) / n, "shift": (sum(finer) - sum(was)) / n,
            "geometry_error_mm": max([part.error_mm] + [f.error_mm for f in fingers]),
            "outcomes": [r.outcome for r in fine], "overflowed": sum(r.overflow > 0 for r in fine), "seconds": round(time.perf_counter() - t0, 3)}


def _margins(ramps, breaks, inp, held: bool = True) -> dict:
    """The break-away figures; all 0 when the nominal pick did not hold the part (a ramp then pushes
    a part lying on the table, or falling: what it measures is not the grip's)."""
    w = inp.weight_n
    L = inp.torque_length_mm * 1e-3
    out = {"force_n": {}, "torque_n_m": {}, "force_weights": {}, "torque_weights": {}, "held": held, "rule":
           "ramped at the nominal pose after the hold until the part slips 1 mm or 2 deg; torques as multiples of "
           "the weight times the torque length L of the grasp model; 0 where the nominal pick did not hold the part"}
    full = []  # the ramps whose contacts overflowed MuJoCo's arena: their figures rest on dropped contacts
    for (u, torque, cap), (b, overflow) in zip(ramps, breaks):
        b = b if held else 0.0
        axis = "xyz"[int(np.argmax(np.abs(u)))]
        key = ("+" if max(u) > 0 else "-") + axis
        if overflow and held:
            full.append(("torque " if torque else "force ") + key)
        v = None if not np.isfinite(b) else b
        if torque:
            out["torque_n_m"][key] = v
            out["torque_weights"][key] = None if v is None else v / (w * L)
        else:
            out["force_n"][key] = v
            out["force_weights"][key] = None if v is None else v / w
    out["arena_full"] = full
    out["force_cap_n"] = ramps[0][2]
    out["torque_cap_n_m"] = ramps[-1][2]
    return out


def _frame(sc, spec, settings, force) -> bytes | None:
    """A picture of the nominal pick at the end of the hold (MuJoCo's off-screen renderer)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import mujoco

        m = sc.model()
        pick = Pick(m, spec, settings, force)
        pick.reset(PoseError(0.0, 0.0, 0.0))
        sched = pick._schedule()
        pick.step_to(sched[4], pick.trajectory(sched, sched[4]))
        with mujoco.Renderer(m, 480, 640) as r:
            cam = mujoco.MjvCamera()
            cam.lookat[:] = pick.d.xpos[pick.part_b]
            cam.distance = 0.35
            cam.azimuth, cam.elevation = 135.0, -25.0
            r.update_scene(pick.d, cam)
            img = r.render()
        from ..png import encode

        return encode(img)
    except Exception as e:  # noqa: BLE001 - a missing GL context costs the picture, not the verification
        log.warning("no rendered frame of the simulation (%s)", e)
        return None


__all__ = ["VerifyOptions", "Verification", "verify", "geometry", "stage_geometry", "asdict", "replace"]
