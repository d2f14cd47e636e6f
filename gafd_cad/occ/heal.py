"""Rebuild surfaces: heal with ShapeFix, sew lone faces and open shells into solids,
unify same-domain faces, orient closed solids outward."""

from __future__ import annotations

from OCP.BRepBuilderAPI import BRepBuilderAPI_Sewing
from OCP.BRepLib import BRepLib
from OCP.ShapeFix import ShapeFix_Shape, ShapeFix_Solid
from OCP.ShapeUpgrade import ShapeUpgrade_UnifySameDomain
from OCP.TopoDS import TopoDS, TopoDS_Shape

from ..errors import OccError
from . import topo


def fix(shape: TopoDS_Shape, precision: float) -> TopoDS_Shape:
    """ShapeFix_Shape with the given working precision (mm)."""
    sf = ShapeFix_Shape(shape)
    sf.SetPrecision(precision)
    sf.SetMaxTolerance(max(precision * 100, 0.01))
    sf.Perform()
    out = sf.Shape()
    if out.IsNull():
        raise OccError("ShapeFix_Shape returned an empty shape")
    return out


def sew(shape: TopoDS_Shape, tolerance: float) -> tuple[TopoDS_Shape, int]:
    """Sew every face of ``shape`` into shells (BRepBuilderAPI_Sewing); returns the sewn
    shape and the number of free edges left (0: every shell is closed)."""
    sewing = BRepBuilderAPI_Sewing(tolerance)
    for f in topo.subshapes(shape, "face"):
        sewing.Add(f)
    sewing.Perform()
    out = sewing.SewedShape()
    if out.IsNull():
        raise OccError("sewing the faces gave an empty shape")
    return out, sewing.NbFreeEdges()


def solid_from_shell(shell: TopoDS_Shape) -> TopoDS_Shape:
    """A solid bounded by a closed shell, oriented outward."""
    sf = ShapeFix_Solid()
    solid = sf.SolidFromShell(TopoDS.Shell_s(shell))
    if solid.IsNull():
        raise OccError("could not make a solid from a closed shell")
    return orient(solid)


def outer_solid(solid: TopoDS_Shape) -> TopoDS_Shape:
    """The solid bounded by the outer shell of ``solid``: its internal voids filled (a finger
    never enters a void, and OpenCascade offsets the outer shell where the hollow solid fails)."""
    from OCP.BRepClass3d import BRepClass3d

    solids = topo.subshapes(solid, "solid")
    if len(solids) != 1 or topo.count(solid, "shell") < 2:
        return solid
    shell = BRepClass3d.OuterShell_s(solids[0])
    return solid if shell.IsNull() else solid_from_shell(shell)


def orient(solid: TopoDS_Shape) -> TopoDS_Shape:
    s = TopoDS.Solid_s(solid)
    BRepLib.OrientClosedSolid_s(s)
    vol, _ = topo.volume_props(s)
    if vol < 0:
        s = TopoDS.Solid_s(s.Reversed())
    return s


def unify(solid: TopoDS_Shape) -> TopoDS_Shape:
    """Merge faces lying on the same surface (ShapeUpgrade_UnifySameDomain)."""
    u = ShapeUpgrade_UnifySameDomain(solid, True, True, False)
    u.AllowInternalEdges(False)
    u.Build()
    out = u.Shape()
    if out.IsNull():
        return solid
    if topo.kind(out) != "solid":
        solids = topo.subshapes(out, "solid")
        if len(solids) != 1:
            return solid
        out = solids[0]
    return out
