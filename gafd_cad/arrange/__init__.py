"""Data arrangement (seed 3.1, 4.1; Fig. 2, top): the two parallel branches that prepare the
inputs of every later stage.

- the gripper and the materials: the friction coefficient of the finger/part pair, the contact
  model it implies and the minimum number of contacts (:mod:`.gripper`, :mod:`.materials`,
  :mod:`.contact`);
- the part: the STEP file imported in mm and healed into one solid (:mod:`.load`), meshed into a
  point cloud with exact normals (:mod:`.sample`), and the work cell's obstacles.

Hands on an :class:`Arrangement`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from ..errors import GeometryError
from ..options import Options
from ..tolerances import RULES, TOL, Tolerances
from .contact import ContactModel, choose
from .gripper import Gripper, load_gripper
from .load import Obstacle, Part, load_obstacles, load_part
from .materials import Material, Materials, load_materials
from .rest import RestPose, parse_rest, stable_poses
from .sample import PointCloud, build_cloud, contact_limits, torque_length

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Arrangement:
    """What the data-arrangement stage hands on."""

    part: Part
    gripper: Gripper
    materials: Materials
    finger_material: Material
    part_material: Material
    cloud: PointCloud
    contact: ContactModel
    mass_g: float
    obstacles: tuple[Obstacle, ...] = ()
    rest_poses: tuple[RestPose, ...] = ()  # how the part can lie on a table, most likely first


def arrange(opts: Options, tol: Tolerances = TOL) -> Arrangement:
    """Data arrangement: gripper and materials (second branch of Fig. 2), then the part."""
    gripper = load_gripper(opts.gripper)
    materials = load_materials()
    finger = materials.get(opts.finger_material or gripper.default_finger_material, "finger")
    part_mat = materials.get(opts.part_material, "part")
    if opts.mu is None:
        materials.friction_for(finger.name, part_mat.name)  # fail early on a missing pair
    part = load_part(opts.part, solid=opts.solid, tol=tol)
    obstacles = load_obstacles(opts.obstacles)
    probe, clearance = contact_limits(part, finger.patch_radius_mm)
    size = max(RULES.cloud_min_points, RULES.cloud_per_sample * opts.points)
    cloud = build_cloud(part, opts.deflection_mm, probe_radius_mm=probe, edge_clearance_mm=clearance, size=size,
                        tol=tol)
    L = torque_length(cloud, part.center_of_mass_mm)
    cm = choose(finger, part_mat, materials, L, mu=opts.mu, cone_edges=opts.cone_edges,
                torsion_model=opts.torsion_model)
    mass_g = part.volume_mm3 * 1e-3 * part_mat.density_g_cm3
    mode, _ = parse_rest(opts.rest)
    try:
        poses = stable_poses(cloud, part.center_of_mass_mm, tol=tol)
    except GeometryError:
        if mode == "stable":
            raise
        poses = ()  # only the plausibility check misses them
    log.info("part: %.1f mm3, %d faces; %s contacts, mu %g, %d contacts; cloud of %d points",
             part.volume_mm3, len(part.faces), cm.model, cm.mu, cm.min_contacts, len(cloud))
    return Arrangement(part, gripper, materials, finger, part_mat, cloud, cm, mass_g, obstacles, poses)


__all__ = ["Arrangement", "arrange", "ContactModel", "Gripper", "Material", "Materials", "Obstacle", "Part", "RestPose",
           "PointCloud"]
