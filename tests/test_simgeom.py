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


def _rod_profile() -> list:
    """The (r, z) outline of :func:`_threaded_rod`: radius 3, six V-grooves 0.6 mm deep."""
    pts = [(0, 0), (3.0, 0)]
    for k in range(6):
        pts += [(3.0, k + 0.1), (2.4, k + 0.5), (3.0, k + 0.9)]
    return pts + [(3.0, 6.0), (0, 6.0)]


def _threaded_rod():
    """A rod of radius 3 with six V-grooves 0.6 mm deep (a thread without its helix): the hull of
    the whole rod is the plain cylinder, whose long facets span every groove."""
    return cq.Workplane("XZ").polyline(_rod_profile()).close().revolve(360, (0, 0, 0), (0, 1, 0)).val().wrapped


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
    # within the rod (sunk onto its roots: see the nut's test below), 2.9 % of it given up
    assert 0.95 <= sum(ConvexHull(P).volume for P in cells) / topo.volume_props(rod)[0] <= 1.0 + 1e-6
    monkeypatch.setattr(pieces, "MIN_CELL_NEAR_MM", 0.5)
    _, coarse = pieces.octree_pieces(rod, regions, 0.2, 2.0)
    assert coarse > 0.2, coarse  # the floor, not the error, stops the split at 0.5 mm


def test_the_cells_of_a_threaded_rod_and_of_its_nut_nest(monkeypatch):
    """An imprint and the part it was cut from conform with no clearance.  Each body's cells are
    hulls, and a hull fills the concavities of its piece: the nut's bore (concave all round) and
    the rod's thread roots.  Each filled concavity is the other body's material, so the two
    bodies' cells overlapped there, and in a pick the fingers stopped short: the corpus ring's
    by 1.19 mm.  A kept hull's facets are now sunk onto the concavities they span: the cells lie
    within their solid to the tessellation's chord (half the error), and the two bodies nest."""
    import shapely
    from scipy.spatial import ConvexHull

    from gafd_cad.occ import topo
    from gafd_cad.verify import pieces

    rod = _threaded_rod()
    nut = build.cut(cq.Workplane("XY").circle(4.0).extrude(6.0).val().wrapped, rod)
    outline = {"rod": shapely.Polygon(_rod_profile()),
               "nut": shapely.Polygon(_rod_profile()[1:-1] + [(4.0, 6.0), (4.0, 0.0)])}
    rng = np.random.default_rng(0)

    def reach(cells, name):
        """How far the cells' hulls reach out of their solid (mm): probes on every hull facet,
        their distance to the solid's outline in the (r, z) plane."""
        X = []
        for P in cells:
            tri = P[ConvexHull(P).simplices]
            w = rng.dirichlet([1.0, 1.0, 1.0], size=(len(tri), 20))
            X += [np.einsum("tkj,tjd->tkd", w, tri).reshape(-1, 3), P]
        X = np.vstack(X)
        rz = np.column_stack([np.hypot(X[:, 0], X[:, 1]), X[:, 2]])
        return float(shapely.distance(outline[name], shapely.points(rz)).max())

    def cells(solid):
        lo, hi = (np.asarray(b) for b in topo.bbox(solid))
        return pieces.octree_pieces(solid, [(lo - 1.0, hi + 1.0)], 0.2, 2.0)

    for name, solid in (("rod", rod), ("nut", nut)):
        got, err = cells(solid)
        assert 0 < err <= 0.2, (name, err)
        assert reach(got, name) <= 0.1 + 1e-3, name  # the chord of a tessellation at err / 2 (0.084, 0.064 mm)
        # what sinking gives up: on average less than half the error over the whole surface
        # (the rod 2.9 % of its volume, the nut 10.0 %: its bore is concave all round)
        vol = topo.volume_props(solid)[0]
        lost = 1 - sum(ConvexHull(P).volume for P in got) / vol
        assert 0 <= lost <= 0.1 * topo.area(solid) / vol, (name, lost)
    monkeypatch.setattr(pieces, "SINK_TOL_MM", float("inf"))  # the hulls as they were
    assert reach(cells(nut)[0], "nut") > 0.12  # 0.170 mm: the bore's hulls fill it
