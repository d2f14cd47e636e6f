"""The grasp pose and the feasibility rules (design/pose.py): where the gripper stands for a
set, which sets it cannot realise and why, the same rule for one set and for arrays of sets."""

from __future__ import annotations

import numpy as np
import pytest

from gafd_cad.design.pose import (
    Infeasible,
    default_setup,
    parse_direction,
    place,
    screen,
)
from gafd_cad.kinds import GraspType

UP = np.array([0.0, 0.0, 1.0])


def setup_for(points, table=-30.0):
    return default_setup(np.asarray(points), UP, table)


def test_parse_direction():
    assert np.allclose(parse_direction("+z"), UP) and np.allclose(parse_direction("-x"), [-1, 0, 0])
    assert np.allclose(parse_direction("1,1,0"), [2 ** -0.5, 2 ** -0.5, 0])
    for bad in ("sideways", "0,0,0", "1,2"):
        with pytest.raises(ValueError):
            parse_direction(bad)


def test_antipodal_pair_on_a_sphere():
    P = np.array([[-20.0, 0, 0], [20.0, 0, 0]])
    N = np.array([[1.0, 0, 0], [-1.0, 0, 0]])  # inward
    g = place(P, N, GraspType.EXTERNAL, setup_for(P))
    assert g.axis_tilt_deg == pytest.approx(0.0)
    assert np.allclose(g.R[:, 2], -UP)  # C's z points down onto the table
    assert g.jaw_of_contact in ((1, 2), (2, 1))
    assert np.allclose(np.sort(g.contacts_C[:, 0]), [-20, 20]) and np.allclose(g.contacts_C[:, 1:], 0)
    assert g.table_z_C == pytest.approx(30.0)  # the table 30 mm below the contacts
    assert np.allclose(g.to_C(P), g.contacts_C)


def test_a_tilted_closing_axis_is_refused_with_its_angle():
    P = np.array([[-20.0, 0, -10], [20.0, 0, 10]])  # 26.6 deg out of the horizontal plane
    N = -P / np.linalg.norm(P, axis=1, keepdims=True)
    with pytest.raises(Infeasible, match=r"closing axis 26.6 deg out .* \(limit 15 deg\)"):
        place(P, N, GraspType.EXTERNAL, setup_for(P))
    assert screen(P, N, np.array([[0, 1]]), setup_for(P))[0] == 1


def test_a_force_across_the_jaw_motion_is_refused():
    P = np.array([[-20.0, 0, 0], [20.0, 0, 0]])
    N = np.array([[0.0, 1, 0], [0.0, -1, 0]])  # the forces point along y, the jaws move along x
    with pytest.raises(Infeasible, match="nearly perpendicular to the jaw motion"):
        place(P, N, GraspType.EXTERNAL, setup_for(P))


def test_an_undercut_contact_is_refused_by_both_rules():
    P = np.array([[-20.0, 0, 0], [20.0, 0, 0]])
    N = np.array([[0.8, 0, 0.6], [-1.0, 0, 0]])  # contact 1 faces 37 deg away from the approach
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    with pytest.raises(Infeasible, match=r"contact 1 faces away from the approach by 37 deg \(limit 20 deg\)"):
        place(P, N, GraspType.EXTERNAL, setup_for(P))
    assert screen(P, N, np.array([[0, 1]]), setup_for(P))[0] == 2


def test_a_contact_at_the_table_is_refused():
    P = np.array([[-20.0, 0, -30.2], [20.0, 0, -30.2]])
    N = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    with pytest.raises(Infeasible, match="above the table"):
        place(P, N, GraspType.EXTERNAL, setup_for(P, table=-30.5))


def test_internal_grasp_pushes_outwards():
    P = np.array([[-20.0, 0, 0], [20.0, 0, 0]])
    N = np.array([[-1.0, 0, 0], [1.0, 0, 0]])  # inward normals point apart: a cavity's walls
    g = place(P, N, GraspType.INTERNAL, setup_for(P))
    with pytest.raises(Infeasible):
        place(P, N, GraspType.EXTERNAL, setup_for(P))
    assert g.grasp_type == GraspType.INTERNAL


def test_screen_agrees_with_place_on_random_pairs():
    rng = np.random.default_rng(3)
    d = rng.normal(size=(40, 3))
    P = 20 * d / np.linalg.norm(d, axis=1, keepdims=True)
    N = -P / 20
    combos = np.array([(i, j) for i in range(40) for j in range(i + 1, 40)])
    s = setup_for(P)
    codes = screen(P, N, combos, s)
    assert set(np.unique(codes)) == {0, 1, 2}
    for (i, j), code in zip(combos, codes):
        try:
            place(P[[i, j]], N[[i, j]], GraspType.EXTERNAL, s)
            placed = "ok"
        except Infeasible as e:
            placed = str(e)
        if code == 1:
            assert "closing axis" in placed
        elif code == 2:  # place may name the weak push first, it refuses the set either way
            assert placed != "ok" and "closing axis" not in placed
        else:
            assert "closing axis" not in placed and "faces away" not in placed


def test_screen_drops_external_sets_wider_than_the_fingers_span():
    """Pairs across x from above (+z), the span limit 97 mm: 105 mm apart is set aside (code 3)
    for an external grasp and kept for an internal one; 90 mm is kept; a 3-contact set is judged
    by its split's extent along the closing axis; place() says the same with the set's figure."""
    from gafd_cad.design import pose as P

    setup = P.Setup(np.array([0.0, 0, 1]), 0.0, 97.0)
    pts = np.array([[-55.0, 0, 10], [50.0, 0, 10], [-45.0, 0, 10], [45.0, 0, 10], [45.0, 5, 10], [45.0, -5, 10]])
    inward_ext = np.array([[1.0, 0, 0], [-1.0, 0, 0], [1.0, 0, 0], [-1.0, 0, 0], [-1.0, 0, 0], [-1.0, 0, 0]])
    pairs, triples = np.array([[0, 1], [2, 3]]), np.array([[2, 4, 5], [0, 4, 5]])
    assert P.screen(pts, inward_ext, pairs, setup).tolist() == [3, 0]
    assert P.screen(pts, inward_ext, triples, setup).tolist() == [0, 3]
    assert P.screen(pts, -inward_ext, pairs, setup).tolist() == [0, 0]  # internal: the fingers open apart
    unlimited = P.Setup(setup.approach_from, 0.0)
    assert P.screen(pts, inward_ext, pairs, unlimited).tolist() == [0, 0]
    assert P.screen(pts, inward_ext, triples, unlimited).tolist() == [0, 0]
    with pytest.raises(P.Infeasible, match=r"105.0 mm apart along the closing axis, more than the 97 mm"):
        P.place(pts[[0, 1]], inward_ext[[0, 1]], "external", setup)
    assert "more than 97 mm apart along the closing axis" in P.screen_reason(3, max_span_mm=97.0)
