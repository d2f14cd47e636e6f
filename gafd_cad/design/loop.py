"""The finger design loop (seed 3.3, 4.3 and Fig. 2, lower half): take the best grasp set,
check the gripper can realise it, lay out and build both fingers, check for clashes; on an
infeasible set, a failed OpenCascade operation or a clash take the next set and start over, up
to ``max_attempts``.

Hands on a :class:`LoopResult`: the :class:`Design` (the two finger solids in the grasp frame,
their parameters, the pose, the clash results), or none, and every :class:`Attempt` with its
outcome and reason.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from ..arrange import Arrangement
from ..grasp.ranking import GraspCandidate
from ..kinds import GraspType, Outcome, Verdict
from ..options import DesignOptions
from ..tolerances import RULES, TOL, Tolerances
from . import clash
from .clip import PartMesh
from .finger import Built
from .finger import build as build_finger
from .layout import Layout, lay_out
from . import interface, strength
from .payload import Payload
from .strength import StrengthCheck
from .pose import GraspPose, Infeasible, Setup, place

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Attempt:
    grasp_id: str
    rank: int
    epsilon: float
    outcome: Outcome
    reason: str
    seconds: float = 0.0
    notes: tuple[str, ...] = ()  # what the design approximated (the stroke shadow)

    def to_dict(self) -> dict:
        d = dict(grasp_id=self.grasp_id, rank=self.rank, epsilon=self.epsilon, outcome=self.outcome,
                 reason=self.reason, seconds=round(self.seconds, 3))
        if self.notes:
            d["notes"] = list(self.notes)
        return d


@dataclass(frozen=True)
class Design:
    """One clash-free (or, inside the loop, checked) design at a grasp pose, in C."""

    grasp: GraspCandidate
    pose: GraspPose
    layout: Layout
    fingers: tuple[Built, ...]
    part_C: object = field(repr=False)
    setup: Setup
    options: DesignOptions
    scene: clash.Scene = field(repr=False)
    pairs: tuple[clash.PairResult, ...]
    poses: tuple[clash.Pose, ...]
    step_mm: float
    lift_mm: float
    attempts: tuple[Attempt, ...] = ()
    payload: Payload | None = None
    notes: tuple[str, ...] = ()
    strength: StrengthCheck | None = None
    access: tuple = ()  # interface.ScrewAccess of every screw

    @property
    def verdict(self) -> Verdict:
        return clash.verdict(list(self.pairs))


@dataclass(frozen=True)
class LoopResult:
    design: Design | None
    attempts: tuple[Attempt, ...]


#: what to try when most attempts failed for one kind of reason
_HINTS = (("stroke", "a gripper with a longer stroke or another --approach"), ("long", "a gripper that allows longer fingers"),
          ("too narrow", "an external grasp (--grasp external) or a gripper with slimmer jaws"),
          ("closing axis", "another --approach"), ("table", "another --table-height or --approach"),
          ("route", "another --approach or gripper"),
          ("overstressed", "a thicker --section or a stronger --finger-material"),
          ("verification", "a larger --grip-force, a lower --min-success or a smaller --pose-error"), ("vs", "another --approach, or move the obstacles"))


def no_design_message(attempts) -> str:
    """One line: how many sets were tried, the commonest reason with an example, what to try."""
    if not attempts:
        return "no grasp set was tried before the deadline; allow more time (--timeout)"
    kinds: dict[str, list] = {}
    for a in attempts:
        word = next((w for w, _ in _HINTS if w in a.reason), a.outcome)
        kinds.setdefault(word, []).append(a)
    word, group = max(kinds.items(), key=lambda kv: len(kv[1]))
    hint = dict(_HINTS).get(word, "more --points or --max-attempts, another --approach or gripper")
    return (f"none of the {len(attempts)} best grasp sets gave fingers that pass the clash, strength and screw-access checks; "
            f"{len(group)} of them because "
            f"{group[0].grasp_id}: {group[0].reason}; try {hint}")


def verified_message(attempts) -> str:
    """One line when every clash-free design failed its verification (--require-verified)."""
    bad = [a for a in attempts if a.outcome == Outcome.UNVERIFIED]
    return (f"none of the {len(attempts)} best grasp sets gave fingers that pass the verification; {len(bad)} were "
            f"clash-free but failed it, e.g. {bad[0].grasp_id}: {bad[0].reason}; try a larger --grip-force, a lower "
            f"--min-success or a smaller --pose-error, or drop --require-verified")


def part_in_C(part_solid, pose: GraspPose):
    from ..occ import transform

    return transform.transformed(part_solid, np.linalg.inv(pose.matrix_C_to_W()))


def _first_line(e: BaseException) -> str:
    lines = str(e).strip().splitlines()
    return lines[0][:120] if lines else type(e).__name__


def _build(params, part_C, grown) -> Built:
    from ..occ import OCC_ERRORS

    try:
        return build_finger(params, part_C, grown, shadow_budget_s=RULES.shadow_budget_s)
    except OCC_ERRORS as e:
        raise Infeasible(f"{params.name}: OpenCascade could not build it ({_first_line(e)})") from None


def try_grasp(grasp: GraspCandidate, arr: Arrangement, setup: Setup, opts: DesignOptions, tol: Tolerances = TOL,
              payload: Payload | None = None) -> Design:
    """Design fingers for one grasp set; raises Infeasible or returns a Design with clash results."""
    pose, part_C, lay = plan(grasp, arr, setup, opts, tol)
    return build_design(grasp, arr, setup, opts, pose, part_C, lay, tol, payload)


def plan(grasp: GraspCandidate, arr: Arrangement, setup: Setup, opts: DesignOptions, tol: Tolerances = TOL):
    """The grasp pose, the part in its frame and the fingers' layout (no solid built yet); raises
    Infeasible where the gripper cannot realise the set (its stroke cannot open to pass the part
    or close on it, no room beside the screw heads ...)."""
    pose = place(grasp.points, grasp.inward, grasp.type, setup, tol)
    part_C = part_in_C(arr.part.solid, pose)
    pmesh = PartMesh(pose.to_C(arr.cloud.mesh_nodes), arr.cloud.mesh_triangles, part_C)
    if opts.tip_style != "vee":
        return pose, part_C, lay_out(pose, arr.gripper, pmesh, arr.part.size_mm, opts)
    from . import vee
    from .layout import default_tip

    rounds = vee.round_contacts(grasp, arr, pose)
    betas = np.where(np.asarray(pose.jaw_of_contact) == 1, -1.0, 1.0)
    if pose.grasp_type == GraspType.INTERNAL:
        betas = -betas
    wide = vee.tip_options(opts, rounds, pose.contacts_C, betas, arr.contact.mu, default_tip(arr.part.size_mm))
    lay, notes = vee.apply(lay_out(pose, arr.gripper, pmesh, arr.part.size_mm, wide), rounds, pose.contacts_C,
                           arr.contact.mu)
    return pose, part_C, replace(lay, notes=notes)


def build_design(grasp: GraspCandidate, arr: Arrangement, setup: Setup, opts: DesignOptions, pose: GraspPose,
                 part_C, lay: Layout, tol: Tolerances = TOL, payload: Payload | None = None) -> Design:
    """The fingers of a planned set and their clash check."""
    from ..occ import OCC_ERRORS, build, transform

    grown = None
    if opts.clearance_mm > 0:
        try:
            grown = build.offset_solid(part_C, opts.clearance_mm)
        except OCC_ERRORS:
            grown = None  # each finger grows the part near its tips instead
    fingers = tuple(_build(params, part_C, grown) for params in lay.fingers)
    access = interface.check(fingers, arr.gripper)
    interface.require_reachable(access)
    W_to_C = np.linalg.inv(pose.matrix_C_to_W())
    obstacles = [(o.name, transform.transformed(o.solid, W_to_C)) for o in arr.obstacles]
    check = clash.check_motion([(b.params.name, b.params.jaw, b.solid) for b in fingers], part_C,
                               lay.boxes(arr.gripper), lay.jaw_grasp_mm, lay.jaw_approach_mm, pose.table_z_C,
                               lay.thinnest_mm(arr.gripper), tol, obstacles, opts.gap_mm,
                               arr.gripper.jaw.face_z_at if arr.gripper.jaw.path == "arc" else None)
    notes = tuple(lay.notes) + tuple(n for b in fingers for n in b.notes)
    return Design(grasp, pose, lay, fingers, part_C, setup, opts, check.scene, check.pairs, check.poses, check.step_mm,
                  check.lift_mm, payload=payload, notes=notes, access=access)


def _wrapped(d: Design, arr: Arrangement, setup: Setup, closure: str, tol: Tolerances, force: float | None = None):
    """(design, notes, why not) after the wrap towards form closure of a clash-free design; every
    wrap level is beam-checked like the set's own design (thickened once, or refused)."""
    from . import metrics, wrap

    def rebuild(o: DesignOptions) -> Design:
        pose, part_C, lay = plan(d.grasp, arr, setup, o, tol)
        o, pose, part_C, lay, sc = _strong(d.grasp, arr, setup, o, tol, pose, part_C, lay, d.payload, force)
        dk = build_design(d.grasp, arr, setup, o, pose, part_C, lay, tol, d.payload)
        return replace(dk, strength=sc, notes=dk.notes + sc.notes())
    w = wrap.wrap(d, arr, rebuild, lambda x: metrics.closure_of(arr, x))
    if w.design is not None:
        return w.design, d.notes + w.notes, None
    if closure == "form":
        return d, d.notes + w.notes, f"no form closure within the stroke, the finger length and the clash check: {w.limit}"
    return d, d.notes + w.notes + (f"force closure kept (--closure auto): {w.limit}",), None


#: the note of an attempt refused at its pose or layout, before any solid: not counted in --max-attempts
PLANNED_ONLY = "refused before any solid was built (not counted in --max-attempts)"


def strength_of(arr: Arrangement, lay: Layout, grasp_type, payload: Payload | None,
                thickened_from: float | None = None, grip_force_n: float | None = None) -> StrengthCheck:
    """The beam check of a layout's fingers at the design's grip force (``grip_force_n``: the
    user's --grip-force, which the fingers must carry too)."""
    mat = arr.materials.strength_for(arr.finger_material.name)
    force = strength.design_force(arr.gripper, payload, grasp_type == GraspType.INTERNAL)
    if grip_force_n is not None:
        force = max(force, float(grip_force_n))
    acc = payload.acceleration_m_s2 if payload is not None else 0.0
    return strength.check(lay.fingers, mat, arr.finger_material.name, force, arr.mass_g / 1000.0, acc,
                          thickened_from)


def _strong(g, arr, setup, o: DesignOptions, tol, pose, part_C, lay: Layout, pl, force=None):
    """The layout's beam check; an overstressed body is thickened once when the user left the
    section to gafd-cad (and the layout planned again), else the attempt is infeasible."""
    sc = strength_of(arr, lay, pose.grasp_type, pl, grip_force_n=force)
    if sc.ok:
        return o, pose, part_C, lay, sc
    if o.section_mm is not None:
        raise Infeasible(sc.reason())
    t0, w = lay.section
    t_new = max(strength.thickness_needed(sc), t0 + 0.5)
    o2 = replace(o, section_mm=(t_new, w))
    pose, part_C, lay2 = plan(g, arr, setup, o2, tol)
    sc2 = strength_of(arr, lay2, pose.grasp_type, pl, thickened_from=t0, grip_force_n=force)
    if not sc2.ok:
        raise Infeasible(sc2.reason())
    return o2, pose, part_C, lay2, sc2


def run(arr: Arrangement, ranked, setup: Setup, opts: DesignOptions, max_attempts: int = 20, tol: Tolerances = TOL,
        progress=None, opts_for: Callable | None = None, payloads: dict | None = None,
        accept: Callable | None = None, closure: str = "force", grip_force_n: float | None = None) -> LoopResult:
    """Fig. 2's loop: the best set first; on an infeasible set, a failed OpenCascade operation or a
    clash, the next one.  ``payloads``: the payload check by grasp set id (``GS-n``);
    ``accept(design)``: None, or why a clash-free design does not do (the verification);
    ``closure`` form or auto: a clash-free design's tips wrap until form closure (:mod:`.wrap`;
    form: a set that cannot reach it is one more failed attempt; auto: it keeps force closure)."""
    from ..occ import OCC_ERRORS

    attempts: list[Attempt] = []
    laid_out = 0  # --max-attempts counts the sets laid out; a set refused by its pose or layout is recorded only
    for g in ranked:
        if laid_out >= max_attempts:
            break
        t0 = time.perf_counter()
        d, notes = None, ()
        o = opts_for(g) if opts_for else opts
        try:
            pose, part_C, lay = plan(g, arr, setup, o, tol)
        except (Infeasible, *OCC_ERRORS) as e:
            why = str(e) if isinstance(e, Infeasible) else f"OpenCascade failed on this grasp set ({_first_line(e)})"
            attempts.append(Attempt(g.id, g.rank, g.epsilon, Outcome.INFEASIBLE, why, time.perf_counter() - t0,
                                    (PLANNED_ONLY,)))
            log.info("%s: %s: %s", g.id, Outcome.INFEASIBLE, why)
            continue
        pl = (payloads or {}).get(g.id)
        try:
            o, pose, part_C, lay, sc = _strong(g, arr, setup, o, tol, pose, part_C, lay, pl, grip_force_n)
        except Infeasible as e:
            attempts.append(Attempt(g.id, g.rank, g.epsilon, Outcome.INFEASIBLE, str(e), time.perf_counter() - t0,
                                    (PLANNED_ONLY,)))
            log.info("%s: %s: %s", g.id, Outcome.INFEASIBLE, e)
            continue
        laid_out += 1
        try:
            d = build_design(g, arr, setup, o, pose, part_C, lay, tol, pl)
            d = replace(d, strength=sc, notes=d.notes + sc.notes())
            notes = d.notes
            bad = [p for p in d.pairs if p.verdict == Verdict.CLASH]
            if bad:
                outcome = Outcome.CLASH
                reason = "; ".join(clash.clash_reason(p) for p in bad)
            else:
                outcome, reason = Outcome.DESIGNED, "clear"
                if closure != "force":
                    d, notes, why = _wrapped(d, arr, setup, closure, tol, grip_force_n)
                    if why:
                        outcome, reason = Outcome.INFEASIBLE, why
                why = accept(d) if accept and outcome == Outcome.DESIGNED else None
                if why:
                    outcome, reason = Outcome.UNVERIFIED, why
        except Infeasible as e:
            outcome, reason = Outcome.INFEASIBLE, str(e)
        except OCC_ERRORS as e:  # an offset, a mesh, a boolean of the clash check OpenCascade could not do
            outcome, reason = Outcome.INFEASIBLE, f"OpenCascade failed on this grasp set ({_first_line(e)})"
        attempts.append(Attempt(g.id, g.rank, g.epsilon, outcome, reason, time.perf_counter() - t0, notes))
        if outcome != Outcome.DESIGNED:
            log.info("%s: %s: %s", g.id, outcome, reason)
        if progress:
            progress(max_attempts if outcome == Outcome.DESIGNED else laid_out, max_attempts)
        if outcome == Outcome.DESIGNED:
            return LoopResult(replace(d, attempts=tuple(attempts)), tuple(attempts))
    return LoopResult(None, tuple(attempts))
