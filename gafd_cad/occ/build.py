"""Solid modelling for the fingers: primitives, checked booleans, chamfers, offsets, the
pipe-shell sweep of a section along a planar wire of lines and arcs, and STL output."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from OCP.BRepAlgoAPI import BRepAlgoAPI_Common, BRepAlgoAPI_Cut, BRepAlgoAPI_Fuse
from OCP.BRepBuilderAPI import (
    BRepBuilderAPI_MakeEdge,
    BRepBuilderAPI_MakeFace,
    BRepBuilderAPI_MakePolygon,
    BRepBuilderAPI_MakeWire,
)
from OCP.BRepFilletAPI import BRepFilletAPI_MakeChamfer
from OCP.BRepOffset import BRepOffset_Skin
from OCP.BRepOffsetAPI import BRepOffsetAPI_MakeOffsetShape, BRepOffsetAPI_MakePipeShell
from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox, BRepPrimAPI_MakeCylinder
from OCP.GC import GC_MakeArcOfCircle, GC_MakeSegment
from OCP.GeomAbs import GeomAbs_Intersection
from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt
from OCP.StlAPI import StlAPI_Writer
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS, TopoDS_Shape
from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape, TopTools_ListOfShape

from ..errors import OccError
from ..tolerances import TOL
from ..vec import unit
from . import heal, topo


def box(lo, hi) -> TopoDS_Shape:
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if np.any(hi - lo <= 0):
        raise OccError(f"box with non-positive size {hi - lo}")
    b = BRepPrimAPI_MakeBox(gp_Pnt(*lo), gp_Pnt(*hi))
    b.Build()
    if not b.IsDone():
        raise OccError("BRepPrimAPI_MakeBox failed")
    return b.Solid()


def prism(polygon, direction) -> TopoDS_Shape:
    """The solid swept by a closed planar polygon ((n, 3) corners) along the vector ``direction``."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakePrism
    from OCP.gp import gp_Vec

    poly = BRepBuilderAPI_MakePolygon()
    for q in np.asarray(polygon, dtype=float):
        poly.Add(gp_Pnt(*q))
    poly.Close()
    face = BRepBuilderAPI_MakeFace(poly.Wire(), True)
    if not face.IsDone():
        raise OccError("the prism's polygon is not a planar face")
    mk = BRepPrimAPI_MakePrism(face.Face(), gp_Vec(*map(float, direction)))
    mk.Build()
    if not mk.IsDone():
        raise OccError("BRepPrimAPI_MakePrism failed")
    return mk.Shape()


def cylinder(base, axis, radius: float, height: float) -> TopoDS_Shape:
    c = BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(*map(float, base)), gp_Dir(*map(float, axis))), float(radius),
                                 float(height))
    c.Build()
    if not c.IsDone():
        raise OccError("BRepPrimAPI_MakeCylinder failed")
    return c.Solid()


def _boolean(op, a, b, what: str, fuzzy: float = TOL.boolean_fuzzy_mm) -> TopoDS_Shape:
    args, tools = TopTools_ListOfShape(), TopTools_ListOfShape()
    args.Append(a)
    tools.Append(b)
    op.SetArguments(args)
    op.SetTools(tools)
    op.SetFuzzyValue(fuzzy)
    op.SetRunParallel(False)
    op.SetNonDestructive(True)  # the arguments stay as they are: a boolean on a finger never alters the finger
    op.Build()
    if not op.IsDone() or op.Shape().IsNull():
        raise OccError(f"boolean {what} failed")
    return op.Shape()


def cut(a, b, fuzzy: float = TOL.boolean_fuzzy_mm) -> TopoDS_Shape:
    return _boolean(BRepAlgoAPI_Cut(), a, b, "cut", fuzzy)


def fuse(a, b, fuzzy: float = TOL.boolean_fuzzy_mm) -> TopoDS_Shape:
    return _boolean(BRepAlgoAPI_Fuse(), a, b, "fuse", fuzzy)


def common(a, b, fuzzy: float = TOL.boolean_fuzzy_mm) -> TopoDS_Shape:
    return _boolean(BRepAlgoAPI_Common(), a, b, "common", fuzzy)


def cut_checked(a, b, what: str) -> TopoDS_Shape:
    """``a`` minus ``b``, checked: no solid of it inside out, and with the common part the whole
    of ``a``'s volume.  A fuzzy cut whose tool shares faces with ``a`` has been seen to remove
    nothing and return the material it should have removed as two more solids, the tool's box
    and an inside-out rest (negative volume), its common part empty: valid solids, wrong
    result.  Such a cut is done again exactly (no fuzzy value)."""
    for fuzzy in (TOL.boolean_fuzzy_mm, 0.0):
        out = cut(a, b, fuzzy)
        vols = [topo.volume_props(s)[0] for s in topo.subshapes(out, "solid") + topo.subshapes(common(a, b, fuzzy), "solid")]
        if makes_up(a, vols):
            return out
    total = topo.volume_props(a)[0]
    raise OccError(f"boolean cut of {what}: OpenCascade's result and its common part make {sum(vols):.3f} mm^3 "
                   f"of {total:.3f} mm^3")


def makes_up(whole, vols) -> bool:
    """Solids of volumes ``vols`` (mm^3) make up the solid ``whole``: none inside out (negative),
    their sum its volume within 0.1 %.  The check for booleans that return valid solids of the
    wrong shape (the M6's cut was 4 % over; OpenCascade's volume of a mug's trimmed B-spline
    pieces, cut right, adds up to 0.02 % over or under)."""
    total = topo.volume_props(whole)[0]
    return min(vols, default=0.0) >= 0.0 and abs(sum(vols) - total) <= 1e-3 * max(abs(total), 1.0) + 1e-3


def common_volume(a, b) -> float:
    """Volume (mm^3) of the intersection of two solids: the exact interference."""
    shape = common(a, b)
    if topo.count(shape, "solid") == 0:
        return 0.0
    return max(0.0, topo.volume_props(shape)[0])


def split_by_planes(shape, planes) -> list:
    """The solids of ``shape`` cut by infinite planes ``(point, normal)`` (BOPAlgo splitter),
    checked where a plane is normal to an axis: no solid of the result reaches across it.  The
    splitter has been seen to ignore most of 24 planes on a mug's 13 faces (its solids made up
    the mug, but one of them was 96 % of it); such a split is done again in two halves, each
    solid of the first split by the second half's planes, down to a plane at a time, and a
    plane that still fails raises :class:`OccError` (on the mug the common with a box bounded
    by such a plane was empty too, for planes over 2.5 mm of its x)."""
    planes = [(p, n) for p, n in planes if _crosses(topo.bbox(shape), p, n, 0.0)]
    if not planes:
        return topo.subshapes(shape, "solid")
    out = _splitter(shape, planes)
    if _split_ok(out, planes):
        return out
    if len(planes) == 1:
        raise OccError("splitting the part by planes failed: a solid of the split still reaches across its plane")
    k = len(planes) // 2
    return [q for half in split_by_planes(shape, planes[:k]) for q in split_by_planes(half, planes[k:])]


def _split_ok(out, planes) -> bool:
    """No solid reaches across a plane: one whose bounding box does (OpenCascade's "optimal" box
    of B-spline faces has been seen 0.9 mm too large) is judged by the vertices of its
    triangulation, which lie on its faces, within 0.1 mm (a right split's vertices have been seen
    0.055 mm across); a wrong split reaches millimetres across (2.6 to 48 mm on the mug, 67 mm on
    a corpus screw)."""
    from . import mesh

    for q in out:
        across = [(p, n) for p, n in planes if _crosses(topo.bbox(q), p, n, 1e-3)]
        if across:
            V, _ = mesh.shape_mesh(q, 0.1)
            if any(_crosses(np.array([V.min(axis=0), V.max(axis=0)]), p, n, 0.1) for p, n in across):
                return False
    return True


def _crosses(box, p, n, tol: float) -> bool:
    """The box ``[lo, hi]`` reaches more than ``tol`` mm to both sides of the plane; planes not
    normal to an axis are taken as crossing (not checked)."""
    n = np.asarray(n, float)
    a = int(np.argmax(np.abs(n)))
    if abs(abs(n[a]) - 1.0) > 1e-9:
        return True
    c = float(np.asarray(p, float)[a])
    return box[0][a] < c - tol and box[1][a] > c + tol


def _splitter(shape, planes) -> list:
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Splitter
    from OCP.gp import gp_Pln

    lo, hi = topo.bbox(shape)
    size = 10.0 * float(np.linalg.norm(hi - lo)) + 1.0
    args, tools = TopTools_ListOfShape(), TopTools_ListOfShape()
    args.Append(shape)
    for p, n in planes:
        tools.Append(BRepBuilderAPI_MakeFace(gp_Pln(gp_Pnt(*map(float, p)), gp_Dir(*map(float, n))),
                                             -size, size, -size, size).Face())
    sp = BRepAlgoAPI_Splitter()
    sp.SetArguments(args)
    sp.SetTools(tools)
    sp.SetFuzzyValue(TOL.boolean_fuzzy_mm)
    sp.SetRunParallel(False)
    sp.SetNonDestructive(True)
    sp.Build()
    if not sp.IsDone() or sp.Shape().IsNull():
        raise OccError("splitting the part by planes failed")
    return topo.subshapes(sp.Shape(), "solid")


def single_solid(shape, what: str) -> TopoDS_Shape:
    """The one solid of a boolean result, same-domain faces merged; raise otherwise."""
    solids = topo.subshapes(shape, "solid")
    if len(solids) != 1:
        raise OccError(f"{what}: expected one solid, got {len(solids)}")
    s = heal.unify(solids[0])
    if not topo.is_valid(s):
        s = solids[0]
        if not topo.is_valid(s):
            raise OccError(f"{what}: the solid is not valid (BRepCheck)")
    return s


def chamfer_box_edges(solid, lines: list[tuple[np.ndarray, np.ndarray]], distance: float) -> TopoDS_Shape:
    """Chamfer the straight edges of ``solid`` that run along the given lines (point, direction)."""
    if distance <= 0 or not lines:
        return solid
    mk = BRepFilletAPI_MakeChamfer(solid)
    emap = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(solid, TopAbs_EDGE, TopAbs_FACE, emap)
    added = 0
    for i in range(1, emap.Extent() + 1):
        e = TopoDS.Edge_s(emap.FindKey(i))
        a, b = _edge_ends(e)
        for p, d in lines:
            d = d / np.linalg.norm(d)
            if _on_line(a, p, d) and _on_line(b, p, d):
                mk.Add(float(distance), e)
                added += 1
    if not added:
        return solid
    mk.Build()
    if not mk.IsDone():
        raise OccError(f"chamfer of {added} edge(s) by {distance:g} mm failed")
    return mk.Shape()


def _edge_ends(e):
    from OCP.BRep import BRep_Tool

    v1, v2 = TopExp.FirstVertex_s(e), TopExp.LastVertex_s(e)
    p1, p2 = BRep_Tool.Pnt_s(v1), BRep_Tool.Pnt_s(v2)
    return np.array([p1.X(), p1.Y(), p1.Z()]), np.array([p2.X(), p2.Y(), p2.Z()])


def _on_line(q, p, d, tol=1e-6) -> bool:
    v = q - p
    return float(np.linalg.norm(v - (v @ d) * d)) < tol


def offset_solid(solid, distance: float) -> TopoDS_Shape:
    """The solid grown by ``distance`` mm (BRepOffsetAPI_MakeOffsetShape, faces extended to their
    intersections, so edges stay sharp: the grown solid holds the exact rounded offset).

    A part with internal voids is grown by its outer shell only (a finger never enters a void),
    which OpenCascade offsets where the whole solid fails (a hollow ball).  Raises OccError when
    neither works (thin-walled parts with many small faces): :func:`offset_near` offsets a
    smaller piece."""
    if distance == 0:
        return solid
    try:
        return _offset(solid, distance)
    except OccError:
        outer = heal.outer_solid(solid)
        if outer is solid:
            raise
        return _offset(outer, distance)


def offset_near(solid, lo, hi, distance: float) -> TopoDS_Shape:
    """The part of ``solid`` inside the box [lo, hi], grown by ``distance``: the offset a
    fingertip's imprint needs, of a piece simpler than the whole part."""
    piece = topo.subshapes(common(solid, box(lo, hi)), "solid")
    if len(piece) == 1:
        return offset_solid(piece[0], distance)
    if not piece:
        raise OccError("the part does not reach the fingertip's box")
    grown = [offset_solid(p, distance) for p in piece]
    out = grown[0]
    for g in grown[1:]:
        out = fuse(out, g)
    return out


def _offset(solid, distance: float) -> TopoDS_Shape:
    mk = BRepOffsetAPI_MakeOffsetShape()
    mk.PerformByJoin(solid, float(distance), 1e-4, BRepOffset_Skin, False, False, GeomAbs_Intersection, False)
    if not mk.IsDone():
        raise OccError(f"offsetting the part by {distance:g} mm failed")
    out = mk.Shape()
    solids = topo.subshapes(out, "solid")
    if solids:
        grown = solids[0]
    else:
        shells = topo.subshapes(out, "shell")
        if len(shells) != 1:
            raise OccError(f"offsetting the part by {distance:g} mm gave no solid")
        grown = heal.solid_from_shell(shells[0])
    vol, vol0 = topo.volume_props(grown)[0], topo.volume_props(solid)[0]
    if not topo.is_valid(grown) or (distance > 0) != (vol > vol0):
        raise OccError(f"offsetting the part by {distance:g} mm gave an invalid solid")
    return grown


def planar_path(points: np.ndarray, radius: float, min_radius: float = 0.0) -> tuple[list, list]:
    """Lines and tangent arcs through a 3-D polyline with corners rounded by ``radius``.

    A corner whose segments are too short for ``radius`` gets a smaller one, never below
    ``min_radius`` (a swept section needs a bend radius above its half thickness).
    Returns the OCC edges and a description ``[("line", a, b) | ("arc", a, m, b)]``.
    """
    P = np.asarray(points, dtype=float)
    pieces = []
    start = P[0]
    for k in range(1, len(P) - 1):
        a, b, c = P[k - 1], P[k], P[k + 1]
        u, v = unit(b - a), unit(c - b)
        turn = np.arccos(np.clip(u @ v, -1, 1))
        if turn < 1e-6:
            continue
        r = radius
        t = r * np.tan(turn / 2)
        t = min(t, 0.45 * np.linalg.norm(b - a), 0.45 * np.linalg.norm(c - b))
        r = t / np.tan(turn / 2)
        if r < min_radius:
            raise OccError(f"a bend of the finger path has room for a {r:.2f} mm radius only, "
                           f"below the {min_radius:.2f} mm the section needs")
        p1, p2 = b - u * t, b + v * t
        bis = unit(v - u)
        centre = b + bis * (r / np.cos(turn / 2))
        mid = centre + unit(b - centre) * r
        if np.linalg.norm(p1 - start) > 1e-9:
            pieces.append(("line", start, p1))
        pieces.append(("arc", p1, mid, p2))
        start = p2
    pieces.append(("line", start, P[-1]))
    edges = []
    for piece in pieces:
        if piece[0] == "line":
            seg = GC_MakeSegment(gp_Pnt(*piece[1]), gp_Pnt(*piece[2]))
            edges.append(BRepBuilderAPI_MakeEdge(seg.Value()).Edge())
        else:
            arc = GC_MakeArcOfCircle(gp_Pnt(*piece[1]), gp_Pnt(*piece[2]), gp_Pnt(*piece[3]))
            edges.append(BRepBuilderAPI_MakeEdge(arc.Value()).Edge())
    return edges, pieces


def sweep_rectangle(points: np.ndarray, radius: float, width: float, thickness: float,
                    binormal: np.ndarray) -> TopoDS_Shape:
    """Sweep a width x thickness rectangle along a planar path (lines and arcs) into a solid.

    ``binormal`` is the path plane's normal: the rectangle's ``width`` side stays along it.
    """
    edges, _ = planar_path(points, radius, min_radius=0.5 * thickness + 0.5)
    wmk = BRepBuilderAPI_MakeWire()
    for e in edges:
        wmk.Add(e)
    if not wmk.IsDone():
        raise OccError("building the finger's path wire failed")
    spine = wmk.Wire()
    P = np.asarray(points, dtype=float)
    t0 = unit(P[1] - P[0])
    bn = unit(np.asarray(binormal, dtype=float))
    nn = np.cross(bn, t0)
    c = P[0]
    corners = [c + bn * width / 2 + nn * thickness / 2, c - bn * width / 2 + nn * thickness / 2,
               c - bn * width / 2 - nn * thickness / 2, c + bn * width / 2 - nn * thickness / 2]
    poly = BRepBuilderAPI_MakePolygon()
    for q in corners:
        poly.Add(gp_Pnt(*q))
    poly.Close()
    pipe = BRepOffsetAPI_MakePipeShell(spine)
    pipe.SetMode(gp_Dir(*bn))
    pipe.Add(poly.Wire(), False, False)
    pipe.Build()
    if not pipe.IsDone() or not pipe.MakeSolid():
        raise OccError("the pipe-shell sweep of the finger body failed")
    solid = topo.subshapes(pipe.Shape(), "solid")
    if len(solid) != 1:
        raise OccError("the pipe-shell sweep of the finger body gave no solid")
    s = heal.orient(solid[0])
    return s


def write_stl(shape, path: Path, deflection: float, angular_rad: float = TOL.stl_angular_rad) -> None:
    """Binary STL (mm) from a fresh mesh of ``shape``."""
    from .mesh import triangulate

    triangulate(shape, deflection, angular_rad)
    w = StlAPI_Writer()
    w.ASCIIMode = False
    if not w.Write(shape, os.fspath(path)):
        raise OccError(f"STL export of {Path(path).name} failed")
