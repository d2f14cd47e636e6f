"""Data arrangement, materials side (seed 3.1, 4.1 second process): the friction coefficient
of the finger/workpiece pair, the contact model it implies, and the minimum number of
contacts for force closure (``../shared/reference/grasp_model.md``, first table).

mu == 0: frictionless point contacts, 7 contacts; a compliant finger material with mu > 0:
soft fingers (coupled elliptic limit surface), 2 contacts; otherwise hard fingers (point
contact with friction), 3 contacts.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import pi

from ..errors import ConfigError
from ..kinds import ContactKind, TorsionModel
from .materials import Material, Materials

MIN_CONTACTS = {ContactKind.FRICTIONLESS: 7, ContactKind.HARD: 3, ContactKind.SOFT: 2}

#: torsion lever gamma / a_p for a contact patch of radius a_p (grasp_model.md)
TORSION_MODELS = {TorsionModel.WINKLER: 8.0 / 15.0, TorsionModel.UNIFORM: 2.0 / 3.0, TorsionModel.HERTZ: 3.0 * pi / 16.0}


@dataclass(frozen=True)
class ContactModel:
    model: ContactKind
    mu: float
    mu_source: str
    min_contacts: int
    cone_edges: int
    torque_length_mm: float  # L
    torsion_lever_mm: float  # gamma
    patch_radius_mm: float
    torsion_model: TorsionModel
    finger_material: str
    part_material: str

    @property
    def wrenches_per_contact(self) -> int:
        return {ContactKind.FRICTIONLESS: 1, ContactKind.HARD: self.cone_edges, ContactKind.SOFT: 20}[self.model]



def choose(finger: Material, part: Material, materials: Materials, torque_length_mm: float, *,
           mu: float | None = None, cone_edges: int = 8, torsion_model: str = TorsionModel.WINKLER,
           model: str | None = None) -> ContactModel:
    """Pick the contact model for a finger material on a part material.

    ``mu`` overrides the table's coefficient; ``model`` forces a contact model (for analysis).
    """
    if mu is None:
        pair = materials.friction_for(finger.name, part.name)
        mu_value, source = pair.mu, pair.source or str(materials.file)
    else:
        if mu < 0:
            raise ConfigError(f"--mu must be >= 0, got {mu}")
        mu_value, source = float(mu), "--mu"
    if cone_edges < 3:
        raise ConfigError(f"--cone-edges must be at least 3, got {cone_edges}")
    if torsion_model not in TORSION_MODELS.keys():
        raise ConfigError(f"unknown torsion model '{torsion_model}'; use one of {', '.join(TORSION_MODELS)}")
    torsion_model = TorsionModel(torsion_model)
    if model is None:
        if mu_value == 0:
            model = ContactKind.FRICTIONLESS
        elif finger.compliant:
            model = ContactKind.SOFT
        else:
            model = ContactKind.HARD
    elif model not in MIN_CONTACTS.keys():
        raise ConfigError(f"unknown contact model '{model}'; use one of {', '.join(MIN_CONTACTS)}")
    model = ContactKind(model)
    patch = finger.patch_radius_mm if model == ContactKind.SOFT else 0.0
    if model == ContactKind.SOFT and patch <= 0:
        raise ConfigError(f"the soft-finger model needs a contact patch radius; material '{finger.name}' has none")
    gamma = TORSION_MODELS[torsion_model] * patch
    return ContactModel(
        model=model, mu=mu_value, mu_source=source, min_contacts=MIN_CONTACTS[model], cone_edges=int(cone_edges),
        torque_length_mm=float(torque_length_mm), torsion_lever_mm=float(gamma), patch_radius_mm=float(patch),
        torsion_model=torsion_model, finger_material=finger.name, part_material=part.name,
    )
