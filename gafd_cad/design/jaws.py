"""The gripper's side of a layout, in the grasp frame C: where the jaws, the housing and each
finger's mounting plate are for a jaw position and a standoff, where a finger body may leave
the plate (clear of the screw heads), and the finger's length from the mounting face."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..arrange.gripper import Gripper
from ..kinds import Mount
from ..options import DesignOptions
from ..tolerances import RULES
from .finger import FingerParams, HoleParams
from .pose import Infeasible


def reserve(g: Gripper, opts: DesignOptions) -> float:
    """Stroke kept in hand beyond the grasp (mm): the jaws must still squeeze."""
    return max(opts.jaw_reserve_mm, RULES.jaw_reserve_fraction * g.stroke_per_jaw_mm)


def bend(t_b: float) -> float:
    """Bend radius of the body's path: its thickness, at least ``min_bend_radius_mm``."""
    return max(t_b, RULES.min_bend_radius_mm)


def _blocked(g: Gripper) -> list[tuple[float, float]]:
    """Spans along the closing axis of an approach mount's face that a body must not cover: the
    screw heads (with their counterbores) and dowels, which a screwdriver must reach."""
    out = []
    for pat in (g.screws, g.dowels):
        if pat.count == 0:
            continue
        r = max(pat.diameter_mm, pat.counterbore_diameter_mm) / 2
        xs = pat.offsets() if pat.along == "closing" else [0.0]
        out += [(x - r, x + r) for x in xs]
    return out


def body_room(g: Gripper) -> float:
    """The widest span (mm) of an approach mount's face, along the closing axis, clear of the
    screw heads and dowels: the thickest body that can leave the plate."""
    half = g.jaw.face_size_mm[0] / 2
    edges = sorted([(-half, -half)] + [(max(lo, -half), min(hi, half)) for lo, hi in _blocked(g)] + [(half, half)])
    room, reach = 0.0, -half
    for lo, hi in edges:
        room = max(room, lo - reach)
        reach = max(reach, hi)
    return max(room, half - reach)


def attach_offset(g: Gripper, sigma: float, x_v: float, t: float) -> float:
    """Where along the closing axis (C's x) the body leaves the plate, relative to the jaw's
    face centre.  A closing mount: the plate's mid-thickness.  An approach mount: the point
    nearest the face centre whose body section (thickness ``t``) clears the screw heads and
    dowels, on the tip's side when there is a choice; :class:`Infeasible` when no position
    clears them."""
    jaw = g.jaw
    if jaw.mount == Mount.CLOSING:
        return -sigma * g.plate_thickness_mm / 2
    half = jaw.face_size_mm[0] / 2 - t / 2
    blocked = _blocked(g)
    cands = np.linspace(-half, half, 41)
    ok = [float(c) for c in cands if all(c + t / 2 <= lo or c - t / 2 >= hi for lo, hi in blocked)]
    if not ok:
        raise Infeasible(f"a {t:g} mm thick finger body leaves the {jaw.face_size_mm[0]:g} mm mounting face over its "
                         f"screw heads or dowels wherever it starts: choose a thinner --section or check the "
                         f"finger interface")
    side = np.sign(x_v - sigma * 0.5 * (jaw.position_closed_mm + jaw.position_open_mm)) or 1.0
    return min(ok, key=lambda c: (round(abs(c), 6), -side * c))


@dataclass(frozen=True, eq=False)
class Plate:
    """A finger's mounting plate on its jaw, in C.

    lo, hi : (3,) the plate's box; frame : (4, 4) the jaw's mounting frame (origin on the face,
    z into the finger); exit : (2,) [x, z] where the body leaves the plate; holes : the screw and
    dowel holes through it.
    """

    lo: np.ndarray
    hi: np.ndarray
    frame: np.ndarray
    exit: np.ndarray
    holes: tuple[HoleParams, ...]
    blocks: tuple = ()  # ([lo], [hi]) boxes joined to it: the foot that sits on the jaw's end face


@dataclass(frozen=True, eq=False)
class Box:
    """A named part of the gripper (housing, jaw_1, jaw_2) in C: lo, hi (3,) its box, or the bounds
    of its vendor mesh when ``mesh`` is set: (STL path, mirrored in x, (3,) shift into C)."""

    name: str
    lo: np.ndarray
    hi: np.ndarray
    mesh: tuple | None = None

    def mesh_C(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(vertices, triangles) of the vendor mesh in C, or None for a box."""
        if self.mesh is None:
            return None
        from ..occ import polymesh

        path, mirror, shift = self.mesh
        V, F = polymesh.stl_mesh(path, mirror)
        return V + np.asarray(shift, float), F

    def solid_C(self):
        """The OpenCascade solid in C (the box, or the vendor mesh's solid)."""
        from ..occ import build, polymesh, transform

        if self.mesh is None:
            return build.box(self.lo, self.hi)
        path, mirror, shift = self.mesh
        m = np.eye(4)
        m[:3, 3] = shift
        return transform.transformed(polymesh.stl_solid(path, mirror), m)


def _mesh_box(name: str, path, mirror: bool, shift) -> Box:
    from ..occ import polymesh

    V, _ = polymesh.stl_mesh(str(path), mirror)
    shift = np.asarray(shift, float)
    return Box(name, V.min(axis=0) + shift, V.max(axis=0) + shift, (str(path), mirror, tuple(map(float, shift))))


def plate(g: Gripper, sigma: float, s: float, h: float, off: float) -> Plate:
    """The plate of the jaw on side ``sigma`` at jaw position ``s`` and standoff ``h``; the body
    leaves it ``off`` from the face centre (see :func:`attach_offset`)."""
    jaw = g.jaw
    t_p = g.plate_thickness_mm
    fz = jaw.face_z_at(s) - h
    if jaw.mount == Mount.APPROACH:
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
    blocks, holes = [], []
    if g.foot is not None and jaw.mount == Mount.CLOSING:  # screws along the approach, through a foot on the jaw's end face
        below, t_f, depth, w_f = g.foot
        x0, x1 = sorted((sigma * s, sigma * (s + depth)))
        blocks.append(([x0, -w_f / 2, fz + below], [x1, w_f / 2, fz + below + t_f]))
        pat = g.screws
        for o in pat.offsets() if pat.axis == "approach" else []:
            # offset_mm from the stock pad's contact face, which is the plate's inner face
            c = np.array([sigma * (s - t_p + pat.offset_mm), o if pat.along == "across" else 0.0, fz + below])
            holes.append(HoleParams(kind="screw", centre=c.tolist(), axis=[0.0, 0.0, 1.0], diameter=pat.diameter_mm,
                                    depth=t_f, counterbore_diameter=pat.counterbore_diameter_mm,
                                    counterbore_depth=pat.counterbore_depth_mm, size=pat.size))
    frame = np.eye(4)
    frame[:3, 0], frame[:3, 1], frame[:3, 2], frame[:3, 3] = xj, yj, zj, origin
    for kind, pat in (("screw", g.screws), ("dowel", g.dowels)):
        if pat.axis != "face":
            continue
        jaw_side = kind == "screw" and pat.entry == "jaw"  # a threaded hole from the jaw's side, no head here
        for o in pat.offsets() if pat.count else []:
            if pat.along == "across":
                c = origin + np.array([0, o, 0])
            elif first_dir == "closing":
                c = origin + np.array([o, 0, 0])
            else:
                c = origin + np.array([0, 0, o])
            head = kind == "screw" and not jaw_side
            holes.append(HoleParams(kind=kind, centre=c.tolist(), axis=axis.tolist(), diameter=pat.diameter_mm,
                                    depth=min(t_p, pat.length_mm or t_p) if jaw_side else t_p,
                                    counterbore_diameter=pat.counterbore_diameter_mm if head else 0.0,
                                    counterbore_depth=pat.counterbore_depth_mm if head else 0.0,
                                    size=pat.size))
    return Plate(lo, hi, frame, exit_pt, tuple(holes), tuple(blocks))


def gripper_boxes(g: Gripper, s: float, h: float) -> list[Box]:
    """Housing and jaw boxes in C for jaw position ``s`` and standoff ``h``."""
    jaw = g.jaw
    hc = np.array(g.housing_center_mm) - np.array([0, 0, h])
    hs = np.array(g.housing_size_mm)
    boxes = [Box("housing", hc - hs / 2, hc + hs / 2) if g.housing_mesh is None else
             _mesh_box("housing", g.housing_mesh, False, (0.0, 0.0, -h))]
    bx, by, bz = jaw.body_size_mm
    fz = jaw.face_z_at(s) - h
    for k, sigma in ((1, -1.0), (2, 1.0)):
        if jaw.mount == Mount.APPROACH:
            lo = np.array([sigma * s - bx / 2, -by / 2, fz - bz])
            hi = np.array([sigma * s + bx / 2, by / 2, fz])
        else:
            x0, x1 = sorted((sigma * s, sigma * (s + bx)))
            lo = np.array([x0, -by / 2, fz - bz / 2])
            hi = np.array([x1, by / 2, fz + bz / 2])
        if g.jaw_mesh is not None:  # jaw 2's link, fully open: moved along the jaw's path (mirrored for jaw 1)
            shift = (sigma * (s - jaw.position_open_mm), 0.0, jaw.face_z_at(s) - jaw.face_z_at(jaw.position_open_mm) - h)
            boxes.append(_mesh_box(f"jaw_{k}", g.jaw_mesh, k == 1, shift))
            continue
        boxes.append(Box(f"jaw_{k}", lo, hi))
    return boxes


def finger_length(g: Gripper, f: FingerParams, h: float, s: float) -> float:
    """From the mounting face (its centre for a closing mount) along the approach to the farthest tip,
    the jaw at position ``s``."""
    face_z = g.jaw.face_z_at(s) - h
    bottom = max(t.box()[1][2] for t in f.tips)
    return float(bottom - face_z)
