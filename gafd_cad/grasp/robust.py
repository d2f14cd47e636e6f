"""How a grasp set fares when the part sits off its nominal pose: the probability of force
closure and the 10th-percentile epsilon under pose error (Dex-Net's robust Ferrari-Canny, with the
verification stage's error model).

The part is displaced uniformly within +-``mm`` along each axis of the table plane and turned
within +-``deg`` about the approach axis through its centre of mass; the fingers stay where the
nominal grasp put them and close along the closing axis, so each fingertip's contact is where a
ray from its side of the part along its push first meets the displaced surface (the part's
tessellation, with the node normals evaluated on the exact surface, interpolated).  Each sample's
contacts are scored with the run's own contact model; a ray that misses, or a set that is not force
closure, scores 0.  Seeded: the same set, error and seed give the same figures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinds import GraspType
from ..tolerances import TOL, Tolerances
from . import quality, wrench

#: samples of the part's pose (Dex-Net: 25 per grasp)
SAMPLES = 25


@dataclass(frozen=True)
class Robustness:
    p_fc: float  # the share of pose samples that keep force closure
    epsilon_p10: float  # the 10th percentile of epsilon over the samples (0 where not force closure)
    samples: int
    pose_error: tuple[float, float]  # (mm, deg)

    def to_dict(self) -> dict:
        return {"p_fc": round(self.p_fc, 6), "epsilon_p10": self.epsilon_p10, "samples": self.samples,
                "pose_error_mm": self.pose_error[0], "pose_error_deg": self.pose_error[1]}


def _first_hits(V: np.ndarray, F: np.ndarray, N: np.ndarray, origins: np.ndarray, dirs: np.ndarray):
    """(points, outward normals, hit) of the first crossing of each ray with the mesh (Moller-
    Trumbore over every triangle; normals interpolated from the nodes')."""
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    e1, e2 = b - a, c - a
    pts = np.full(origins.shape, np.nan)
    nrm = np.full(origins.shape, np.nan)
    hit = np.zeros(len(origins), dtype=bool)
    for i, (o, d) in enumerate(zip(origins, dirs)):
        h = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, h)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = o - a
        u = inv * np.einsum("ij,ij->i", s, h)
        q = np.cross(s, e1)
        v = inv * (q @ d)
        t = inv * np.einsum("ij,ij->i", e2, q)
        good = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
        if not good.any():
            continue
        k = np.flatnonzero(good)[np.argmin(t[good])]
        hit[i] = True
        pts[i] = o + t[k] * d
        w = np.array([1.0 - u[k] - v[k], u[k], v[k]])
        n = w @ N[F[k]]
        nrm[i] = n / max(np.linalg.norm(n), 1e-300)
    return pts, nrm, hit


def robustness(points: np.ndarray, normals: np.ndarray, grasp_type: str, jaw_of_contact, closing_axis: np.ndarray,
               approach_from: np.ndarray, nodes: np.ndarray, triangles: np.ndarray, node_normals: np.ndarray,
               com: np.ndarray, contact, pose_error: tuple[float, float], seed: int = 0, samples: int = SAMPLES,
               tol: Tolerances = TOL) -> Robustness:
    """p_fc and the 10th-percentile epsilon of one grasp set under pose error.

    points, normals : (k, 3) the nominal contacts and their outward normals (W); jaw_of_contact :
    (k,) 1 or 2; closing_axis : (3,) W, from jaw 1 to jaw 2; nodes (v, 3), triangles (m, 3),
    node_normals (v, 3): the part's tessellation; contact: the run's ContactModel.
    """
    P = np.asarray(points, dtype=float)
    x = np.asarray(closing_axis, dtype=float) / np.linalg.norm(closing_axis)
    a = np.asarray(approach_from, dtype=float) / np.linalg.norm(approach_from)
    com = np.asarray(com, dtype=float)
    sign = 1.0 if grasp_type != GraspType.INTERNAL else -1.0
    push = np.array([sign * x if j == 1 else -sign * x for j in jaw_of_contact])
    reach = float(np.linalg.norm(np.ptp(nodes, axis=0)))
    centre = P.mean(axis=0)
    # where each finger's ray starts: outside the part (external) or on the mid-plane between the
    # fingers (internal: they open from there)
    start = P - push * (reach if sign > 0 else np.abs((P - centre) @ x)[:, None] + 1e-3)
    u = np.cross(a, x)
    u /= np.linalg.norm(u)
    xt = np.cross(u, a)  # the closing axis flattened into the table plane
    rng = np.random.default_rng(seed)
    mm, deg = pose_error
    eps = np.zeros(samples)
    for s in range(samples):
        dx, dy = rng.uniform(-mm, mm, 2)
        th = np.radians(rng.uniform(-deg, deg))
        # the fingers' rays in the frame of the displaced part: the inverse motion
        K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        R = np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K  # about the approach axis
        t = dx * xt + dy * u
        o = (start - com - t) @ R + com  # R^T (p - com - t) + com
        d = push @ R
        hit_p, hit_n, hit = _first_hits(nodes, triangles, node_normals, o, d)
        if not hit.all():
            continue
        W = wrench.model_wrenches(contact, hit_p, -hit_n, com)
        e = quality.hull_epsilon(W.reshape(-1, 6), tol)
        eps[s] = max(e, 0.0)
    return Robustness(float(np.mean(eps > 0)), float(np.percentile(eps, 10)), samples, (float(mm), float(deg)))


def of_design(design, arr, pose_error: tuple[float, float], seed: int = 0, samples: int = SAMPLES,
              tol: Tolerances = TOL) -> Robustness:
    """The robustness of a design's grasp set, the fingers as the design placed them."""
    g, p, c = design.grasp, design.pose, arr.cloud
    return robustness(g.points, g.normals, g.type, p.jaw_of_contact, p.R[:, 0], design.setup.approach_from,
                      c.mesh_nodes, c.mesh_triangles, c.mesh_normals, arr.part.center_of_mass_mm, arr.contact,
                      pose_error, seed, samples, tol)


__all__ = ["Robustness", "SAMPLES", "of_design", "robustness"]
