"""How a grasp set fares when the part sits off its nominal pose: the probability of force
closure and the 10th-percentile epsilon under pose error and friction uncertainty (Dex-Net's
robust Ferrari-Canny, with the verification stage's error model), for one set or for hundreds at
once (the robust ranking).

The part is displaced uniformly within +-``mm`` along each axis of the table plane and turned
within +-``deg`` about the approach axis through its centre of mass; the friction coefficient of a
sample is mu + N(0, sigma), clipped at 0.  The fingers stay where the nominal grasp put them and
close along the closing axis, so each fingertip's contact is where a ray from its side of the part
along its push first meets the displaced surface (the part's tessellation, with the node normals
evaluated on the exact surface, interpolated).  Each sample's contacts are scored with the run's
own contact model; a ray that misses, or a set that is not force closure, scores 0.  Every set is
scored on the same samples (common random numbers: two sets differ by their geometry, not by their
luck), seeded: the same sets, error and seed give the same figures.

The ray casts go to Embree (``embreex``, through trimesh) in one batch; without it, a numpy
Moller-Trumbore over every triangle does the same, slower.

The robust score of a set is ``epsilon_p10 x torque_share``.  ``torque_share`` (see
:func:`torque_share`) is the grip force the part's weight and the verification's shake need by slip
alone over the force they need once their torque about the contact line is counted: a set whose
line passes far from the centre of mass, where that torque rests on the contacts' torsional
friction, scores lower in proportion.  Ties, and sets with no epsilon_p10, fall back to ``p_fc x
torque_share``, then the nominal epsilon.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..kinds import GraspType
from ..tolerances import TOL, Tolerances
from . import pool, wrench

#: samples of the part's pose (Dex-Net: 25 per grasp)
SAMPLES = 25
#: the spread of the friction coefficient (Dex-Net: 0.1)
FRICTION_SIGMA = 0.1


@dataclass(frozen=True)
class Robustness:
    p_fc: float  # the share of pose samples that keep force closure
    epsilon_p10: float  # the 10th percentile of epsilon over the samples (0 where not force closure)
    samples: int
    pose_error: tuple[float, float]  # (mm, deg)
    friction_sigma: float = 0.0
    torque_share: float = 1.0  # min(1, F_slip / F_task), see the module docstring

    @property
    def score(self) -> float:
        return self.epsilon_p10 * self.torque_share

    def key(self) -> tuple[float, float]:
        return (self.score, self.p_fc * self.torque_share)

    def to_dict(self) -> dict:
        return {"p_fc": round(self.p_fc, 6), "epsilon_p10": self.epsilon_p10, "samples": self.samples,
                "pose_error_mm": self.pose_error[0], "pose_error_deg": self.pose_error[1],
                "friction_sigma": self.friction_sigma, "torque_share": round(self.torque_share, 6),
                "score": self.score}


class Caster:
    """First hits of rays on the part's tessellation (nodes (v, 3), triangles (m, 3), node normals
    (v, 3)): points, normals interpolated from the nodes', and whether the ray hit."""

    def __init__(self, nodes: np.ndarray, triangles: np.ndarray, node_normals: np.ndarray):
        self.V, self.F, self.N = (np.asarray(nodes, dtype=float), np.asarray(triangles, dtype=np.int64),
                                  np.asarray(node_normals, dtype=float))
        self._embree = None
        try:
            import trimesh
            from trimesh.ray.ray_pyembree import RayMeshIntersector

            self._embree = RayMeshIntersector(trimesh.Trimesh(self.V, self.F, process=False))
        except ImportError:  # no embreex: the numpy fallback
            pass

    @property
    def engine(self) -> str:
        return "embree" if self._embree is not None else "numpy"

    def first_hits(self, origins: np.ndarray, dirs: np.ndarray):
        o, d = np.asarray(origins, dtype=float), np.asarray(dirs, dtype=float)
        tri = self._embree.intersects_first(o, d) if self._embree is not None else self._brute(o, d)
        hit = tri >= 0
        pts = np.full(o.shape, np.nan)
        nrm = np.full(o.shape, np.nan)
        if hit.any():
            f = self.F[tri[hit]]
            a, b, c = self.V[f[:, 0]], self.V[f[:, 1]], self.V[f[:, 2]]
            oo, dd = o[hit], d[hit]
            # the hit in double precision on the triangle the cast found
            u, v, t, _ = _moller_trumbore(oo, dd, a, b - a, c - a, eps=1e-300)
            pts[hit] = oo + t[:, None] * dd
            w = np.clip(np.column_stack([1.0 - u - v, u, v]), 0.0, 1.0)
            n = np.einsum("ij,ijk->ik", w, self.N[f])
            nrm[hit] = n / np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
        return pts, nrm, hit

    def _brute(self, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        V, F = self.V, self.F
        a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
        e1, e2 = b - a, c - a
        out = np.full(len(origins), -1, dtype=np.int64)
        for i, (o, d) in enumerate(zip(origins, dirs)):
            u, v, t, ok = _moller_trumbore(o, d, a, e1, e2)
            good = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
            if good.any():
                out[i] = np.flatnonzero(good)[np.argmin(t[good])]
        return out


def _moller_trumbore(o, d, a, e1, e2, eps: float = 1e-12):
    """Barycentric u, v and ray parameter t of rays o + t d on triangles (a, a + e1, a + e2)
    (Moller-Trumbore; o and d one ray, or one per triangle), and where the ray is not
    parallel to the triangle."""
    d = np.broadcast_to(d, e1.shape)
    h = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(det) > eps
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = o - a
    q = np.cross(s, e1)
    u = inv * np.einsum("ij,ij->i", s, h)
    v = inv * np.einsum("ij,ij->i", d, q)
    t = inv * np.einsum("ij,ij->i", e2, q)
    return u, v, t, ok


@dataclass(frozen=True)
class PoseSamples:
    """The samples every set is scored on: shifts (n, 2) mm along the table plane's axes, turns
    (n,) rad about the approach, friction coefficients (n,)."""

    shift: np.ndarray
    turn: np.ndarray
    mu: np.ndarray

    @classmethod
    def draw(cls, pose_error: tuple[float, float], mu: float, samples: int = SAMPLES, seed: int = 0,
             friction_sigma: float = 0.0) -> "PoseSamples":
        rng = np.random.default_rng(seed)
        mm, deg = pose_error
        draws = rng.uniform(-1.0, 1.0, (samples, 3))
        f = rng.normal(0.0, 1.0, samples)
        return cls(draws[:, :2] * mm, np.radians(draws[:, 2] * deg), np.maximum(mu + friction_sigma * f, 0.0))


def robustness_many(points: np.ndarray, normals: np.ndarray, types, jaws: np.ndarray, closing_axes: np.ndarray,
                    approach_from: np.ndarray, caster: Caster, com: np.ndarray, contact, pose_error: tuple[float, float],
                    seed: int = 0, samples: int = SAMPLES, friction_sigma: float = 0.0,
                    torque_share: np.ndarray | None = None, tol: Tolerances = TOL,
                    workers: int = 1) -> list[Robustness]:
    """The robustness of s sets of k contacts, scored on the same samples.

    points, normals : (s, k, 3) nominal contacts and their outward normals (W); types : (s,) grasp
    types; jaws : (s, k) 1 or 2; closing_axes : (s, 3) W, from jaw 1 to jaw 2; torque_share : (s,)
    or None (1); workers: processes for the hulls.
    """
    P = np.asarray(points, dtype=float)
    s_n, k = P.shape[:2]
    a = np.asarray(approach_from, dtype=float) / np.linalg.norm(approach_from)
    com = np.asarray(com, dtype=float)
    x = np.asarray(closing_axes, dtype=float)
    x = x / np.linalg.norm(x, axis=1)[:, None]
    sign = np.where(np.asarray(types) == GraspType.INTERNAL, -1.0, 1.0)
    push = np.where((np.asarray(jaws) == 1)[..., None], 1.0, -1.0) * (sign[:, None] * x)[:, None, :].repeat(k, 1)
    reach = float(np.linalg.norm(np.ptp(caster.V, axis=0)))
    centre = P.mean(axis=1)
    # where each finger's ray starts: outside the part (external) or on the mid-plane between the
    # fingers (internal: they open from there)
    back = np.where(sign[:, None] > 0, reach, np.abs(np.einsum("skd,sd->sk", P - centre[:, None], x)) + 1e-3)
    start = P - push * back[..., None]
    u = np.cross(a, x)
    u /= np.linalg.norm(u, axis=1)[:, None]
    xt = np.cross(u, a)  # the closing axis flattened into the table plane
    smp = PoseSamples.draw(pose_error, contact.mu, samples, seed, friction_sigma)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    R = (np.eye(3)[None] + np.sin(smp.turn)[:, None, None] * K[None]
         + (1 - np.cos(smp.turn))[:, None, None] * (K @ K)[None])  # (n, 3, 3) about the approach axis
    t = smp.shift[:, 0, None, None] * xt[None] + smp.shift[:, 1, None, None] * u[None]  # (n, s, 3)
    # the fingers' rays in the frame of the displaced part: the inverse motion R^T (p - com - t) + com
    o = np.einsum("nskd,nde->nske", start[None] - com - t[:, :, None, :], R) + com
    d = np.einsum("skd,nde->nske", push, R)
    hp, hn, hit = caster.first_hits(o.reshape(-1, 3), d.reshape(-1, 3))
    hp, hn, hit = hp.reshape(o.shape), hn.reshape(o.shape), hit.reshape(o.shape[:3])
    eps = np.zeros((samples, s_n))
    which, blocks = [], []
    for i in range(samples):
        ok = np.flatnonzero(hit[i].all(axis=1))
        if not len(ok):
            continue
        c = replace(contact, mu=float(smp.mu[i]))
        B = wrench.model_wrenches(c, hp[i, ok].reshape(-1, 3), -hn[i, ok].reshape(-1, 3), com)
        blocks.append(B.reshape(len(ok), k, -1, 6))
        which += [(i, j) for j in ok]
    if which:
        e = pool.hull_epsilons(np.concatenate(blocks), workers, tol)
        rows, cols = np.array(which).T
        eps[rows, cols] = np.maximum(e, 0.0)
    share = np.ones(s_n) if torque_share is None else np.asarray(torque_share, dtype=float)
    p10 = np.percentile(eps, 10, axis=0)
    mm, deg = pose_error
    return [Robustness(float(np.mean(eps[:, j] > 0)), float(p10[j]), samples, (float(mm), float(deg)),
                       float(friction_sigma), float(share[j])) for j in range(s_n)]


def robustness(points: np.ndarray, normals: np.ndarray, grasp_type: str, jaw_of_contact, closing_axis: np.ndarray,
               approach_from: np.ndarray, nodes: np.ndarray, triangles: np.ndarray, node_normals: np.ndarray,
               com: np.ndarray, contact, pose_error: tuple[float, float], seed: int = 0, samples: int = SAMPLES,
               tol: Tolerances = TOL, friction_sigma: float = 0.0, caster: Caster | None = None,
               torque_share: float = 1.0) -> Robustness:
    """p_fc and the 10th-percentile epsilon of one grasp set under pose error.

    points, normals : (k, 3) the nominal contacts and their outward normals (W); jaw_of_contact :
    (k,) 1 or 2; closing_axis : (3,) W, from jaw 1 to jaw 2; nodes (v, 3), triangles (m, 3),
    node_normals (v, 3): the part's tessellation; contact: the run's ContactModel.
    """
    caster = caster or Caster(nodes, triangles, node_normals)
    return robustness_many(np.asarray(points, dtype=float)[None], np.asarray(normals, dtype=float)[None], [grasp_type],
                           np.asarray(jaw_of_contact)[None], np.asarray(closing_axis, dtype=float)[None], approach_from,
                           caster, com, contact, pose_error, seed, samples, friction_sigma,
                           np.array([torque_share]), tol)[0]


def torque_share(points: np.ndarray, com: np.ndarray, forces: np.ndarray, torsion_lever_mm: float) -> float:
    """For two soft contacts on a line e through the points, and a centre of mass at r_perp from it:
    min over the task forces f of 1 / sqrt(1 + (tau / (|f| gamma))^2), tau = (r_perp x f) . e the
    force's torque about the line.  That is the slip rule's grip force |f| / (2 mu) over the coupled
    soft-finger limit surface's |f| / (2 mu) sqrt(1 + (tau / (|f| gamma))^2) (:mod:`.task`).  Sets of
    three contacts, whose pair on one jaw holds the torque about the closing axis by a force couple,
    get 1."""
    P = np.asarray(points, dtype=float)
    if len(P) != 2:
        return 1.0
    e = (P[1] - P[0]) / np.linalg.norm(P[1] - P[0])
    r = np.asarray(com, dtype=float) - P.mean(axis=0)
    r = r - (r @ e) * e
    F = np.atleast_2d(np.asarray(forces, dtype=float))
    lever = np.abs(np.cross(r, F) @ e) / np.linalg.norm(F, axis=1)  # mm
    if torsion_lever_mm <= 0:
        return 1.0 if np.all(lever < 1e-9) else 0.0
    return float(np.min(1.0 / np.sqrt(1.0 + (lever / torsion_lever_mm) ** 2)))


def order(rb: list[Robustness | None], epsilon: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """Indices of the sets by robust score, best first (see the module docstring); sets without
    a figure (None: the gripper cannot place them) last, by epsilon."""
    big = [(-r.key()[0], -r.key()[1]) if r is not None else (np.inf, np.inf) for r in rb]
    k1, k2 = np.array([b[0] for b in big]), np.array([b[1] for b in big])
    return np.lexsort((np.asarray(ids), -np.asarray(epsilon, dtype=float), k2, k1))


__all__ = ["Caster", "FRICTION_SIGMA", "PoseSamples", "Robustness", "SAMPLES", "order", "robustness",
           "robustness_many", "torque_share"]
