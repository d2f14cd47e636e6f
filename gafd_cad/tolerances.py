"""Every tolerance and design rule gafd-cad uses, in two frozen dataclasses.

``Tolerances`` are numerical: when two numbers count as equal, a set as flat, a solid as
touching.  ``DesignRules`` are engineering choices: how far a contact must stay from an edge,
how a jaw must press, how a finger is sized.  Lengths are in mm, volumes in mm^3, angles in
degrees unless the name says otherwise.  Pass a modified copy (``dataclasses.replace(TOL,
...)``) where a caller needs other values; no module keeps bare epsilons of its own.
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
    #: angular deflection of the STL a user prints (radians): a little finer than the analysis mesh
    stl_angular_rad: float = 0.3
    #: linear deflection of the STL (mm): finer than any printer's resolution
    stl_deflection_mm: float = 0.02
    #: an edge whose adjacent faces meet at more than this angle is sharp: no contact there (deg)
    sharp_edge_deg: float = 10.0
    #: relative rank tolerance of a wrench matrix (times its largest singular value)
    rank_rel: float = 1e-9
    #: force closure needs epsilon above this times the largest wrench norm
    epsilon_rel: float = 1e-9
    #: two grasp epsilons closer than this (relative to the larger) are ties, broken by set id
    epsilon_tie_rel: float = 1e-12
    #: interference volume above which a finger clashes (mm^3)
    clash_volume_mm3: float = 1e-2
    #: a distance measured on tessellations counts as the gap when within this (mm): the exact
    #: B-rep distance then decides
    gap_slack_mm: float = 1e-6
    #: boolean fuzzy value for touching faces (mm)
    boolean_fuzzy_mm: float = 1e-5
    #: approach direction must be this close to perpendicular to the closing axis (deg)
    approach_perp_deg: float = 15.0


@dataclass(frozen=True)
class DesignRules:
    """Engineering rules of the design stage, each with the reason it has its value."""

    #: a fingertip coming from the approach side cannot reach far under the part: no contact on
    #: a surface facing away from the approach by more than this (deg)
    undercut_deg: float = 20.0
    #: the jaw must press each contact: the cosine between its inward normal and the jaw's push
    #: is at least this (below, the force is nearly perpendicular to the jaw motion)
    min_push_cos: float = 0.2
    #: a contact this close to the table (mm) leaves no room for the fingertip below it
    min_contact_above_table_mm: float = 0.5
    #: the point cloud holds at least this many points ...
    cloud_min_points: int = 10000
    #: ... and this many per requested sample point (so samples are drawn from a dense cloud)
    cloud_per_sample: int = 4
    #: the largest --points accepted (the cloud then holds cloud_per_sample times as many)
    max_points: int = 50000
    #: contacts keep this fraction of the patch radius from sharp edges (the patch stays on one
    #: face) ...
    edge_clearance_patch_fraction: float = 0.5
    #: ... but at most this fraction of the part's smallest size (a 3 mm nut's rim) ...
    edge_clearance_size_fraction: float = 0.1
    #: ... and at least this (mm)
    edge_clearance_min_mm: float = 0.25
    #: the probe ball that must touch a contact from outside has at least this radius (mm)
    probe_min_radius_mm: float = 1.0
    #: stroke kept in hand beyond the grasp, the jaws must still squeeze (mm) ...
    jaw_reserve_mm: float = 1.0
    #: ... or this fraction of the stroke, whichever is more
    jaw_reserve_fraction: float = 0.02
    #: the clash check's step is at most this fraction of the thinnest finger feature (the
    #: reference's rule: half of it)
    clash_step_fraction: float = 0.5
    #: the clash scene's tessellation: deflection per step of the motion, within [min, max] (mm)
    scene_deflection_per_step: float = 1.0 / 20.0
    scene_deflection_min_mm: float = 0.02
    scene_deflection_max_mm: float = 0.1
    #: obstacles are meshed no finer than this (mm): they only need to be seen, not measured
    obstacle_deflection_min_mm: float = 0.1
    #: a short stroke makes the imprint shallower, down to this depth (mm) ...
    min_imprint_depth_mm: float = 0.5
    #: ... then the tips narrower, down to this width (mm)
    min_tip_width_mm: float = 4.0
    #: the default tip width is this fraction of the part's median size, within [min, max] (mm)
    tip_size_fraction: float = 0.3
    tip_width_min_mm: float = 6.0
    tip_width_max_mm: float = 16.0
    #: the default imprint depth is this fraction of the part's median size, within [min, max]
    tip_depth_fraction: float = 0.1
    tip_depth_min_mm: float = 2.0
    tip_depth_max_mm: float = 5.0
    #: an approach-mount finger body is at least this thick (mm), or this fraction of the jaw face
    body_min_thickness_mm: float = 5.0
    body_face_fraction: float = 0.5
    #: the body is at least this wide (mm)
    body_min_width_mm: float = 8.0
    #: the body's bend radius is its thickness, at least this (mm)
    min_bend_radius_mm: float = 3.0
    #: the first straight run below the plate, in bend radii (a 90 deg bend needs 1 / 0.45 of it)
    leg_drop_bends: float = 2.3
    #: plausibility warnings: a friction coefficient above this is more than dry finger/part
    #: pairs show (rubber on clean steel reaches about 1; the materials table's highest is below)
    plausible_mu_max: float = 1.5
    #: ... a part smaller than this overall (mm) was probably exported in other units
    plausible_min_size_mm: float = 1.0
    #: the design loop is offered this many realisable sets per --max-attempts: a set whose pose
    #: or layout the gripper refuses (its stroke cannot open to pass the part ...) is passed over
    #: without counting, so the attempts go to sets that can work
    offered_per_attempt: int = 4
    #: resting poses: one whose tipping angle (how far it must tilt before its centre of mass
    #: leaves the support) is below this falls over at tan(10 deg) = 0.18 g of sideways
    #: acceleration (a tray jolted, a conveyor starting), so a cell cannot rely on it (deg)
    rest_min_tip_deg: float = 10.0
    #: ... and one less likely than this under a quasi-static drop is left out (a sliver of the
    #: tessellation's hull, not a way the part lies)
    rest_min_probability: float = 0.01
    #: ... and the file's orientation counts as a resting pose when its +Z is this close to one's up
    rest_match_deg: float = 5.0
    #: the part's stroke shadow is cut from a fingertip by one boolean a prism: on a thread's
    #: helical faces each cut leaves more faces for the next, and the cuts slow down without end
    #: (an M6 thread: 1 s, 5 s, 11 s, 22 s, 38 s for the 13th to 16th of 84).  Past this the
    #: tip's shadow is cut as one convex sweep of the part there instead (conservative: the tip
    #: meets the thread's crests); the corpus's other parts cut theirs within 10 s (s)
    shadow_budget_s: float = 30.0


TOL = Tolerances()
RULES = DesignRules()
