"""The shadow of a part along a finger's opening stroke, as exact cutting tools: every point
whose line of sight towards the finger is blocked by the part.  A fingertip's material there
would hook behind the part and drag through it as the jaw opens."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
from OCP.BRepPrimAPI import BRepPrimAPI_MakePrism
from OCP.gp import gp_Dir, gp_Pnt, gp_Vec
from OCP.TopTools import TopTools_ListOfShape

from ..tolerances import TOL
from ..vec import unit
from . import topo


@dataclass(frozen=True)
class Shadow:
    """The cutting tools that remove a part's shadow along a direction.

    ``tools`` are exact prisms of the faces that see the finger; a face whose prism OpenCascade
    cannot build as a valid solid (a face that folds back along the direction, past its
    silhouette) is covered instead by copies of the whole piece moved step by step along the
    direction: ``approximated`` faces, with the copies' ``step_mm``.  Between two copies a convex
    surface of radius r leaves a ridge at most step^2 / (8 r) high.
    """

    tools: tuple
    faces: int  # faces that see the finger
    approximated: int  # of which covered by shifted copies
    step_mm: float = 0.0

    @property
    def note(self) -> str:
        if not self.approximated:
            return ""
        return (f"the stroke shadow of {self.approximated} of {self.faces} face(s) was approximated by shifted copies "
                f"of the part every {self.step_mm:g} mm")


def shadow_prisms(shape, direction: np.ndarray, length: float) -> Shadow:
    """The prisms of the faces of ``shape`` that face ``-direction``, swept along ``direction``.

    With ``direction`` pointing away from the finger into the part, each face that the finger
    sees is swept through and beyond the part: the union of the prisms is every point whose
    line of sight towards the finger's side is blocked by the part (the part's shadow).  A
    point x + t d of the part swept along d lies on the prism of the face where the line from x
    against d leaves the part, a face that sees the finger, so the union is exact.

    A face that folds back along d (its silhouette crosses it) sweeps a self-overlapping prism:
    spheres, cylinders and cones are split at their silhouette, which is planar, and their
    facing halves swept exactly; any other folded face (a torus, a B-spline) is covered by
    shifted copies, and the :class:`Shadow` says so.
    """
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    out, skipped, facing_count = [], 0, 0
    for f in topo.subshapes(shape, "face"):
        pieces = _split_at_silhouette(f, d)
        seen = [(p, _facing(p, d)) for p in pieces]
        if not any(fs[0] for _, fs in seen):
            continue
        facing_count += 1
        folded = False
        for piece, (faces_finger, folds) in seen:
            if not faces_finger:
                continue
            good = _prism(piece, d, length) if not folds else None
            if good is None:
                folded = True
            else:
                out += good
        skipped += folded
    step = 0.0
    if skipped:
        # those faces' shadow: the piece itself moved step by step along d (the clash check still
        # confirms what remains)
        from .transform import transformed

        step = max(0.5, length / 40.0)
        for k in range(1, int(np.ceil(length / step)) + 1):
            m = np.eye(4)
            m[:3, 3] = d * step * k
            out.append(transformed(shape, m))
    return Shadow(tuple(out), facing_count, skipped, step)


#: samples per parameter direction when looking for a face's normals against the stroke
FACING_SAMPLES = 9


def _facing(face, d: np.ndarray) -> tuple[bool, bool]:
    """Does the face see the finger (a normal against ``d``), and does it fold back (normals
    both against and along ``d``)?  Sampled on a grid of its parameter rectangle."""
    from OCP.BRepGProp import BRepGProp_Face

    gf = BRepGProp_Face(face)
    u0, u1, v0, v1 = gf.Bounds()
    P, V = gp_Pnt(), gp_Vec()
    lo, hi = np.inf, -np.inf
    for u in np.linspace(u0, u1, FACING_SAMPLES):
        for v in np.linspace(v0, v1, FACING_SAMPLES):
            gf.Normal(float(u), float(v), P, V)
            if V.Magnitude() > 1e-12:
                c = (V.X() * d[0] + V.Y() * d[1] + V.Z() * d[2]) / V.Magnitude()
                lo, hi = min(lo, c), max(hi, c)
    return lo < -1e-6, lo < -1e-6 and hi > 1e-6


def _split_at_silhouette(face, d: np.ndarray) -> list:
    """The face cut along its silhouette seen along ``d`` where that is a plane (spheres,
    cylinders, cones); the face itself otherwise."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Splitter
    from OCP.GeomAbs import GeomAbs_Cone, GeomAbs_Cylinder, GeomAbs_Sphere
    from OCP.gp import gp_Pln

    ad = BRepAdaptor_Surface(face)
    kind = ad.GetType()
    plane = None
    if kind == GeomAbs_Sphere:
        c = ad.Sphere().Location()
        plane = (np.array([c.X(), c.Y(), c.Z()]), d)
    elif kind in (GeomAbs_Cylinder, GeomAbs_Cone):
        surf = ad.Cylinder() if kind == GeomAbs_Cylinder else ad.Cone()
        ax = surf.Axis()
        a = np.array([ax.Direction().X(), ax.Direction().Y(), ax.Direction().Z()])
        dp = d - (d @ a) * a
        if np.linalg.norm(dp) > 1e-9:
            e1 = dp / np.linalg.norm(dp)
            if kind == GeomAbs_Cylinder:  # the silhouette lines lie in the plane through the axis, normal to d_perp
                o = ax.Location()
                plane = (np.array([o.X(), o.Y(), o.Z()]), e1)
            else:  # two generators through the apex: n(theta) . d_perp = tan(alpha) (a . d)
                alpha = surf.SemiAngle()
                k = np.tan(alpha) * (a @ d) / np.linalg.norm(dp)
                if abs(k) < 1.0 - 1e-9:
                    e2 = np.cross(a, e1)
                    s = np.sqrt(1.0 - k * k)
                    g1 = np.cos(alpha) * a + np.sin(alpha) * (k * e1 + s * e2)
                    g2 = np.cos(alpha) * a + np.sin(alpha) * (k * e1 - s * e2)
                    apex = surf.Apex()
                    plane = (np.array([apex.X(), apex.Y(), apex.Z()]), unit(np.cross(g1, g2)))
    if plane is None:
        return [face]
    size = 10.0 * float(np.linalg.norm(np.diff(topo.bbox(face), axis=0))) + 1.0
    tool = BRepBuilderAPI_MakeFace(gp_Pln(gp_Pnt(*plane[0]), gp_Dir(*plane[1])), -size, size, -size, size).Face()
    sp = BRepAlgoAPI_Splitter()
    args, tools = TopTools_ListOfShape(), TopTools_ListOfShape()
    args.Append(face)
    tools.Append(tool)
    sp.SetArguments(args)
    sp.SetTools(tools)
    sp.SetFuzzyValue(TOL.boolean_fuzzy_mm)
    sp.Build()
    if not sp.IsDone():
        return [face]
    pieces = topo.subshapes(sp.Shape(), "face")
    return pieces or [face]


def _prism(face, d: np.ndarray, length: float) -> list | None:
    """The valid solids of the face's prism along d, or None when OpenCascade cannot sweep it."""
    mk = BRepPrimAPI_MakePrism(face, gp_Vec(*(d * float(length))), True)
    mk.Build()
    if not mk.IsDone():
        return None
    good = []
    for solid in topo.subshapes(mk.Shape(), "solid"):
        # a prism of a reversed face comes out inside-out: as a cutting tool it would take away
        # everything but itself
        vol, _ = topo.volume_props(solid)
        if abs(vol) < 1e-9:
            continue
        if vol < 0:
            solid = solid.Reversed()
        if not topo.is_valid(solid):
            return None
        good.append(solid)
    return good


#: the hull grows by this much more than the tessellation's deflection, so the hull of the
#: mesh's vertices covers the exact surface (mm)
HULL_MARGIN_MM = 0.01


def hull_sweep(shape, direction: np.ndarray, length: float, deflection_mm: float = 0.02):
    """One convex solid covering ``shape`` and its shadow along ``direction``: the convex hull of
    the shape's tessellation and its copy moved ``length`` along ``direction`` (the sweep of a
    convex solid along a line is the hull of its two ends), grown by a cube of half-side the
    deflection plus a margin (the hull of the points plus its 8 corners holds every point within
    that distance) so the exact surface stays inside.  A conservative shadow where the exact
    prisms take too long: it also fills the part's own hollows (a thread's valleys) on that side."""
    from scipy.spatial import ConvexHull

    from .mesh import shape_mesh
    from .polymesh import solid_from_triangles

    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    V, _ = shape_mesh(shape, deflection_mm, 0.2)
    P = np.vstack([V, V + d * float(length)])
    P = P[ConvexHull(P).vertices]
    cube = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    Q = (P[:, None, :] + cube[None] * (deflection_mm + HULL_MARGIN_MM)).reshape(-1, 3)
    h = ConvexHull(Q)
    tris = h.simplices.copy()
    n = np.cross(Q[tris[:, 1]] - Q[tris[:, 0]], Q[tris[:, 2]] - Q[tris[:, 0]])
    inward = np.einsum("ij,ij->i", n, h.equations[:, :3]) < 0  # against qhull's outward normal
    tris[inward] = tris[inward][:, [0, 2, 1]]
    return solid_from_triangles(Q, tris, tolerance=1e-5)
