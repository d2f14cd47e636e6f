"""Payload check: the grip force the part needs against what the gripper gives.

Vendor sizing rule for friction grips (``../shared/reference/grippers.md``):
F >= m (g + a) S / (mu n), with m the part's mass, a the robot's acceleration, S a safety
factor and n the number of contact surfaces.  The rule weighs the part against friction along
the jaws and ignores where the contacts sit: a set whose contact line passes d mm from the centre
of mass must also hold the torque m (g + a) d about that line, which only the contacts' torsional
friction (mu gamma F each) resists.  So, given the set's contacts, the check asks for the least
jaw force whose contact wrenches (the run's contact model) balance the weight, and the weight with
the acceleration along each hand axis, at the centre of mass (:func:`..grasp.task.grip_force`),
times S; the vendor rule's figure is reported beside it.  (The verification computes the same
figure for its own shake, :mod:`..verify.handcheck`.)
The finger's own mass and lever arm derate a real gripper further (vendors publish the curves);
gafd-cad reports the finger masses and lengths so that a user can apply them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..grasp import task
from ..grasp.wrench import model_wrenches
from ..tolerances import TOL, Tolerances
from . import pose

G = 9.81

RULE = "least jaw force whose contact wrenches balance m (g + a) at the centre of mass (torque included), times S"
VENDOR_RULE = "F >= m (g + a) S / (mu n)"


@dataclass(frozen=True)
class Payload:
    mass_kg: float
    mu: float
    contacts: int
    safety_factor: float
    acceleration_m_s2: float
    required_force_n: float
    gripper_force_n: float
    gripper_min_force_n: float
    max_payload_kg: float
    grip: str  # closing | opening
    ok: bool
    reason: str
    rule: str = VENDOR_RULE
    vendor_rule_force_n: float = 0.0  # F = m (g + a) S / (mu n), no torque
    com_to_axis_mm: float | None = None  # the centre of mass's distance from the closing axis through the contacts

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class SetGeometry:
    """What the torque-aware check needs of one grasp set: its contact wrenches (unit normal force,
    :func:`..grasp.wrench.model_wrenches`), the jaw pressing each contact, the direction of gravity
    and the hand's axes (rows x, y, z), all in the part's frame."""

    blocks: np.ndarray
    jaws: tuple[int, ...]
    down: np.ndarray
    hand_axes: np.ndarray
    com_to_axis_mm: float


def check(mass_g: float, mu: float, contacts: int, gripper, grasp_type: str, safety_factor: float = 2.0,
          acceleration_m_s2: float = 0.0, geometry: SetGeometry | None = None) -> Payload:
    """The check of one set (``geometry``), or by the vendor rule alone (None)."""
    m = mass_g / 1000.0
    vendor = float("inf") if mu <= 0 else m * (G + acceleration_m_s2) * safety_factor / (mu * contacts)
    required, rule = vendor, VENDOR_RULE
    if geometry is not None:
        axes = geometry.hand_axes[:2]  # the robot moves the part sideways and (on top of g) up and down
        D = task.weight_and_shake(m, geometry.down, acceleration_m_s2, np.vstack([geometry.down, axes]), G)
        required = safety_factor * float(np.max(task.grip_force(geometry.blocks, D, geometry.jaws)))
        rule = RULE
    opening = grasp_type == "internal"
    force = gripper.grip_force_opening_max_n if opening else gripper.grip_force_max_n
    reasons = []
    if m > gripper.max_payload_kg:
        reasons.append(f"the part weighs {m:.3g} kg, more than the gripper's {gripper.max_payload_kg:g} kg payload")
    if required > force:
        arm = (f", its centre of mass {geometry.com_to_axis_mm:.1f} mm from the contacts' line"
               if geometry is not None and geometry.com_to_axis_mm >= 1.0 else "")
        need = "no grip force balances its weight" if not np.isfinite(required) else f"it needs {required:.1f} N of grip force"
        reasons.append(f"{need} (mu {mu:g}, safety factor {safety_factor:g}{arm}), more than the gripper's {force:g} N "
                       f"{'opening' if opening else 'closing'} force")
    return Payload(m, mu, contacts, safety_factor, acceleration_m_s2, required, force, gripper.grip_force_min_n,
                   gripper.max_payload_kg, "opening" if opening else "closing", not reasons,
                   "; ".join(reasons) if reasons else "ok", rule, vendor,
                   None if geometry is None else round(geometry.com_to_axis_mm, 4))


def set_geometry(arr, g, setup, tol: Tolerances = TOL) -> SetGeometry | None:
    """A set's contacts as the torque-aware payload check needs them (None: the gripper cannot place
    it, and the design loop will say why)."""
    try:
        p = pose.place(g.points, g.inward, g.type, setup, tol)
    except pose.Infeasible:
        return None
    com = arr.part.center_of_mass_mm
    x = p.R[:, 0] if len(g.points) != 2 else (g.points[1] - g.points[0]) / np.linalg.norm(g.points[1] - g.points[0])
    r = com - g.points.mean(axis=0)
    return SetGeometry(model_wrenches(arr.contact, g.points, g.inward, com), p.jaw_of_contact,
                       -setup.approach_from, p.R.T.copy(), float(np.linalg.norm(r - (r @ x) * x)))
