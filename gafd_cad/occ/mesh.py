"""Tessellation (BRepMesh) into numpy arrays, with exact B-rep points and outward normals
evaluated on the faces' surfaces at the mesh nodes' (u, v), not facet normals."""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepGProp import BRepGProp_Face
from OCP.BRepLib import BRepLib
from OCP.BRepMesh import BRepMesh_IncrementalMesh
from OCP.BRepTools import BRepTools
from OCP.GeomAbs import GeomAbs_C0
from OCP.gp import gp_Pnt, gp_Vec
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_REVERSED
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS, TopoDS_Shape
from OCP.TopTools import TopTools_IndexedDataMapOfShapeListOfShape

from ..errors import OccError


@dataclass(frozen=True)
class Tessellation:
    """A triangle mesh of a set of faces.

    nodes : (n, 3) float  node positions (mm), exact surface points
    normals : (n, 3) float  exact outward unit normals of the node's own face
    face_index : (n,) int  0-based index of the node's face in the list meshed
    sharp : (n,) bool  node lies on a sharp (C0) edge or a vertex between faces
    triangles : (m, 3) int  node indices, counter-clockwise seen from outside
    uv : (n, 2) float  surface parameters of each node on its face (nan without UV)
    sharp_segments : (q, 2, 3) float  polyline segments of the sharp edges (mm)
    """

    nodes: np.ndarray
    normals: np.ndarray
    face_index: np.ndarray
    sharp: np.ndarray
    triangles: np.ndarray
    uv: np.ndarray
    sharp_segments: np.ndarray


def triangulate(shape: TopoDS_Shape, linear_mm: float, angular_rad: float) -> None:
    """Mesh every face of ``shape`` in place (replacing a coarser earlier mesh)."""
    BRepTools.Clean_s(shape)
    m = BRepMesh_IncrementalMesh(shape, float(linear_mm), False, float(angular_rad), True)
    if not m.IsDone():
        raise OccError(f"BRepMesh failed with deflection {linear_mm:g} mm")


def tessellate(shape: TopoDS_Shape, faces: list, *, exact_normals: bool = True,
               sharp_angle_rad: float | None = None) -> Tessellation:
    """Collect the (already computed) triangulation of ``faces`` of ``shape``.

    With ``exact_normals`` the node points and normals are evaluated on the B-rep surface
    (``BRepGProp_Face``, which honours the face orientation) at each node's (u, v).  With
    ``sharp_angle_rad``, edges whose faces meet at a larger angle are marked sharp (``sharp``,
    ``sharp_segments``); without it nothing is marked.
    """
    edge_faces = TopTools_IndexedDataMapOfShapeListOfShape()
    TopExp.MapShapesAndAncestors_s(shape, TopAbs_EDGE, TopAbs_FACE, edge_faces)
    if sharp_angle_rad is not None:
        BRepLib.EncodeRegularity_s(shape, float(sharp_angle_rad))

    all_nodes, all_normals, all_fi, all_sharp, all_tris, all_uv, segments = [], [], [], [], [], [], []
    offset = 0
    P, V = gp_Pnt(), gp_Vec()
    for k, face in enumerate(faces):
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(face, loc)
        if tri is None or tri.NbNodes() == 0:
            continue
        trsf = loc.Transformation()
        n = tri.NbNodes()
        nodes = np.empty((n, 3))
        for i in range(1, n + 1):
            p = tri.Node(i).Transformed(trsf)
            nodes[i - 1] = (p.X(), p.Y(), p.Z())
        tris = np.array([tri.Triangle(i).Get() for i in range(1, tri.NbTriangles() + 1)], dtype=np.int64) - 1
        if face.Orientation() == TopAbs_REVERSED:
            tris = tris[:, [0, 2, 1]]
        normals = np.zeros((n, 3))
        uv = (np.array([(q.X(), q.Y()) for q in (tri.UVNode(i) for i in range(1, n + 1))])
              if tri.HasUVNodes() else np.full((n, 2), np.nan))
        if exact_normals and tri.HasUVNodes():
            gf = BRepGProp_Face(face)
            bad = []
            for i in range(n):
                gf.Normal(float(uv[i, 0]), float(uv[i, 1]), P, V)
                mag = V.Magnitude()
                if mag < 1e-12:
                    bad.append(i)
                    continue
                nodes[i] = (P.X(), P.Y(), P.Z())
                normals[i] = (V.X() / mag, V.Y() / mag, V.Z() / mag)
            # singular points (a sphere's poles): evaluate a hair towards a neighbouring triangle
            for i in bad:
                owner = np.nonzero((tris == i).any(axis=1))[0]
                if len(owner) == 0:
                    continue
                c = uv[tris[owner[0]]].mean(axis=0)
                q = uv[i] + 1e-6 * (c - uv[i]) / max(np.linalg.norm(c - uv[i]), 1e-300)
                gf.Normal(float(q[0]), float(q[1]), P, V)
                mag = V.Magnitude()
                if mag > 1e-12:
                    normals[i] = (V.X() / mag, V.Y() / mag, V.Z() / mag)
        else:
            normals = _area_weighted_normals(nodes, tris)
        sharp = np.zeros(n, dtype=bool)
        exp = TopExp_Explorer(face, TopAbs_EDGE)
        while sharp_angle_rad is not None and exp.More():
            edge = TopoDS.Edge_s(exp.Current())
            exp.Next()
            if _is_sharp(edge, face, edge_faces):
                poly = BRep_Tool.PolygonOnTriangulation_s(edge, tri, loc)
                if poly is not None:
                    idx = np.array([poly.Node(j) for j in range(1, poly.NbNodes() + 1)]) - 1
                    sharp[idx] = True
                    if len(idx) > 1:
                        segments.append(np.stack([nodes[idx[:-1]], nodes[idx[1:]]], axis=1))
        all_nodes.append(nodes)
        all_normals.append(normals)
        all_fi.append(np.full(n, k, dtype=np.int64))
        all_sharp.append(sharp)
        all_tris.append(tris + offset)
        all_uv.append(uv)
        offset += n
    if not all_nodes:
        raise OccError("the part has no triangulated faces")
    return Tessellation(
        np.vstack(all_nodes), np.vstack(all_normals), np.concatenate(all_fi),
        np.concatenate(all_sharp), np.vstack(all_tris), np.vstack(all_uv),
        np.vstack(segments) if segments else np.empty((0, 2, 3)),
    )


def surface_points(faces: list, face_index: np.ndarray, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact points and outward unit normals at (u, v) on the given faces.

    face_index : (s,) index into ``faces``; uv : (s, 2).  Returns points (s, 3), normals
    (s, 3) and ok (s,) False where the surface is singular (normal undefined).
    """
    pts = np.zeros((len(uv), 3))
    nrm = np.zeros((len(uv), 3))
    ok = np.zeros(len(uv), dtype=bool)
    P, V = gp_Pnt(), gp_Vec()
    for k in np.unique(face_index):
        gf = BRepGProp_Face(faces[int(k)])
        for s in np.nonzero(face_index == k)[0]:
            gf.Normal(float(uv[s, 0]), float(uv[s, 1]), P, V)
            mag = V.Magnitude()
            pts[s] = (P.X(), P.Y(), P.Z())
            if mag > 1e-12:
                nrm[s] = (V.X() / mag, V.Y() / mag, V.Z() / mag)
                ok[s] = True
    return pts, nrm, ok


def _is_sharp(edge, face, edge_faces) -> bool:
    idx = edge_faces.FindIndex(edge)
    if idx == 0:
        return False
    others = [TopoDS.Face_s(f) for f in edge_faces.FindFromIndex(idx) if not f.IsSame(face)]
    if not others:  # a seam or a pole of this face, or a free edge of an open shell
        return not (BRep_Tool.Degenerated_s(edge) or BRep_Tool.IsClosed_s(edge, face))
    for other in others:
        if not BRep_Tool.HasContinuity_s(edge, face, other):
            return True
        if BRep_Tool.Continuity_s(edge, face, other) == GeomAbs_C0:
            return True
    return False


def _area_weighted_normals(nodes: np.ndarray, tris: np.ndarray) -> np.ndarray:
    fn = np.cross(nodes[tris[:, 1]] - nodes[tris[:, 0]], nodes[tris[:, 2]] - nodes[tris[:, 0]])
    out = np.zeros_like(nodes)
    for j in range(3):
        np.add.at(out, tris[:, j], fn)
    mag = np.linalg.norm(out, axis=1, keepdims=True)
    return out / np.where(mag > 0, mag, 1.0)


#: meshes of whole shapes already computed: (shape, deflections) -> (vertices, triangles)
_MESHES: OrderedDict = OrderedDict()
_MESHES_KEPT = 64


def shape_mesh(shape: TopoDS_Shape, linear_mm: float, angular_rad: float = 0.35) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) and triangles (m, 3) of a whole shape, with coincident nodes of
    neighbouring faces merged so the mesh is watertight for a closed solid.

    Each shape is tessellated once per deflection: later calls return the arrays computed first
    (read-only), whatever other mesh BRepMesh has attached to the shape since."""
    from . import topo

    key = (hash(shape), int(shape.Orientation()), float(linear_mm), float(angular_rad))
    hit = _MESHES.get(key)
    if hit is not None and hit[0].IsEqual(shape):
        _MESHES.move_to_end(key)
        return hit[1], hit[2]
    triangulate(shape, linear_mm, angular_rad)
    t = tessellate(shape, topo.subshapes(shape, "face"), exact_normals=False, sharp_angle_rad=None)
    V, F = weld(t.nodes, t.triangles, tol=max(linear_mm * 1e-3, 1e-7))
    V.flags.writeable = False
    F.flags.writeable = False
    _MESHES[key] = (shape, V, F)
    while len(_MESHES) > _MESHES_KEPT:
        _MESHES.popitem(last=False)
    return V, F


def weld(nodes: np.ndarray, tris: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Merge nodes closer than ``tol`` and drop the triangles that degenerate."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    pairs = cKDTree(nodes).query_pairs(tol, output_type="ndarray")
    n = len(nodes)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    # representative of each cluster: its first node, so the output order is stable
    first = np.full(label.max() + 1, n)
    np.minimum.at(first, label, np.arange(n))
    order = np.argsort(first)
    new_id = np.empty_like(order)
    new_id[order] = np.arange(len(order))
    v = nodes[first[order]]
    f = new_id[label[tris]]
    keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    return v, f[keep]
