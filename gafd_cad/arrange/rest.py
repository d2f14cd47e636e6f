"""How the part rests on a horizontal table: its stable poses and how likely each is.

trimesh's ``compute_stable_poses`` does the mechanics (Goldberg's quasi-static drop over the
faces of the convex hull: a hull face is stable when the centre of mass projects inside it, and
its probability is the share of orientations that topple onto it); it gets the part's
tessellation and the centre of mass OpenCascade computed.  This module turns its answer into
ways a part *lies*:

- hull faces on the same curved B-rep face at the same height of the centre of mass are one pose
  that rolls (a cylinder on its side is one pose, not the sixty facets of its tessellation);
- a pose with a tipping angle below ``RULES.rest_min_tip_deg`` (a disc on its rim) or a
  probability below ``RULES.rest_min_probability`` is left out, and the others' probabilities
  renormalised.

The tipping angle is atan(d / h): h the centre of mass's height over the table, d its projection's
distance to the nearest edge of the support polygon, or, for a pose that rolls on a line (a
cylinder's side), to the nearer end of that line.  A pose that rolls on a point (a sphere) has
no tipping angle.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import GeometryError, UsageError
from ..tolerances import RULES, TOL, DesignRules, Tolerances
from .sample import PointCloud


#: the resting hull faces of one curved contact that span more than this turn the part about an
#: axis: it rolls (the faces of a tessellation 0.35 rad coarse never span it at one contact)
ROLL_SPREAD_DEG = 30.0


@dataclass(frozen=True)
class RestPose:
    """One way the part lies on a table.

    up_W : (3,) unit vector in the part's (STEP) frame: the table's upward normal, the
        direction a gripper comes from above
    """

    index: int  # 1: the most likely
    up_W: np.ndarray
    probability: float
    table_height_mm: float  # the table plane's position along up_W (the part's lowest point)
    com_height_mm: float  # the centre of mass above the table
    tip_angle_deg: float | None  # None: rolls on a point
    rolls: bool  # on a curved face: free to roll about one or every horizontal axis
    face_ids: tuple[int, ...]  # the B-rep faces touching the table (S-n)
    #: (m, 3) the up vectors of the hull faces the pose stands or rolls on (m = 1 unless it rolls)
    family_W: np.ndarray | None = field(default=None, repr=False)

    def holds(self, up: np.ndarray, match_deg: float, step_deg: float) -> bool:
        """The part lies in this pose with ``up`` up (W): within ``match_deg`` of its up, or, for a
        pose that rolls, within a tessellation step ``step_deg`` of one of the faces it rolls over."""
        ups = self.family_W if self.rolls and self.family_W is not None else self.up_W[None]
        limit = max(match_deg, step_deg) if self.rolls else match_deg
        return bool(np.any(ups @ np.asarray(up, dtype=float) >= np.cos(np.radians(limit))))

    def describe(self) -> str:
        up = ", ".join(f"{v:+.3f}" for v in self.up_W)
        how = "rolls" if self.rolls else "stands"
        tip = f", tips over at {self.tip_angle_deg:.0f} deg" if self.tip_angle_deg is not None else ""
        faces = ", ".join(f"S-{f}" for f in self.face_ids[:4]) + (" ..." if len(self.face_ids) > 4 else "")
        return f"{100 * self.probability:.1f} %: up ({up}), {how} on {faces or 'edges'}{tip}"

    def to_dict(self) -> dict:
        return {"index": self.index, "probability": round(self.probability, 6), "up": self.up_W.round(6).tolist(),
                "table_height_mm": round(self.table_height_mm, 6), "com_height_mm": round(self.com_height_mm, 6),
                "tip_angle_deg": None if self.tip_angle_deg is None else round(self.tip_angle_deg, 3),
                "rolls": self.rolls, "faces": [f"S-{f}" for f in self.face_ids]}


def _plane_basis(n: np.ndarray) -> np.ndarray:
    a = np.eye(3)[int(np.argmin(np.abs(n)))]
    u = np.cross(n, a)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(n, u)])


def _support_margin(pts2: np.ndarray, c2: np.ndarray, size: float) -> tuple[float, np.ndarray | None]:
    """(d, line) for support points ``pts2`` (m, 2) and the centre of mass's projection ``c2``:
    d the distance from c2 to the support polygon's nearest edge (<= 0 outside); for a support
    that is a line, d along it to its nearer end and the line's direction; for a point, (0, None)."""
    from scipy.spatial import ConvexHull, QhullError

    centred = pts2 - pts2.mean(axis=0)
    if len(pts2) < 2 or np.ptp(centred, axis=0).max() < 1e-6 * size:
        return 0.0, None
    _, sv, vt = np.linalg.svd(centred, full_matrices=False)
    if len(pts2) < 3 or sv[1] < 1e-4 * size * np.sqrt(len(pts2)):
        t = vt[0]
        s = centred @ t
        cs = (c2 - pts2.mean(axis=0)) @ t
        return float(min(cs - s.min(), s.max() - cs)), t
    try:
        hull = ConvexHull(pts2)
    except QhullError:
        return 0.0, None
    # each facet's equation: normal . x + offset <= 0 inside
    return float(np.min(-(hull.equations[:, :2] @ c2 + hull.equations[:, 2]))), None


def _roll_axis(members: list[dict]) -> np.ndarray | None:
    """The axis a rolling pose turns about: normal to every member's up vector (a cylinder's
    axis), or its contact line's direction for one member; None when it rolls every way."""
    ups = np.array([m["up"] for m in members])
    if len(members) == 1:
        m = members[0]
        return None if m["line"] is None else m["basis"].T @ m["line"]
    _, sv, vt = np.linalg.svd(ups, full_matrices=False)
    if len(members) == 2 or sv[-1] < 0.05 * sv[0]:
        a = np.cross(ups[0], ups[1]) if len(members) == 2 else vt[-1]
        n = np.linalg.norm(a)
        return a / n if n > 1e-9 else None
    return None


def _along(m: dict, axis: np.ndarray, nodes: np.ndarray, com: np.ndarray) -> float:
    """How far the centre of mass lies inside the ends of a member's contact along ``axis``."""
    s = nodes[m["touching"]] @ axis
    c = float(com @ axis)
    return float(min(c - s.min(), s.max() - c))


def _planar_faces(cloud: PointCloud) -> set[int]:
    """The B-rep faces whose sampled normals all agree: planes."""
    out = set()
    for fid in np.unique(cloud.face_ids):
        n = cloud.normals[cloud.face_ids == fid]
        if np.all(n @ n[0] > 1.0 - 1e-6):
            out.add(int(fid))
    return out


def stable_poses(cloud: PointCloud, com_W: np.ndarray, rules: DesignRules = RULES,
                 tol: Tolerances = TOL) -> tuple[RestPose, ...]:
    """The part's resting poses on a horizontal table, most likely first."""
    import trimesh

    nodes, tris = cloud.mesh_nodes, cloud.mesh_triangles
    size = float(np.linalg.norm(np.ptp(nodes, axis=0)))
    com = np.asarray(com_W, dtype=float)
    try:
        # trimesh divides by zero on the hull's slivers and says so on stderr; the answer is whole
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            tm = trimesh.Trimesh(nodes, tris, process=True)
            transforms, probs = trimesh.poses.compute_stable_poses(tm, center_mass=com)
    except Exception as e:  # qhull or the topple graph on a degenerate mesh
        raise GeometryError(f"the part's resting poses could not be computed ({type(e).__name__}: {e})") from None
    if len(probs) == 0:
        raise GeometryError("the part has no resting pose on a plane (its convex hull is flat)")
    face_of = cloud.mesh_face_ids if cloud.mesh_face_ids is not None else np.zeros(len(nodes), dtype=int)
    normal_of = cloud.mesh_normals
    touch_tol = max(1e-3, 1e-5 * size)
    height_tol = max(0.02, 2e-3 * size)
    planar = _planar_faces(cloud)
    raw = []
    for T, p in zip(transforms, probs):
        up = np.linalg.inv(T[:3, :3]) @ np.array([0.0, 0.0, 1.0])
        up /= np.linalg.norm(up)
        h = nodes @ up
        low = float(h.min())
        touching = h - low < touch_tol
        # a face touches where it faces the table, within the tessellation's angular deflection
        # (a side face's edge on the table does not)
        facing = touching if normal_of is None else touching & (normal_of @ up < -np.cos(1.5 * tol.mesh_angular_rad))
        faces = frozenset(int(f) for f in face_of[facing])
        basis = _plane_basis(up)
        d, line = _support_margin(nodes[touching] @ basis.T, basis @ com, size)
        raw.append(dict(up=up, p=float(p), low=low, hcom=float(com @ up - low), faces=faces, d=d, line=line,
                        basis=basis, touching=touching))
    # one pose per curved face and height: union-find over the hull faces
    parent = list(range(len(raw)))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    on_face: dict[int, list[int]] = {}
    for i, a in enumerate(raw):
        for f in a["faces"] - planar:
            on_face.setdefault(f, []).append(i)
    for members in on_face.values():  # by height: neighbours within the tolerance join
        members.sort(key=lambda i: raw[i]["hcom"])
        for i, j in zip(members, members[1:]):
            if raw[j]["hcom"] - raw[i]["hcom"] < height_tol:
                parent[root(j)] = root(i)
    # ... and the groups that roll about one axis at one height are one (a cylinder whose side
    # is two half-faces rolls from one onto the other)
    axes = {}
    for r in {root(i) for i in range(len(raw))}:
        members = [raw[i] for i in range(len(raw)) if root(i) == r]
        if len(members) > 1:
            axes[r] = _roll_axis(members)
    for r1, a1 in axes.items():
        for r2, a2 in axes.items():
            if (r1 < r2 and a1 is not None and a2 is not None and abs(a1 @ a2) > np.cos(np.radians(2.0))
                    and abs(raw[r1]["hcom"] - raw[r2]["hcom"]) < height_tol):
                parent[root(r2)] = root(r1)
    groups: dict[int, list[dict]] = {}
    for i, a in enumerate(raw):
        groups.setdefault(root(i), []).append(a)
    poses = []
    for members in groups.values():
        best = max(members, key=lambda m: m["p"])
        # it rolls when the hull faces of one curved contact turn it by more than a tessellation
        # step (a cylinder's side), or its one contact on a curved face is a line
        spread = max(float(np.degrees(np.arccos(np.clip(m["up"] @ best["up"], -1.0, 1.0)))) for m in members)
        rolls = spread > ROLL_SPREAD_DEG or (len(members) == 1 and bool(best["faces"] - planar)
                                              and best["line"] is not None)
        if rolls:
            axis = _roll_axis(members)
            tip = None
            if axis is not None:  # rolls about one axis: it tips over the nearer end of its contact line
                tip = float(np.degrees(np.arctan2(max(min(_along(m, axis, nodes, com) for m in members),
                                                      0.0), best["hcom"])))
        else:
            tip = float(np.degrees(np.arctan2(max(best["d"], 0.0), best["hcom"])))
        faces = frozenset().union(*(m["faces"] for m in members))
        poses.append((sum(m["p"] for m in members), best, rolls, tip, tuple(sorted(faces)),
                      np.array([m["up"] for m in members])))
    kept = [q for q in poses if q[0] >= rules.rest_min_probability and (q[3] is None or q[3] >= rules.rest_min_tip_deg)]
    if not kept:
        kept = [max(poses, key=lambda q: q[0])]  # nothing dependable: the likeliest, whatever it is
    total = sum(q[0] for q in kept)
    kept.sort(key=lambda q: -q[0])
    return tuple(RestPose(i + 1, b["up"], p / total, b["low"], b["hcom"], tip, rolls, faces, family)
                 for i, (p, b, rolls, tip, faces, family) in enumerate(kept))


def parse_rest(text: str) -> tuple[str, int]:
    """``model`` -> ("model", 0); ``stable`` -> ("stable", 1); ``stable:I`` -> ("stable", I)."""
    t = text.strip().lower()
    if t == "model":
        return "model", 0
    if t == "stable":
        return "stable", 1
    if t.startswith("stable:"):
        try:
            i = int(t.split(":", 1)[1])
        except ValueError:
            i = 0
        if i >= 1:
            return "stable", i
    raise UsageError(f"--rest must be model, stable or stable:I with I = 1, 2 ... (the I-th most likely pose), "
                     f"got {text!r}")


def choose(poses: tuple[RestPose, ...], index: int) -> RestPose:
    if index > len(poses):
        raise UsageError(f"--rest stable:{index}: the part has {len(poses)} resting pose(s); "
                         + "; ".join(f"stable:{p.index} {p.describe()}" for p in poses))
    return poses[index - 1]
