"""Data arrangement, point cloud (seed 4.1 steps 3-5): mesh the part with BRepMesh, spread a
dense point cloud over the mesh, lift every point onto the exact B-rep surface through its
face's (u, v), give it the exact outward normal of that face and its face id, mark which
points a fingertip can touch, and draw the N random samples.

The cloud is area-uniform: points fall in mesh triangles with probability proportional to
their area, at barycentric (u, v), then are evaluated on the surface, so planar faces (which
BRepMesh leaves without interior nodes) get points as densely as curved ones.

A point is a candidate contact when it lies on the outer shell (not an internal void), at
least ``edge_clearance`` from every sharp edge (the contact patch stays on one face and the
normal is defined) and a probe ball of the contact patch radius can touch it from outside
(not inside a hole or slot narrower than the fingertip).  Hands on a :class:`PointCloud` and
the indices of the samples.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from ..errors import GeometryError
from ..meshquery import MeshQuery
from ..tolerances import RULES, TOL, DesignRules, Tolerances
from .load import Part

log = logging.getLogger(__name__)

#: the cloud's own random stream: point ids of a part do not depend on --seed
CLOUD_SEED = 20170101


@dataclass(frozen=True)
class PointCloud:
    """Points spread over the part with exact normals, and the mesh they came from.

    points : (n, 3) float  on the B-rep surface (mm)
    normals : (n, 3) float  outward unit normals
    face_ids : (n,) int  1-based face id (``S-n``)
    candidate : (n,) bool  a fingertip can touch the point (see module docstring)
    mesh_nodes : (v, 3), mesh_triangles : (m, 3)  the BRepMesh tessellation (per face, not welded)
    mesh_face_ids : (v,) int  1-based face id of each node; mesh_normals : (v, 3) its exact
        outward normal on that face
    """

    points: np.ndarray
    normals: np.ndarray
    face_ids: np.ndarray
    candidate: np.ndarray
    mesh_nodes: np.ndarray = field(repr=False)
    mesh_triangles: np.ndarray = field(repr=False)
    deflection_mm: float = 0.0
    probe_radius_mm: float = 0.0
    edge_clearance_mm: float = 0.0
    mesh_face_ids: np.ndarray | None = field(default=None, repr=False)
    mesh_normals: np.ndarray | None = field(default=None, repr=False)

    def __len__(self) -> int:
        return len(self.points)


def contact_limits(part: Part, patch_radius_mm: float, rules: DesignRules = RULES) -> tuple[float, float]:
    """The probe ball's radius and the edge clearance (mm) for a fingertip's contact patch:
    the patch must fit outside the part at the contact and stay on one face."""
    probe = max(patch_radius_mm, rules.probe_min_radius_mm)
    clearance = max(rules.edge_clearance_min_mm, min(rules.edge_clearance_patch_fraction * patch_radius_mm,
                                                     rules.edge_clearance_size_fraction * float(np.min(part.size_mm))))
    return probe, clearance


def default_deflection(part: Part, tol: Tolerances = TOL) -> float:
    return float(np.linalg.norm(part.size_mm)) * tol.mesh_rel_deflection


def build_cloud(part: Part, deflection_mm: float | None = None, *, probe_radius_mm: float = 1.0,
                edge_clearance_mm: float = 0.25, size: int = 10000, tol: Tolerances = TOL) -> PointCloud:
    """Mesh ``part`` and spread ``size`` points over it (``candidate`` marks contacts)."""
    from ..occ import mesh

    defl = float(deflection_mm) if deflection_mm else default_deflection(part, tol)
    if defl <= 0:
        raise GeometryError(f"mesh deflection must be > 0 mm, got {defl}")
    mesh.triangulate(part.solid, defl, tol.mesh_angular_rad)
    t = mesh.tessellate(part.solid, list(part.faces), exact_normals=True,
                        sharp_angle_rad=np.radians(tol.sharp_edge_deg))
    rng = np.random.default_rng(CLOUD_SEED)
    tri = t.triangles
    corners = t.nodes[tri]
    area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    uv_ok = ~np.isnan(t.uv[tri]).any(axis=(1, 2))
    area = np.where(uv_ok, area, 0.0)
    if area.sum() <= 0:
        raise GeometryError("the part's mesh has no area with surface parameters; re-export the part")
    pick = rng.choice(len(tri), size=int(size), p=area / area.sum())
    r1, r2 = rng.random(size), rng.random(size)
    flip = r1 + r2 > 1.0
    r1, r2 = np.where(flip, 1.0 - r1, r1), np.where(flip, 1.0 - r2, r2)
    bary = np.column_stack([1.0 - r1 - r2, r1, r2])
    uv = np.einsum("sk,skd->sd", bary, t.uv[tri[pick]])
    findex = t.face_index[tri[pick, 0]]
    order = np.lexsort((pick, findex))  # group by face, then triangle: stable ids
    uv, findex = uv[order], findex[order]
    pts, nrm, ok = mesh.surface_points(list(part.faces), findex, uv)
    face_ids = findex + 1
    reachable_face = np.isin(face_ids, np.fromiter(part.reachable_face_ids, dtype=np.int64))
    cand = ok & reachable_face
    if len(t.sharp_segments) and edge_clearance_mm > 0:
        cand &= _edge_distance(pts, t.sharp_segments, edge_clearance_mm) >= edge_clearance_mm
    if cand.any():
        cand[cand] = _probe_clear(t.nodes, tri, pts[cand], nrm[cand], probe_radius_mm, defl)
    return PointCloud(pts, nrm, face_ids, cand, t.nodes, tri, defl, probe_radius_mm, edge_clearance_mm,
                      t.face_index + 1, t.normals)


def _edge_distance(points: np.ndarray, segments: np.ndarray, clearance: float) -> np.ndarray:
    """Distance (mm, to within clearance / 8) from each point to the nearest sharp edge."""
    from scipy.spatial import cKDTree

    step = clearance / 4.0
    a, b = segments[:, 0], segments[:, 1]
    length = np.linalg.norm(b - a, axis=1)
    count = np.maximum(1, np.ceil(length / step).astype(int))
    reps = np.repeat(np.arange(len(segments)), count + 1)
    frac = np.concatenate([np.linspace(0.0, 1.0, c + 1) for c in count])
    dense = a[reps] + frac[:, None] * (b - a)[reps]
    d, _ = cKDTree(dense).query(points, k=1, distance_upper_bound=4.0 * clearance)
    return d


def _probe_clear(nodes, tris, points, normals, radius: float, defl: float) -> np.ndarray:
    """A ball of ``radius`` resting on each point from outside (centre p + radius n) meets no
    other part of the mesh (the ball shrunk by the mesh's chordal error)."""
    gap = max(0.05 * radius, 2.0 * defl)
    return MeshQuery(nodes, tris).balls_clear(points + radius * normals, max(radius - gap, 1e-3))


def select_points(cloud: PointCloud, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` distinct candidate points drawn uniformly at random (the cloud is area-uniform),
    returned sorted by point id."""
    idx = np.nonzero(cloud.candidate)[0]
    if len(idx) == 0:
        raise GeometryError("no point of the part can be touched by a fingertip (every face is an internal void, "
                            "narrower than the contact patch or too close to an edge); check the part")
    if n > len(idx):
        raise GeometryError(f"--points {n} exceeds the {len(idx)} touchable points of the cloud; "
                            f"use fewer points")
    return np.sort(rng.choice(idx, size=int(n), replace=False))


def torque_length(cloud: PointCloud, com: np.ndarray) -> float:
    """GraspIt!'s ``maxRadius``: the largest distance from the centre of mass to the surface (mm),
    over the mesh nodes, which lie on the exact surface."""
    return float(np.max(np.linalg.norm(cloud.mesh_nodes - com, axis=1)))
