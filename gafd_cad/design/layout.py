"""Finger layout: from a grasp pose to the parameters of both fingers (seed 4.3.1, 4.3.2).

Works on the workpiece's mesh in the grasp frame C (see :mod:`.pose`): the finger parts are
placed where the part leaves room, the jaws at the position that keeps the fingers straight
when the stroke allows it, and the gripper as low as the housing and jaws let it come, which
makes the fingers as short and light as the constraints allow.  Hands on a :class:`Layout`, or
raises :class:`~.pose.Infeasible` with the reason when no layout exists.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..arrange.gripper import Gripper
from ..kinds import GraspType, Mount
from ..options import DesignOptions
from ..tolerances import RULES
from .clip import PartMesh, free_offset
from .finger import BodyParams, FingerParams, PlateParams, TipParams
from .jaws import (
    attach_offset,
    bend,
    body_room,
    finger_length,
    gripper_boxes,
    plate,
    reserve,
)
from .pose import GraspPose, Infeasible

#: narrower tips tried, as fractions of the requested width, when the stroke is short
TIP_NARROWING = (0.75, 0.5)
#: imprint-depth reductions tried per tip width before narrowing the tips
DEPTH_STEPS = 8
#: offsets tried outwards from the contact before giving up the body's column
COLUMN_TRIES = 50


@dataclass(frozen=True)
class JawPlan:
    """Where one jaw's finger goes, in C (mm): what the layout decides before the jaw position.

    sigma : -1 jaw 1, +1 jaw 2; beta : the outward direction from the part along x (sigma for an
    external grasp, -sigma for an internal one); xc : the outermost contact on this finger;
    a : the free offset outwards from xc where the body's column starts; x_v : the column's centre
    line; yb : the body's plane; zc : where the body meets the tips; zc_top : the tips' top;
    ywin : the body column's window across; delta : the opening the tips need to pass the part.
    """

    sigma: float
    beta: float
    xc: float
    a: float
    x_v: float
    yb: float
    zc: float
    zc_top: float
    ywin: tuple[float, float]
    delta: float
    tips: tuple[TipParams, ...]
    bridges: tuple  # ([lo], [hi]) boxes joining the tips of a two-tip finger


@dataclass(frozen=True)
class Layout:
    """Both fingers' parameters and where the gripper stands (mm, C)."""

    fingers: tuple[FingerParams, ...]
    jaw_grasp_mm: float
    jaw_approach_mm: float
    standoff_mm: float
    opening_needed_mm: float
    tip: tuple[float, float, float]  # width, height, depth asked for
    section: tuple[float, float]  # body thickness, width
    gap_mm: float
    notes: tuple[str, ...] = ()  # what the layout could not do as asked (a vee kept as an imprint ...)

    def lengths(self, gripper: Gripper) -> list[float]:
        return [finger_length(gripper, f, self.standoff_mm, self.jaw_grasp_mm) for f in self.fingers]

    def boxes(self, gripper: Gripper):
        """The housing and jaw boxes at the grasp pose."""
        return gripper_boxes(gripper, self.jaw_grasp_mm, self.standoff_mm)

    def thinnest_mm(self, gripper: Gripper) -> float:
        """The thinnest feature of the fingers: the clash check's step is half of it."""
        w_t, h_t, _ = self.tip
        t_b, w_b = self.section
        return float(min(w_t, h_t, t_b, w_b, gripper.plate_thickness_mm))


def default_tip(size_mm: np.ndarray) -> tuple[float, float, float]:
    """Tip width, height and depth from the part's size (mm)."""
    s = float(np.median(size_mm))
    w = float(np.clip(RULES.tip_size_fraction * s, RULES.tip_width_min_mm, RULES.tip_width_max_mm))
    return w, w, float(np.clip(RULES.tip_depth_fraction * s, RULES.tip_depth_min_mm, RULES.tip_depth_max_mm))


def _free_column(mesh: PartMesh, iv, xc, beta, yb, z_top_of_tip, t_b, gap) -> float:
    """The first gap in the part's surface intervals, outwards from the contact, that is air
    (not the inside of a thick section between two surfaces)."""
    start = gap
    top = float(mesh.nodes[:, 2].min())
    for _ in range(COLUMN_TRIES):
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


def _plan_jaw(k: int, sigma: float, pose: GraspPose, gripper: Gripper, mesh: PartMesh, opts: DesignOptions,
              tip: tuple[float, float, float], t_b: float, w_b: float, avail: float) -> JawPlan:
    """Where jaw ``k``'s tips, bridge and body column go, and how far the jaw must open."""
    w_t, h_t, d_in = tip
    jaw, gap = gripper.jaw, opts.gap_mm
    table_limit = pose.table_z_C - gap
    C = pose.contacts_C[[i for i, j in enumerate(pose.jaw_of_contact) if j == k]]
    beta = sigma if pose.grasp_type != GraspType.INTERNAL else -sigma
    xc = float(C[:, 0].max() if beta > 0 else C[:, 0].min())  # the outermost contact on this finger
    ylo, yhi = float(C[:, 1].min() - w_t / 2), float(C[:, 1].max() + w_t / 2)
    zc_top = float(C[:, 2].min() - h_t / 2)
    zc_bot = float(min(C[:, 2].max() + h_t / 2, table_limit))
    if np.any(C[:, 2] + RULES.min_contact_above_table_mm >= table_limit):
        raise Infeasible(f"a contact of jaw {k} lies within {gap + RULES.min_contact_above_table_mm:g} mm of the table")
    yb = float(C[:, 1].mean())
    two = len(C) > 1
    if two:  # a bridge joins the two tips at their backs: it must clear the part between them
        ywin, zcol = (ylo - gap, yhi + gap), (-np.inf, zc_bot)
    else:  # the column (body, and for a closing mount the plate) above the tip
        col_w = max(w_b, jaw.face_size_mm[1] if jaw.mount == Mount.CLOSING else w_b)
        ywin, zcol = (yb - col_w / 2 - gap, yb + col_w / 2 + gap), (-np.inf, zc_top)
    iv = _to_xi(mesh.x_intervals(ywin, zcol), xc, beta)
    a = _free_column(mesh, iv, xc, beta, yb, zc_top, t_b, gap)
    back = a + t_b
    # the opening each fingertip needs to pass the part on the way down (and into the grasp);
    # when the stroke is short: a shallower imprint, then narrower tips
    backs = [float(back + beta * (xc - c[0])) for c in C]
    widths = {w_t, RULES.min_tip_width_mm} | {max(RULES.min_tip_width_mm, f * w_t) for f in TIP_NARROWING}
    for w_k in sorted(widths, reverse=True):
        tip_iv = [_to_xi(mesh.x_intervals((c[1] - w_k / 2 - gap, c[1] + w_k / 2 + gap),
                                          (-np.inf, min(c[2] + h_t / 2, table_limit))), c[0], beta) for c in C]
        d_k = d_in
        for _ in range(DEPTH_STEPS):
            delta = max(free_offset(t_iv, -d_k, b + d_k, gap) + d_k for t_iv, b in zip(tip_iv, backs))
            if delta <= avail or d_k <= RULES.min_imprint_depth_mm:
                break
            d_k = max(RULES.min_imprint_depth_mm, d_k - (delta - avail) - 0.05)
        if delta <= avail:
            break
    z_top = float(mesh.nodes[:, 2].min()) if opts.tip_to_part_top else None
    tips = tuple(TipParams(contact=C[i].tolist(), beta=beta, depth_in=d_k, back=backs[i], width=w_k, height=h_t,
                           z_limit=table_limit, clearance=opts.clearance_mm,
                           side_clearance=opts.side_clearance_mm,
                           chamfer=0.0 if opts.flat_tips else opts.position_error_mm,
                           z_top=z_top) for i in range(len(C)))
    bridges = ()
    if two:
        x0, x1 = sorted((xc + beta * a, xc + beta * back))
        bridges = ([[x0, ylo, zc_top], [x1, yhi, zc_bot]],)
    x_v = xc + beta * (a + t_b / 2)
    zc = float(C[:, 2].mean()) if not two else zc_top + t_b
    return JawPlan(sigma, beta, xc, a, x_v, yb, zc, zc_top, ywin, delta, tips, bridges)


def lay_out(pose: GraspPose, gripper: Gripper, mesh: PartMesh, part_size: np.ndarray, opts: DesignOptions,
            names=("finger_1", "finger_2")) -> Layout:
    """Parameters of both fingers, the jaw positions and the standoff for one grasp pose."""
    w_t, h_t, d_in = default_tip(part_size)
    tip = (opts.tip_width_mm or w_t, opts.tip_height_mm or h_t, 0.0 if opts.flat_tips else (opts.tip_depth_mm or d_in))
    jaw = gripper.jaw
    t_p = gripper.plate_thickness_mm
    if opts.section_mm:
        t_b, w_b = opts.section_mm
    else:
        # an approach mount's body leaves the plate beside the screw heads: no thicker than the room
        t_b = t_p if jaw.mount == Mount.CLOSING else min(max(RULES.body_min_thickness_mm,
                                                             RULES.body_face_fraction * jaw.face_size_mm[0]),
                                                         body_room(gripper))
        w_b = min(jaw.face_size_mm[1], max(tip[0], RULES.body_min_width_mm))
    gap = opts.gap_mm
    ext = pose.grasp_type != GraspType.INTERNAL
    keep = reserve(gripper, opts)
    plans = {k: _plan_jaw(k, sigma, pose, gripper, mesh, opts, tip, t_b, w_b, gripper.stroke_per_jaw_mm - keep)
             for k, sigma in ((1, -1.0), (2, 1.0))}

    # ---- jaw position at the grasp: straight fingers when the stroke allows
    if ext:
        span = float(np.ptp(pose.contacts_C[:, 0]))
        if span > gripper.max_span_mm:
            raise Infeasible(f"the contacts are {span:.1f} mm apart, wider than the {gripper.max_span_mm:g} mm the "
                             f"fingers can span with the jaws open: the stroke is too short")
    delta = max(p.delta for p in plans.values())
    s_lo, s_hi = jaw.position_closed_mm, jaw.position_open_mm
    rng = (s_lo + keep, s_hi - delta) if ext else (s_lo + delta, s_hi - keep)
    if rng[0] > rng[1]:
        need = delta + keep
        raise Infeasible(f"the fingers need {delta:.1f} mm of opening a jaw to pass the part and {keep:.1f} mm to "
                         f"squeeze, {need:.1f} mm against the jaw's stroke of {gripper.stroke_per_jaw_mm:g} mm: the "
                         f"stroke is too short ({_strokes_text(need)})")
    offs = {k: attach_offset(gripper, p.sigma, p.x_v, t_b) for k, p in plans.items()}
    ideal = [p.sigma * (p.x_v - offs[k]) for k, p in plans.items()]
    s_g = float(np.clip(np.mean(ideal), *rng))
    s_a = s_hi if ext else max(s_lo, s_g - delta - gap)
    if ext and jaw.path == "arc":  # a linkage's pads rise as they open: open no further than passing the part needs
        s_a = min(s_hi, s_g + delta + gap)

    if jaw.path == "arc" and abs(s_a - s_g) > 1e-9:  # the tips leave along the arc, not straight out
        for p in plans.values():
            dirs = _arc_directions(jaw, p.sigma, s_g, s_a)
            for t in p.tips:
                t.stroke_dir = dirs

    # ---- standoff h: the gripper as low as its housing, jaws and plates allow
    h = _standoff(gripper, mesh, pose, plans, offs, s_g, s_a, gap, t_b)

    fingers = []
    for k, p in plans.items():
        pl = plate(gripper, p.sigma, s_g, h, offs[k])
        path = _route(pl.exit, p, mesh, t_b, gap)
        body = BodyParams(path=path, y=p.yb, thickness=t_b, width=w_b, bend_radius=bend(t_b))
        fingers.append(FingerParams(name=names[k - 1], jaw=k, tips=list(p.tips), body=body,
                                    plate=PlateParams(lo=pl.lo.tolist(), hi=pl.hi.tolist(), holes=list(pl.holes),
                                                      blocks=[[list(lo), list(hi)] for lo, hi in pl.blocks]),
                                    mount_frame_C=pl.frame.tolist(), bridges=list(p.bridges)))
    if not ext:
        # the fingers close by (s_g - s_a) to enter the cavity: they must not meet on the way
        room = min(_inner_reach(f, 1.0 if f.jaw == 2 else -1.0, t_b) for f in fingers) - gap / 2
        if s_g - s_a > room:
            raise Infeasible(f"the cavity is too narrow for two fingers: they must close by {s_g - s_a:.1f} mm to "
                             f"clear its walls but meet after {max(room, 0):.1f} mm")
    length = max(finger_length(gripper, f, h, s_g) for f in fingers)
    if length > gripper.max_finger_length_mm:
        raise Infeasible(f"the fingers would be {length:.1f} mm long, more than the gripper's "
                         f"{gripper.max_finger_length_mm:g} mm: the housing must stay {h:.1f} mm above the contacts")
    return Layout(tuple(fingers), s_g, s_a, h, delta, tip, (t_b, w_b), gap)


def _arc_directions(jaw, sigma: float, s_g: float, s_a: float, n: int = 3) -> list:
    """Unit [x, z] directions from the tangent of the jaw's arc at the grasp to its chord towards the
    approach: a tip on the arc stays inside the wedge they span, so the shadows along them cover its path."""
    sgn = 1.0 if s_a > s_g else -1.0
    h = 1e-3
    tangent = np.array([sigma, (jaw.face_z_at(s_g + sgn * h) - jaw.face_z_at(s_g)) / h]) * np.array([sgn, 1.0])
    chord = np.array([sigma * (s_a - s_g), jaw.face_z_at(s_a) - jaw.face_z_at(s_g)])
    tangent, chord = tangent / np.linalg.norm(tangent), chord / np.linalg.norm(chord)
    out = []
    for w in np.linspace(0.0, 1.0, n):
        d = (1 - w) * tangent + w * chord
        out.append((d / np.linalg.norm(d)).round(9).tolist())
    return out


def _standoff(g: Gripper, mesh: PartMesh, pose: GraspPose, plans: dict, offs: dict, s_g: float, s_a: float,
              gap: float, t_b: float) -> float:
    need = []
    for s in (s_g, s_a):
        boxes = [(b.lo, b.hi) for b in gripper_boxes(g, s, 0.0)]
        for pl in (plate(g, p.sigma, s, 0.0, offs[k]) for k, p in plans.items()):
            boxes += [(pl.lo, pl.hi)] + [(np.asarray(lo), np.asarray(hi)) for lo, hi in pl.blocks]
        for lo, hi in boxes:
            top = mesh.top_z((lo[0] - gap, hi[0] + gap), (lo[1] - gap, hi[1] + gap))
            bottom = hi[2]
            if np.isfinite(top):
                need.append(bottom - top + gap)
            need.append(bottom - pose.table_z_C + gap)
    # the body leaves the plate no lower than the contacts, and high enough for its leg to pass
    # over the part when the jaw is not above the fingertip's column
    for k, p in plans.items():
        exit_pt = plate(g, p.sigma, s_g, 0.0, offs[k]).exit
        need.append(exit_pt[1] - p.zc)
        dx = abs(p.x_v - exit_pt[0])
        if dx > 0.05:
            lo, hi = sorted((exit_pt[0], p.x_v))
            top = mesh.top_z((lo - t_b / 2 - gap, hi + t_b / 2 + gap), p.ywin)
            if np.isfinite(top):  # the horizontal leg of _route must fit between plate and part
                need.append(exit_pt[1] + RULES.leg_drop_bends * bend(t_b) + t_b / 2 + gap - top)
    return float(max(need))


def _route(exit_pt, p: JawPlan, mesh: PartMesh, t_b: float, gap: float) -> list:
    """Lines of the body's path in the x-z plane: down from the plate, a 45 deg dog-leg to the
    tip's column when the jaw is not above it, down into the tip."""
    xs, zs = float(exit_pt[0]), float(exit_pt[1])
    xv, zt = float(p.x_v), float(p.zc)
    if zt <= zs + 1.0:  # the tip sits at the plate's end: a short straight link
        return [[xs, zs], [xv, zt + max(1.0, zs + 1.0 - zt)]] if abs(xs - xv) > 1e-6 else [[xs, zs], [xv, zs + 1.5]]
    dx = abs(xv - xs)
    if dx < 0.05:
        return [[xs, zs], [xv, zt]]
    r = bend(t_b)
    drop = RULES.leg_drop_bends
    top = mesh.top_z((min(xs, xv) - t_b / 2 - gap, max(xs, xv) + t_b / 2 + gap), p.ywin)
    if dx < drop * (0.5 * t_b + 0.5):
        # a jog shorter than two bends: one straight slanted run from the plate to the tip
        return [[xs, zs], [xv, zt]]
    # a 45 deg leg right below the plate, or a horizontal one when the slanted leg would dip
    # into the part; then straight down into the tip
    z1 = zs + drop * r
    z2 = z1 + dx
    if (np.isfinite(top) and z2 + t_b > top - gap) or z2 > zt - drop * r:
        z2 = z1
        if (np.isfinite(top) and z1 + t_b / 2 > top - gap + 1e-6) or z1 > zt - drop * r:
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


TRY_AUTO = ": give the gripper as auto to try every template"  # left out of the refusal when that is the run


def _strokes_text(need_mm: float) -> str:
    """The library's grippers whose jaws travel ``need_mm`` or more, for the stroke refusal."""
    fits = [(n, st) for n, st in _library_strokes() if st >= need_mm]
    if not fits:
        return "no template's jaws travel that far, but another gripper's jaws and fingers may need less" + TRY_AUTO
    return "the library's grippers that do: " + ", ".join(f"{n} ({st:g} mm)" for n, st in fits)


@lru_cache(maxsize=1)
def _library_strokes() -> tuple[tuple[str, float], ...]:
    """(template name, stroke a jaw) of the library's grippers, read once."""
    from ..arrange.gripper import available_grippers, load_gripper

    return tuple((n, load_gripper(n).stroke_per_jaw_mm) for n in available_grippers())
