"""Payload check: the grip force the part needs against what the gripper gives.

Vendor sizing rule for friction grips (``../shared/reference/grippers.md``):
F >= m (g + a) S / (mu n), with m the part's mass, a the robot's acceleration, S a safety
factor and n the number of contact surfaces.  The finger's own mass and lever arm derate a
real gripper further (vendors publish the curves); gafd-cad reports the finger masses and
lengths so that a user can apply them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

G = 9.81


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
    rule: str = "F >= m (g + a) S / (mu n)"

    def to_dict(self) -> dict:
        return asdict(self)


def check(mass_g: float, mu: float, contacts: int, gripper, grasp_type: str, safety_factor: float = 2.0,
          acceleration_m_s2: float = 0.0) -> Payload:
    m = mass_g / 1000.0
    required = float("inf") if mu <= 0 else m * (G + acceleration_m_s2) * safety_factor / (mu * contacts)
    opening = grasp_type == "internal"
    force = gripper.grip_force_opening_max_n if opening else gripper.grip_force_max_n
    reasons = []
    if m > gripper.max_payload_kg:
        reasons.append(f"the part weighs {m:.3g} kg, more than the gripper's {gripper.max_payload_kg:g} kg payload")
    if required > force:
        reasons.append(f"it needs {required:.1f} N of grip force (mu {mu:g}, safety factor {safety_factor:g}), more than "
                       f"the gripper's {force:g} N {'opening' if opening else 'closing'} force")
    return Payload(m, mu, contacts, safety_factor, acceleration_m_s2, required, force, gripper.grip_force_min_n,
                   gripper.max_payload_kg, "opening" if opening else "closing", not reasons,
                   "; ".join(reasons) if reasons else "ok")
