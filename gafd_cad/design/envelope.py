"""``--method envelope``: fingers the way the enveloping tools make them (Velasco and Newman
1998, SCHUNK eGrip): one block per jaw sized to cover the workpiece's side, minus the workpiece
(exact boolean), trimmed so that the part can leave along the jaw's opening stroke, mounted on
the same jaw interface and checked for clashes like GAFD fingers.

No grasp synthesis chooses the contacts: the closing axis is the horizontal direction in which
the part is narrowest (the candidates are tried narrowest first), and each block reaches from
the part's outermost point on its side back to the part's middle plane.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..grasp.ranking import GraspCandidate
from ..grasp.wrench import tangents
from ..kinds import GraspType
from ..options import DesignOptions
from .pose import Setup

#: directions tried for the closing axis (deg, in the plane normal to the approach)
ANGLE_STEP_DEG = 7.5
#: the blocks' margin around the part across the closing axis and below its top (mm)
WALL_MM = 3.0


def candidates(nodes_W: np.ndarray, setup: Setup, count: int = 12) -> list[GraspCandidate]:
    """Pseudo grasp sets: the two outermost points of the part along each trial closing axis,
    narrowest axis first (``ENV-<angle>``)."""
    a = setup.approach_from
    t1, t2 = tangents(a)  # the reference's tangent convention, as for the friction cones
    e1, e2 = t1[0], t2[0]
    rows = []
    centre = 0.5 * (nodes_W.min(axis=0) + nodes_W.max(axis=0))
    for ang in np.arange(0.0, 180.0, ANGLE_STEP_DEG):
        t = np.radians(ang)
        x = np.cos(t) * e1 + np.sin(t) * e2
        s = nodes_W @ x
        rows.append((float(s.max() - s.min()), float(ang), x, float(s.min()), float(s.max())))
    rows.sort(key=lambda r: (round(r[0], 6), r[1]))
    out = []
    for rank, (width, ang, x, lo, hi) in enumerate(rows[:count]):
        # the blocks' reference points: the part's extent along the axis, on the line through its
        # bounding-box centre (the blocks cover the whole side, so only their distance matters)
        base = centre - (centre @ x) * x
        p_lo, p_hi = base + lo * x, base + hi * x
        out.append(GraspCandidate(f"ENV-{ang:g}", 0, rank + 1, float("nan"), GraspType.EXTERNAL, (0, 0), (0, 0),
                                  np.array([p_lo, p_hi]), np.array([-x, x]), width_mm=width))
    return out


def options_for(grasp: GraspCandidate, nodes_W: np.ndarray, setup: Setup, base: DesignOptions) -> DesignOptions:
    """Block sizes for one candidate: across the closing axis the part's width plus a wall,
    along the approach the part's height above the table, deep to the part's middle plane."""
    p1, p2 = grasp.points
    x = grasp.normals[1]
    a = setup.approach_from
    y = np.cross(a, x)
    span_y = float(np.ptp(nodes_W @ y))
    height = float(np.ptp(nodes_W @ a))
    half = 0.5 * float((p2 - p1) @ x)
    return replace(base, tip_width_mm=span_y + 2 * WALL_MM, tip_height_mm=2.0 * height,
                   tip_depth_mm=max(0.5, half - 0.5 * base.gap_mm), position_error_mm=0.0, tip_to_part_top=True)
