"""Topology queries, mass properties, validity and point classification."""

from __future__ import annotations

import numpy as np
from OCP.Bnd import Bnd_Box
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepClass3d import BRepClass3d, BRepClass3d_SolidClassifier
from OCP.BRepGProp import BRepGProp
from OCP.gp import gp_Pnt
from OCP.GProp import GProp_GProps
from OCP.TopAbs import (
    TopAbs_COMPOUND,
    TopAbs_EDGE,
    TopAbs_FACE,
    TopAbs_IN,
    TopAbs_ON,
    TopAbs_SHELL,
    TopAbs_SOLID,
)
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS, TopoDS_Shape
from OCP.TopTools import TopTools_IndexedMapOfShape

_KIND = {
    "solid": TopAbs_SOLID,
    "shell": TopAbs_SHELL,
    "face": TopAbs_FACE,
    "edge": TopAbs_EDGE,
    "compound": TopAbs_COMPOUND,
}


def kind(shape: TopoDS_Shape) -> str:
    """The shape type as a lower-case word (``solid``, ``shell``, ``compound`` ...)."""
    return str(shape.ShapeType()).rsplit("_", 1)[-1].lower()


def subshapes(shape: TopoDS_Shape, what: str) -> list:
    """Distinct sub-shapes of one type, in OpenCascade's stable map order."""
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, _KIND[what], m)
    cast = {"solid": TopoDS.Solid_s, "shell": TopoDS.Shell_s, "face": TopoDS.Face_s, "edge": TopoDS.Edge_s}[what]
    return [cast(m.FindKey(i)) for i in range(1, m.Extent() + 1)]


def count(shape: TopoDS_Shape, what: str) -> int:
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, _KIND[what], m)
    return m.Extent()


def is_valid(shape: TopoDS_Shape) -> bool:
    return not shape.IsNull() and BRepCheck_Analyzer(shape).IsValid()


def volume_props(shape: TopoDS_Shape) -> tuple[float, np.ndarray]:
    """Volume (mm^3) and centre of mass (mm) of a solid."""
    g = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, g)
    c = g.CentreOfMass()
    return float(g.Mass()), np.array([c.X(), c.Y(), c.Z()])


def inertia(shape: TopoDS_Shape) -> np.ndarray:
    """Inertia tensor (3, 3) about the centre of mass of a solid of unit density (mm^5)."""
    g = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, g)
    m = g.MatrixOfInertia()
    return np.array([[m.Value(i, j) for j in (1, 2, 3)] for i in (1, 2, 3)])


def ray_entries(shape: TopoDS_Shape, origins: np.ndarray, direction: np.ndarray,
                reach: float) -> tuple[np.ndarray, np.ndarray]:
    """For each ray from ``origins`` along ``direction``: the distance (mm) to its first crossing
    of the shape's faces within ``reach``, and to its last entry into the solid (the start of the
    material it leaves last, or still holds at ``reach``; the first crossing where OpenCascade
    gives no entry); nan where it meets none."""
    from OCP.gp import gp_Dir, gp_Lin
    from OCP.IntCurveSurface import IntCurveSurface_In
    from OCP.IntCurvesFace import IntCurvesFace_ShapeIntersector

    hit = IntCurvesFace_ShapeIntersector()
    hit.Load(shape, 1e-7)
    d = gp_Dir(*map(float, direction))
    first, last = np.full(len(origins), np.nan), np.full(len(origins), np.nan)
    for i, o in enumerate(np.asarray(origins, dtype=float)):
        hit.Perform(gp_Lin(gp_Pnt(*o), d), 0.0, float(reach))
        if not hit.IsDone() or hit.NbPnt() == 0:
            continue
        w = [(hit.WParameter(k), hit.Transition(k) == IntCurveSurface_In) for k in range(1, hit.NbPnt() + 1)]
        first[i] = min(t for t, _ in w)
        last[i] = max((t for t, into in w if into), default=first[i])
    return first, last


def area(shape: TopoDS_Shape) -> float:
    g = GProp_GProps()
    BRepGProp.SurfaceProperties_s(shape, g)
    return float(g.Mass())


def bbox(shape: TopoDS_Shape, optimal: bool = True) -> np.ndarray:
    """Axis-aligned bounding box as ``[[xmin, ymin, zmin], [xmax, ymax, zmax]]`` (mm)."""
    b = Bnd_Box()
    if optimal:
        BRepBndLib.AddOptimal_s(shape, b, False, False)
    else:
        BRepBndLib.Add_s(shape, b, True)
    x0, y0, z0, x1, y1, z1 = b.Get()
    return np.array([[x0, y0, z0], [x1, y1, z1]])


def distance(a: TopoDS_Shape, b: TopoDS_Shape) -> float:
    """Exact smallest distance (mm) between the boundaries of two shapes (0 where they touch or
    cross; a shape wholly inside another is not detected: check interference first)."""
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape

    from ..errors import OccError

    d = BRepExtrema_DistShapeShape(a, b)
    if not d.IsDone():
        raise OccError("BRepExtrema_DistShapeShape failed")
    return float(d.Value())


def point_distance(shape: TopoDS_Shape, point) -> float:
    """Exact distance (mm) from a point to the boundary of ``shape``."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex

    x, y, z = (float(v) for v in point)
    return distance(BRepBuilderAPI_MakeVertex(gp_Pnt(x, y, z)).Vertex(), shape)


def outer_shell_faces(solid: TopoDS_Shape) -> list:
    """Faces of the solid's outer shell (internal voids excluded)."""
    shell = BRepClass3d.OuterShell_s(TopoDS.Solid_s(solid))
    if shell.IsNull():
        return []
    return subshapes(shell, "face")


def face_index_map(shape: TopoDS_Shape) -> TopTools_IndexedMapOfShape:
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_FACE, m)
    return m


def classify(solid: TopoDS_Shape, points: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Classify points against a solid: +1 inside, 0 on the boundary, -1 outside."""
    clf = BRepClass3d_SolidClassifier(solid)
    out = np.empty(len(points), dtype=int)
    for i, p in enumerate(np.asarray(points, dtype=float)):
        clf.Perform(gp_Pnt(*p), tol)
        st = clf.State()
        out[i] = 1 if st == TopAbs_IN else (0 if st == TopAbs_ON else -1)
    return out


__all__ = [
    "area",
    "bbox",
    "classify",
    "count",
    "distance",
    "face_index_map",
    "inertia",
    "is_valid",
    "kind",
    "outer_shell_faces",
    "subshapes",
    "volume_props",
]


def round_surface(face) -> tuple[str, float, np.ndarray, np.ndarray] | None:
    """("cylinder" or "sphere", radius, axis (a unit vector; any for a sphere), centre on the axis)
    of a face whose surface is one of them; None otherwise."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.GeomAbs import GeomAbs_Cylinder, GeomAbs_Sphere

    ad = BRepAdaptor_Surface(face)
    k = ad.GetType()
    if k == GeomAbs_Cylinder:
        c = ad.Cylinder()
        ax, o = c.Axis().Direction(), c.Axis().Location()
        return "cylinder", float(c.Radius()), np.array([ax.X(), ax.Y(), ax.Z()]), np.array([o.X(), o.Y(), o.Z()])
    if k == GeomAbs_Sphere:
        sp = ad.Sphere()
        o = sp.Location()
        return "sphere", float(sp.Radius()), np.array([0.0, 0.0, 1.0]), np.array([o.X(), o.Y(), o.Z()])
    return None
