"""Mesh queries (gafd_cad/meshquery.py): exact point distances against an independent answer
and against python-fcl, containment, and the probe-ball test on the ball."""

from __future__ import annotations

import fcl
import numpy as np
import pytest
from conftest import PARTS

from gafd_cad import meshquery
from gafd_cad.meshquery import MeshQuery, point_triangle_distance
from gafd_cad.occ import build, mesh


def test_point_triangle_distance_in_every_region():
    tri = np.array([[0.0, 0, 0], [4, 0, 0], [0, 3, 0]])
    cases = {(1, 1, 2): 2.0, (-1, -1, 0): np.sqrt(2), (6, 0, 0): 2.0, (0, 5, 1): np.sqrt(5), (2, -3, 0): 3.0,
             (-2, 1, 0): 2.0, (4, 3, 0): 12 / 5}  # the last beyond the hypotenuse 3x + 4y = 12
    for p, d in cases.items():
        got = point_triangle_distance(np.array([p], float), tri[None])[0]
        assert got == pytest.approx(d, abs=1e-12), p


@pytest.fixture(scope="module")
def box_query():
    V, F = mesh.shape_mesh(build.box([0, 0, 0], [10, 20, 30]), 0.1)
    return MeshQuery(V, F)


def test_distances_to_a_box_are_exact_and_bounded(box_query):
    rng = np.random.default_rng(1)
    pts = rng.uniform(-5, 35, size=(3000, 3))
    d = box_query.distances(pts, 4.0)
    q = np.clip(pts, [0, 0, 0], [10, 20, 30])
    outside = np.linalg.norm(pts - q, axis=1)
    inner = np.min(np.abs(np.column_stack([pts, [10, 20, 30] - pts])), axis=1)  # inside: to the nearest face
    exact = np.where(outside > 0, outside, inner)
    assert np.allclose(d[exact < 4.0], exact[exact < 4.0], atol=1e-9)
    assert np.all(np.isinf(d[exact > 4.0 + 1e-9]))
    # and they agree with python-fcl's distances where fcl is right (points outside the box)
    obj, probe = box_query.fcl_object(), fcl.CollisionObject(fcl.Sphere(1e-6), fcl.Transform())
    for p, di in zip(pts[:200], d[:200]):
        if np.isfinite(di) and outside[np.where((pts == p).all(axis=1))[0][0]] > 0.01:
            probe.setTranslation(p)
            assert fcl.distance(probe, obj, fcl.DistanceRequest(), fcl.DistanceResult()) + 1e-6 == pytest.approx(di, abs=1e-6)


@pytest.mark.parametrize("path", ["pairs", "tree"])
def test_both_distance_paths_are_exact_on_a_box(path):
    """Few points on a small mesh are measured against every triangle, others through the
    KD-tree; both give the exact distances (and the same ``inf`` beyond the bound)."""
    V, F = mesh.shape_mesh(build.box([0, 0, 0], [10, 20, 30]), 0.1)
    q = MeshQuery(V, F)
    if path == "tree":
        q._kd()  # a tree built once is used for every later query
    pts = np.random.default_rng(2).uniform(-5, 35, size=(400, 3))
    assert len(pts) * len(F) <= meshquery.BRUTE_PAIRS
    d = q.distances(pts, 4.0)
    clip = np.clip(pts, [0, 0, 0], [10, 20, 30])
    outside = np.linalg.norm(pts - clip, axis=1)
    inner = np.min(np.abs(np.column_stack([pts, [10, 20, 30] - pts])), axis=1)
    exact = np.where(outside > 0, outside, inner)
    assert np.allclose(d[exact < 4.0], exact[exact < 4.0], atol=1e-9)
    assert np.all(np.isinf(d[exact > 4.0 + 1e-9]))


def test_containment_by_winding_number(box_query):
    pts = np.array([[5.0, 10, 15], [-1, 10, 15], [9.99, 19.99, 29.99], [10.01, 1, 1]])
    assert box_query.contains(pts).tolist() == [True, False, True, False]


def test_probe_balls_keep_every_point_of_a_smooth_ball():
    """A 3 mm ball rolled over a 40 mm sphere touches nothing else: every point of the outer
    shell is a candidate contact (python-fcl 0.7's sphere-mesh test refused 47 of them)."""
    from gafd_cad.arrange.load import load_part
    from gafd_cad.arrange.sample import build_cloud

    ball = load_part(PARTS / "ping_pong_ball.step")
    cloud = build_cloud(ball, probe_radius_mm=3.0, edge_clearance_mm=1.5, size=10000)
    outer = cloud.face_ids == next(iter(ball.reachable_face_ids))
    assert np.array_equal(cloud.candidate, outer)
