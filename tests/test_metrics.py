"""Design metrics (design/metrics.py) on shapes whose answer is known: footprints, the free
ring around a part, contact patches, and the patch epsilon."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from gafd_cad.design.metrics import (
    APPROACH_MARGIN_MM,
    approach_space,
    contact_points,
    footprint,
    patch_epsilon,
)
from gafd_cad.kinds import ContactKind
from gafd_cad.occ import build, mesh


def test_footprint_of_a_box_is_its_plan_area():
    V, F = mesh.shape_mesh(build.box([0, 0, 0], [30, 20, 10]), 0.1)
    assert footprint(V, F).area == pytest.approx(600.0, rel=1e-9)


def test_approach_space_ring_around_a_square():
    V, F = mesh.shape_mesh(build.box([-10, -10, 0], [10, 10, 10]), 0.1)
    space = approach_space(V, F, [mesh.shape_mesh(build.box([10, -5, 0], [14, 5, 10]), 0.1)])
    m = APPROACH_MARGIN_MM
    ring = 80 * m + np.pi * m * m  # the square grown by m (rounded corners) less the square
    assert space["approach_ring_mm2"] == pytest.approx(ring, rel=2e-3)  # shapely's arcs are polygons
    assert space["approach_space_mm2"] == pytest.approx(space["approach_ring_mm2"] - 40.0, rel=1e-9)


def test_contact_points_are_the_cloud_points_on_the_finger():
    rng = np.random.default_rng(0)
    cloud = np.column_stack([rng.uniform(-10, 10, 4000), rng.uniform(-10, 10, 4000), np.zeros(4000)])
    finger = build.box([0, 0, 0], [5, 5, 3])  # sits on the plane z = 0, over x, y in [0, 5]
    hits = contact_points(cloud, [finger])[0]
    inside = np.nonzero((cloud[:, 0] >= 0) & (cloud[:, 0] <= 5) & (cloud[:, 1] >= 0) & (cloud[:, 1] <= 5))[0]
    near = np.nonzero((cloud[:, 0] >= -0.07) & (cloud[:, 0] <= 5.07) & (cloud[:, 1] >= -0.07) & (cloud[:, 1] <= 5.07))[0]
    assert set(inside) <= set(hits) <= set(near)


def test_patch_epsilon_of_a_squeezed_sphere():
    """Two antipodal soft contacts on a unit sphere: the reference's oracle 3 (with its t1 = +e_z)
    is 0.0994798; with the reference's tangent convention the hull differs slightly but stays
    force closure, and frictionless contacts are not."""
    contact = SimpleNamespace(model=ContactKind.SOFT, mu=0.5, torque_length_mm=1.0, cone_edges=8, torsion_lever_mm=0.2)
    P = np.array([[-1.0, 0, 0], [1.0, 0, 0]])
    out = P.copy()  # outward normals
    e = patch_epsilon(P, out, np.zeros(3), contact)
    assert 0.05 < e < 0.2
    assert patch_epsilon(P, out, np.zeros(3), contact, model=ContactKind.FRICTIONLESS) == 0.0
