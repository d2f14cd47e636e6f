"""Verification scenes of known physics: a box held by two flat fingertips (OpenCascade solids),
for the hand-physics tests and the bench."""

from __future__ import annotations

import numpy as np

from gafd_cad.design.finger import TipParams
from gafd_cad.design.jaws import Box
from gafd_cad.kinds import GraspType
from gafd_cad.verify.inputs import SimFinger, SimInputs, mass_properties


def box_grasp(size=(20.0, 100.0, 20.0), density=2.7, contact_y=0.0, tip=(20.0, 16.0), mu=0.5,
              torsion_lever_mm=0.0, grip_force_n=3.0) -> SimInputs:
    """A box part (``size`` mm, x along the closing axis) on the table, its centre of mass at C's
    origin, held by two flat fingertips ``tip`` (width along y, height along z) at y = ``contact_y``."""
    from gafd_cad.occ import build

    sx, sy, sz = (s / 2 for s in size)
    part = build.box([-sx, -sy, -sz], [sx, sy, sz])
    m, com, inertia = mass_properties(part, density)
    fingers, boxes = [], [Box("housing", np.array([-60.0, -30.0, -110.0]), np.array([60.0, 30.0, -70.0]))]
    back, col = 5.0, 4.0
    for jaw, sigma in ((1, -1.0), (2, 1.0)):
        t = TipParams(contact=[sigma * sx, contact_y, 0.0], beta=sigma, depth_in=0.0, back=back, width=tip[0],
                      height=tip[1], z_limit=sz - 0.5)
        lo, hi = t.box()
        x0, x1 = sorted((sigma * (sx + back), sigma * (sx + back + col)))
        column = build.box([x0, contact_y - 5.0, -60.0], [x1, contact_y + 5.0, tip[1] / 2])
        plate = (np.array([min(x0, x1) - 3, contact_y - 10, -65.0]), np.array([max(x0, x1) + 3, contact_y + 10, -60.0]))
        solid = build.fuse(build.fuse(build.box(lo, hi), column), build.box(*plate))
        fm = mass_properties(solid, 1.2)[0]
        fingers.append(SimFinger(f"finger_{jaw}", jaw, solid, (t,), fm, plate))
        jx0, jx1 = sorted((sigma * (sx + back - 2), sigma * (sx + back + col + 8)))
        boxes.append(Box(f"jaw_{jaw}", np.array([jx0, contact_y - 12, -70.0]), np.array([jx1, contact_y + 12, -65.0])))
    return SimInputs(
        part_solid=part, mass_kg=m, com_C=com, inertia_C_kg_m2=inertia, fingers=tuple(fingers), boxes=tuple(boxes),
        grasp_type=GraspType.EXTERNAL, jaw_grasp_mm=sx, jaw_approach_mm=sx + 4.0, jaw_closed_mm=0.0, jaw_open_mm=40.0,
        standoff_mm=110.0, table_z_C=sz, approach_lift_mm=2.0,
        contacts_C=np.array([[-sx, contact_y, 0.0], [sx, contact_y, 0.0]]), mu=mu, torsion_lever_mm=torsion_lever_mm,
        grip_force_min_n=grip_force_n, grip_force_max_n=10 * grip_force_n, payload_force_n=0.0,
        position_error_mm=1.0, torque_length_mm=float(np.linalg.norm(size) / 2))
