"""Gripper feasibility and the grasp pose (the first check of the seed's finger design stage).

The part rests on a table; the gripper comes from the approach side (default: from +Z of the
part, the table at the part's lowest point).  A grasp set is feasible when its closing axis
(through the two contacts; for three, from the pair on one finger to the lone contact) is
perpendicular to the approach within a tolerance, no contact sits on a surface facing away from
the approach (an undercut a fingertip coming from there cannot reach), every contact force has
a component along its jaw's push, and the contacts lie above the table.  :func:`screen` applies
the first two rules to whole arrays of sets (the grasp ranking the design loop receives),
:func:`place` all of them to one set.

Frames, all right-handed, lengths in mm:

- W, the part's STEP frame;
- C, the grasp frame: x along the closing axis (jaw 2 at +x), z along the approach (pointing
  from the gripper towards the part, i.e. down onto the table), origin on the gripper's axis
  at the mean height of the contacts;
- G, the gripper frame of the template: C shifted by the standoff h along z (G = C - h z).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..grasp.sets import grasp_types
from ..kinds import GraspType
from ..tolerances import RULES, TOL, DesignRules, Tolerances

AXES = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0), "+z": (0, 0, 1), "-z": (0, 0, -1)}


def parse_direction(text: str) -> np.ndarray:
    """``+z``, ``-x`` ... or ``nx,ny,nz`` -> unit vector."""
    t = text.strip().lower()
    if t in AXES:
        return np.array(AXES[t], dtype=float)
    if t in ("x", "y", "z"):
        return np.array(AXES["+" + t], dtype=float)
    try:
        v = np.array([float(x) for x in t.split(",")])
    except ValueError:
        raise ValueError(f"expected +x, -y, +z ... or three numbers nx,ny,nz, got {text!r}") from None
    if v.shape != (3,) or np.linalg.norm(v) < 1e-9:
        raise ValueError(f"expected three numbers nx,ny,nz not all zero, got {text!r}")
    return v / np.linalg.norm(v)


@dataclass(frozen=True)
class Setup:
    """Where the part sits and where the gripper comes from."""

    approach_from: np.ndarray  # unit vector, W: the side the gripper comes from (+z: from above)
    table_height_mm: float  # the table plane's position along approach_from (W)
    #: the widest an external grasp's contacts may lie apart along the closing axis (the jaws open
    #: plus each finger's reach past its jaw, the layout's rule); None: not screened
    max_span_mm: float | None = None
    #: the part does not rest on the table as it is held (the file's orientation, which none of its
    #: resting poses has): a fixture keeps it there (the verification models one)
    fixture: bool = False


def default_setup(nodes_W: np.ndarray, approach_from: np.ndarray, table_height_mm: float | None = None,
                  max_span_mm: float | None = None, fixture: bool = False) -> Setup:
    a = np.asarray(approach_from, dtype=float)
    a = a / np.linalg.norm(a)
    h = float(np.min(nodes_W @ a)) if table_height_mm is None else float(table_height_mm)
    return Setup(a, h, max_span_mm, fixture)


@dataclass(frozen=True)
class GraspPose:
    """A grasp set placed in the gripper: R maps C to W, ``origin_W`` is C's origin in W."""

    R: np.ndarray  # (3, 3) columns: C's x, y, z in W
    origin_W: np.ndarray
    jaw_of_contact: tuple[int, ...]  # 1 or 2 per contact
    contacts_C: np.ndarray  # (k, 3)
    inward_C: np.ndarray  # (k, 3)
    grasp_type: GraspType
    axis_tilt_deg: float  # angle of the closing axis out of the plane normal to the approach
    table_z_C: float  # the table plane in C (z grows towards the table)

    def to_C(self, pts_W: np.ndarray) -> np.ndarray:
        return (np.asarray(pts_W) - self.origin_W) @ self.R

    def matrix_C_to_W(self) -> np.ndarray:
        M = np.eye(4)
        M[:3, :3] = self.R
        M[:3, 3] = self.origin_W
        return M


class Infeasible(Exception):
    """A grasp set the gripper cannot realise; the message is the reason, recorded per set."""


def _splits(k: int) -> list[tuple[tuple[int, ...], tuple[int, ...]]]:
    """The ways to share k contacts between jaw 1 (left) and jaw 2 (right)."""
    if k == 2:
        return [((0,), (1,)), ((1,), (0,))]
    if k == 3:
        splits = [((a, b), (c,)) for c in range(3) for a, b in [tuple(i for i in range(3) if i != c)]]
        return splits + [((c,), (a, b)) for (a, b), (c,) in splits]
    raise Infeasible(f"a two-jaw gripper realises 2 or 3 contacts, not {k}")


def _axis_ok(d: np.ndarray, approach_from: np.ndarray, tol: Tolerances) -> np.ndarray:
    """The closing axis ``d`` (..., 3) lies within the tolerance of the plane normal to the approach."""
    limit = np.sin(np.radians(tol.approach_perp_deg))
    return np.abs(d @ approach_from) <= limit * np.linalg.norm(d, axis=-1) + 1e-12


def _undercut_ok(inward: np.ndarray, approach_from: np.ndarray, rules: DesignRules) -> np.ndarray:
    """No contact on a surface facing away from the approach by more than ``undercut_deg``."""
    return inward @ approach_from <= np.sin(np.radians(rules.undercut_deg))


#: what :func:`screen` returns for each set: 0 realisable, else the first rule it breaks
SCREEN_REASONS = {
    1: "its closing axis is more than {tilt:g} deg out of the plane normal to the approach",
    2: "a contact sits on a surface facing away from the approach by more than {undercut:g} deg",
    3: "its contacts lie more than {span:g} mm apart along the closing axis, wider than the fingers can span",
}


def _span(P: np.ndarray, d: np.ndarray, a: np.ndarray) -> np.ndarray:
    """The contacts' extent (s,) along the closing axis ``d`` (s, 3) flattened normal to ``a``."""
    flat = d - (d @ a)[:, None] * a
    x = flat / np.maximum(np.linalg.norm(flat, axis=1), 1e-12)[:, None]
    proj = np.einsum("skd,sd->sk", P, x)
    return proj.max(axis=1) - proj.min(axis=1)


def screen(points: np.ndarray, inward: np.ndarray, combos: np.ndarray, setup: Setup, tol: Tolerances = TOL,
           rules: DesignRules = RULES) -> np.ndarray:
    """The feasibility rules that need no layout, for many sets at once.

    points, inward : (n, 3); combos : (s, k) int.  Returns (s,) int: 0 where the gripper can
    realise the set, else the key of :data:`SCREEN_REASONS` of the first rule it breaks.
    """
    P = points[combos]
    a = setup.approach_from
    if combos.shape[1] == 2:
        axes = [P[:, 1] - P[:, 0]]
    else:
        axes = [P[:, k] - 0.5 * (P[:, (k + 1) % 3] + P[:, (k + 2) % 3]) for k in range(3)]
    axis = np.zeros(len(combos), dtype=bool)
    spans = np.zeros(len(combos), dtype=bool)
    external = np.ones(len(combos), dtype=bool)
    if setup.max_span_mm is not None:
        external = grasp_types(points, inward, combos) != GraspType.INTERNAL
    for d in axes:  # some split of the contacts between the jaws
        ok = _axis_ok(d, a, tol)
        axis |= ok
        if setup.max_span_mm is None:
            spans |= ok
        else:
            spans |= ok & (~external | (_span(P, d, a) <= setup.max_span_mm))
    under = np.all(_undercut_ok(inward[combos], a, rules), axis=1)
    return np.where(~axis, 1, np.where(~spans, 3, np.where(~under, 2, 0)))


def screen_reason(code: int, tol: Tolerances = TOL, rules: DesignRules = RULES, max_span_mm: float | None = None) -> str:
    return SCREEN_REASONS[int(code)].format(tilt=tol.approach_perp_deg, undercut=rules.undercut_deg,
                                            span=max_span_mm if max_span_mm is not None else float("nan"))


def place(points_W: np.ndarray, inward_W: np.ndarray, grasp_type: str, setup: Setup,
          tol: Tolerances = TOL, rules: DesignRules = RULES) -> GraspPose:
    """The grasp pose of a 2- or 3-contact set, or :class:`Infeasible` with the reason."""
    P = np.asarray(points_W, dtype=float)
    N = np.asarray(inward_W, dtype=float)
    z = -setup.approach_from  # C's z points from the gripper down to the table
    k = len(P)
    best, best_score, reason = None, -np.inf, "no jaw assignment pushes every contact"
    least_tilt = np.inf
    for left, right in _splits(k):
        axis = P[list(right)].mean(axis=0) - P[list(left)].mean(axis=0)
        along = float(axis @ z)
        flat = axis - along * z
        if np.linalg.norm(flat) < 1e-9:
            reason = "the contacts lie on one line along the approach"
            continue
        x = flat / np.linalg.norm(flat)
        tilt = float(np.degrees(np.arctan2(abs(along), np.linalg.norm(flat))))
        if not _axis_ok(axis, setup.approach_from, tol):
            least_tilt = min(least_tilt, tilt)
            continue
        # jaw 1 (-x) pushes its contacts towards +x for an external grasp, -x for an internal one
        sign = 1.0 if grasp_type != GraspType.INTERNAL else -1.0
        push = [sign * (N[i] @ x) for i in left] + [-sign * (N[i] @ x) for i in right]
        score = min(push) - 0.01 * tilt
        if score > best_score:
            best_score, best = score, (left, right, x, tilt, push)
    if best is None:
        if np.isfinite(least_tilt):
            raise Infeasible(f"closing axis {least_tilt:.1f} deg out of the plane normal to the approach "
                             f"(limit {tol.approach_perp_deg:g} deg)")
        raise Infeasible(reason)
    left, right, x, tilt, push = best
    span = float(np.ptp(P @ x))
    if setup.max_span_mm is not None and grasp_type != GraspType.INTERNAL and span > setup.max_span_mm:
        raise Infeasible(f"the contacts are {span:.1f} mm apart along the closing axis, more than the "
                         f"{setup.max_span_mm:g} mm the fingers can span")
    if min(push) < rules.min_push_cos:
        raise Infeasible("a contact's force is nearly perpendicular to the jaw motion "
                         f"(cosine {min(push):.2f}); the jaw cannot press it")
    facing = N @ setup.approach_from
    if not np.all(_undercut_ok(N, setup.approach_from, rules)):
        i = int(np.argmax(facing))
        raise Infeasible(f"contact {i + 1} faces away from the approach by {np.degrees(np.arcsin(min(1.0, facing[i]))):.0f} "
                         f"deg (limit {rules.undercut_deg:g} deg): a fingertip coming from the approach side cannot "
                         f"reach under it")
    y = np.cross(z, x)
    R = np.column_stack([x, y, z])
    centre_x = 0.5 * (P[list(left)].mean(axis=0) + P[list(right)].mean(axis=0))
    origin = centre_x.copy()
    Pc = (P - origin) @ R
    # origin on the gripper axis through the middle of the jaws, at the contacts' mean height
    origin = origin + R @ np.array([0.0, Pc[:, 1].mean(), Pc[:, 2].mean()])
    Pc = (P - origin) @ R
    Nc = N @ R
    jaw = tuple(1 if i in left else 2 for i in range(k))
    # C's z is -approach_from: the table plane (q . a = height) sits at z = origin . a - height
    table_z = float(origin @ setup.approach_from - setup.table_height_mm)
    for i in range(k):
        if table_z - Pc[i, 2] < rules.min_contact_above_table_mm:
            raise Infeasible(f"contact {i + 1} is {table_z - Pc[i, 2]:.2f} mm above the table; "
                             f"a fingertip cannot reach under it")
    return GraspPose(R, origin, jaw, Pc, Nc, GraspType(grasp_type), tilt, table_z)
