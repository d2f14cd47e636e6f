"""The finger's solids (design/finger.py): the stroke shadow cut against analytic volumes of a
cylinder and a sphere, exact where OpenCascade sweeps every face and recorded as approximated
where it cannot, the imprint's clearance, and a whole finger on a cube."""

from __future__ import annotations

from dataclasses import replace

import cadquery as cq
import numpy as np
import pytest
from scipy import integrate

from gafd_cad.design.finger import TipParams, tip_block, tip_shadow
from gafd_cad.occ import build, topo, transform

R = 10.0


def cut_by_shadow(tip: TipParams, part):
    block = tip_block(tip)
    shadow = tip_shadow(tip, part)
    cut = build.cut(block, part)
    for tool in shadow.tools:
        cut = build.cut(cut, tool)
    return topo.volume_props(cut)[0], shadow


def tip_at(contact, depth, back, width, height) -> TipParams:
    # the finger sits on the part's -x side and opens towards -x: its shadow is the part swept to +x
    return TipParams(contact=list(contact), beta=-1.0, depth_in=depth, back=back, width=width, height=height,
                     z_limit=1e9, clearance=0.0, chamfer=0.0)


def test_shadow_of_a_cylinder_is_exact():
    """Cylinder r = 10 along z; a 12 mm wide block 3 mm into it: what stays is the block left of
    the cylinder's near half, x < -sqrt(r^2 - y^2), over its height."""
    cyl = cq.Solid.makeCylinder(R, 40, cq.Vector(0, 0, -20)).wrapped
    w, h, depth, back = 12.0, 8.0, 3.0, 6.0
    vol, shadow = cut_by_shadow(tip_at((-R, 0, 0), depth, back, w, h), cyl)
    x0 = -R - back
    expected = h * integrate.quad(lambda y: -np.sqrt(R * R - y * y) - x0, -w / 2, w / 2, epsabs=1e-12)[0]
    assert shadow.approximated == 0 and shadow.note == ""
    assert vol == pytest.approx(expected, rel=1e-7)


def test_shadow_of_a_sphere_is_exact_near_the_contact():
    sph = cq.Solid.makeSphere(R, angleDegrees1=-90, angleDegrees2=90).wrapped
    w = h = 8.0
    depth, back = 3.0, 6.0
    vol, shadow = cut_by_shadow(tip_at((-R, 0, 0), depth, back, w, h), sph)
    x0 = -R - back
    expected = integrate.dblquad(lambda z, y: -np.sqrt(R * R - y * y - z * z) - x0, -w / 2, w / 2, -h / 2, h / 2,
                                 epsabs=1e-10)[0]
    assert shadow.approximated == 0
    assert vol == pytest.approx(expected, rel=1e-6)


def test_shadow_past_a_sphere_s_silhouette_is_exact():
    """A block reaching past the sphere's equator (its silhouette seen along x): the sphere's face
    folds back there; it is split at the silhouette's plane and its near half swept exactly."""
    sph = cq.Solid.makeSphere(R, angleDegrees1=-90, angleDegrees2=90).wrapped
    w = h = 24.0  # wider than the sphere: its whole near half is in the block's window
    depth, back = 12.0, 4.0  # the block reaches 2 mm past the sphere's centre
    vol, shadow = cut_by_shadow(tip_at((-R, 0, 0), depth, back, w, h), sph)
    x0, x1 = -R - back, -R + depth
    # blocked: the sphere and all behind it, x > -sqrt(r^2 - rho^2), up to the block's end x1
    expected = w * h * (x1 - x0) - (np.pi * R * R * x1 + 2 / 3 * np.pi * R ** 3)
    assert shadow.approximated == 0
    assert vol == pytest.approx(expected, rel=1e-7)


def test_shadow_past_a_torus_silhouette_is_approximated_and_says_so():
    """A torus's silhouette is not planar: where its face folds back in the block's window the
    cut is approximated by shifted copies and the shadow says so, within 1 % of the exact one."""
    Rt, rt = 10.0, 4.0
    torus = cq.Solid.makeTorus(Rt, rt).wrapped
    w, h, depth, back = 10.0, 12.0, 6.0, 4.0
    vol, shadow = cut_by_shadow(tip_at((-Rt - rt, 0, 0), depth, back, w, h), torus)
    x0, x1 = -Rt - rt - back, -Rt - rt + depth

    def inside(z, y):  # the torus's leftmost point on the line (y, z), if the line meets it
        if abs(z) >= rt:
            return x1 - x0
        rho = Rt + np.sqrt(rt * rt - z * z)
        if rho <= abs(y):
            return x1 - x0
        return max(0.0, min(-np.sqrt(rho * rho - y * y), x1) - x0)

    expected = integrate.dblquad(inside, -w / 2, w / 2, -h / 2, h / 2, epsabs=1e-6)[0]
    assert shadow.approximated >= 1 and "approximated by shifted copies" in shadow.note
    assert vol == pytest.approx(expected, rel=1e-2) and vol >= expected - 1e-6


def test_the_convex_sweep_covers_the_exact_shadow_and_the_part():
    """The fallback when the exact prisms take too long (a thread): one convex sweep of the part's
    piece at the tip.  On the sphere r = 10 past its silhouette it holds the part's piece and the
    exact shadow, and on a convex part adds nothing but its margin (deflection + 0.01 mm a facet)."""
    from gafd_cad.design.finger import tip_shadow_hull

    sph = cq.Solid.makeSphere(R, angleDegrees1=-90, angleDegrees2=90).wrapped
    tip = tip_at((-R, 0, 0), 12.0, 6.0, 8.0, 8.0)
    exact, _ = cut_by_shadow(tip, sph)
    hulls = tip_shadow_hull(tip, sph)
    assert len(hulls) == 1 and topo.is_valid(hulls[0])
    cut = build.cut(build.cut(tip_block(tip), sph), hulls[0])
    vol = topo.volume_props(cut)[0]
    # what the block keeps: at most the exact cut's, and no less than it less a 0.03 mm skin over the
    # silhouette's band (the cut's faces within the block are under 12 x 8 x 2 mm2)
    assert exact - 0.03 * 12.0 * 8.0 * 2 <= vol <= exact + 1e-6, (vol, exact)


def test_a_shadow_whose_prisms_run_long_is_cut_as_the_convex_sweep():
    """Past the budget (0 s here) the tip is cut again with the convex sweep and the finger's
    note says so; with no budget (a rebuild) the exact prisms always run."""
    from gafd_cad.design import finger

    sph = cq.Solid.makeSphere(R, angleDegrees1=-90, angleDegrees2=90).wrapped
    tip = tip_at((-R, 0, 0), 12.0, 6.0, 8.0, 8.0)
    block = build.cut(tip_block(tip), sph)
    fell_back, note, hull = finger._cut_shadow(block, tip, 0, sph, 0.0)
    exact, note_exact, exact_hull = finger._cut_shadow(block, tip, 0, sph, None)
    assert note_exact == "" and not exact_hull and hull
    assert "ran past 0 s in OpenCascade (0 of" in note and "convex sweep" in note
    # a tip whose params say so (a rebuild of that design) gets the same sweep with no budget at all
    again, note_again, _ = finger._cut_shadow(block, replace(tip, shadow="hull"), 0, sph, None)
    assert "params say shadow: hull" in note_again
    assert topo.volume_props(again)[0] == pytest.approx(topo.volume_props(fell_back)[0], rel=1e-9)
    assert topo.is_valid(fell_back) and topo.volume_props(fell_back)[0] <= topo.volume_props(exact)[0] + 1e-6
    assert build.common_volume(fell_back, sph) < 1e-6  # still nothing of the finger in the part


def test_clearance_grows_the_imprint():
    """With --clearance the tip is cut by the part grown by that much (a hollow ball: its outer
    shell is offset, the void does not matter)."""
    from gafd_cad.design.finger import FingerParams, PlateParams
    from gafd_cad.design.finger import build as build_finger

    outer = cq.Solid.makeSphere(20.0, angleDegrees1=-90, angleDegrees2=90)
    ball = outer.cut(cq.Solid.makeSphere(19.6, angleDegrees1=-90, angleDegrees2=90)).wrapped
    tip = TipParams(contact=[-20.0, 0, 0], beta=-1.0, depth_in=3.0, back=6.0, width=8.0, height=8.0, z_limit=1e9,
                    clearance=0.4, chamfer=0.0)
    plate = PlateParams(lo=[-30.0, -5, -12], hi=[-26.0, 5, 12])
    f = FingerParams(name="finger_1", jaw=1, tips=[tip], body=None, plate=plate, mount_frame_C=np.eye(4).tolist(),
                     bridges=[[[-26.0, -4, -4], [-25.5, 4, 4]]])
    grown = build.offset_solid(ball, 0.4)
    built = build_finger(f, ball, grown)
    assert topo.is_valid(built.solid)
    d = topo.distance(built.solid, cq.Vertex.makeVertex(-20.0, 0, 0).wrapped)
    assert d == pytest.approx(0.4, abs=1e-6)
    assert build.common_volume(built.solid, ball) == 0.0


def _wrapping_box_end(part, side: float):
    """A finger whose tip wraps the -x end of a box 10 mm across y (16 mm wide, 4 mm deep), built
    on ``part`` with the side clearance ``side``: a valid solid, nothing of it in the part."""
    from gafd_cad.design.finger import FingerParams, PlateParams
    from gafd_cad.design.finger import build as build_finger

    tip = TipParams(contact=[-10.0, 0, 0], beta=-1.0, depth_in=4.0, back=6.0, width=16.0, height=6.0, z_limit=1e9,
                    side_clearance=side)
    f = FingerParams(name="finger_1", jaw=1, tips=[tip], body=None, plate=PlateParams(lo=[-30.0, -5, -12], hi=[-26.0, 5, 12]),
                     mount_frame_C=np.eye(4).tolist(), bridges=[[[-26.0, -4, -3], [-15.5, 4, 3]]])
    built = build_finger(f, part)
    assert topo.is_valid(built.solid) and build.common_volume(built.solid, part) == 0.0
    return built.solid


def test_a_side_clearance_frees_the_walls_along_the_stroke():
    """With --side-clearance a tip that wraps a box's end is cut by the box moved +-c across the
    closing axis: the pocket's floor (across the stroke) still touches the box's end, and the walls
    beside it (along the stroke) stand c off its sides; with no side clearance they touch."""
    part = build.box([-10.0, -5, -5], [10.0, 5, 5])
    gaps = {}
    for c in (0.0, 0.2):
        solid = _wrapping_box_end(part, c)
        gaps[c] = {k: topo.distance(solid, cq.Vertex.makeVertex(*p).wrapped)
                   for k, p in (("end", (-10.0, 0, 0)), ("side", (-8.0, 5.0, 0)), ("other side", (-8.0, -5.0, 0)))}
    assert gaps[0.0] == pytest.approx({"end": 0.0, "side": 0.0, "other side": 0.0}, abs=1e-6)
    assert gaps[0.2] == pytest.approx({"end": 0.0, "side": 0.2, "other side": 0.2}, abs=1e-6)

    # a tab at the box's end, 1 mm wider each side: its stroke shadow leaves the wall inside the
    # tip flush with the tab's sides, which slide along it as the finger opens, unless each moved
    # copy's shadow is cut too
    tabbed = build.fuse(part, build.box([-10.0, -6, -5], [-8.0, 6, 5]))
    opened = {}
    for c in (0.0, 0.2):
        solid = _wrapping_box_end(tabbed, c)
        assert topo.distance(solid, cq.Vertex.makeVertex(-10.0, 0, 0).wrapped) == pytest.approx(0.0, abs=1e-6)
        opened[c] = topo.distance(transform.translated(solid, [-1.0, 0, 0]), tabbed)  # 1 mm open
    assert opened[0.0] == pytest.approx(0.0, abs=1e-6) and opened[0.2] == pytest.approx(0.2, abs=1e-6)
