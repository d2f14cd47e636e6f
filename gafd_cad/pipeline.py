"""The one orchestrator: ``run(Options) -> Result``, used by the CLI, the FreeCAD macro (through
the CLI) and the tests.  Follows the seed's Fig. 2, one pass per stage:

1. data arrangement (:mod:`.arrange`): gripper and materials, then the part and its cloud;
2. grasp (:mod:`.grasp`): one synthesis giving the ranking of every set (grasps.csv, Table 1)
   and the ranking of the sets the gripper can realise (:func:`.design.pose.screen`);
3. finger design (:mod:`.design`): the payload check, then the loop over the realisable sets:
   tips, bodies, clash check, next set on failure;
4. output (:mod:`.output`): the files, report.json and report.html from the same data.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from .arrange import Arrangement, arrange, plausible, rest
from .arrange.sample import select_points
from .design import aside, envelope, loop, payload, pose, robust_rank
from .design.loop import Attempt, Design
from .errors import NoFeasibleDesign, NoForceClosure, NotVerified, PayloadError, UsageError
from .optcheck import check_options
from .grasp import synthesis
from .grasp.ranking import GraspCandidate, Synthesis, candidates
from .kinds import ContactKind, GraspChoice, GraspType, Method, Outcome
from .options import DEFAULTS, DesignOptions, Options, resolve_workers
from .output import report
from .output.outdir import OutputFolder, inside
from .verify.scene import SimSettings
from .tolerances import RULES, TOL, Tolerances

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Result:
    report: dict
    out_dir: Path
    arrangement: Arrangement
    samples: np.ndarray  # (N,) cloud indices of the sampled points
    synthesis: Synthesis
    design: Design | None = None
    attempts: tuple[Attempt, ...] = ()


ProgressFactory = Callable[[str], Callable[[int, int], None] | None]


def no_progress(label: str):
    return None


@dataclass
class Prepared:
    """A part's data arrangement and grasp stage, and (when designing) the sets the design loop is
    offered with their payload checks and robust ranking: what :func:`run` and a family of parts
    (:mod:`.family`) start their designs from."""

    arr: Arrangement
    sample_idx: np.ndarray
    syn: Synthesis
    setup: pose.Setup | None
    rep: dict
    timings: dict
    offered: list = field(default_factory=list)
    payloads: dict = field(default_factory=dict)
    ranking: robust_rank.RobustRanking | None = None


def prepare(opts: Options, tol: Tolerances = TOL, progress: ProgressFactory = no_progress) -> Prepared:
    """Stages 1 and 2 for one part, and the design stage's offered sets (see :class:`Prepared`)."""
    timings: dict[str, float] = {}
    t = time.perf_counter()
    log.info("data arrangement: %s", opts.part)
    arr = arrange(opts, tol)
    timings["sample"] = time.perf_counter() - t

    rng = np.random.default_rng(opts.seed)
    sample_idx = select_points(arr.cloud, opts.points, rng)
    pts = arr.cloud.points[sample_idx]
    inward = -arr.cloud.normals[sample_idx]
    designing = not opts.grasp_only
    setup = _setup(opts, arr) if designing else None
    warnings = plausible.warnings(arr, opts.grasp, setup.approach_from if setup is not None else None,
                                  opts.grip_force_n if opts.verify and designing else None,
                                  on_table=opts.rest == "model" and opts.approach == "above"
                                  and opts.table_height_mm is None)
    mask = None
    if designing and opts.method in (Method.GAFD, Method.PADS):
        def mask(combos: np.ndarray) -> np.ndarray:
            return pose.screen(pts, inward, combos, setup, tol) == 0
    t = time.perf_counter()
    syn = synthesis.synthesize(pts, inward, arr.part.center_of_mass_mm, arr.contact, top_k=opts.top_k,
                               budget=opts.budget, rng=rng, grasp_filter=opts.grasp, kernel=opts.kernel,
                               workers=opts.workers, tol=tol, progress=progress("grasp sets"), mask=mask,
                               mask_top_k=_offered_count(opts))
    timings["grasp"] = time.perf_counter() - t
    log.info("grasp: %d sets, %d force closure, %d qhull calls, %.2f s", syn.sets_considered, syn.force_closure_sets,
             syn.hulls, timings["grasp"])
    if syn.sampled:
        warnings.append(f"C({syn.points},{syn.k}) = {syn.sets_total} sets exceed the budget of {syn.budget}: "
                        f"{syn.sets_considered} sets were sampled uniformly")
    if not syn.ranked:
        what = "" if opts.grasp == GraspChoice.AUTO else f" {opts.grasp}"
        raise NoForceClosure(
            f"no{what} force-closure grasp among {syn.sets_considered} sets of {syn.points} points with "
            f"{arr.contact.model.replace('_', ' ')} contacts (mu {arr.contact.mu:g}); "
            + ("try --grasp auto, " if opts.grasp != GraspChoice.AUTO else "")
            + "more --points, or a finger material with more friction (--finger-material)")
    ranked = candidates(syn.ranked, sample_idx, arr.cloud)
    rep = report.build(opts, arr, sample_idx, syn, [g.to_dict() for g in ranked], warnings)
    prep = Prepared(arr, sample_idx, syn, setup, rep, timings)
    if designing:
        offered = _offered(opts, arr, syn, sample_idx, setup, tol)
        if opts.method != Method.ENVELOPE:
            t_r = time.perf_counter()
            prep.ranking = robust_rank.rank(arr, offered, setup, pose_error(opts), by=opts.rank, sets=opts.robust_sets,
                                            seed=opts.seed, friction_sigma=opts.friction_sigma, tol=tol,
                                            workers=resolve_workers(opts.workers), shake_g=SimSettings().shake_g)
            offered = list(prep.ranking.offered)
            timings["robust"] = time.perf_counter() - t_r
            report.add_robust(rep, prep.ranking)
        prep.offered, prep.payloads = _payloads(opts, arr, offered[:opts.max_attempts * RULES.offered_per_attempt],
                                                setup, tol)
    return prep


def run(opts: Options, tol: Tolerances = TOL, progress: ProgressFactory = no_progress) -> Result:
    check_options(opts)
    t_start = time.perf_counter()
    folder = OutputFolder(opts.out_dir(), force=opts.force)
    folder.check()
    prep = prepare(opts, tol, progress)
    arr, sample_idx, syn, setup, rep, timings = prep.arr, prep.sample_idx, prep.syn, prep.setup, prep.rep, prep.timings
    ranking, payloads, offered = prep.ranking, prep.payloads, prep.offered
    pts, inward = arr.cloud.points[sample_idx], -arr.cloud.normals[sample_idx]
    designing = not opts.grasp_only

    result = Result(rep, folder.target, arr, sample_idx, syn)
    outcome, verification = None, None
    if designing:
        t = time.perf_counter()
        checked: dict = {}
        accept = _acceptor(opts, arr, checked, progress) if opts.verify and opts.require_verified else None
        outcome = loop.run(arr, offered, setup, _design_options(opts), opts.max_attempts, tol,
                           progress=progress("design attempts"), opts_for=_opts_for(opts, arr, setup),
                           payloads=payloads, accept=accept, closure=opts.closure, grip_force_n=opts.grip_force_n)
        timings["design"] = time.perf_counter() - t
        _mark_ranking(rep, opts, syn, pts, inward, setup, outcome, payloads, tol)
        if outcome.design is None:
            if any(a.outcome == Outcome.UNVERIFIED for a in outcome.attempts):
                raise NotVerified(loop.verified_message(outcome.attempts))
            raise NoFeasibleDesign(loop.no_design_message(outcome.attempts))
        result = Result(rep, folder.target, arr, sample_idx, syn, outcome.design, outcome.attempts)
        if opts.verify:
            t = time.perf_counter()
            verification = checked.get(outcome.design.grasp.id) or _verify(opts, arr, outcome.design, progress)
            timings["verify"] = time.perf_counter() - t
    # seconds are not part of the result: they go to timings_s, which a comparison leaves aside
    for key in [k for k in syn.stats if k.endswith("_s")]:
        timings[f"grasp_{key[:-2]}"] = syn.stats[key]
    with folder as tmp:
        t = time.perf_counter()
        log.info("writing the results")
        c = arr.cloud
        report.write_samples(inside(tmp, "samples.csv"), sample_idx + 1, c.face_ids[sample_idx], c.points[sample_idx],
                             c.normals[sample_idx])
        report.write_grasps(inside(tmp, "grasps.csv"), rep["grasps"], arr.contact.min_contacts)
        clash_doc = None
        if result.design is not None:
            clash_doc = _write_design(tmp, opts, arr, result.design, rep, syn, len(offered), ranking)
        if verification is not None:
            from .verify import outputs as vout

            vout.write(tmp, verification, verification.spec, verification.summary["grip_force_n"])
            rep["verification"] = verification.summary
        timings["export"] = time.perf_counter() - t
        if opts.html:
            from .output import htmlreport

            t = time.perf_counter()
            timings["total"] = time.perf_counter() - t_start
            rep["timings_s"] = {k: round(v, 4) for k, v in timings.items()}
            htmlreport.write(inside(tmp, "report.html"), arr, sample_idx, rep, result.design, clash_doc)
            if verification is not None:
                page = inside(tmp, "report.html")
                page.write_text(vout.put_section(page.read_text(), vout.section(verification)))
            timings["report"] = time.perf_counter() - t
        timings["total"] = time.perf_counter() - t_start
        rep["timings_s"] = {k: round(v, 4) for k, v in timings.items()}
        report.write_json(inside(tmp, "report.json"), rep)
    return result


def _mark_ranking(rep: dict, opts: Options, syn: Synthesis, pts: np.ndarray, inward: np.ndarray, setup: pose.Setup,
                  outcome: loop.LoopResult, payloads: dict, tol: Tolerances) -> None:
    """Table 1's sets marked realisable or not, and the rule that set aside each set ranked above
    the designed one (report.json's ``grasps[].realisable`` and ``set_aside``)."""
    if opts.method == Method.ENVELOPE:  # its sets come from the part's shape, not from the ranking
        return
    screened = aside.realisable(syn.ranked, pts, inward, setup, tol)
    for g, why in zip(rep["grasps"], screened):
        g["realisable"] = why is None
        if why is not None:
            g["not_realisable"] = why
    designed = outcome.design.grasp.id if outcome.design is not None else None
    failed = {key: c.reason for key, c in payloads.items() if not c.ok}
    rep["set_aside"] = [s.to_dict() for s in aside.set_aside(syn.ranked, screened, designed, outcome.attempts, failed,
                                                             _robust_below(rep, designed))]


def _robust_below(rep: dict, designed: str | None) -> dict:
    """--rank robust: the sets the robust ranking put after the designed one, with their figures."""
    rk = rep.get("ranking")
    if not rk or rk["rank"] != "robust" or designed is None:
        return {}
    rows = {g["id"]: g for g in rep["grasps"] if "robust_rank" in g}
    mine = rows.get(designed) or next((t for t in rk["top"] if t["id"] == designed), None)
    if mine is None:
        return {}
    return {gid: (f"ranked after it by robust score: {g['robust_score']:.4g} (p_fc {g['p_fc']:.2f}, epsilon_p10 "
                  f"{g['epsilon_p10']:.4g}, torque share {g['torque_share']:.2f}) against {designed}'s "
                  f"{mine.get('robust_score', mine.get('score', 0.0)):.4g}")
            for gid, g in rows.items() if g["robust_rank"] > mine["robust_rank"]}


def _design_options(opts: Options) -> DesignOptions:
    if opts.method == Method.PADS:
        return replace(opts.design, flat_tips=True)
    return opts.design


def pose_error(opts: Options) -> tuple[float, float]:
    """(mm, deg) of the part's pose error: --pose-error, else twice --position-error and 5 deg
    (the verification's default too)."""
    return opts.pose_error or (2.0 * opts.design.position_error_mm, 5.0)


def verify_options(opts: Options):
    from .verify.stage import VerifyOptions

    mm, deg = opts.pose_error if opts.pose_error else (None, 5.0)
    return VerifyOptions(trials=opts.trials, pose_error_mm=mm, pose_error_deg=deg, min_success=opts.min_success,
                         seed=opts.seed, grip_force_n=opts.grip_force_n, workers=opts.workers,
                         reuse=not opts.fresh, settings=SimSettings.of(opts.sim_tips, opts.timestep_ms))


def _verify(opts: Options, arr: Arrangement, design: Design, progress):
    """The verification stage on one design."""
    from .verify import inputs, stage

    log.info("verification: %s", design.grasp.id)
    inp = inputs.from_design(arr, design, arr.finger_material.density_g_cm3)
    return stage.verify(inp, verify_options(opts), progress(f"verify {design.grasp.id}"),
                        geometry_progress=progress(f"collision geometry {design.grasp.id}"))


def _acceptor(opts: Options, arr: Arrangement, checked: dict, progress):
    """--require-verified: a clash-free design is accepted when its verification passes."""
    def accept(design: Design) -> str | None:
        v = _verify(opts, arr, design, progress)
        checked[design.grasp.id] = v
        s = v.summary
        if s["verdict"] == "pass":
            return None
        return (f"verification {s['verdict']}: {s['successes']}/{s['trials']} picks held "
                f"({100 * s['success_rate']:.0f} % < {100 * s['min_success']:.0f} %)"
                + (f", {s['inconclusive_reason']}" if s.get("inconclusive_reason") else ""))
    return accept


def _setup(opts: Options, arr: Arrangement) -> pose.Setup:
    """Where the part sits and where the gripper comes from; refuses what no gripper can do."""
    cm = arr.contact
    if cm.min_contacts > 3:
        raise NoForceClosure(f"{cm.model.replace('_', ' ')} contacts need {cm.min_contacts} contacts for a force-closure "
                             f"grasp; a two-jaw gripper's fingertips give 2 or 3: choose a finger material with friction "
                             f"(--finger-material) or a --mu above 0")
    if arr.mass_g / 1000.0 > arr.gripper.max_payload_kg:
        raise PayloadError(f"the part weighs {arr.mass_g / 1000:.3g} kg, more than the {arr.gripper.max_payload_kg:g} kg "
                           f"payload of the {arr.gripper.name}; choose a larger gripper")
    return pose.default_setup(arr.cloud.mesh_nodes, approach_vector(opts, arr), opts.table_height_mm,
                              arr.gripper.max_span_mm, fixture=opts.fixture)


def approach_vector(opts: Options, arr: Arrangement) -> np.ndarray:
    """The side the gripper comes from (W): ``above`` is the file's +Z, or the resting pose's up."""
    mode, index = rest.parse_rest(opts.rest)
    if opts.approach == "above":
        return rest.choose(arr.rest_poses, index).up_W if mode == "stable" else np.array([0.0, 0.0, 1.0])
    try:
        return pose.parse_direction(opts.approach)
    except ValueError as e:
        raise UsageError(f"--approach: {e}") from None


def approach_name(opts: Options, arr: Arrangement) -> str:
    return f"{opts.approach} ({report.direction_name(approach_vector(opts, arr))})" if opts.approach == "above" \
        else opts.approach


def _offered(opts: Options, arr: Arrangement, syn: Synthesis, sample_idx: np.ndarray, setup: pose.Setup,
             tol: Tolerances) -> list[GraspCandidate]:
    """The grasp sets the design loop tries, best first."""
    if opts.method == Method.ENVELOPE:
        return envelope.candidates(arr.cloud.mesh_nodes, setup, count=opts.max_attempts)
    offered = list(candidates(syn.feasible, sample_idx, arr.cloud))
    if not offered and syn.ranked and setup.max_span_mm is not None:
        combos = np.array([r.samples for r in syn.ranked])
        codes = pose.screen(arr.cloud.points[sample_idx], -arr.cloud.normals[sample_idx], combos, setup, tol)
        wide = int(np.count_nonzero(codes == 3))
        if wide and wide >= np.count_nonzero(codes == 2):  # the sets that fit the approach are too wide
            g = arr.gripper
            raise NoFeasibleDesign(
                f"{wide} of the {len(codes)} best force-closure sets lie wider along the closing axis than the "
                f"{setup.max_span_mm:g} mm the {g.name}'s fingers can span ({g.span_text()}), "
                f"and no set fits the approach {approach_name(opts, arr)}; try a gripper with a longer stroke, another "
                f"--approach or --grasp internal")
    if not offered:
        raise NoForceClosure(f"no force-closure grasp has its closing axis within {tol.approach_perp_deg:g} deg of the "
                             f"plane normal to the approach {approach_name(opts, arr)}, with no contact on a surface facing away "
                             f"from it by more than {RULES.undercut_deg:g} deg; try another --approach or more --points")
    return offered


def _opts_for(opts: Options, arr: Arrangement, setup: pose.Setup):
    if opts.method != Method.ENVELOPE:
        return None
    nodes = arr.cloud.mesh_nodes

    def opts_for(g: GraspCandidate) -> DesignOptions:
        return envelope.options_for(g, nodes, setup, opts.design)
    return opts_for


def _payloads(opts: Options, arr: Arrangement, offered: list[GraspCandidate], setup: pose.Setup, tol: Tolerances):
    """The grip force each offered set needs against the gripper's (closing force for an external
    grasp, opening force for an internal one), before any finger is built: the sets the gripper can
    hold, and the check of each set by id.  The check weighs the part's weight and the torque it
    puts about the set's contacts (:mod:`.design.payload`)."""
    checks = {g.id: payload.check(arr.mass_g, arr.contact.mu, len(g.points), arr.gripper, g.type, opts.safety_factor,
                                  opts.acceleration_m_s2, payload.set_geometry(arr, g, setup, tol))
              for g in offered}
    held = [g for g in offered if checks[g.id].ok]
    if not held:
        pl = checks[offered[0].id]
        raise PayloadError(f"the {arr.gripper.name} cannot hold the part: {pl.reason}; choose a stronger gripper, a "
                           f"finger material with more friction or a lower --safety-factor")
    return held, checks


def _write_design(tmp: Path, opts: Options, arr: Arrangement, d: Design, rep: dict, syn: Synthesis,
                  offered: int, ranking: robust_rank.RobustRanking | None) -> dict:
    from .design import metrics
    from .output import export

    fingers = export.write_fingers(tmp, d, arr.gripper, arr.finger_material.density_g_cm3)
    export.write_assembly(tmp, d, arr)
    export.write_params(tmp, export.params_document(d, arr, opts.obstacles))
    clash_doc = export.clash_document(d)
    export.write_clash(tmp, clash_doc)
    rb = robust_rank.for_design(ranking, arr, d, pose_error(opts), opts.seed, opts.friction_sigma)
    report.add_design(rep, opts, arr, d, fingers, clash_doc, metrics.evaluate(arr, d), offered, syn, rb.to_dict())
    return clash_doc


def _offered_count(opts: Options) -> int:
    """How many realisable sets the synthesis ranks for the design stage: what the loop may try,
    and the robust pass's sets."""
    tried = opts.max_attempts * RULES.offered_per_attempt
    return tried if opts.method == Method.ENVELOPE else max(tried, opts.robust_sets)


__all__ = ["DEFAULTS", "Options", "DesignOptions", "Result", "run", "ContactKind", "GraspType"]
