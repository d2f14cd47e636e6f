"""Every tolerance gafd-cad uses, in one frozen dataclass.

Lengths are in mm, volumes in mm^3, angles in degrees unless the name says otherwise.
Pass a modified copy (``dataclasses.replace(TOL, ...)``) where a caller needs other values;
no module keeps bare epsilons of its own.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    #: sewing tolerance used to close shells from lone faces (mm)
    sew_mm: float = 1e-3
    #: parts whose volume is below this are "zero volume" (mm^3)
    min_volume_mm3: float = 1e-6
    #: largest number of B-rep faces a part may have before it is refused
    max_faces: int = 20000
    #: largest bounding-box diagonal accepted (mm); 10 m parts are beyond any gripper anyway
    max_size_mm: float = 5000.0
    #: smallest bounding-box diagonal accepted (mm)
    min_size_mm: float = 0.5
    #: default linear mesh deflection as a fraction of the bounding-box diagonal
    mesh_rel_deflection: float = 2e-3
    #: angular mesh deflection (radians)
    mesh_angular_rad: float = 0.35
    #: an edge whose adjacent faces meet at more than this angle is sharp: no contact there (deg)
    sharp_edge_deg: float = 10.0
    #: relative rank tolerance of a wrench matrix (times its largest singular value)
    rank_rel: float = 1e-9
    #: force closure needs epsilon above this times the largest wrench norm
    epsilon_rel: float = 1e-9
    #: two grasp epsilons closer than this (relative) are ties, broken by set id
    epsilon_tie_rel: float = 1e-12
    #: interference volume above which a finger clashes (mm^3)
    clash_volume_mm3: float = 1e-2
    #: boolean fuzzy value for touching faces (mm)
    boolean_fuzzy_mm: float = 1e-5
    #: approach direction must be this close to perpendicular to the closing axis (deg)
    approach_perp_deg: float = 15.0


TOL = Tolerances()
