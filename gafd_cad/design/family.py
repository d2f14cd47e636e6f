"""One finger pair for several workpieces (the seed's third future-work item: fingers that grasp
multi-objects).

Each part comes with its own clash-free design (its grasp set, its pose in its grasp frame C_i,
its tips).  The family's first part is the reference: its plate, body and mounting frames are
the shared fingers', in its frame C_0.  Every other part i is placed against the same fingers:

- its jaws stand ``d_i`` further out than the reference's (``s_i = s_0 + d_i``), ``d_i`` chosen so
  that its contacts meet the reference's tip faces (the mean over both fingers of each finger's
  contacts, along the closing axis);
- its grasp frame is moved by ``v_i = (0, dy_i, dz_i)`` relative to the hand: ``dz_i`` brings its
  contacts to the reference's height along the approach (the robot picks it that much higher or
  lower), ``dy_i`` is 0 when the parts share one tip region (``overlaid``) or puts it beside the
  parts before it, along the jaw's width (``side by side``).

In finger k's coordinates (C_0) part i sits at ``part_C_i + v_i - sigma_k d_i x``.  Each finger's
tips are the union of every part's tips placed so, joined behind their contact faces by one block,
minus every part (grown by the clearance) and every part's shadow along the stroke at every tip.
Each part then gets the shared fingers in its own moved frame C_i' (a :class:`~.loop.Design` the
output and verification stages take as they are) and the checks a single design passes: the
stroke, the finger length, the clash check over its own approach and stroke, the beam check, and
its contacts on the finger (within the clearance + ``CONTACT_TOL_MM``: another part's imprint must
not have cut them away).  Anything failed raises :class:`~.pose.Infeasible` naming the part.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..kinds import GraspType, Verdict
from ..tolerances import RULES, TOL, Tolerances
from . import clash, interface
from .finger import Built, FingerParams, PlateParams, TipParams, grown
from .finger import build as build_finger
from .pose import Infeasible

#: a contact lies on the finger when the finger's surface passes this close to it (beyond the clearance)
CONTACT_TOL_MM = 0.05
#: air between two parts placed side by side along the jaw's width (mm, beyond the clearances)
SIDE_GAP_MM = 3.0
MODES = ("overlaid", "side by side")


@dataclass(frozen=True)
class Member:
    """A part of the family with its own clash-free design (``design``: a :class:`~.loop.Design`)."""

    name: str
    arr: object  # Arrangement
    design: object
    score: float  # its set's robust score (or epsilon): the family keeps the best worst part


@dataclass(frozen=True)
class Placement:
    d_mm: float  # the jaw position beyond the reference's (s_i - s_0)
    shift_C: tuple[float, float, float]  # v_i: C_i -> C_i'

    def to_dict(self) -> dict:
        return {"jaw_offset_mm": round(self.d_mm, 4), "frame_shift_mm": [round(float(x), 4) for x in self.shift_C]}


@dataclass(frozen=True)
class Shared:
    mode: str
    placements: tuple[Placement, ...]
    designs: tuple  # each part's Design with the shared fingers, in its moved frame
    volume_mm3: float  # both shared fingers
    separate_volume_mm3: float  # the members' own fingers, summed


def _sigma(jaw: int) -> float:
    return -1.0 if jaw == 1 else 1.0


def _contacts_x(f: FingerParams) -> float:
    return float(np.mean([t.contact[0] for t in f.tips]))


def placements(members: list[Member], mode: str, clearance: float) -> list[Placement]:
    """Where each part sits against the reference's fingers (see the module's text)."""
    ref = members[0].design
    z_ref = float(np.mean([t.contact[2] for f in ref.layout.fingers for t in f.tips]))
    y_hi = float(np.max(ref.pose.to_C(members[0].arr.cloud.mesh_nodes)[:, 1]))
    out = [Placement(0.0, (0.0, 0.0, 0.0))]
    side = max((t.side_clearance for f in ref.layout.fingers for t in f.tips), default=0.0)  # --side-clearance
    for m in members[1:]:
        lay = m.design.layout
        d = float(np.mean([_sigma(f.jaw) * (_contacts_x(f) - _contacts_x(g))
                           for f, g in zip(lay.fingers, ref.layout.fingers)]))
        dz = z_ref - float(np.mean([t.contact[2] for f in lay.fingers for t in f.tips]))
        dy = 0.0
        if mode == "side by side":
            ys = m.design.pose.to_C(m.arr.cloud.mesh_nodes)[:, 1]
            dy = y_hi + SIDE_GAP_MM + 2 * (clearance + side) - float(ys.min())
            y_hi = float(ys.max()) + dy
        out.append(Placement(d, (0.0, dy, dz)))
    return out


def _moved(v, t: np.ndarray):
    return (np.asarray(v, float) + t).tolist()


def translated(f: FingerParams, t: np.ndarray, part: int | None = None) -> FingerParams:
    """``f`` moved by ``t`` (3,) in C; ``part``: re-tag its tips as that family member's."""
    t = np.asarray(t, float)
    M = np.asarray(f.mount_frame_C, float).copy()
    M[:3, 3] += t
    tips = [replace(tp, contact=_moved(tp.contact, t), z_limit=tp.z_limit + t[2],
                    z_top=None if tp.z_top is None else tp.z_top + t[2],
                    vee_centre=None if tp.vee_centre is None else _moved(tp.vee_centre, t[:2]),
                    part=tp.part if part is None else part) for tp in f.tips]
    body = None if f.body is None else replace(f.body, path=[[x + t[0], z + t[2]] for x, z in f.body.path],
                                               y=f.body.y + t[1])
    holes = [replace(h, centre=_moved(h.centre, t)) for h in f.plate.holes]
    plate = PlateParams(_moved(f.plate.lo, t), _moved(f.plate.hi, t), holes,
                        [[_moved(lo, t), _moved(hi, t)] for lo, hi in f.plate.blocks])
    return replace(f, tips=tips, body=body, plate=plate, mount_frame_C=M.tolist(),
                   bridges=[[_moved(lo, t), _moved(hi, t)] for lo, hi in f.bridges])


def _finger_shift(jaw: int, pl: Placement) -> np.ndarray:
    """C_i -> finger coordinates (C_0) of the finger on ``jaw``."""
    return np.array([-_sigma(jaw) * pl.d_mm, 0.0, 0.0]) + np.asarray(pl.shift_C)


def _joining_block(tips: list[TipParams], clearance: float) -> list:
    """One box behind all the tips' contact faces that joins them into one fingertip."""
    beta = tips[0].beta
    u_c = max(beta * t.contact[0] for t in tips) + clearance + 0.5
    u_b = max(beta * t.back_x() for t in tips)
    if u_b - u_c < 1.0:
        u_c = u_b - 1.0
    boxes = [t.box() for t in tips]
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    x0, x1 = sorted((beta * u_c, beta * u_b))
    return [[x0, float(lo[1]), float(lo[2])], [x1, float(hi[1]), float(hi[2])]]


def _part_C(m: Member, t: np.ndarray):
    from ..occ import transform

    return transform.translated(m.design.part_C, t)


def shared_fingers(members: list[Member], pls: list[Placement], clearance: float) -> tuple[Built, ...]:
    """Both fingers of the family in the reference's frame C_0."""
    from ..occ import OCC_ERRORS

    ref = members[0].design
    out = []
    for k, f0 in enumerate(ref.layout.fingers):
        tips, bridges = list(f0.tips), list(f0.bridges)
        for i, (m, pl) in enumerate(zip(members[1:], pls[1:]), start=1):
            fi = translated(m.design.layout.fingers[k], _finger_shift(f0.jaw, pl), part=i)
            tips += fi.tips
            bridges += fi.bridges
        z_limit = min(t.z_limit for t in tips)  # no tip below the table of any part
        tips = [replace(t, z_limit=z_limit) for t in tips]
        bridges.append(_joining_block(tips, clearance))
        params = replace(f0, tips=tips, bridges=bridges)
        others = [grown(_part_C(m, _finger_shift(f0.jaw, pl)), clearance, tips)
                  for m, pl in zip(members[1:], pls[1:])]
        try:
            out.append(build_finger(params, ref.part_C, grown(ref.part_C, clearance, tips), others,
                                    shadow_budget_s=RULES.shadow_budget_s))
        except OCC_ERRORS as e:
            raise Infeasible(f"{members[0].name}: OpenCascade could not build the shared {f0.name} "
                             f"({str(e).strip()[:100]})") from None
    return tuple(out)


def _moved_pose(pose, v: np.ndarray):
    return replace(pose, origin_W=pose.origin_W - pose.R @ v, contacts_C=pose.contacts_C + v,
                   table_z_C=pose.table_z_C + float(v[2]))


def contact_gaps(design) -> list[float]:
    """How far (mm) each contact of ``design`` lies from the finger of its jaw."""
    from ..occ import topo

    by_jaw = {b.params.jaw: b.solid for b in design.fingers}
    return [float(topo.point_distance(by_jaw[j], c)) for c, j in zip(design.pose.contacts_C, design.pose.jaw_of_contact)]


def member_design(m: Member, pl: Placement, fingers: tuple[Built, ...], ref, clearance: float,
                  tol: Tolerances = TOL):
    """Part ``m``'s design with the shared fingers, in its moved frame, after its own checks."""
    from ..occ import transform

    from .loop import strength_of

    d, g = m.design, m.arr.gripper
    v = np.asarray(pl.shift_C, float)
    pose = _moved_pose(d.pose, v)
    part_C = _part_C(m, v)
    s_i = ref.layout.jaw_grasp_mm + pl.d_mm
    jaw = g.jaw
    # the tips of the other parts reach further into the gap than this part's own: open that much more
    sign = 1.0 if pose.grasp_type == GraspType.EXTERNAL else -1.0
    moved, built = [], []
    extra = 0.0
    for b, own in zip(fingers, d.layout.fingers):
        t = np.array([_sigma(b.params.jaw) * pl.d_mm, 0.0, 0.0])
        p = translated(b.params, t)
        moved.append(p)
        built.append(Built(p, transform.translated(b.solid, t), b.notes))
        reach = max(-t_.beta * t_.front_x() for t_ in p.tips)
        extra = max(extra, reach - max(-t_.beta * t_.front_x() for t_ in own.tips))
    s_a = s_i + (d.layout.jaw_approach_mm - d.layout.jaw_grasp_mm) + sign * extra
    lo, hi = jaw.position_closed_mm, jaw.position_open_mm
    for what, s in (("grasp", s_i), ("approach", s_a)):
        if not lo - 1e-6 <= s <= hi + 1e-6:
            raise Infeasible(f"{m.name}: the shared fingers need its jaws at {s:.1f} mm at the {what}, outside the "
                             f"{g.name}'s stroke ({lo:g}..{hi:g} mm)")
    h = ref.layout.standoff_mm + jaw.face_z_at(s_i) - jaw.face_z_at(ref.layout.jaw_grasp_mm)
    lay = replace(ref.layout, fingers=tuple(moved), jaw_grasp_mm=s_i, jaw_approach_mm=s_a, standoff_mm=h)
    longest = max(lay.lengths(g))
    if longest > g.max_finger_length_mm + 1e-6:
        raise Infeasible(f"{m.name}: the shared fingers reach {longest:.1f} mm, longer than the {g.name} allows "
                         f"({g.max_finger_length_mm:g} mm)")
    W_to_C = np.linalg.inv(pose.matrix_C_to_W())
    obstacles = [(o.name, transform.transformed(o.solid, W_to_C)) for o in m.arr.obstacles]
    check = clash.check_motion([(b.params.name, b.params.jaw, b.solid) for b in built], part_C, lay.boxes(g),
                               s_i, s_a, pose.table_z_C, lay.thinnest_mm(g), tol, obstacles, d.options.gap_mm,
                               jaw.face_z_at if jaw.path == "arc" else None)
    bad = [p for p in check.pairs if p.verdict == Verdict.CLASH]
    if bad:
        raise Infeasible(f"{m.name}: " + "; ".join(clash.clash_reason(p) for p in bad))
    sc = strength_of(m.arr, lay, pose.grasp_type, d.payload)
    if not sc.ok:
        raise Infeasible(f"{m.name}: {sc.reason()}")
    out = replace(d, pose=pose, layout=lay, fingers=tuple(built), part_C=part_C, scene=check.scene, pairs=check.pairs,
                  poses=check.poses, step_mm=check.step_mm, lift_mm=check.lift_mm, strength=sc,
                  access=interface.check(tuple(built), g),
                  notes=tuple(n for b in built for n in b.notes) + sc.notes())
    gaps = contact_gaps(out)
    worst = int(np.argmax(gaps))
    if gaps[worst] > clearance + CONTACT_TOL_MM:
        raise Infeasible(f"{m.name}: its contact {worst + 1} lies {gaps[worst]:.2f} mm off the shared finger (another "
                         f"part's imprint cuts it away)")
    return out


def share(members: list[Member], mode: str, clearance: float, tol: Tolerances = TOL) -> Shared:
    """The family's shared pair placed by ``mode`` (overlaid | side by side), checked for every part."""
    from ..occ import topo

    pls = placements(members, mode, clearance)
    fingers = shared_fingers(members, pls, clearance)
    ref = members[0].design
    designs = tuple(member_design(m, pl, fingers, ref, clearance, tol) for m, pl in zip(members, pls))
    interface.require_reachable(designs[0].access)
    vol = sum(topo.volume_props(b.solid)[0] for b in fingers)
    sep = sum(topo.volume_props(b.solid)[0] for m in members for b in m.design.fingers)
    return Shared(mode, tuple(pls), designs, float(vol), float(sep))


__all__ = ["CONTACT_TOL_MM", "MODES", "Member", "Placement", "Shared", "contact_gaps", "placements", "share",
           "shared_fingers", "translated"]
