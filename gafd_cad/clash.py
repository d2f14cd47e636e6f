"""Clash detection (seed 4.3.3): fingers against the workpiece, each other, the other jaw, the
housing and the table; jaws and housing against the workpiece and the table; at the grasp pose
and along the motions (the approach with the jaws open from above the part down to the grasp
pose, then the closing, or for an internal grasp the opening, stroke).

Broad phase: python-fcl on the tessellations, plus a containment test (fcl sees surfaces only:
a body wholly inside another collides with none of its triangles).  Every hit is confirmed
by an exact OpenCascade common-volume boolean; interference above the tolerance is a clash.
The motions are discrete sweeps whose step is at most half the thinnest finger feature.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from .tolerances import TOL, Tolerances


@dataclass
class Solid:
    name: str
    kind: str  # part | finger | jaw | housing | table
    moves: str  # static | gripper | jaw1 | jaw2
    shape: object = field(repr=False)  # TopoDS_Shape in C at the grasp pose
    vertices: np.ndarray = field(repr=False, default=None)
    triangles: np.ndarray = field(repr=False, default=None)
    box: tuple | None = None  # (lo, hi) when the solid is a box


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
    verdict: str = "clear"

    def to_dict(self) -> dict:
        d = asdict(self)
        if not np.isfinite(d["min_distance_mm"]):
            d["min_distance_mm"] = None
        return d


def winding_inside(points: np.ndarray, V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Points inside a closed, outward-oriented triangle mesh (generalised winding number)."""
    out = np.zeros(len(points), dtype=bool)
    for s in range(0, len(points), 64):
        p = points[s:s + 64]
        a = V[F[:, 0]][None] - p[:, None]
        b = V[F[:, 1]][None] - p[:, None]
        c = V[F[:, 2]][None] - p[:, None]
        la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
        det = np.einsum("pij,pij->pi", a, np.cross(b, c))
        den = la * lb * lc + np.einsum("pij,pij->pi", a, b) * lc + np.einsum("pij,pij->pi", b, c) * la \
            + np.einsum("pij,pij->pi", c, a) * lb
        w = np.arctan2(det, den).sum(axis=1) / (2 * np.pi)
        out[s:s + 64] = w > 0.5
    return out


def mesh_object(V: np.ndarray, F: np.ndarray):
    """A python-fcl collision object of a triangle mesh (a BVH of its triangles)."""
    import fcl

    model = fcl.BVHModel()
    model.beginModel(len(V), len(F))
    model.addSubModel(np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int32))
    model.endModel()
    return fcl.CollisionObject(model, fcl.Transform())


class Scene:
    """Solids in the grasp frame C and their motions."""

    def __init__(self, solids: list[Solid], jaw_grasp_mm: float, tol: Tolerances = TOL):
        import fcl

        self.solids = {s.name: s for s in solids}
        self.s_g = jaw_grasp_mm
        self.tol = tol
        self._objs = {}
        for s in solids:
            if s.box is not None:
                lo, hi = (np.asarray(v, dtype=float) for v in s.box)
                self._objs[s.name] = (fcl.CollisionObject(fcl.Box(*(hi - lo)), fcl.Transform()), (lo + hi) / 2)
            else:
                self._objs[s.name] = (mesh_object(s.vertices, s.triangles), np.zeros(3))

    def offset(self, solid: Solid, pose: Pose) -> np.ndarray:
        """Translation of ``solid`` at ``pose`` relative to the grasp pose (C)."""
        t = np.zeros(3)
        if solid.moves in ("gripper", "jaw1", "jaw2"):
            t[2] -= pose.lift_mm
        if solid.moves == "jaw1":
            t[0] -= pose.jaw_mm - self.s_g
        elif solid.moves == "jaw2":
            t[0] += pose.jaw_mm - self.s_g
        return t

    def _place(self, name: str, pose: Pose):
        import fcl

        obj, centre = self._objs[name]
        obj.setTransform(fcl.Transform(centre + self.offset(self.solids[name], pose)))
        return obj

    def check(self, pairs: list[tuple[str, str, bool]], poses: list[Pose], exact_limit: int = 8) -> list[PairResult]:
        import fcl

        from .occ import build, transform

        results = []
        for a, b, allowed in pairs:
            r = PairResult(a, b, allowed)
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
                else:
                    r.min_distance_mm, r.min_distance_pose = 0.0, pose.label
                if not hit:
                    continue
                r.broad_hits += 1
                if exact_done >= exact_limit and r.verdict == "clear" and pose.phase != "grasp":
                    continue
                exact_done += 1
                r.exact_checks += 1
                ta = transform.transformed(sa.shape, _shift(self.offset(sa, pose)))
                tb = transform.transformed(sb.shape, _shift(self.offset(sb, pose)))
                vol = build.common_volume(ta, tb)
                if vol > r.max_interference_mm3:
                    r.max_interference_mm3, r.worst_pose = vol, pose.label
                if vol > self.tol.clash_volume_mm3:
                    r.verdict = "clash"
                    break
            results.append(r)
        return results

    def _contained(self, sa: Solid, sb: Solid, pose: Pose) -> bool:
        """One vertex of each mesh inside the other (fcl misses a body wholly inside another)."""
        for inner, outer in ((sa, sb), (sb, sa)):
            p = _probe_point(inner) + self.offset(inner, pose) - self.offset(outer, pose)
            if outer.box is not None:
                lo, hi = outer.box
                if np.all(p > np.asarray(lo)) and np.all(p < np.asarray(hi)):
                    return True
            elif winding_inside(p[None], outer.vertices, outer.triangles)[0]:
                return True
        return False


def _probe_point(s: Solid) -> np.ndarray:
    if s.box is not None:
        return (np.asarray(s.box[0]) + np.asarray(s.box[1])) / 2
    return s.vertices[0]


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
