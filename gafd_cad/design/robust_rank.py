"""The robust ranking (issue 13): the best M realisable sets by nominal epsilon, scored under the
verification's pose error and friction uncertainty (:mod:`..grasp.robust`) and weighed by the
torque their contact line leaves the weight (:mod:`..grasp.task`), then offered to the design loop
by robust score (``--rank robust``) or by epsilon as before (``--rank epsilon``).  Either way every
evaluated set keeps its figures, so Table 1 shows both orders side by side."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..grasp import robust
from ..grasp.ranking import GraspCandidate
from ..kinds import ContactKind
from ..tolerances import TOL, Tolerances
from . import pose

#: the verification's linear shake (g; its SimSettings.shake_g), which the torque share weighs with the weight
SHAKE_G = 2.0
#: sets the robust pass scores (the best by nominal epsilon among the realisable ones)
DEFAULT_SETS = 200


@dataclass(frozen=True)
class RobustRanking:
    rank: str  # epsilon | robust: the order the design loop receives
    offered: tuple[GraspCandidate, ...]  # in that order, ``rank`` renumbered 1..
    figures: dict  # grasp id -> Robustness (None: the gripper cannot place the set)
    epsilon_order: tuple[str, ...]  # the evaluated ids by nominal epsilon
    robust_order: tuple[str, ...]  # the same ids by robust score
    engine: str  # the ray caster

    def to_dict(self, shown: int = 20) -> dict:
        eps_rank = {g: i + 1 for i, g in enumerate(self.epsilon_order)}
        rob_rank = {g: i + 1 for i, g in enumerate(self.robust_order)}
        eps = {c.id: float(c.epsilon) for c in self.offered}
        some = next((r for r in self.figures.values() if r is not None), None)
        return {"rank": self.rank, "sets": len(self.figures), "samples": some.samples if some else robust.SAMPLES,
                "pose_error_mm": some.pose_error[0] if some else None,
                "pose_error_deg": some.pose_error[1] if some else None,
                "friction_sigma": some.friction_sigma if some else None, "ray_caster": self.engine,
                "score": "epsilon_p10 x torque_share; ties: p_fc x torque_share, then epsilon",
                "torque_share": "slip-only over torque-aware grip force for the weight and the verification's shake",
                "top": [{"id": g, "robust_rank": rob_rank[g], "epsilon_rank": eps_rank[g], "epsilon": eps.get(g),
                         **(self.figures[g].to_dict() if self.figures[g] is not None else {})}
                        for g in self.robust_order[:shown]]}


def task_forces(setup: pose.Setup, p: pose.GraspPose, shake_g: float = SHAKE_G) -> np.ndarray:
    """(7, 3) the forces the part feels per unit weight: its weight, and its weight with the
    verification's shake (``shake_g`` along each hand axis, both signs)."""
    down = -setup.approach_from
    return np.array([down] + [down - s * shake_g * e for e in p.R.T for s in (1.0, -1.0)])


def torque_share(arr, g: GraspCandidate, p: pose.GraspPose, setup: pose.Setup, shake_g: float = SHAKE_G) -> float:
    """:func:`..grasp.robust.torque_share` of a placed set, for its weight and the shake."""
    if arr.contact.model != ContactKind.SOFT:
        return 1.0
    return robust.torque_share(g.points, arr.part.center_of_mass_mm, task_forces(setup, p, shake_g),
                               arr.contact.torsion_lever_mm)


def rank(arr, offered: list[GraspCandidate], setup: pose.Setup, pose_error: tuple[float, float], *, by: str = "robust",
         sets: int = DEFAULT_SETS, seed: int = 0, samples: int = robust.SAMPLES,
         friction_sigma: float = robust.FRICTION_SIGMA, tol: Tolerances = TOL, workers: int = 1,
         shake_g: float = SHAKE_G) -> RobustRanking:
    """Score the first ``sets`` of ``offered`` (ranked by epsilon) and order them ``by``."""
    head = list(offered[:sets])
    placed, shares = [], []
    for g in head:
        try:
            p = pose.place(g.points, g.inward, g.type, setup, tol)
        except pose.Infeasible:
            p = None
        placed.append(p)
        shares.append(torque_share(arr, g, p, setup, shake_g) if p is not None else 0.0)
    figures: dict = {g.id: None for g in head}
    c = arr.cloud
    caster = robust.Caster(c.mesh_nodes, c.mesh_triangles, c.mesh_normals)
    for k in sorted({len(g.points) for g in head}):
        idx = [i for i, (g, p) in enumerate(zip(head, placed)) if p is not None and len(g.points) == k]
        if not idx:
            continue
        res = robust.robustness_many(
            np.array([head[i].points for i in idx]), np.array([head[i].normals for i in idx]),
            [head[i].type for i in idx], np.array([placed[i].jaw_of_contact for i in idx]),
            np.array([placed[i].R[:, 0] for i in idx]), setup.approach_from, caster, arr.part.center_of_mass_mm,
            arr.contact, pose_error, seed, samples, friction_sigma, np.array([shares[i] for i in idx]), tol, workers)
        for i, r in zip(idx, res):
            figures[head[i].id] = r
    o = robust.order([figures[g.id] for g in head], np.array([g.epsilon for g in head]),
                     np.array([g.set_id for g in head]))
    by_robust = [head[i] for i in o]
    ordered = (by_robust + list(offered[sets:])) if by == "robust" else list(offered)
    ordered = [replace(g, rank=i + 1) for i, g in enumerate(ordered)]
    return RobustRanking(by, tuple(ordered), figures, tuple(g.id for g in head), tuple(g.id for g in by_robust),
                         caster.engine)


def of_design(arr, d, pose_error: tuple[float, float], seed: int = 0,
              friction_sigma: float = robust.FRICTION_SIGMA, tol: Tolerances = TOL) -> robust.Robustness:
    """The robustness of a design's set, the fingers as the design placed them (for a set the
    robust pass did not score)."""
    g, p, c = d.grasp, d.pose, arr.cloud
    return robust.robustness(g.points, g.normals, g.type, p.jaw_of_contact, p.R[:, 0], d.setup.approach_from,
                             c.mesh_nodes, c.mesh_triangles, c.mesh_normals, arr.part.center_of_mass_mm, arr.contact,
                             pose_error, seed, tol=tol, friction_sigma=friction_sigma,
                             torque_share=torque_share(arr, g, p, d.setup))


def for_design(ranking: RobustRanking | None, arr, d, pose_error: tuple[float, float], seed: int = 0,
               friction_sigma: float = robust.FRICTION_SIGMA) -> robust.Robustness:
    """The robust figures of a design's set: the robust pass's, else :func:`of_design` (a set the pass
    did not score: the enveloping method's, or one past ``--robust-sets``)."""
    rb = ranking.figures.get(d.grasp.id) if ranking is not None else None
    return rb if rb is not None else of_design(arr, d, pose_error, seed, friction_sigma)


__all__ = ["DEFAULT_SETS", "RobustRanking", "for_design", "of_design", "rank", "torque_share"]
