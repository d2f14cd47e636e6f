"""The finger design stage (seed 3.3, 4.3 and Fig. 2, lower half): take the best grasp set,
check the gripper can realise it, lay out and build both fingers, check for clashes; on a
clash take the next set and start over, up to ``max_attempts``.

Hands on a :class:`Design`: the two finger solids in the grasp frame, their parameters, the
pose, the clash results and every attempt with its reason.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from . import clash, layout
from .errors import NoFeasibleDesign
from .finger import build as build_finger
from .occ import OCC_ERRORS
from .pose import GraspPose, Infeasible, Setup, place
from .tolerances import TOL, Tolerances

log = logging.getLogger(__name__)


@dataclass
class Attempt:
    grasp_id: str
    rank: int
    epsilon: float
    outcome: str  # designed | infeasible | clash | failed
    reason: str
    seconds: float = 0.0

    def to_dict(self) -> dict:
        return dict(grasp_id=self.grasp_id, rank=self.rank, epsilon=self.epsilon, outcome=self.outcome,
                    reason=self.reason, seconds=round(self.seconds, 3))


@dataclass
class Design:
    grasp: dict  # the report's grasp entry
    pose: GraspPose
    layout: dict
    fingers: list  # [(FingerParams, solid in C)]
    part_C: object = field(repr=False)
    scene: clash.Scene | None = field(repr=False, default=None)
    pairs: list = field(default_factory=list)  # clash.PairResult
    poses: list = field(default_factory=list)
    attempts: list = field(default_factory=list)
    step_mm: float = 0.0
    lift_mm: float = 0.0
    setup: Setup | None = None
    payload: object = None  # payload.Payload, set by the pipeline
    candidates: object = None  # the feasible ranking the attempts came from
    options: object = None  # layout.DesignOptions


#: what to try when most attempts failed for one kind of reason
_HINTS = (("stroke", "a gripper with a longer stroke"), ("long", "a gripper that allows longer fingers"),
          ("too narrow", "an external grasp (--grasp external) or a gripper with slimmer jaws"),
          ("closing axis", "another --approach"), ("table", "another --table-height or --approach"),
          ("route", "another --approach or gripper"), ("vs", "another --approach, or move the obstacles"))


def no_design_message(attempts: list) -> str:
    """One line: how many sets were tried, the commonest reason with an example, what to try."""
    if not attempts:
        return "no grasp set was tried before the deadline; allow more time (--timeout)"
    kinds: dict[str, list] = {}
    for a in attempts:
        word = next((w for w, _ in _HINTS if w in a.reason), a.outcome)
        kinds.setdefault(word, []).append(a)
    word, group = max(kinds.items(), key=lambda kv: len(kv[1]))
    hint = dict(_HINTS).get(word, "more --points or --max-attempts, another --approach or gripper")
    return (f"none of the {len(attempts)} best grasp sets gave clash-free fingers; {len(group)} of them because "
            f"{group[0].grasp_id}: {group[0].reason}; try {hint}")


def part_in_C(part_solid, pose: GraspPose):
    from .occ import transform

    return transform.transformed(part_solid, np.linalg.inv(pose.matrix_C_to_W()))


def build_scene(design_fingers: list, part_C, gripper, lay: dict, pose: GraspPose, mesh_defl: float,
                tol: Tolerances = TOL, obstacles: list | None = None) -> clash.Scene:
    """Workpiece, fingers, jaws, housing, table and the work cell's obstacles, in C."""
    from .occ import build, mesh, transform

    solids = []
    V, F = mesh.shape_mesh(part_C, mesh_defl)
    solids.append(clash.Solid("workpiece", "part", "static", part_C, V, F))
    for params, solid in design_fingers:
        V, F = mesh.shape_mesh(solid, mesh_defl)
        solids.append(clash.Solid(params.name, "finger", f"jaw{params.jaw}", solid, V, F))
    for name, lo, hi in layout._gripper_boxes(gripper, lay["jaw_grasp_mm"], lay["standoff_mm"]):
        moves = {"housing": "gripper", "jaw_1": "jaw1", "jaw_2": "jaw2"}[name]
        kind = "housing" if name == "housing" else "jaw"
        solids.append(clash.Solid(name, kind, moves, build.box(lo, hi), box=(lo.tolist(), hi.tolist())))
    span = 1000.0
    tz = pose.table_z_C
    lo, hi = np.array([-span, -span, tz]), np.array([span, span, tz + 20.0])
    solids.append(clash.Solid("table", "table", "static", build.box(lo, hi), box=(lo.tolist(), hi.tolist())))
    W_to_C = np.linalg.inv(pose.matrix_C_to_W())
    for i, (name, shape_W) in enumerate(obstacles or []):
        shape = transform.transformed(shape_W, W_to_C)
        V, F = mesh.shape_mesh(shape, max(mesh_defl, 0.1))
        solids.append(clash.Solid(name, "obstacle", "static", shape, V, F))
    return clash.Scene(solids, lay["jaw_grasp_mm"], tol)


def clash_pairs(names: list[str]) -> list[tuple[str, str, bool]]:
    """Every pair that must stay apart (True: contact allowed, the intended fingertip contact)."""
    pairs = [("finger_1", "workpiece", True), ("finger_2", "workpiece", True), ("finger_1", "finger_2", False),
             ("finger_1", "housing", False), ("finger_2", "housing", False), ("finger_1", "jaw_2", False),
             ("finger_2", "jaw_1", False), ("finger_1", "table", False), ("finger_2", "table", False),
             ("jaw_1", "workpiece", False), ("jaw_2", "workpiece", False), ("housing", "workpiece", False),
             ("jaw_1", "table", False), ("jaw_2", "table", False), ("housing", "table", False)]
    for ob in (n for n in names if n.startswith("obstacle")):
        pairs += [(m, ob, False) for m in ("finger_1", "finger_2", "jaw_1", "jaw_2", "housing")]
    return [p for p in pairs if p[0] in names and p[1] in names]


def thinnest_feature(lay: dict, gripper) -> float:
    w_t, h_t, d_in = lay["tip"]
    t_b, w_b = lay["section"]
    return float(min(w_t, h_t, t_b, w_b, gripper.plate_thickness_mm))


def _first_line(e: BaseException) -> str:
    lines = str(e).strip().splitlines()
    return lines[0][:120] if lines else type(e).__name__


def try_grasp(grasp: dict, arr, setup: Setup, opts: layout.DesignOptions, tol: Tolerances = TOL,
              obstacles: list | None = None) -> Design:
    """Design fingers for one grasp set; raises Infeasible or returns a Design with clash results."""
    P = np.array([c["position_mm"] for c in grasp["contacts"]])
    N = -np.array([c["normal"] for c in grasp["contacts"]])
    pose = place(P, N, grasp["type"], setup, tol)
    part_C = part_in_C(arr.part.solid, pose)
    nodes_C = pose.to_C(arr.cloud.mesh_nodes)
    pmesh = layout.PartMesh(nodes_C, arr.cloud.mesh_triangles, part_C)
    lay = layout.lay_out(pose, arr.gripper, pmesh, arr.part.size_mm, opts)
    grown = None
    if opts.clearance_mm > 0:
        from .occ import build

        grown = build.offset_solid(part_C, opts.clearance_mm)
    fingers = []
    for params in lay["fingers"]:
        try:
            fingers.append((params, build_finger(params, part_C, grown)))
        except OCC_ERRORS as e:
            raise Infeasible(f"{params.name}: OpenCascade could not build it ({_first_line(e)})") from None
    d = Design(grasp, pose, lay, fingers, part_C, setup=setup, options=opts)
    step = 0.5 * thinnest_feature(lay, arr.gripper)
    defl = max(0.02, min(0.1, step / 20))
    scene = build_scene(fingers, part_C, arr.gripper, lay, pose, defl, tol, obstacles)
    finger_bottom = max(float(np.max(s.vertices[:, 2])) for s in scene.solids.values() if s.kind == "finger")
    part_top = float(np.min(scene.solids["workpiece"].vertices[:, 2]))
    lift = max(0.0, finger_bottom - part_top) + 2 * opts.gap_mm
    poses = clash.motion_poses(lay["jaw_grasp_mm"], lay["jaw_approach_mm"], lift, step)
    d.scene, d.poses, d.step_mm, d.lift_mm = scene, poses, step, lift
    d.pairs = scene.check(clash_pairs(list(scene.solids)), poses)
    return d


def design(arr, ranked: list[dict], setup: Setup, opts: layout.DesignOptions, max_attempts: int = 20,
           tol: Tolerances = TOL, progress=None, deadline: float | None = None,
           obstacles: list | None = None, opts_for=None) -> Design:
    """Fig. 2's loop: the best set first; on an infeasible set or a clash, the next one."""
    attempts: list[Attempt] = []
    for i, g in enumerate(ranked[:max_attempts]):
        if deadline is not None and time.monotonic() > deadline:
            break
        t0 = time.perf_counter()
        try:
            d = try_grasp(g, arr, setup, opts_for(g) if opts_for else opts, tol, obstacles)
        except Infeasible as e:
            attempts.append(Attempt(g["id"], g["rank"], g["epsilon"], "infeasible", str(e), time.perf_counter() - t0))
            log.info("%s: %s", g["id"], e)
            if progress:
                progress(i + 1, min(max_attempts, len(ranked)))
            continue
        bad = [p for p in d.pairs if p.verdict == "clash"]
        if bad:
            why = "; ".join(f"{p.a} vs {p.b}: {p.max_interference_mm3:.3g} mm3 at {p.worst_pose}" for p in bad)
            attempts.append(Attempt(g["id"], g["rank"], g["epsilon"], "clash", why, time.perf_counter() - t0))
            log.info("%s: clash: %s", g["id"], why)
            if progress:
                progress(i + 1, min(max_attempts, len(ranked)))
            continue
        attempts.append(Attempt(g["id"], g["rank"], g["epsilon"], "designed", "clear", time.perf_counter() - t0))
        d.attempts = attempts
        if progress:
            progress(min(max_attempts, len(ranked)), min(max_attempts, len(ranked)))
        return d
    err = NoFeasibleDesign(no_design_message(attempts))
    err.attempts = attempts
    raise err
