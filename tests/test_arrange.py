"""Data arrangement: STEP import in mm, healing, one solid, reachable surfaces, the point
cloud's exact normals, and the contact model chosen from the materials."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PARTS

from gafd_cad.arrange import contact
from gafd_cad.arrange.load import load_part
from gafd_cad.arrange.materials import load_materials
from gafd_cad.arrange.sample import build_cloud, select_points, torque_length
from gafd_cad.errors import GeometryError
from gafd_cad.occ import topo


@pytest.fixture(scope="module")
def ball():
    return load_part(PARTS / "ping_pong_ball.step")


@pytest.fixture(scope="module")
def cap():
    return load_part(PARTS / "emergency_lamp_cap.step")


def test_ball_is_a_hollow_40mm_ball(ball):
    assert ball.size_mm == pytest.approx([40, 40, 40], abs=1e-3)
    assert ball.volume_mm3 == pytest.approx(4 / 3 * np.pi * (20**3 - 19.6**3), rel=1e-6)
    assert np.allclose(ball.center_of_mass_mm, 0, atol=1e-6)
    # two faces (outer and void); only the outer shell is reachable
    assert len(ball.faces) == 2 and len(ball.reachable_face_ids) == 1


def test_cloud_points_lie_on_the_surface_with_unit_outward_normals(cap):
    cloud = build_cloud(cap, size=3000, probe_radius_mm=3.0, edge_clearance_mm=1.5)
    idx = select_points(cloud, 300, np.random.default_rng(0))
    p, n = cloud.points[idx], cloud.normals[idx]
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    delta = 0.05  # the cap's wall is 2.5 mm: 0.05 mm either side stays within the wall or outside
    inside = topo.classify(cap.solid, p - delta * n)
    outside = topo.classify(cap.solid, p + delta * n)
    on = topo.classify(cap.solid, p, tol=1e-6)
    assert np.all(inside == 1), "a point just behind the surface must be in the material"
    assert np.all(outside == -1), "a point just in front of the surface must be outside"
    assert np.all(on == 0)


def test_cloud_normals_are_the_exact_sphere_normals(ball):
    cloud = build_cloud(ball, size=2000)
    c = cloud.candidate
    radial = cloud.points[c] / np.linalg.norm(cloud.points[c], axis=1, keepdims=True)
    assert np.allclose(np.linalg.norm(cloud.points[c], axis=1), 20.0, atol=1e-9)  # exact, not the mesh chord
    assert np.allclose(cloud.normals[c], radial, atol=1e-9)
    # the void's face carries points but none is a candidate
    assert np.all(cloud.face_ids[c] == next(iter(ball.reachable_face_ids)))
    assert torque_length(cloud, ball.center_of_mass_mm) == pytest.approx(20.0, abs=1e-9)


def test_cube_faces_get_points_but_edges_do_not():
    cube = load_part(PARTS / "cube_20.step")
    cloud = build_cloud(cube, size=4000, edge_clearance_mm=1.5)
    c = cloud.candidate
    assert len(np.unique(cloud.face_ids[c])) == 6
    # each candidate is at least the clearance away from the cube's edges
    p = cloud.points[c] - np.array([0, 0, 10.0])
    outer = np.sort(np.abs(p), axis=1)  # largest coordinate is the face (10), the next two must keep 1.5 from 10
    assert np.allclose(outer[:, 2], 10.0, atol=1e-9)
    assert np.all(outer[:, 1] <= 10.0 - 1.5 + 0.05)
    # axis-aligned unit normals
    assert np.allclose(np.abs(cloud.normals[c]).max(axis=1), 1.0)


def test_cap_inner_walls_are_reachable(cap):
    assert len(cap.reachable_face_ids) == len(cap.faces)  # an open cavity is part of the outer shell
    cloud = build_cloud(cap, size=6000, probe_radius_mm=3.0, edge_clearance_mm=1.5)
    c = cloud.candidate
    # points facing into the cavity (normal pointing to the cap's centre line) on the inner walls
    p, n = cloud.points[c], cloud.normals[c]
    inner = (np.abs(p[:, 1]) > 25) & (np.abs(p[:, 1]) < 33) & (np.sign(p[:, 1]) == -np.sign(n[:, 1])) \
        & (np.abs(n[:, 1]) > 0.99)
    assert inner.sum() > 50
    # the boss holes (3 mm, from z 3.5 to 16.5) are narrower than the 3 mm probe ball: no candidate in them
    hole_axis = np.array([[54.0, 21.0], [-54.0, 21.0], [54.0, -21.0], [-54.0, -21.0]])
    r = np.min(np.linalg.norm(p[:, None, :2] - hole_axis[None], axis=2), axis=1)
    in_hole = (r < 1.6) & (p[:, 2] > 3.4) & (p[:, 2] < 16.4)
    assert not np.any(in_hole)
    all_in_hole = (np.min(np.linalg.norm(cloud.points[:, None, :2] - hole_axis[None], axis=2), axis=1) < 1.6) \
        & (cloud.points[:, 2] > 3.4) & (cloud.points[:, 2] < 16.4)
    assert all_in_hole.sum() > 5  # the cloud has points there; the probe test refuses them


def test_two_solids_need_a_choice(tmp_path):
    import cadquery as cq

    from gafd_cad.occ.step import Component, write_step

    a = cq.Solid.makeBox(10, 10, 10)
    b = cq.Solid.makeSphere(5, pnt=cq.Vector(30, 0, 0), angleDegrees1=-90, angleDegrees2=90)
    path = tmp_path / "two.step"
    write_step([Component("a", a.wrapped), Component("b", b.wrapped)], path, assembly_name="two")
    with pytest.raises(GeometryError, match=r"holds 2 solids .*--solid N"):
        load_part(path)
    assert load_part(path, solid=2).volume_mm3 == pytest.approx(4 / 3 * np.pi * 125, rel=1e-3)
    with pytest.raises(GeometryError, match="out of range"):
        load_part(path, solid=3)


def test_inch_step_is_converted_to_mm(tmp_path):
    src = (PARTS / "cube_20.step").read_text()
    inch = src.replace("( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) )",
                       "( CONVERSION_BASED_UNIT('INCH',#9001) LENGTH_UNIT() NAMED_UNIT(#9002) )")
    assert inch != src
    inch = inch.replace("ENDSEC;\nEND-ISO", "#9001=LENGTH_MEASURE_WITH_UNIT(LENGTH_MEASURE(25.4),#9003);\n"
                        "#9002=DIMENSIONAL_EXPONENTS(1.,0.,0.,0.,0.,0.,0.);\n"
                        "#9003=( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) );\nENDSEC;\nEND-ISO")
    path = tmp_path / "cube_inch.step"
    path.write_text(inch)
    part = load_part(path)
    assert part.size_mm == pytest.approx([20 * 25.4] * 3, rel=1e-6)
    assert part.converted_from == "inch"
    assert any("inch" in h for h in part.healing)


def test_seed_materials_give_the_soft_finger_with_two_contacts():
    mats = load_materials()
    cm = contact.choose(mats.get("rubber", "finger"), mats.get("abs", "part"), mats, 20.0)
    assert (cm.model, cm.mu, cm.min_contacts) == ("soft_finger", 0.6, 2)
    assert cm.torsion_lever_mm == pytest.approx(8 / 15 * 3.0)
    hard = contact.choose(mats.get("aluminium", "finger"), mats.get("abs", "part"), mats, 20.0)
    assert (hard.model, hard.min_contacts, hard.torsion_lever_mm) == ("hard_finger", 3, 0.0)
    none = contact.choose(mats.get("rubber", "finger"), mats.get("abs", "part"), mats, 20.0, mu=0.0)
    assert (none.model, none.min_contacts) == ("frictionless", 7)
