"""Design metrics shared by both methods (``--method gafd`` and ``--method envelope``), so the
seed's section-5 claims can be measured side by side:

- ``contact_points``: the part's cloud points where a finger touches it at the grasp pose
  (within ``CONTACT_MM`` of the finger's surface): the contact patches;
- ``patch_epsilon``: the Ferrari-Canny epsilon of all patch points together, with the run's
  contact model (how well the fingers as made hold the part);
- ``form_closure``: the same patch points hold the part without friction (frictionless
  epsilon > 0): the part cannot move at all, whatever the friction;
- ``approach_space_mm2``: free floor around the part at the grasp pose: the part's footprint
  grown by ``APPROACH_MARGIN_MM`` on the plane normal to the approach, minus the part's and the
  fingers' footprints; what is left for neighbouring parts and fixtures.  Its ratio to the
  same ring without fingers is ``approach_space_ratio``;
- the footprint, volume and mass of each finger (from export) and the payload's required force.
"""

from __future__ import annotations

import numpy as np

CONTACT_MM = 0.05
APPROACH_MARGIN_MM = 20.0
#: largest number of patch points per finger in the epsilon hulls (spread evenly)
MAX_PATCH_POINTS = 40


def contact_points(cloud_C: np.ndarray, finger_solids_C: list, deflection: float = 0.02) -> list[np.ndarray]:
    """Indices of the cloud points within CONTACT_MM of each finger's surface (python-fcl
    point-to-triangle distances on a fine tessellation, after a bounding-box prefilter)."""
    import fcl

    from .clash import mesh_object
    from .occ import mesh

    out = []
    probe = fcl.CollisionObject(fcl.Sphere(1e-4), fcl.Transform())
    for solid in finger_solids_C:
        V, F = mesh.shape_mesh(solid, deflection)
        obj = mesh_object(V, F)
        lo, hi = V.min(axis=0) - 1.0, V.max(axis=0) + 1.0
        near = np.nonzero(np.all((cloud_C >= lo) & (cloud_C <= hi), axis=1))[0]
        hits = []
        for i in near:
            probe.setTranslation(cloud_C[i])
            d = fcl.distance(probe, obj, fcl.DistanceRequest(), fcl.DistanceResult())
            if d < CONTACT_MM + deflection:
                hits.append(int(i))
        out.append(np.array(hits, dtype=np.int64))
    return out


def _spread(idx: np.ndarray, pts: np.ndarray, count: int) -> np.ndarray:
    """Up to ``count`` of the points, farthest-point sampled (deterministic)."""
    if len(idx) <= count:
        return idx
    chosen = [int(idx[0])]
    d = np.linalg.norm(pts[idx] - pts[idx[0]], axis=1)
    for _ in range(count - 1):
        k = int(np.argmax(d))
        chosen.append(int(idx[k]))
        d = np.minimum(d, np.linalg.norm(pts[idx] - pts[idx[k]], axis=1))
    return np.array(chosen)


def patch_epsilon(points: np.ndarray, outward: np.ndarray, com: np.ndarray, contact, model: str | None = None) -> float:
    """Epsilon of all patch points together (0.0 when not force closure)."""
    from .grasp import quality
    from .grasp.wrench import contact_wrenches

    if len(points) == 0:
        return 0.0
    m = model or contact.model
    W = contact_wrenches(points, -outward, com, m, mu=0.0 if m == "frictionless" else contact.mu,
                         torque_length=contact.torque_length_mm, cone_edges=contact.cone_edges,
                         torsion_lever=contact.torsion_lever_mm).reshape(-1, 6)
    e = quality.hull_epsilon(W)
    return float(e) if np.isfinite(e) and e > 0 else 0.0


def footprint(V: np.ndarray, F: np.ndarray):
    """The projection of a triangle mesh on C's xy plane (normal to the approach), as a shapely
    geometry: the union of its triangles' shadows."""
    import shapely

    tri = V[F][:, :, :2]
    area2 = np.abs(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]))
    tri = tri[area2 > 1e-12]
    return shapely.union_all(shapely.polygons(np.concatenate([tri, tri[:, :1]], axis=1)), grid_size=1e-6)


def approach_space(part_nodes_C: np.ndarray, part_tris: np.ndarray, finger_meshes_C: list) -> dict:
    import shapely

    part_fp = footprint(part_nodes_C, part_tris)
    ring = part_fp.buffer(APPROACH_MARGIN_MM).difference(part_fp)
    fingers = shapely.union_all([footprint(V, F) for V, F in finger_meshes_C])
    free = ring.difference(fingers)
    return {"approach_space_mm2": float(free.area), "approach_ring_mm2": float(ring.area),
            "approach_space_ratio": float(free.area / ring.area) if ring.area > 0 else 0.0,
            "margin_mm": APPROACH_MARGIN_MM}


def evaluate(arr, design) -> dict:
    """Every metric of one design (frame C of its grasp pose)."""
    from .occ import mesh

    pose = design.pose
    cloud_C = pose.to_C(arr.cloud.points)
    normals_C = arr.cloud.normals @ pose.R
    com_C = pose.to_C(arr.part.center_of_mass_mm[None])[0]
    solids = [s for _, s in design.fingers]
    patches = contact_points(cloud_C, solids)
    chosen = np.concatenate([_spread(p, cloud_C, MAX_PATCH_POINTS) for p in patches]) if patches else np.empty(0, int)
    P, N = cloud_C[chosen], normals_C[chosen]
    eps = patch_epsilon(P, N, com_C, arr.contact)
    form = patch_epsilon(P, N, com_C, arr.contact, model="frictionless")
    meshes = [mesh.shape_mesh(s, 0.1) for s in solids]
    space = approach_space(pose.to_C(arr.cloud.mesh_nodes), arr.cloud.mesh_triangles, meshes)
    area_per_point = arr.part.area_mm2 / max(len(arr.cloud), 1)
    return {
        "contact_points": [int(len(p)) for p in patches],
        "contact_area_mm2": [float(len(p) * area_per_point) for p in patches],
        "patch_epsilon": eps,
        "closure": "form" if form > 0 else ("force" if eps > 0 else "none"),
        "form_closure_epsilon": form,
        **space,
    }
