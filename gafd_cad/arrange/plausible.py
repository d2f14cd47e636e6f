"""Plausibility warnings: inputs that gafd-cad accepts but that are probably a mistake.

Each is one line for stderr and report.json's ``warnings``: a friction coefficient no dry
material pair reaches, a part too small to be in mm, too wide for the gripper to open around it
or (with ``--grasp-only``, where no design refuses it) heavier than the payload, a grip force
outside what the gripper can set.  These only warn; refusals are errors elsewhere.
"""

from __future__ import annotations

import numpy as np

from ..kinds import GraspChoice
from ..tolerances import RULES, TOL, DesignRules
from . import Arrangement


def narrowest_width_mm(nodes: np.ndarray, approach_from: np.ndarray, steps: int = 180) -> float:
    """The part's smallest width across the directions normal to the approach (mm)."""
    a = np.asarray(approach_from, dtype=float)
    a = a / np.linalg.norm(a)
    u = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    t = np.linspace(0.0, np.pi, steps, endpoint=False)
    dirs = np.outer(np.cos(t), u) + np.outer(np.sin(t), v)  # (steps, 3)
    proj = np.asarray(nodes, dtype=float) @ dirs.T
    return float(np.min(proj.max(axis=0) - proj.min(axis=0)))


def rests(arr: Arrangement, approach_from: np.ndarray, rules: DesignRules = RULES) -> bool:
    """The part lies on a table in its file's orientation (one of its resting poses has the
    approach side up), or nothing is known of its poses."""
    if not arr.rest_poses:
        return True
    step = np.degrees(1.5 * TOL.mesh_angular_rad)  # the hull faces a rolling pose turns over
    return any(p.holds(approach_from, rules.rest_match_deg, step) for p in arr.rest_poses)


def warnings(arr: Arrangement, grasp: str, approach_from: np.ndarray | None, grip_force_n: float | None,
             rules: DesignRules = RULES, on_table: bool = False) -> list[str]:
    """The plausibility warnings of a run (``approach_from`` None: no design, no stroke check;
    ``on_table``: the part lies on a table in its file's orientation, the gripper above it)."""
    out = []
    if on_table and approach_from is not None and arr.rest_poses:
        if not rests(arr, approach_from, rules):
            best = arr.rest_poses[0]
            out.append(f"the part does not rest in its file's orientation: on a table it lies in one of "
                       f"{len(arr.rest_poses)} pose(s), the likeliest {best.describe()}, none with the approach side "
                       f"up; the design holds it as the file has it: use --rest stable for the part as it lies, or "
                       f"--fixture if a fixture holds it so")
    cm, g = arr.contact, arr.gripper
    if cm.mu > rules.plausible_mu_max:
        source = "--mu" if cm.mu_source == "--mu" else f"the materials table ({cm.mu_source})"
        out.append(f"friction coefficient {cm.mu:g} from {source} is above {rules.plausible_mu_max:g}, more than dry "
                   f"finger/part pairs show (rubber on steel is about 0.6 to 1): the grasp ranking and the payload "
                   f"check will be optimistic; check --mu")
    if arr.mass_g / 1000.0 > g.max_payload_kg:  # a design run refuses it (exit 8); --grasp-only warns
        out.append(f"the part weighs {arr.mass_g / 1000:.3g} kg, more than the {g.max_payload_kg:g} kg payload of the "
                   f"{g.name}: a design would be refused; choose a larger gripper")
    size = float(np.max(arr.part.size_mm))
    if size < rules.plausible_min_size_mm:
        out.append(f"the part is only {size:.3g} mm across: check the STEP file's length units (was it exported in "
                   f"metres or inches without a unit?)")
    if approach_from is not None and grasp != GraspChoice.INTERNAL:
        width = narrowest_width_mm(arr.cloud.mesh_nodes, approach_from)
        span = g.max_span_mm
        if width > span:
            out.append(f"the part is at least {width:.1f} mm wide in every direction across the approach, more than "
                       f"the {span:g} mm the {g.name}'s fingers can span ({g.span_text()}): an external grasp has to "
                       f"find a narrower section; try another --approach, --grasp internal or a gripper with a "
                       f"longer stroke")
    if grip_force_n is not None:
        top = g.grip_force_opening_max_n if grasp == GraspChoice.INTERNAL else g.grip_force_max_n
        w = grip_force_warning(grip_force_n, g.grip_force_min_n, top, g.name)
        out += [w] if w else []
    return out


def grip_force_warning(force_n: float, low_n: float, high_n: float, gripper: str) -> str | None:
    """A --grip-force the gripper cannot set (below its minimum or above its maximum)."""
    if low_n <= force_n <= high_n:
        return None
    side = f"below the {gripper}'s minimum of {low_n:g} N" if force_n < low_n else \
        f"above the {gripper}'s maximum of {high_n:g} N"
    return (f"--grip-force {force_n:g} N is {side}: the real gripper cannot set it, so the verification's "
            f"figures do not carry over to it")


__all__ = ["grip_force_warning", "narrowest_width_mm", "warnings"]
