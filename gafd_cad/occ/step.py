"""STEP and STL exchange: read a part with its units, write named, coloured solids and
assemblies (XCAF) with a fixed header, write watertight STL."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from OCP.APIHeaderSection import APIHeaderSection_MakeHeader
from OCP.IFSelect import IFSelect_RetDone
from OCP.Interface import Interface_Static
from OCP.Message import Message, Message_Gravity
from OCP.Quantity import Quantity_Color, Quantity_TOC_RGB
from OCP.STEPCAFControl import STEPCAFControl_Reader, STEPCAFControl_Writer
from OCP.STEPControl import STEPControl_AsIs, STEPControl_Reader
from OCP.TCollection import TCollection_ExtendedString, TCollection_HAsciiString
from OCP.TColStd import TColStd_SequenceOfAsciiString
from OCP.TDataStd import TDataStd_Name
from OCP.TDF import TDF_Label, TDF_LabelSequence
from OCP.TDocStd import TDocStd_Document
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS_Shape
from OCP.XCAFDoc import XCAFDoc_ColorSurf, XCAFDoc_DocumentTool

from ..errors import OccError
from .transform import trsf_from_matrix

_quiet_done = False


def _quiet() -> None:
    """Silence OpenCascade's own messages on stdout (the CLI owns the terminal)."""
    global _quiet_done
    if _quiet_done:
        return
    for printer in Message.DefaultMessenger_s().Printers():
        printer.SetTraceLevel(Message_Gravity.Message_Fail)
    _quiet_done = True


@dataclass(frozen=True)
class StepRead:
    shape: TopoDS_Shape
    #: length unit names declared in the file, e.g. ``["MILLIMETRE"]`` or ``["INCH"]``
    length_units: tuple[str, ...]
    roots: int


def read_step(path: Path) -> StepRead:
    """Read every root of a STEP file into one shape, converted to millimetres.

    OpenCascade converts lengths to the session unit, which gafd-cad pins to mm
    (``xstep.cascade.unit``).  Raises :class:`OccError` when the file is not readable STEP.
    """
    _quiet()
    Interface_Static.SetCVal_s("xstep.cascade.unit", "MM")
    reader = STEPControl_Reader()
    status = reader.ReadFile(os.fspath(path))
    if status != IFSelect_RetDone:
        raise OccError(f"{path}: not a readable STEP file ({str(status).rsplit('_', 1)[-1]})")
    lu, au, su = TColStd_SequenceOfAsciiString(), TColStd_SequenceOfAsciiString(), TColStd_SequenceOfAsciiString()
    reader.FileUnits(lu, au, su)
    units = tuple(lu.Value(i).ToCString() for i in range(1, lu.Length() + 1))
    nroots = reader.NbRootsForTransfer()
    reader.TransferRoots()
    if reader.NbShapes() == 0:
        raise OccError(f"{path}: the STEP file holds no shape entities")
    return StepRead(reader.OneShape(), units, nroots)


def read_step_names(path: Path) -> list[tuple[str, TopoDS_Shape]]:
    """Read a STEP file through XCAF and return ``(name, shape)`` of every free top-level
    shape and, for assemblies, every component (located), in file order."""
    _quiet()
    doc = TDocStd_Document(TCollection_ExtendedString("gafd"))
    reader = STEPCAFControl_Reader()
    reader.SetNameMode(True)
    reader.SetColorMode(True)
    if reader.ReadFile(os.fspath(path)) != IFSelect_RetDone or not reader.Transfer(doc):
        raise OccError(f"{path}: not a readable STEP file")
    tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    labels = TDF_LabelSequence()
    tool.GetFreeShapes(labels)
    out: list[tuple[str, TopoDS_Shape]] = []

    def name_of(label: TDF_Label) -> str:
        attr = TDataStd_Name()
        if label.FindAttribute(TDataStd_Name.GetID_s(), attr):
            return attr.Get().ToExtString()
        return ""

    for i in range(1, labels.Length() + 1):
        top = labels.Value(i)
        if tool.IsAssembly_s(top):
            comps = TDF_LabelSequence()
            tool.GetComponents_s(top, comps, False)
            for j in range(1, comps.Length() + 1):
                comp = comps.Value(j)
                ref = TDF_Label()
                tool.GetReferredShape_s(comp, ref)
                nm = name_of(comp) or name_of(ref)
                out.append((nm, tool.GetShape_s(comp)))
        else:
            out.append((name_of(top), tool.GetShape_s(top)))
    return out


@dataclass(frozen=True)
class Component:
    """One named, coloured solid placed by a 4x4 pose (mm) in an assembly."""

    name: str
    shape: TopoDS_Shape
    rgb: tuple[float, float, float] = (0.7, 0.7, 0.7)
    pose: np.ndarray | None = None


#: fixed header values: the same inputs give byte-identical STEP files
HEADER_TIMESTAMP = "2000-01-01T00:00:00"
HEADER_AUTHOR = "gafd-cad"


def write_step(components: list[Component], path: Path, *, assembly_name: str | None = None,
               description: str = "gafd-cad output") -> None:
    """Write named, coloured solids to STEP AP214 (mm).

    One component without ``assembly_name`` is written as a single named part; otherwise an
    XCAF assembly named ``assembly_name`` holds every component at its pose.
    """
    _quiet()
    Interface_Static.SetCVal_s("write.step.unit", "MM")
    Interface_Static.SetCVal_s("write.step.schema", "AP214IS")
    Interface_Static.SetIVal_s("write.step.assembly", 1)
    doc = TDocStd_Document(TCollection_ExtendedString("gafd"))
    shapes = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    colors = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())

    def add_part(c: Component) -> TDF_Label:
        label = shapes.AddShape(c.shape, False, False)
        TDataStd_Name.Set_s(label, TCollection_ExtendedString(c.name))
        colors.SetColor(label, Quantity_Color(*c.rgb, Quantity_TOC_RGB), XCAFDoc_ColorSurf)
        return label

    if assembly_name is None and len(components) == 1 and components[0].pose is None:
        add_part(components[0])
    else:
        top = shapes.NewShape()
        TDataStd_Name.Set_s(top, TCollection_ExtendedString(assembly_name or "assembly"))
        for c in components:
            part = add_part(c)
            loc = TopLoc_Location() if c.pose is None else TopLoc_Location(trsf_from_matrix(c.pose))
            comp = shapes.AddComponent(top, part, loc)
            TDataStd_Name.Set_s(comp, TCollection_ExtendedString(c.name))
        shapes.UpdateAssemblies()

    writer = STEPCAFControl_Writer()
    writer.SetNameMode(True)
    writer.SetColorMode(True)
    if not writer.Transfer(doc, STEPControl_AsIs):
        raise OccError(f"STEP export of {path.name}: transfer failed")
    model = writer.ChangeWriter().Model()
    header = APIHeaderSection_MakeHeader(model)
    header.SetName(TCollection_HAsciiString(path.name))
    header.SetTimeStamp(TCollection_HAsciiString(HEADER_TIMESTAMP))
    header.SetAuthorValue(1, TCollection_HAsciiString(HEADER_AUTHOR))
    header.SetOrganizationValue(1, TCollection_HAsciiString(HEADER_AUTHOR))
    header.SetOriginatingSystem(TCollection_HAsciiString("gafd-cad"))
    header.SetDescriptionValue(1, TCollection_HAsciiString(description))
    status = writer.Write(os.fspath(path))
    if status != IFSelect_RetDone:
        raise OccError(f"STEP export of {path.name} failed ({str(status).rsplit('_', 1)[-1]})")
    canonical_styles(Path(path))


_ENTITY = re.compile(r"#(\d+) = (.*?);\n(?=#\d+ = |ENDSEC;)", re.S)
_REF = re.compile(r"#(\d+)")


def canonical_styles(path: Path) -> None:
    """Write the colour styles in a fixed order.

    OpenCascade writes an assembly's styled items in the order of a map keyed by memory
    addresses, so two identical runs differ there.  The styles are the file's last block, one
    group per MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION; sort the groups by the
    item they colour and renumber the block's entities in the new order (forward references
    are legal in ISO 10303-21).
    """
    text = path.read_text()
    start = text.find("MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION")
    if start < 0:
        return
    start = text.rfind("\n#", 0, start) + 1
    end = text.find("ENDSEC;", start)
    block = text[start:end]
    ents = _ENTITY.findall(text[start:end + len("ENDSEC;")])
    if not ents or sum(len(f"#{i} = {b};\n") for i, b in ents) != len(block):
        return  # not the layout this canonicaliser knows: leave the file as written
    groups, cur = [], []
    for i, body in ents:
        if body.startswith("MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION") and cur:
            groups.append(cur)
            cur = []
        cur.append((int(i), body))
    groups.append(cur)
    ids = {i for g in groups for i, _ in g}

    def key(g):
        for _, body in g:
            if body.startswith("STYLED_ITEM"):
                return int(_REF.findall(body)[-1])
        return -1

    groups.sort(key=key)
    body_of = {i: b for g in groups for i, b in g}
    # entities in first-visit order from each sorted group's head (a colour shared by several
    # groups goes with the first of them, whichever wrote it)
    order, seen = [], set()

    def visit(i: int) -> None:
        if i in seen or i not in ids:
            return
        seen.add(i)
        order.append(i)
        for m in _REF.findall(body_of[i]):
            visit(int(m))

    for g in groups:
        visit(g[0][0])
    order += [i for g in groups for i, _ in g if i not in seen]
    first = min(ids)
    new = {old: first + k for k, old in enumerate(order)}
    out = "".join(f"#{new[i]} = " + _REF.sub(lambda m: f"#{new.get(int(m.group(1)), int(m.group(1)))}"
                                                if int(m.group(1)) in ids else m.group(0), body_of[i]) + ";\n"
                  for i in order)
    path.write_text(text[:start] + out + text[end:])
