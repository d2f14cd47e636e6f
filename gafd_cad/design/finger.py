"""One finger from its parameters: fingertip (seed 4.3.1), body (seed 4.3.2) and mounting plate.

Everything here is in the grasp frame C at the grasp pose (see :mod:`gafd_cad.pose`): x along
the closing axis, z along the approach (down to the table), mm.  A :class:`FingerParams` is
plain data (it is what ``params.yaml`` stores); :func:`build` turns it into one solid, given
the workpiece in the same frame.

- Tip: a block centred on the contact (the seed's rule), aligned with the jaw, reaching
  ``back`` mm outwards along the closing axis, minus the workpiece (exact boolean; grown by
  ``clearance`` when asked), with lead-in chamfers on its entry edges; only the piece
  connected to the jaw side is kept.
- Body: a width x thickness rectangle swept along a planar wire of lines and tangent arcs from
  the plate to the tip's back.
- Plate: the jaw's mounting face, thickness from the gripper's finger interface, with screw
  clearance holes (counterbored on the free side) and dowel holes.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

import numpy as np

from ..errors import OccError


@dataclass
class TipParams:
    contact: list  # [x, y, z] C
    beta: float  # +1 / -1: the outward direction (away from the part's material) along x
    depth_in: float  # the block reaches this far into the part side of the contact (mm)
    back: float  # ... and this far outwards (mm)
    width: float  # along y
    height: float  # along z
    z_limit: float  # the block stops here on the table side (z of the table minus clearance)
    clearance: float = 0.0  # offset of the imprint from the workpiece (mm)
    #: and this much more across the closing axis (the imprint cut by the part moved +-this along y):
    #: a wrap's side walls along the stroke stand off the part instead of pinching it (mm)
    side_clearance: float = 0.0
    chamfer: float = 0.0  # lead-in chamfer leg on the entry edges (mm)
    z_top: float | None = None  # the block stops here on the gripper's side (an envelope block: the part's top)
    vee_deg: float = 0.0  # --tip-style vee: the V-groove's half angle (0: the imprint), see design/vee.py
    vee_radius: float = 0.0  # ... the round part's radius it is laid out for
    vee_gap: float = 0.0  # ... how far its flanks stand off the part at the nominal pose
    vee_centre: list | None = None  # ... the round's centre [x, y] in C (the groove is symmetric about it)
    stroke_dir: list | None = None  # [[x, z], ...] unit directions the tip leaves the grasp along, spanning a
    #                                 linkage's arc (its tangent at the grasp to its chord); None: beta x
    part: int = 0  # the workpiece of a family this tip holds (0: the run's one part, or the family's first)
    shadow: str = "exact"  # hull: its stroke shadow is cut as one convex sweep of the part (the exact prisms
    #                        ran past the design loop's time budget, RULES.shadow_budget_s)

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        c = np.asarray(self.contact, dtype=float)
        x0, x1 = sorted((c[0] - self.beta * self.depth_in, c[0] + self.beta * self.back))
        z0 = c[2] - self.height / 2 if self.z_top is None else max(c[2] - self.height / 2, self.z_top)
        z1 = min(c[2] + self.height / 2, self.z_limit)
        return (np.array([x0, c[1] - self.width / 2, z0]), np.array([x1, c[1] + self.width / 2, z1]))

    def front_x(self) -> float:
        return float(self.contact[0] - self.beta * self.depth_in)

    def back_x(self) -> float:
        return float(self.contact[0] + self.beta * self.back)


@dataclass
class BodyParams:
    path: list  # [[x, z], ...] in the plane y = ``y`` of C, from the plate to the tip
    y: float
    thickness: float  # in the path's plane, across the path
    width: float  # along y
    bend_radius: float


@dataclass
class HoleParams:
    kind: str  # screw | dowel
    centre: list  # [x, y, z] on the jaw-side face of the plate, C
    axis: list  # unit vector from the jaw side through the plate
    diameter: float
    depth: float
    counterbore_diameter: float = 0.0
    counterbore_depth: float = 0.0
    size: str = ""


@dataclass
class PlateParams:
    lo: list  # box corners, C
    hi: list
    holes: list = field(default_factory=list)  # HoleParams
    blocks: list = field(default_factory=list)  # [[lo], [hi]] boxes joined to the plate (the foot that sits on the jaw's end face)


@dataclass
class FingerParams:
    name: str
    jaw: int  # 1 (at -x) or 2 (at +x)
    tips: list  # TipParams (one, or two on the finger that carries two contacts)
    body: BodyParams | None
    plate: PlateParams
    mount_frame_C: list  # 4x4: the jaw's mounting frame (origin on the face, z into the finger) in C
    bridges: list = field(default_factory=list)  # [[lo], [hi]] boxes joining the tips of a two-tip finger

    def to_dict(self) -> dict:
        return asdict(self)

    def thinnest_mm(self) -> float:
        """The thinnest feature of the tips and the body (the plate is the gripper's)."""
        sizes = [v for t in self.tips for v in (t.width, t.height)]
        if self.body is not None:
            sizes += [self.body.thickness, self.body.width]
        return float(min(sizes))

    @staticmethod
    def from_dict(d: dict) -> FingerParams:
        return FingerParams(
            name=d["name"], jaw=int(d["jaw"]), tips=[TipParams(**t) for t in d["tips"]],
            body=BodyParams(**d["body"]) if d.get("body") else None,
            plate=PlateParams(lo=d["plate"]["lo"], hi=d["plate"]["hi"],
                              holes=[HoleParams(**h) for h in d["plate"].get("holes", [])],
                              blocks=d["plate"].get("blocks", [])),
            mount_frame_C=d["mount_frame_C"], bridges=d.get("bridges", []),
        )


def tip_block(tip: TipParams):
    """The fingertip's block, its entry edges chamfered; with a vee, its V-groove cut along z."""
    from ..occ import build

    lo, hi = tip.box()
    block = build.box(lo, hi)
    if tip.chamfer > 0:
        xf = tip.front_x()
        lines = [(np.array([xf, 0.0, hi[2]]), np.array([0.0, 1.0, 0.0])),  # bottom entry edge
                 (np.array([xf, lo[1], 0.0]), np.array([0.0, 0.0, 1.0])),  # front vertical edges
                 (np.array([xf, hi[1], 0.0]), np.array([0.0, 0.0, 1.0]))]
        leg = min(tip.chamfer, 0.45 * (hi[1] - lo[1]), 0.45 * (hi[2] - lo[2]), 0.45 * (hi[0] - lo[0]))
        block = build.chamfer_box_edges(block, lines, leg)
    if tip.vee_deg > 0:
        from .vee import groove

        tri = groove(tip)
        z0, z1 = lo[2] - 1.0, hi[2] + 1.0
        block = build.cut(block, build.prism([[x, y, z0] for x, y in tri], (0.0, 0.0, z1 - z0)))
    return block


def _tip_local(tip: TipParams, tool):
    """The part's material in front of the tip's block (only: past its front face the part's
    surface may turn away, a silhouette, and a face that folds back makes a self-overlapping
    prism), and how far its shadow must reach."""
    from ..occ import build

    lo, hi = tip.box()
    x_back = tip.back_x() + tip.beta * 0.5
    x_front = tip.front_x()
    loc_lo = np.array([min(x_front, x_back), lo[1] - 1.0, lo[2] - 1.0])
    loc_hi = np.array([max(x_front, x_back), hi[1] + 1.0, hi[2] + 1.0])
    return build.common(tool, build.box(loc_lo, loc_hi)), float(loc_hi[0] - loc_lo[0]) + 2.0


def _stroke_dirs(tip: TipParams) -> list[np.ndarray]:
    if tip.stroke_dir is None:
        return [np.array([-tip.beta, 0.0, 0.0])]
    return [-np.array([x, 0.0, z]) for x, z in tip.stroke_dir]


def tip_shadow(tip: TipParams, tool, local: tuple | None = None):
    """Prisms covering the part's shadow at the tip: block material behind the part, seen
    along the stroke, would hook around an edge and drag through the part as the jaw opens.
    ``local``: the part's piece at the tip and its depth (:func:`_tip_local`) when made already."""
    from ..occ.shadow import Shadow, shadow_prisms

    local, depth = local or _tip_local(tip, tool)
    parts = [shadow_prisms(local, d, depth) for d in _stroke_dirs(tip)]
    if len(parts) == 1:
        return parts[0]
    worst = max(parts, key=lambda p: p.approximated)
    return Shadow(tuple(t for p in parts for t in p.tools), worst.faces, worst.approximated, worst.step_mm)


def tip_shadow_hull(tip: TipParams, tool, local: tuple | None = None) -> list:
    """The conservative shadow at the tip: one convex sweep of the part's piece there a stroke
    direction (:func:`gafd_cad.occ.shadow.hull_sweep`); ``local`` as for :func:`tip_shadow`."""
    from ..occ.shadow import hull_sweep

    local, depth = local or _tip_local(tip, tool)
    return [hull_sweep(local, d, depth) for d in _stroke_dirs(tip)]


def cut_holes(solid, plate: PlateParams):
    """The plate's screw and dowel holes (with their counterbores) cut through ``solid``."""
    from ..occ import build

    for h in plate.holes:
        axis = np.asarray(h.axis, dtype=float)
        base = np.asarray(h.centre, dtype=float) - axis * 0.5
        solid = build.cut(solid, build.cylinder(base, axis, h.diameter / 2, h.depth + 1.0))
        if h.counterbore_diameter > 0 and h.counterbore_depth > 0:
            top = np.asarray(h.centre, dtype=float) + axis * (h.depth - h.counterbore_depth)
            solid = build.cut(solid, build.cylinder(top, axis, h.counterbore_diameter / 2, h.counterbore_depth + 0.5))
    return solid


def build_plate(plate: PlateParams):
    from ..occ import build

    solid = build.box(plate.lo, plate.hi)
    for lo, hi in plate.blocks:
        solid = build.single_solid(build.fuse(solid, build.box(lo, hi)), "mounting plate and its foot")
    return build.single_solid(cut_holes(solid, plate), "mounting plate")


def build_body(body: BodyParams):
    from ..occ import build

    pts = np.array([[x, body.y, z] for x, z in body.path], dtype=float)
    return build.sweep_rectangle(pts, body.bend_radius, body.width, body.thickness, np.array([0.0, 1.0, 0.0]))


@dataclass(frozen=True)
class Built:
    """A finger built from its parameters: the solid in C and what its building approximated."""

    params: FingerParams
    solid: object = field(repr=False)  # TopoDS_Solid in C
    notes: tuple[str, ...] = ()


def grown(part_C, clearance: float, tips, whole: bool = True):
    """The part grown by ``clearance``: all of it (when ``whole`` and OpenCascade can offset it),
    else the piece of it near the ``tips``; the part itself when the clearance is 0."""
    from ..occ import OCC_ERRORS
    from ..occ import build as b

    if clearance <= 0:
        return part_C
    if whole:
        try:
            return b.offset_solid(part_C, clearance)
        except OCC_ERRORS:
            pass
    lo = np.min([t.box()[0] for t in tips], axis=0) - (clearance + 2.0)
    hi = np.max([t.box()[1] for t in tips], axis=0) + (clearance + 2.0)
    return b.offset_near(part_C, lo, hi, clearance)


def side_offsets(side: float) -> tuple:
    """The moves along y (mm) the part cuts a tip at: 0, and +-``side`` with a side clearance.  Cut
    one after the other, each with its stroke shadow (a fuse of the three copies fails on
    near-coincident faces: OpenCascade returned an empty compound for a bent sheet moved 0.1 mm),
    they leave the walls facing +-y that far off the part, the faces across the closing axis where
    they were (a face at angle a to y: side x |cos a|), and the part's shadow's walls too: the
    imprint's own shadow alone left a wall the part slid along, flush, through the last 4 mm of the
    stroke (the corpus adapter block)."""
    return (0.0,) if side <= 0 else (0.0, side, -side)


def build(params: FingerParams, part_C, part_grown_C=None, others=(), shadow_budget_s: float | None = None) -> Built:
    """The finger as one valid solid in C: plate, body, bridges and tip blocks joined, then the
    workpiece (and its shadow at each tip) cut away, so nothing of the finger enters the part
    at the grasp pose; the piece that holds the plate is kept.  ``others``: a family's other
    workpieces, each placed where it sits against this finger in C (grown by the clearance
    already), cut away with their shadows at every tip too.  ``shadow_budget_s``: a tip whose
    exact shadow takes OpenCascade longer than this to cut gets the conservative one and says so
    in its params (``shadow: hull``); a rebuild of a finished design has no budget: it cuts the
    shadow its params name, so it makes the same solid the design loop did."""
    from ..occ import build as b
    from ..occ import topo, transform

    solid = build_plate(params.plate)
    if params.body is not None:
        solid = b.single_solid(b.fuse(solid, build_body(params.body)), f"{params.name}: plate and body")
    for lo, hi in params.bridges:
        solid = b.single_solid(b.fuse(solid, b.box(lo, hi)), f"{params.name}: bridge between its tips")
    for tip in params.tips:
        solid = b.single_solid(b.fuse(solid, tip_block(tip)), f"{params.name}: fingertip block")
    clearance = max((t.clearance for t in params.tips), default=0.0)
    tool = part_C
    if clearance > 0:
        # the whole part grown when OpenCascade could offset it, else the piece at the tips
        tool = part_grown_C if part_grown_C is not None else grown(part_C, clearance, params.tips, whole=False)
    cut = solid
    notes = []
    tips = list(params.tips)
    side = max((t.side_clearance for t in params.tips), default=0.0)
    for j, tool_j in enumerate((tool, *others)):
        for dy in side_offsets(side):  # each copy with its stroke shadow: the walls stay clear along the stroke
            moved = transform.translated(tool_j, [0.0, dy, 0.0]) if dy else tool_j
            cut = b.cut(cut, moved)
            for i, tip in enumerate(tips):
                cut, note, hull = _cut_shadow(cut, tip, i, moved, shadow_budget_s)
                if hull and tip.shadow != "hull":  # recorded, so that a rebuild cuts the same shadow
                    tips[i] = tip = replace(tip, shadow="hull")
                note = note and f"{params.name} tip {i + 1}" + (f" (part {j + 1})" if others else "") + f": {note}"
                if note and note not in notes:
                    notes.append(note)
    params = replace(params, tips=tips) if tips != list(params.tips) else params
    pieces = topo.subshapes(cut, "solid")
    if not pieces:
        raise OccError(f"{params.name} lies inside the workpiece")
    centre = (np.asarray(params.plate.lo) + np.asarray(params.plate.hi)) / 2
    corner = np.asarray(params.plate.lo) + 0.3
    holding = [p for p in pieces if topo.classify(p, np.array([centre, corner])).max() == 1]
    keep = max(holding or pieces, key=lambda s: topo.volume_props(s)[0])
    if params.tips and not any(_touches(keep, t) for t in params.tips):
        raise OccError(f"{params.name}: the workpiece cuts the fingertip off the body")
    # the plate's holes again: the body or a tip may have grown over them (or their counterbores)
    return Built(params, b.single_solid(cut_holes(keep, params.plate), params.name), tuple(notes))


def _cut_shadow(solid, tip: TipParams, i: int, tool, budget_s: float | None):
    """``solid`` without the part's stroke shadow at the tip, the note on how it was cut, and
    whether that was the convex sweep (a tip whose params say ``shadow: hull`` gets it directly).

    The exact prisms, one cut each.  On a thread's helical faces every cut leaves more faces for
    the next and they slow down without end (seconds, then minutes a cut), so past ``budget_s``
    the shadow is cut again from ``solid`` as one convex sweep of the part's piece at the tip:
    a few fast cuts, conservative (the tip then meets the thread's crests, not its valleys)."""
    import time

    from ..occ import build as b

    why = "its params say shadow: hull"
    t0 = time.perf_counter()  # the budget counts the common that finds the part's piece too
    local = _tip_local(tip, tool)  # the part's piece at the tip, for either shadow
    if tip.shadow != "hull":
        exact = tip_shadow(tip, tool, local)
        cut = solid
        for k, prism in enumerate(exact.tools):
            if budget_s is not None and time.perf_counter() - t0 > budget_s:
                break
            cut = b.cut(cut, prism)
        else:
            return cut, exact.note, False
        why = f"its exact stroke shadow ran past {budget_s:g} s in OpenCascade ({k} of {len(exact.tools)} cuts: a " \
              f"thread or a freeform face)"
    cut = solid
    for hull in tip_shadow_hull(tip, tool, local):
        cut = b.cut(cut, hull)
    return cut, f"{why}, so it was cut as the convex sweep of the part there (the tip meets the part's outer " \
                f"envelope, not its hollows)", True


def _touches(solid, tip: TipParams) -> bool:
    """The kept solid still holds material of this tip's block (near its back)."""
    from ..occ import topo

    c = np.asarray(tip.contact, dtype=float)
    probe = np.array([[tip.back_x() - tip.beta * 0.2, c[1], c[2]]])
    return topo.classify(solid, probe)[0] >= 0
