"""Headless pictures of the result, rendered off-screen with VTK (which cadquery installs and
which renders through EGL without a display): shaded triangle meshes with edges, points and
normals as glyphs, lines for grasp sets.  Only the CLI and the HTML report call this."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class MeshItem:
    vertices: np.ndarray
    triangles: np.ndarray
    rgb: tuple = (0.8, 0.8, 0.8)
    opacity: float = 1.0
    edges: bool = False


@dataclass
class PointsItem:
    points: np.ndarray
    rgb: tuple = (0.1, 0.3, 0.9)
    size: float = 4.0
    normals: np.ndarray | None = None
    normal_length: float = 3.0


@dataclass
class LinesItem:
    segments: np.ndarray  # (k, 2, 3)
    rgb: tuple = (0.9, 0.1, 0.1)
    width: float = 3.0


@dataclass
class View:
    direction: tuple = (1.0, -1.2, 0.8)  # from the focal point towards the camera
    up: tuple = (0.0, 0.0, 1.0)
    title: str = ""
    zoom: float = 1.0


@dataclass
class Scene:
    items: list = field(default_factory=list)


def _vtk():
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import vtk

    vtk.vtkObject.GlobalWarningDisplayOff()
    return vtk


def _polydata(vtk, V, F):
    pts = vtk.vtkPoints()
    pts.SetNumberOfPoints(len(V))
    for i, p in enumerate(np.asarray(V, dtype=float)):
        pts.SetPoint(i, *p)
    cells = vtk.vtkCellArray()
    for t in np.asarray(F, dtype=np.int64):
        cells.InsertNextCell(3)
        for j in t:
            cells.InsertCellPoint(int(j))
    pd = vtk.vtkPolyData()
    pd.SetPoints(pts)
    pd.SetPolys(cells)
    return pd


def render(scene: Scene, view: View, path: Path, size=(900, 700)) -> Path:
    vtk = _vtk()
    ren = vtk.vtkRenderer()
    ren.SetBackground(1.0, 1.0, 1.0)
    ren.SetBackground2(0.86, 0.89, 0.94)
    ren.GradientBackgroundOn()
    for item in scene.items:
        if isinstance(item, MeshItem):
            pd = _polydata(vtk, item.vertices, item.triangles)
            normals = vtk.vtkPolyDataNormals()
            normals.SetInputData(pd)
            normals.SetFeatureAngle(35.0)
            normals.SplittingOn()
            mapper = vtk.vtkPolyDataMapper()
            mapper.SetInputConnection(normals.GetOutputPort())
            actor = vtk.vtkActor()
            actor.SetMapper(mapper)
            prop = actor.GetProperty()
            prop.SetColor(*item.rgb)
            prop.SetOpacity(item.opacity)
            prop.SetSpecular(0.25)
            prop.SetSpecularPower(20)
            ren.AddActor(actor)
            if item.edges:
                fe = vtk.vtkFeatureEdges()
                fe.SetInputData(pd)
                fe.BoundaryEdgesOff()
                fe.ManifoldEdgesOff()
                fe.NonManifoldEdgesOff()
                fe.FeatureEdgesOn()
                fe.SetFeatureAngle(30.0)
                em = vtk.vtkPolyDataMapper()
                em.SetInputConnection(fe.GetOutputPort())
                em.ScalarVisibilityOff()
                ea = vtk.vtkActor()
                ea.SetMapper(em)
                ea.GetProperty().SetColor(0.15, 0.15, 0.15)
                ea.GetProperty().SetLineWidth(1.2)
                ren.AddActor(ea)
        elif isinstance(item, PointsItem):
            pts = vtk.vtkPoints()
            for p in np.asarray(item.points, dtype=float):
                pts.InsertNextPoint(*p)
            pd = vtk.vtkPolyData()
            pd.SetPoints(pts)
            sphere = vtk.vtkSphereSource()
            sphere.SetRadius(item.size / 10.0)
            sphere.SetThetaResolution(10)
            sphere.SetPhiResolution(10)
            g = vtk.vtkGlyph3D()
            g.SetInputData(pd)
            g.SetSourceConnection(sphere.GetOutputPort())
            g.ScalingOff()
            m = vtk.vtkPolyDataMapper()
            m.SetInputConnection(g.GetOutputPort())
            a = vtk.vtkActor()
            a.SetMapper(m)
            a.GetProperty().SetColor(*item.rgb)
            ren.AddActor(a)
            if item.normals is not None:
                segs = np.stack([item.points, item.points + item.normal_length * np.asarray(item.normals)], axis=1)
                ren.AddActor(_lines_actor(vtk, segs, (0.1, 0.6, 0.2), 1.5))
        elif isinstance(item, LinesItem):
            ren.AddActor(_lines_actor(vtk, item.segments, item.rgb, item.width))
    cam = ren.GetActiveCamera()
    cam.SetPosition(*np.asarray(view.direction, dtype=float))
    cam.SetFocalPoint(0, 0, 0)
    cam.SetViewUp(*view.up)
    ren.ResetCamera()
    cam.Zoom(view.zoom)
    ren.TwoSidedLightingOn()
    key = vtk.vtkLight()
    key.SetLightTypeToCameraLight()
    key.SetPosition(0.4, 0.6, 1.0)
    key.SetIntensity(0.9)
    ren.AddLight(key)
    fill = vtk.vtkLight()
    fill.SetLightTypeToCameraLight()
    fill.SetPosition(-0.6, -0.3, 1.0)
    fill.SetIntensity(0.45)
    ren.AddLight(fill)
    if view.title:
        txt = vtk.vtkTextActor()
        txt.SetInput(view.title)
        txt.GetTextProperty().SetFontSize(18)
        txt.GetTextProperty().SetColor(0.1, 0.1, 0.1)
        txt.SetDisplayPosition(12, size[1] - 30)
        ren.AddActor2D(txt)
    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetMultiSamples(8)
    win.AddRenderer(ren)
    win.SetSize(*size)
    win.Render()
    w2i = vtk.vtkWindowToImageFilter()
    w2i.SetInput(win)
    w2i.ReadFrontBufferOff()
    w2i.Update()
    writer = vtk.vtkPNGWriter()
    writer.SetFileName(os.fspath(path))
    writer.SetInputConnection(w2i.GetOutputPort())
    writer.Write()
    win.Finalize()
    return Path(path)


def _lines_actor(vtk, segments, rgb, width):
    pts = vtk.vtkPoints()
    lines = vtk.vtkCellArray()
    for a, b in np.asarray(segments, dtype=float):
        i = pts.InsertNextPoint(*a)
        j = pts.InsertNextPoint(*b)
        lines.InsertNextCell(2)
        lines.InsertCellPoint(i)
        lines.InsertCellPoint(j)
    pd = vtk.vtkPolyData()
    pd.SetPoints(pts)
    pd.SetLines(lines)
    m = vtk.vtkPolyDataMapper()
    m.SetInputData(pd)
    a = vtk.vtkActor()
    a.SetMapper(m)
    a.GetProperty().SetColor(*rgb)
    a.GetProperty().SetLineWidth(width)
    return a
