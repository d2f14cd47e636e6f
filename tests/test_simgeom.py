"""The fingertip's height field against the exact B-rep, on a linkage's tilted stroke.

A linkage gripper's fingertip leaves the grasp along an arc, and its stroke shadow is cut along
that arc: seen along the closing axis, the tip may hold material in front of the part's (past
the part's far side).  A height field cast along the closing axis took that material for the
face and filled the part's own volume behind it (the lamp cap on the 2F-85: the fingers stopped
1.8 mm short).  Cast along the stroke, nothing of the part lies under it.
"""

from __future__ import annotations

from dataclasses import replace

import cadquery as cq
import numpy as np
import pytest

from gafd_cad.design.finger import TipParams, tip_block, tip_shadow
from gafd_cad.occ import build, mesh

R = 10.0  # the part: a sphere at the origin


def _heights_at(h, pts):
    """Where the points lie in the field's frame, and the field's surface over them (bilinear)."""
    q = (pts - h.origin) @ h.axes
    n_z, n_y = h.heights.shape
    fy = (q[:, 0] + h.half[0]) / (2 * h.half[0]) * (n_y - 1)
    fz = (q[:, 1] + h.half[1]) / (2 * h.half[1]) * (n_z - 1)
    inside = (fy >= 0) & (fy <= n_y - 1) & (fz >= 0) & (fz <= n_z - 1)
    i0 = np.clip(np.floor(fz).astype(int), 0, n_z - 2)
    j0 = np.clip(np.floor(fy).astype(int), 0, n_y - 2)
    a, b = fz - i0, fy - j0
    H = h.heights
    surf = (H[i0, j0] * (1 - a) * (1 - b) + H[i0, j0 + 1] * (1 - a) * b + H[i0 + 1, j0] * a * (1 - b)
            + H[i0 + 1, j0 + 1] * a * b)
    return q, surf, inside


@pytest.mark.parametrize("stroke", [None, [[-0.84, -0.54]]], ids=["closing axis", "linkage arc"])
def test_the_tip_height_field_holds_no_part_material(stroke):
    from gafd_cad.verify.pieces import tip_hfield

    tip = TipParams(contact=[-R, 0.0, 0.0], beta=-1.0, depth_in=19.0, back=6.0, width=16.0, height=24.0,
                    z_limit=50.0, stroke_dir=stroke)
    sphere = cq.Solid.makeSphere(R, angleDegrees1=-90, angleDegrees2=90).wrapped
    finger = build.cut(tip_block(tip), sphere)
    for prism in tip_shadow(tip, sphere).tools:
        finger = build.cut(finger, prism)
    h = tip_hfield(finger, tip, 0.2)
    # the part's surface where the field lies: above the field's surface, within its error
    V, _ = mesh.shape_mesh(sphere, 0.02)
    q, surf, inside = _heights_at(h, V)
    under = inside & (q[:, 2] < surf - (h.error_mm + 0.05))
    assert not under.any(), f"{under.sum()} part points up to {(surf - q[:, 2])[under].max():.2f} mm inside the field"
    # and the field is the finger's face: it meets the sphere at the contact
    q0, s0, in0 = _heights_at(h, np.array([tip.contact]))
    assert in0[0] and s0[0] == pytest.approx(q0[0, 2], abs=h.error_mm + 0.05)


def test_a_ray_s_first_face_and_last_entry():
    """Two slabs along x ([0, 3] and [6, 10]): from x = 12 towards -x the first face is 2 mm
    away, the material it enters last 9 mm (the slab at the back); a ray past the back still
    holds the last slab it entered; one that meets nothing gives nan."""
    from gafd_cad.occ import topo

    slabs = build.cut(build.box([0, 0, 0], [10, 10, 10]), build.box([3, -1, -1], [6, 11, 11]))
    first, last = topo.ray_entries(slabs, np.array([[12.0, 5, 5], [12.0, 5, 5], [12.0, 50, 5]]),
                                   np.array([-1.0, 0, 0]), 20.0)
    assert first[0] == pytest.approx(2.0) and last[0] == pytest.approx(9.0)
    first, last = topo.ray_entries(slabs, np.array([[12.0, 5, 5]]), np.array([-1.0, 0, 0]), 10.0)
    assert first[0] == pytest.approx(2.0) and last[0] == pytest.approx(9.0)  # inside the back slab at the reach
    f, l2 = topo.ray_entries(slabs, np.array([[12.0, 50, 5]]), np.array([-1.0, 0, 0]), 20.0)
    assert np.isnan(f[0]) and np.isnan(l2[0])


def test_a_ledge_the_grid_cannot_resolve_does_not_refine_the_field_past_a_step_s_ramp():
    """A 0.3 mm ledge at the tip box's rim (the lamp cap's finger_2: 0.152 mm of error from a
    4 mm grid to a 0.5 mm one) keeps the same error however fine the grid: it is a step lower
    than STEP_MM, resolved like a step (a ramp of STEP_RAMP_MM at most), with its error reported,
    not a 65 x 65 field that made the finer picks ten times slower.  A curved face still refines
    until it meets the error asked."""
    from gafd_cad.verify.pieces import STEP_RAMP_MM, tip_hfield

    tip = TipParams(contact=[0.0, 0.0, 0.0], beta=-1.0, depth_in=5.0, back=6.0, width=16.0, height=24.0,
                    z_limit=50.0)
    face = build.box([-6.0, -9.0, -14.0], [0.0, 9.0, 14.0])  # the tip's face at x = 0, facing +x (the part)
    ledge = build.fuse(face, build.box([0.0, -9.0, -14.0], [0.3, 9.0, -11.8]))  # 0.3 mm high, past the box's rim
    flat = tip_hfield(face, tip, 0.1)
    assert flat.error_mm < 1e-9 and flat.heights.max() == pytest.approx(6.0, abs=1e-6)
    h = tip_hfield(ledge, tip, 0.1)
    assert h.spacing_mm == pytest.approx(STEP_RAMP_MM), h.spacing_mm  # not 0.25 mm
    assert h.error_mm == pytest.approx(0.15, abs=0.01)  # the ledge's half height: said, not hidden
    assert h.heights[0].max() == pytest.approx(6.3, abs=1e-6) and h.heights[1:].max() == pytest.approx(6.0, abs=1e-6)
    sphere = cq.Solid.makeSphere(R, angleDegrees1=-90, angleDegrees2=90).wrapped
    curved = tip_hfield(build.cut(tip_block(replace(tip, contact=[-R, 0.0, 0.0], depth_in=19.0)), sphere),
                        replace(tip, contact=[-R, 0.0, 0.0], depth_in=19.0), 0.01)
    assert curved.error_mm <= 0.01 and curved.spacing_mm < 1.0, (curved.error_mm, curved.spacing_mm)


def _threaded_rod():
    """A rod of radius 3 with six V-grooves 0.6 mm deep (a thread without its helix): the hull of
    the whole rod is the plain cylinder, whose long facets span every groove."""
    pts = [(0, 0), (3.0, 0)]
    for k in range(6):
        pts += [(3.0, k + 0.1), (2.4, k + 0.5), (3.0, k + 0.9)]
    pts += [(3.0, 6.0), (0, 6.0)]
    return cq.Workplane("XZ").polyline(pts).close().revolve(360, (0, 0, 0), (0, 1, 0)).val().wrapped


def test_the_cells_leave_a_groove_open_and_reach_their_error_near_the_contacts(monkeypatch):
    """The octree keeps a cell whole when its hull stays within the error of it.  Its probes once
    were the hull facets' centres and edge midpoints only, which lie on the crests here: the
    rod's one cell was its cylinder, every groove filled, its error "0".  The depth of the
    piece's surface under the hull catches them; near the contacts the cells go down to 0.25 mm,
    where 0.5 mm cells leave a V's root above the error."""
    from scipy.spatial import ConvexHull

    from gafd_cad.occ import topo
    from gafd_cad.verify import pieces

    rod = _threaded_rod()
    lo, hi = (np.asarray(b) for b in topo.bbox(rod))
    regions = [(lo - 1.0, hi + 1.0)]
    cells, err = pieces.octree_pieces(rod, regions, 0.2, 2.0)
    assert 0 < err <= 0.2, err
    # in every groove, 0.3 mm under the crests, no cell: the grooves stay open
    probes = np.array([[0.0, -2.75, k + 0.5] for k in range(6)] + [[2.75, 0.0, k + 0.5] for k in range(6)])
    for P in cells:
        eq = ConvexHull(P).equations
        inside = np.all(probes @ eq[:, :3].T + eq[:, 3] <= 1e-9, axis=1)
        assert not inside.any(), probes[inside]
    assert sum(ConvexHull(P).volume for P in cells) == pytest.approx(topo.volume_props(rod)[0], rel=0.02)
    monkeypatch.setattr(pieces, "MIN_CELL_NEAR_MM", 0.5)
    _, coarse = pieces.octree_pieces(rod, regions, 0.2, 2.0)
    assert coarse > 0.2, coarse  # the floor, not the error, stops the split at 0.5 mm
