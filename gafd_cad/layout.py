"""Finger layout: from a grasp pose to the parameters of both fingers (seed 4.3.1, 4.3.2).

Works on the workpiece's mesh in the grasp frame C (see :mod:`gafd_cad.pose`): the finger
parts are placed where the part leaves room, the jaws at the position that keeps the fingers
straight when the stroke allows it, and the gripper as low as the housing and jaws let it
come, which makes the fingers as short and light as the constraints allow.  Raises
:class:`~gafd_cad.pose.Infeasible` with the reason when no layout exists.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import Gripper
from .finger import BodyParams, FingerParams, HoleParams, PlateParams, TipParams
from .pose import GraspPose, Infeasible


@dataclass(frozen=True)
class DesignOptions:
    tip_width_mm: float | None = None  # along y (across the closing axis); default from the part's size
    tip_height_mm: float | None = None  # along the approach
    tip_depth_mm: float | None = None  # how far the tip block reaches into the part side of the contact
    clearance_mm: float = 0.0  # offset of the imprint (0: the exact contour)
    position_error_mm: float = 1.0  # lead-in chamfers let the part self-centre within this error
    section_mm: tuple[float, float] | None = None  # body (thickness, width)
    gap_mm: float = 1.0  # free space kept between the fingers and anything they must not touch
    jaw_reserve_mm: float = 1.0  # stroke kept in hand beyond the grasp (the jaws must still squeeze)
    tip_to_part_top: bool = False  # the tip blocks stop at the part's top (envelope blocks)


BIG = 1e6  # stands in for an unbounded side of a slab (mm)


def clip_range(tri: np.ndarray, a: int, ab: tuple, b: int, bb: tuple, o: int):
    """Range of coordinate ``o`` over each triangle clipped to the slab ab[0] <= p_a <= ab[1],
    bb[0] <= p_b <= bb[1] (exact: vertices, edge/plane crossings and the slab's corner lines).

    tri : (m, 3, 3).  Returns lo, hi (m,) and valid (m,) (False: the triangle misses the slab).
    """
    with np.errstate(all="ignore"):
        return _clip_range(tri, a, ab, b, bb, o)


def _clip_range(tri, a, ab, b, bb, o):
    a0, a1 = (np.clip(v, -BIG, BIG) for v in ab)
    b0, b1 = (np.clip(v, -BIG, BIG) for v in bb)
    eps = 1e-9
    vals, oks = [], []

    def inside(pa, pb):
        return (pa >= a0 - eps) & (pa <= a1 + eps) & (pb >= b0 - eps) & (pb <= b1 + eps)

    for k in range(3):
        v = tri[:, k]
        vals.append(v[:, o])
        oks.append(inside(v[:, a], v[:, b]))
    for k in range(3):
        p, q = tri[:, k], tri[:, (k + 1) % 3]
        d = q - p
        for ax, level in ((a, a0), (a, a1), (b, b0), (b, b1)):
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (level - p[:, ax]) / d[:, ax]
            ok = np.isfinite(t) & (t >= -eps) & (t <= 1 + eps)
            pt = p + np.clip(np.nan_to_num(t), 0, 1)[:, None] * d
            vals.append(pt[:, o])
            oks.append(ok & inside(pt[:, a], pt[:, b]))
    # the slab's corner lines (parallel to o) through the triangle
    P0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    det = e1[:, a] * e2[:, b] - e1[:, b] * e2[:, a]
    for la in (a0, a1):
        for lb in (b0, b1):
            ra, rb = la - P0[:, a], lb - P0[:, b]
            with np.errstate(divide="ignore", invalid="ignore"):
                u = (ra * e2[:, b] - rb * e2[:, a]) / det
                w = (e1[:, a] * rb - e1[:, b] * ra) / det
            ok = (np.abs(det) > 1e-12) & (u >= -eps) & (w >= -eps) & (u + w <= 1 + eps)
            vals.append(P0[:, o] + np.nan_to_num(u) * e1[:, o] + np.nan_to_num(w) * e2[:, o])
            oks.append(ok)
    V = np.column_stack(vals)
    K = np.column_stack(oks)
    valid = K.any(axis=1)
    lo = np.where(K, V, np.inf).min(axis=1)
    hi = np.where(K, V, -np.inf).max(axis=1)
    return lo, hi, valid


class PartMesh:
    """The workpiece's triangles (and solid) in C, with exact window queries."""

    def __init__(self, nodes_C: np.ndarray, triangles: np.ndarray, solid_C=None):
        self.tri = nodes_C[triangles]
        self.lo = self.tri.min(axis=1)
        self.hi = self.tri.max(axis=1)
        self.nodes = nodes_C
        self.solid = solid_C

    def _near(self, ax, rng, bx, brng):
        return (self.hi[:, ax] >= rng[0]) & (self.lo[:, ax] <= rng[1]) & (self.hi[:, bx] >= brng[0]) \
            & (self.lo[:, bx] <= brng[1])

    def x_intervals(self, y, z) -> np.ndarray:
        """x-ranges of the part's surface inside the band y0..y1, z0..z1."""
        m = self._near(1, y, 2, z)
        lo, hi, ok = clip_range(self.tri[m], 1, y, 2, z, 0)
        return np.column_stack([lo[ok], hi[ok]])

    def top_z(self, x: tuple[float, float], y: tuple[float, float]) -> float:
        """Highest point (smallest z) of the part over the footprint, +inf if none."""
        m = self._near(0, x, 1, y)
        if not m.any():
            return np.inf
        lo, hi, ok = clip_range(self.tri[m], 0, x, 1, y, 2)
        return float(lo[ok].min()) if ok.any() else np.inf

    def inside(self, pts: np.ndarray) -> np.ndarray:
        """Points in the part's material (exact classification when the solid is known)."""
        if self.solid is None:
            return np.zeros(len(pts), dtype=bool)
        from .occ import topo

        return topo.classify(self.solid, pts) >= 0


def free_offset(intervals_xi: np.ndarray, start: float, length: float, gap: float) -> float:
    """Smallest a >= start with [a, a + length] at least ``gap`` away from every interval."""
    if len(intervals_xi) == 0:
        return start
    iv = intervals_xi[np.argsort(intervals_xi[:, 0])]
    a = start
    for _ in range(len(iv) + 1):
        hit = (iv[:, 0] - gap < a + length) & (iv[:, 1] + gap > a)
        if not hit.any():
            return a
        a = float(iv[hit, 1].max() + gap)
    return a


def _free_column(mesh: PartMesh, iv, xc, beta, yb, z_top_of_tip, t_b, gap) -> float:
    """The first gap in the part's surface intervals, outwards from the contact, that is air
    (not the inside of a thick section between two surfaces)."""
    start = gap
    top = float(mesh.nodes[:, 2].min())
    for _ in range(50):
        a = free_offset(iv, start, t_b, gap)
        x = xc + beta * (a + t_b / 2)
        zs = np.linspace(top, z_top_of_tip, 6)[1:] if z_top_of_tip > top else np.array([z_top_of_tip])
        pts = np.column_stack([np.full(len(zs), x), np.full(len(zs), yb), zs])
        if not mesh.inside(pts).any():
            return a
        start = a + t_b / 2
    raise Infeasible("no free room next to the contact for the finger body")


def _to_xi(intervals_x: np.ndarray, xc: float, beta: float) -> np.ndarray:
    a = beta * (intervals_x - xc)
    return np.sort(a, axis=1)


def default_tip(size_mm: np.ndarray) -> tuple[float, float, float]:
    """Tip width, height and depth from the part's size (mm)."""
    s = float(np.median(size_mm))
    w = float(np.clip(0.3 * s, 6.0, 16.0))
    return w, w, float(np.clip(0.1 * s, 2.0, 5.0))


def lay_out(pose: GraspPose, gripper: Gripper, mesh: PartMesh, part_size: np.ndarray, opts: DesignOptions,
            names=("finger_1", "finger_2")) -> dict:
    """Parameters of both fingers, the jaw positions and the standoff for one grasp pose."""
    w_t, h_t, d_in = default_tip(part_size)
    w_t = opts.tip_width_mm or w_t
    h_t = opts.tip_height_mm or h_t
    d_in = opts.tip_depth_mm or d_in
    jaw = gripper.jaw
    t_p = gripper.plate_thickness_mm
    if opts.section_mm:
        t_b, w_b = opts.section_mm
    else:
        t_b = t_p if jaw.mount == "closing" else max(5.0, 0.5 * jaw.face_size_mm[0])
        w_b = min(jaw.face_size_mm[1], max(w_t, 8.0))
    gap = opts.gap_mm
    ext = pose.grasp_type != "internal"
    table_limit = pose.table_z_C - gap

    # ---- per jaw: where the tip's back and the body go, and how far the jaw must open
    per_jaw = {}
    avail = gripper.stroke_per_jaw_mm - max(opts.jaw_reserve_mm, 0.02 * gripper.stroke_per_jaw_mm)
    for k, sigma in ((1, -1.0), (2, 1.0)):
        idx = [i for i, j in enumerate(pose.jaw_of_contact) if j == k]
        C = pose.contacts_C[idx]
        beta = sigma if ext else -sigma
        xc = float(C[:, 0].max() if beta > 0 else C[:, 0].min())  # the outermost contact on this finger
        ylo, yhi = float(C[:, 1].min() - w_t / 2), float(C[:, 1].max() + w_t / 2)
        zc_top = float(C[:, 2].min() - h_t / 2)
        zc_bot = float(min(C[:, 2].max() + h_t / 2, table_limit))
        if np.any(C[:, 2] + 0.5 >= table_limit):
            raise Infeasible(f"a contact of jaw {k} lies within {gap + 0.5:g} mm of the table")
        yb = float(C[:, 1].mean())
        two = len(C) > 1
        if two:  # a bridge joins the two tips at their backs: it must clear the part between them
            ywin, zcol = (ylo - gap, yhi + gap), (-np.inf, zc_bot)
        else:  # the column (body, and for a closing mount the plate) above the tip
            col_w = max(w_b, jaw.face_size_mm[1] if jaw.mount == "closing" else w_b)
            ywin, zcol = (yb - col_w / 2 - gap, yb + col_w / 2 + gap), (-np.inf, zc_top)
        iv = _to_xi(mesh.x_intervals(ywin, zcol), xc, beta)
        a = _free_column(mesh, iv, xc, beta, yb, zc_top, t_b, gap)
        back = a + t_b
        # the opening each fingertip needs to pass the part on the way down (and into the grasp);
        # when the stroke is short: a shallower imprint (down to 0.5 mm), then narrower tips
        backs = [float(back + beta * (xc - c[0])) for c in C]
        for w_k in sorted({w_t, max(4.0, 0.75 * w_t), max(4.0, 0.5 * w_t), 4.0}, reverse=True):
            tip_iv = [_to_xi(mesh.x_intervals((c[1] - w_k / 2 - gap, c[1] + w_k / 2 + gap),
                                              (-np.inf, min(c[2] + h_t / 2, table_limit))), c[0], beta) for c in C]
            d_k = d_in
            for _ in range(8):
                delta = max(free_offset(t_iv, -d_k, b + d_k, gap) + d_k for t_iv, b in zip(tip_iv, backs))
                if delta <= avail or d_k <= 0.5:
                    break
                d_k = max(0.5, d_k - (delta - avail) - 0.05)
            if delta <= avail:
                break
        z_top = float(mesh.nodes[:, 2].min()) if opts.tip_to_part_top else None
        tips = [TipParams(contact=C[i].tolist(), beta=beta, depth_in=d_k, back=backs[i], width=w_k, height=h_t,
                          z_limit=table_limit, clearance=opts.clearance_mm, chamfer=opts.position_error_mm,
                          z_top=z_top)
                for i in range(len(C))]
        bridges = []
        if two:
            x0, x1 = sorted((xc + beta * a, xc + beta * back))
            bridges.append([[x0, ylo, zc_top], [x1, yhi, zc_bot]])
        x_v = xc + beta * (a + t_b / 2)
        per_jaw[k] = dict(sigma=sigma, beta=beta, xc=xc, tips=tips, x_v=x_v, delta=delta, yb=yb,
                          zc=float(C[:, 2].mean()) if not two else zc_top + t_b, zc_top=zc_top,
                          ywin=ywin, a=a, bridges=bridges)

    # ---- jaw position at the grasp: straight fingers when the stroke allows
    if ext:
        span = float(np.ptp(pose.contacts_C[:, 0]))
        open_span = 2.0 * (jaw.position_open_mm + t_p)
        if span > open_span:
            raise Infeasible(f"the contacts are {span:.1f} mm apart, wider than the {2 * jaw.position_open_mm:g} mm the "
                             f"jaws open (the fingers may reach {t_p:g} mm past each jaw): the stroke is too short")
    delta = max(p["delta"] for p in per_jaw.values())
    s_lo, s_hi = jaw.position_closed_mm, jaw.position_open_mm
    reserve = max(opts.jaw_reserve_mm, 0.02 * gripper.stroke_per_jaw_mm)
    if ext:
        rng = (s_lo + reserve, s_hi - delta)
    else:
        rng = (s_lo + delta, s_hi - reserve)
    if rng[0] > rng[1]:
        raise Infeasible(f"the fingers need {delta:.1f} mm of opening to pass the part and {reserve:.1f} mm to "
                         f"squeeze; the jaw's stroke of {gripper.stroke_per_jaw_mm:g} mm is too short")
    offs = {k: _attach_offset(gripper, p["sigma"], p["x_v"], t_b) for k, p in per_jaw.items()}
    ideal = [p["sigma"] * (p["x_v"] - offs[k]) for k, p in per_jaw.items()]
    s_g = float(np.clip(np.mean(ideal), *rng))
    s_a = s_hi if ext else max(s_lo, s_g - delta - gap)

    # ---- standoff h: the gripper as low as its housing, jaws and plates allow
    h = _standoff(gripper, mesh, pose, per_jaw, offs, s_g, s_a, gap, t_b)

    fingers = []
    for k, p in per_jaw.items():
        sigma = p["sigma"]
        plate, frame, exit_pt, holes = _plate(gripper, sigma, s_g, h, offs[k])
        path = _route(exit_pt, p, mesh, t_b, w_b, gap)
        body = BodyParams(path=path, y=p["yb"], thickness=t_b, width=w_b, bend_radius=_bend(t_b))
        fingers.append(FingerParams(name=names[k - 1], jaw=k, tips=p["tips"], body=body,
                                    plate=PlateParams(lo=plate[0].tolist(), hi=plate[1].tolist(), holes=holes),
                                    mount_frame_C=frame.tolist(), bridges=p["bridges"]))
    if not ext:
        # the fingers close by (s_g - s_a) to enter the cavity: they must not meet on the way
        room = min(_inner_reach(f, 1.0 if f.jaw == 2 else -1.0, t_b) for f in fingers) - gap / 2
        if s_g - s_a > room:
            raise Infeasible(f"the cavity is too narrow for two fingers: they must close by {s_g - s_a:.1f} mm to "
                             f"clear its walls but meet after {max(room, 0):.1f} mm")
    length = max(_finger_length(gripper, f, h) for f in fingers)
    if length > gripper.max_finger_length_mm:
        raise Infeasible(f"the fingers would be {length:.1f} mm long, more than the gripper's "
                         f"{gripper.max_finger_length_mm:g} mm: the housing must stay {h:.1f} mm above the contacts")
    return dict(fingers=fingers, jaw_grasp_mm=s_g, jaw_approach_mm=s_a, standoff_mm=h, opening_needed_mm=delta,
                tip=(w_t, h_t, d_in), section=(t_b, w_b), gap_mm=gap)


def _attach_offset(g: Gripper, sigma: float, x_v: float, t: float) -> float:
    """Where along the closing axis (C's x) the body leaves the plate, relative to the jaw's
    face centre.  A closing mount: the plate's mid-thickness.  An approach mount: the point
    nearest the face centre whose body section (thickness ``t``) clears the screw heads and
    dowels, on the tip's side when there is a choice."""
    jaw = g.jaw
    if jaw.mount == "closing":
        return -sigma * g.plate_thickness_mm / 2
    half = jaw.face_size_mm[0] / 2 - t / 2
    blocked = []
    for pat in (g.screws, g.dowels):
        if pat.count == 0:
            continue
        r = max(pat.diameter_mm, pat.counterbore_diameter_mm) / 2
        xs = pat.offsets() if pat.along == "closing" else [0.0]
        blocked += [(x - r, x + r) for x in xs]
    cands = np.linspace(-half, half, 41)
    ok = [float(c) for c in cands if all(c + t / 2 <= lo or c - t / 2 >= hi for lo, hi in blocked)]
    if not ok:
        return 0.0
    side = np.sign(x_v - sigma * 0.5 * (jaw.position_closed_mm + jaw.position_open_mm)) or 1.0
    return min(ok, key=lambda c: (round(abs(c), 6), -side * c))


def _plate(g: Gripper, sigma: float, s: float, h: float, off: float):
    """Plate box, the mounting frame, the body's exit point and the holes, all in C."""
    jaw = g.jaw
    t_p = g.plate_thickness_mm
    fz = jaw.face_z_mm - h
    if jaw.mount == "approach":
        fx, fy = jaw.face_size_mm
        lo = np.array([sigma * s - fx / 2, -fy / 2, fz])
        hi = np.array([sigma * s + fx / 2, fy / 2, fz + t_p])
        origin = np.array([sigma * s, 0.0, fz])
        zj, xj = np.array([0, 0, 1.0]), np.array([-sigma, 0, 0.0])
        exit_pt = np.array([sigma * s + off, fz + t_p - 0.5])
        first_dir, axis = "closing", zj
    else:
        fa, fy = jaw.face_size_mm
        x_face = sigma * s
        x_in = sigma * (s - t_p)
        lo = np.array([min(x_face, x_in), -fy / 2, fz - fa / 2])
        hi = np.array([max(x_face, x_in), fy / 2, fz + fa / 2])
        origin = np.array([x_face, 0.0, fz])
        zj, xj = np.array([-sigma, 0, 0.0]), np.array([0, 0, 1.0])
        exit_pt = np.array([sigma * (s - t_p / 2), fz + fa / 2 - 0.5])
        first_dir, axis = "approach", zj
    yj = np.cross(zj, xj)
    frame = np.eye(4)
    frame[:3, 0], frame[:3, 1], frame[:3, 2], frame[:3, 3] = xj, yj, zj, origin
    holes = []
    for kind, pat in (("screw", g.screws), ("dowel", g.dowels)):
        for o in pat.offsets() if pat.count else []:
            if pat.along == "across":
                c = origin + np.array([0, o, 0])
            elif first_dir == "closing":
                c = origin + np.array([o, 0, 0])
            else:
                c = origin + np.array([0, 0, o])
            holes.append(HoleParams(kind=kind, centre=c.tolist(), axis=axis.tolist(), diameter=pat.diameter_mm,
                                    depth=t_p, counterbore_diameter=pat.counterbore_diameter_mm if kind == "screw" else 0.0,
                                    counterbore_depth=pat.counterbore_depth_mm if kind == "screw" else 0.0,
                                    size=pat.size))
    return (lo, hi), frame, exit_pt, holes


def _gripper_boxes(g: Gripper, s: float, h: float):
    """Housing and jaw boxes in C for jaw position ``s`` and standoff ``h``."""
    jaw = g.jaw
    hc = np.array(g.housing_center_mm) - np.array([0, 0, h])
    hs = np.array(g.housing_size_mm)
    boxes = [("housing", hc - hs / 2, hc + hs / 2)]
    bx, by, bz = jaw.body_size_mm
    fz = jaw.face_z_mm - h
    for k, sigma in ((1, -1.0), (2, 1.0)):
        if jaw.mount == "approach":
            lo = np.array([sigma * s - bx / 2, -by / 2, fz - bz])
            hi = np.array([sigma * s + bx / 2, by / 2, fz])
        else:
            x0, x1 = sorted((sigma * s, sigma * (s + bx)))
            lo = np.array([x0, -by / 2, fz - bz / 2])
            hi = np.array([x1, by / 2, fz + bz / 2])
        boxes.append((f"jaw_{k}", lo, hi))
    return boxes


def _standoff(g: Gripper, mesh: PartMesh, pose: GraspPose, per_jaw, offs, s_g, s_a, gap, t_b) -> float:
    need = []
    for s in (s_g, s_a):
        boxes = _gripper_boxes(g, s, 0.0)
        for k, p in per_jaw.items():
            (lo, hi), _, _, _ = _plate(g, p["sigma"], s, 0.0, offs[k])
            boxes.append((f"plate_{k}", lo, hi))
        for name, lo, hi in boxes:
            top = mesh.top_z((lo[0] - gap, hi[0] + gap), (lo[1] - gap, hi[1] + gap))
            bottom = hi[2]
            if np.isfinite(top):
                need.append(bottom - top + gap)
            need.append(bottom - pose.table_z_C + gap)
    # the body leaves the plate no lower than the contacts, and high enough for its leg to pass
    # over the part when the jaw is not above the fingertip's column
    for k, p in per_jaw.items():
        _, _, exit_pt, _ = _plate(g, p["sigma"], s_g, 0.0, offs[k])
        need.append(exit_pt[1] - p["zc"])
        dx = abs(p["x_v"] - exit_pt[0])
        if dx > 0.05:
            lo, hi = sorted((exit_pt[0], p["x_v"]))
            top = mesh.top_z((lo - t_b / 2 - gap, hi + t_b / 2 + gap), p["ywin"])
            if np.isfinite(top):  # the horizontal leg of _route must fit between plate and part
                need.append(exit_pt[1] + LEG_DROP * _bend(t_b) + t_b / 2 + gap - top)
    return float(max(need))


#: the first straight run below the plate, in bend radii (a 90 deg bend needs 1 / 0.45 of its radius)
LEG_DROP = 2.3


def _bend(t_b: float) -> float:
    """Bend radius of the body's path: twice the half thickness, at least 3 mm."""
    return max(t_b, 3.0)


def _route(exit_pt, p, mesh: PartMesh, t_b, w_b, gap):
    """Lines of the body's path in the x-z plane: down from the plate, a 45 deg dog-leg to the
    tip's column when the jaw is not above it, down into the tip."""
    xs, zs = float(exit_pt[0]), float(exit_pt[1])
    xv, zt = float(p["x_v"]), float(p["zc"])
    if zt <= zs + 1.0:  # the tip sits at the plate's end: a short straight link
        return [[xs, zs], [xv, zt + max(1.0, zs + 1.0 - zt)]] if abs(xs - xv) > 1e-6 else [[xs, zs], [xv, zs + 1.5]]
    dx = abs(xv - xs)
    if dx < 0.05:
        return [[xs, zs], [xv, zt]]
    r = _bend(t_b)
    ywin = p["ywin"]
    top = mesh.top_z((min(xs, xv) - t_b / 2 - gap, max(xs, xv) + t_b / 2 + gap), ywin)
    if dx < LEG_DROP * (0.5 * t_b + 0.5):
        # a jog shorter than two bends: one straight slanted run from the plate to the tip
        return [[xs, zs], [xv, zt]]
    # a 45 deg leg right below the plate, or a horizontal one when the slanted leg would dip
    # into the part; then straight down into the tip
    z1 = zs + LEG_DROP * r
    z2 = z1 + dx
    if (np.isfinite(top) and z2 + t_b > top - gap) or z2 > zt - LEG_DROP * r:
        z2 = z1
        if (np.isfinite(top) and z1 + t_b / 2 > top - gap + 1e-6) or z1 > zt - LEG_DROP * r:
            raise Infeasible("no route for the finger body over the part between the jaw and the fingertip")
    return [[xs, zs], [xs, z1], [xv, z2], [xv, zt]]


def _inner_reach(f: FingerParams, sigma: float, t_b: float) -> float:
    """How close the finger of the jaw on side ``sigma`` comes to the gripper's axis (sigma x, min)."""
    xs = [f.plate.lo[0], f.plate.hi[0]]
    for t in f.tips:
        lo, hi = t.box()
        xs += [lo[0], hi[0]]
    for lo, hi in f.bridges:
        xs += [lo[0], hi[0]]
    if f.body is not None:
        xs += [x + d for x, _ in f.body.path for d in (-t_b / 2, t_b / 2)]
    return float(min(sigma * x for x in xs))


def _finger_length(g: Gripper, f: FingerParams, h: float) -> float:
    """From the mounting face (its centre for a closing mount) along the approach to the farthest tip."""
    face_z = g.jaw.face_z_mm - h
    bottom = max(t.box()[1][2] for t in f.tips)
    return float(bottom - face_z)
