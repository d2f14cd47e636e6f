"""Design metrics shared by both methods (``--method gafd`` and ``--method envelope``), so the
seed's section-5 claims can be measured side by side:

- ``contact_points``: the part's cloud points where a finger touches it at the grasp pose
  (within ``CONTACT_MM`` of the finger's surface): the contact patches;
- ``patch_epsilon``: the Ferrari-Canny epsilon of all patch points together, with the run's
  contact model (how well the fingers as made hold the part);
- ``closure``: ``form`` when the frictionless normals of the same patch points positively span
  the wrench space (first-order form closure, the linear program of :mod:`..grasp.formclosure`:
  the part cannot move at all, whatever the friction), else ``force`` when the patch epsilon is
  positive, else ``none``; ``form_closure_margin`` is the LP's margin and ``form_closure_epsilon``
  the frictionless epsilon (qhull) of the same points;
- ``approach_space_mm2``: free floor around the part at the grasp pose: the part's footprint
  grown by ``APPROACH_MARGIN_MM`` on the plane normal to the approach, minus the part's and the
  fingers' footprints; what is left for neighbouring parts and fixtures.  Its ratio to the
  same ring without fingers is ``approach_space_ratio``;
- the footprint, volume and mass of each finger (from export) and the payload's required force.
"""

from __future__ import annotations

import numpy as np
import shapely

from ..grasp import formclosure, quality
from ..grasp.wrench import model_wrenches
from ..kinds import ContactKind
from ..meshquery import MeshQuery

CONTACT_MM = 0.05
APPROACH_MARGIN_MM = 20.0
#: largest number of patch points per finger in the epsilon hulls (spread evenly)
MAX_PATCH_POINTS = 40


#: the probe's radius in the contact test (mm): a point on the surface is at distance 0
PROBE_MM = 1e-4


def contact_points(cloud_C: np.ndarray, finger_solids_C: list, deflection: float = 0.02,
                   clearances=None) -> list[np.ndarray]:
    """Indices of the cloud points within CONTACT_MM of each finger's surface beyond its imprint's
    clearance (``clearances``: one a finger, mm; None: 0), by exact point-to-triangle distances on
    a fine tessellation, whose chordal error is allowed for: the faces the finger closes on."""
    from ..occ import mesh

    out = []
    for solid, c in zip(finger_solids_C, clearances or [0.0] * len(finger_solids_C)):
        limit = CONTACT_MM + c + deflection + PROBE_MM
        d = MeshQuery(*mesh.shape_mesh(solid, deflection)).distances(cloud_C, limit)
        out.append(np.nonzero(d < limit)[0].astype(np.int64))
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


def patch_epsilon(points: np.ndarray, outward: np.ndarray, com: np.ndarray, contact,
                  model: ContactKind | None = None) -> float:
    """Epsilon of all patch points together (0.0 when not force closure)."""
    if len(points) == 0:
        return 0.0
    W = model_wrenches(contact, points, -outward, com, model).reshape(-1, 6)
    e = quality.hull_epsilon(W)
    return float(e) if np.isfinite(e) and e > 0 else 0.0


def footprint(V: np.ndarray, F: np.ndarray):
    """The projection of a triangle mesh on C's xy plane (normal to the approach), as a shapely
    geometry: the union of its triangles' shadows."""
    tri = V[F][:, :, :2]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    area2 = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    tri = tri[area2 > 1e-12]
    return shapely.union_all(shapely.polygons(np.concatenate([tri, tri[:, :1]], axis=1)), grid_size=1e-6)


def approach_space(part_nodes_C: np.ndarray, part_tris: np.ndarray, finger_meshes_C: list) -> dict:
    part_fp = footprint(part_nodes_C, part_tris)
    ring = part_fp.buffer(APPROACH_MARGIN_MM).difference(part_fp)
    fingers = shapely.union_all([footprint(V, F) for V, F in finger_meshes_C])
    free = ring.difference(fingers)
    return {"approach_space_mm2": float(free.area), "approach_ring_mm2": float(ring.area),
            "approach_space_ratio": float(free.area / ring.area) if ring.area > 0 else 0.0,
            "margin_mm": APPROACH_MARGIN_MM}


def closure_of(arr, design) -> tuple[str, float]:
    """(form | force | none, the form-closure LP's margin) of the patches a design's fingers share
    with the part at the grasp pose."""
    P, N, com_C, _ = _patches(arr, design)
    return _closure(arr, P, N, com_C)


def _patches(arr, design):
    pose = design.pose
    cloud_C = pose.to_C(arr.cloud.points)
    normals_C = arr.cloud.normals @ pose.R
    com_C = pose.to_C(arr.part.center_of_mass_mm[None])[0]
    clear = [max((t.clearance + t.side_clearance for t in b.params.tips), default=0.0)  # --clearance, --side-clearance
             for b in design.fingers]
    patches = contact_points(cloud_C, [b.solid for b in design.fingers], clearances=clear)
    chosen = np.concatenate([_spread(p, cloud_C, MAX_PATCH_POINTS) for p in patches]) if patches else np.empty(0, int)
    return cloud_C[chosen], normals_C[chosen], com_C, patches


def _closure(arr, P, N, com_C) -> tuple[str, float]:
    lp = formclosure.margin(formclosure.frictionless_wrenches(P, -N, com_C, arr.contact.torque_length_mm)) \
        if len(P) else 0.0
    if lp > 0:
        return "form", lp
    return ("force" if patch_epsilon(P, N, com_C, arr.contact) > 0 else "none"), 0.0


def evaluate(arr, design) -> dict:
    """Every metric of one design (frame C of its grasp pose)."""
    from ..occ import mesh

    pose = design.pose
    solids = [b.solid for b in design.fingers]
    P, N, com_C, patches = _patches(arr, design)
    eps = patch_epsilon(P, N, com_C, arr.contact)
    form = patch_epsilon(P, N, com_C, arr.contact, model=ContactKind.FRICTIONLESS)
    closure, lp = _closure(arr, P, N, com_C)
    meshes = [mesh.shape_mesh(s, 0.1) for s in solids]
    space = approach_space(pose.to_C(arr.cloud.mesh_nodes), arr.cloud.mesh_triangles, meshes)
    area_per_point = arr.part.area_mm2 / max(len(arr.cloud), 1)
    return {
        "contact_points": [int(len(p)) for p in patches],
        "contact_area_mm2": [float(len(p) * area_per_point) for p in patches],
        "patch_epsilon": eps,
        "closure": closure,
        "form_closure_margin": lp,
        "form_closure_epsilon": form,
        **space,
    }
