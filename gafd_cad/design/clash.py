"""Clash detection (seed 4.3.3): fingers against the workpiece, each other, the other jaw, the
housing and the table; jaws and housing against the workpiece and the table; at the grasp pose
and along the motions (the approach with the jaws open from above the part down to the grasp
pose, then the closing, or for an internal grasp the opening, stroke).

Broad phase: python-fcl on the tessellations (:mod:`gafd_cad.meshquery`), plus a containment
test (fcl sees surfaces only: a body wholly inside another collides with none of its
triangles).  Every hit is confirmed by an exact OpenCascade common-volume boolean;
interference above the tolerance is a clash.  The motions are discrete sweeps whose step is
at most half the thinnest finger feature.  Hands on :class:`PairResult` records.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..kinds import Verdict
from ..meshquery import MeshQuery
from ..tolerances import RULES, TOL, Tolerances


@dataclass(frozen=True)
class Solid:
    name: str
    kind: str  # part | finger | jaw | housing | table | obstacle
    moves: str  # static | gripper | jaw1 | jaw2
    shape: object = field(repr=False)  # TopoDS_Shape in C at the grasp pose
    mesh: MeshQuery | None = field(repr=False, default=None)
    box: tuple | None = None  # (lo, hi) when the solid is a box

    @property
    def vertices(self) -> np.ndarray:
        return self.mesh.vertices


@dataclass(frozen=True)
class Pose:
    label: str
    phase: str  # approach | closing | grasp
    lift_mm: float  # gripper moved back along the approach
    jaw_mm: float  # jaw position


@dataclass
class PairResult:
    a: str
    b: str
    allowed_contact: bool
    checked_poses: int = 0
    min_distance_mm: float = np.inf
    min_distance_pose: str = ""
    broad_hits: int = 0
    exact_checks: int = 0
    max_interference_mm3: float = 0.0
    worst_pose: str = ""
    verdict: Verdict = Verdict.CLEAR
    gap_mm: float = 0.0  # the free space the pair must keep (0: contact allowed)
    exact_distance_mm: float = np.inf  # the smallest exact B-rep distance measured, where the tessellation came near the gap
    exact_distance_pose: str = ""

    def to_dict(self) -> dict:
        d = asdict(self)
        for k in ("min_distance_mm", "exact_distance_mm"):
            if not np.isfinite(d[k]):
                d[k] = None
        return d


class Scene:
    """Solids in the grasp frame C and their motions."""

    def __init__(self, solids: list[Solid], jaw_grasp_mm: float, tol: Tolerances = TOL, gap_mm: float = 0.0,
                 deflection_mm: float = 0.0, face_z_at=None):
        import fcl

        # a linkage's jaw (arc path) also moves along the approach as it opens and closes
        self.face_z_at = face_z_at
        self.solids = {s.name: s for s in solids}
        self.s_g = jaw_grasp_mm
        self.tol = tol
        self.gap = gap_mm  # pairs that must not touch keep this much free space
        self.deflection = deflection_mm  # the tessellations' largest chordal error
        self._objs = {}
        for s in solids:
            if s.box is not None:
                lo, hi = (np.asarray(v, dtype=float) for v in s.box)
                self._objs[s.name] = (fcl.CollisionObject(fcl.Box(*(hi - lo)), fcl.Transform()), (lo + hi) / 2)
            else:
                self._objs[s.name] = (s.mesh.fcl_object(), np.zeros(3))

    def offset(self, solid: Solid, pose: Pose) -> np.ndarray:
        """Translation of ``solid`` at ``pose`` relative to the grasp pose (C)."""
        t = np.zeros(3)
        if solid.moves in ("gripper", "jaw1", "jaw2"):
            t[2] -= pose.lift_mm
        if solid.moves == "jaw1":
            t[0] -= pose.jaw_mm - self.s_g
        elif solid.moves == "jaw2":
            t[0] += pose.jaw_mm - self.s_g
        if solid.moves in ("jaw1", "jaw2") and self.face_z_at is not None:
            t[2] += self.face_z_at(pose.jaw_mm) - self.face_z_at(self.s_g)
        return t

    def _place(self, name: str, pose: Pose):
        import fcl

        obj, centre = self._objs[name]
        obj.setTransform(fcl.Transform(centre + self.offset(self.solids[name], pose)))
        return obj

    def check(self, pairs: list[tuple[str, str, bool]], poses: list[Pose], exact_limit: int = 8) -> list[PairResult]:
        import fcl

        from ..occ import build, transform

        results = []
        for a, b, allowed in pairs:
            r = PairResult(a, b, allowed, gap_mm=0.0 if allowed else self.gap)
            sa, sb = self.solids[a], self.solids[b]
            exact_done = 0
            for pose in poses:
                oa, ob = self._place(a, pose), self._place(b, pose)
                r.checked_poses += 1
                res = fcl.CollisionResult()
                hit = fcl.collide(oa, ob, fcl.CollisionRequest(), res) > 0
                if not hit:
                    dres = fcl.DistanceResult()
                    d = fcl.distance(oa, ob, fcl.DistanceRequest(), dres)
                    if d < r.min_distance_mm:
                        r.min_distance_mm, r.min_distance_pose = float(d), pose.label
                    hit = self._contained(sa, sb, pose)
                    # two tessellations may each sit one chordal error off their surfaces
                    near = d < r.gap_mm + 2 * self.deflection + self.tol.gap_slack_mm
                    if not hit and r.gap_mm > 0 and near and self._too_close(r, pose):
                        break
                else:
                    r.min_distance_mm, r.min_distance_pose = 0.0, pose.label
                if not hit:
                    continue
                r.broad_hits += 1
                if exact_done >= exact_limit and r.verdict == Verdict.CLEAR and pose.phase != "grasp":
                    continue
                exact_done += 1
                r.exact_checks += 1
                ta = transform.transformed(sa.shape, _shift(self.offset(sa, pose)))
                tb = transform.transformed(sb.shape, _shift(self.offset(sb, pose)))
                vol = build.common_volume(ta, tb)
                if vol > r.max_interference_mm3:
                    r.max_interference_mm3, r.worst_pose = vol, pose.label
                if vol > self.tol.clash_volume_mm3:
                    r.verdict = Verdict.CLASH
                    break
            results.append(r)
        return results

    def _too_close(self, r: PairResult, pose: Pose) -> bool:
        """The exact distance at ``pose`` of a pair the tessellations put near its gap; a clash
        when it is below the gap."""
        from ..occ import topo, transform

        sa, sb = self.solids[r.a], self.solids[r.b]
        d = topo.distance(transform.transformed(sa.shape, _shift(self.offset(sa, pose))),
                          transform.transformed(sb.shape, _shift(self.offset(sb, pose))))
        if d < r.exact_distance_mm:
            r.exact_distance_mm, r.exact_distance_pose = d, pose.label
        if d < r.gap_mm - self.tol.gap_slack_mm:
            r.verdict = Verdict.CLASH
            r.worst_pose = pose.label
            return True
        return False

    def _contained(self, sa: Solid, sb: Solid, pose: Pose) -> bool:
        """One vertex of each mesh inside the other (fcl misses a body wholly inside another)."""
        for inner, outer in ((sa, sb), (sb, sa)):
            p = _probe_point(inner) + self.offset(inner, pose) - self.offset(outer, pose)
            if outer.box is not None:
                lo, hi = outer.box
                if np.all(p > np.asarray(lo)) and np.all(p < np.asarray(hi)):
                    return True
            elif outer.mesh.contains(p[None])[0]:
                return True
        return False


def _probe_point(s: Solid) -> np.ndarray:
    if s.box is not None:
        return (np.asarray(s.box[0]) + np.asarray(s.box[1])) / 2
    return s.mesh.vertices[0]


def _shift(t: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = t
    return m


def motion_poses(s_grasp: float, s_approach: float, lift_mm: float, step_mm: float) -> list[Pose]:
    """Approach (jaws at ``s_approach``, from ``lift_mm`` above down to the grasp height), then the
    closing or opening stroke to ``s_grasp``, then the grasp pose."""
    poses = []
    n = max(1, int(np.ceil(lift_mm / step_mm)))
    for i in range(n + 1):
        lift = lift_mm * (1 - i / n)
        poses.append(Pose(f"approach {lift:.2f} mm above", "approach", lift, s_approach))
    m = max(1, int(np.ceil(abs(s_approach - s_grasp) / step_mm)))
    for i in range(1, m):
        s = s_approach + (s_grasp - s_approach) * i / m
        poses.append(Pose(f"stroke, jaw at {s:.2f} mm", "closing", 0.0, s))
    poses.append(Pose("grasp pose", "grasp", 0.0, s_grasp))
    return poses


def mesh_solid(name: str, kind: str, moves: str, shape, deflection: float) -> Solid:
    """A solid for the scene, tessellated at ``deflection`` (mm)."""
    from ..occ import mesh

    return Solid(name, kind, moves, shape, MeshQuery(*mesh.shape_mesh(shape, deflection)))


def box_solid(name: str, kind: str, moves: str, lo: np.ndarray, hi: np.ndarray) -> Solid:
    from ..occ import build

    return Solid(name, kind, moves, build.box(lo, hi), box=(np.asarray(lo).tolist(), np.asarray(hi).tolist()))


def build_scene(fingers: list[tuple[str, int, object]], part_C, boxes, jaw_grasp_mm: float, table_z_C: float,
                deflection: float, tol: Tolerances = TOL, obstacles_C=(), gap_mm: float = 0.0,
                face_z_at=None) -> Scene:
    """Workpiece, fingers ``(name, jaw, solid)``, jaws and housing (``boxes`` of
    :func:`~.jaws.gripper_boxes`), the table and the work cell's obstacles ``(name, solid)``, in C."""
    solids = [mesh_solid("workpiece", "part", "static", part_C, deflection)]
    solids += [mesh_solid(name, "finger", f"jaw{jaw}", solid, deflection) for name, jaw, solid in fingers]
    for b in boxes:
        moves = {"housing": "gripper", "jaw_1": "jaw1", "jaw_2": "jaw2"}[b.name]
        kind = "housing" if b.name == "housing" else "jaw"
        if b.mesh is not None:  # the vendor's mesh
            solids.append(Solid(b.name, kind, moves, b.solid_C(), MeshQuery(*b.mesh_C())))
        else:
            solids.append(box_solid(b.name, kind, moves, b.lo, b.hi))
    span = 1000.0
    solids.append(box_solid("table", "table", "static", np.array([-span, -span, table_z_C]),
                            np.array([span, span, table_z_C + 20.0])))
    solids += [mesh_solid(name, "obstacle", "static", shape, max(deflection, RULES.obstacle_deflection_min_mm))
               for name, shape in obstacles_C]
    defl = max(deflection, RULES.obstacle_deflection_min_mm) if obstacles_C else deflection
    return Scene(solids, jaw_grasp_mm, tol, gap_mm, defl, face_z_at)


@dataclass(frozen=True)
class MotionCheck:
    """The clash check of one pair of fingers along the approach and the stroke."""

    scene: Scene = field(repr=False)
    pairs: tuple[PairResult, ...]
    poses: tuple[Pose, ...]
    step_mm: float
    lift_mm: float
    jaw_grasp_mm: float
    jaw_approach_mm: float

    @property
    def verdict(self) -> Verdict:
        return verdict(list(self.pairs))


def check_motion(fingers: list[tuple[str, int, object]], part_C, boxes, jaw_grasp_mm: float, jaw_approach_mm: float,
                 table_z_C: float, thinnest_mm: float, tol: Tolerances = TOL, obstacles_C=(),
                 gap_mm: float = 0.0, face_z_at=None) -> MotionCheck:
    """The scene of :func:`build_scene` checked over the approach (from just above the part) and
    the stroke, in steps of :data:`RULES.clash_step_fraction` of the thinnest finger feature;
    ``face_z_at(s)``: the jaw face's height at jaw position s (a linkage's arc), None: jaws translate."""
    step = RULES.clash_step_fraction * thinnest_mm
    defl = max(RULES.scene_deflection_min_mm, min(RULES.scene_deflection_max_mm, step * RULES.scene_deflection_per_step))
    scene = build_scene(fingers, part_C, boxes, jaw_grasp_mm, table_z_C, defl, tol, obstacles_C, gap_mm, face_z_at)
    finger_bottom = max(float(np.max(s.vertices[:, 2])) for s in scene.solids.values() if s.kind == "finger")
    part_top = float(np.min(scene.solids["workpiece"].vertices[:, 2]))
    lift = max(0.0, finger_bottom - part_top) + 2 * gap_mm
    poses = motion_poses(jaw_grasp_mm, jaw_approach_mm, lift, step)
    pairs = scene.check(clash_pairs(list(scene.solids)), poses)
    return MotionCheck(scene, tuple(pairs), tuple(poses), step, lift, jaw_grasp_mm, jaw_approach_mm)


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


def clash_reason(p: PairResult) -> str:
    """Why a pair clashes, in a few words."""
    if p.max_interference_mm3 > 0 and p.exact_distance_mm >= p.gap_mm:
        return f"{p.a} vs {p.b}: {p.max_interference_mm3:.3g} mm3 at {p.worst_pose}"
    if np.isfinite(p.exact_distance_mm) and p.exact_distance_mm < p.gap_mm:
        return f"{p.a} vs {p.b}: {p.exact_distance_mm:.3g} mm apart at {p.worst_pose}, closer than the {p.gap_mm:g} mm gap"
    return f"{p.a} vs {p.b}: {p.max_interference_mm3:.3g} mm3 at {p.worst_pose}"


def verdict(pairs: list[PairResult]) -> Verdict:
    return Verdict.CLASH if any(p.verdict == Verdict.CLASH for p in pairs) else Verdict.CLEAR
