"""First-order form closure by the linear program (grasp.formclosure) on analytic cases: a cube
held on some of its faces, frictionless."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gafd_cad.grasp import formclosure, quality

H = 10.0  # half the cube's edge
L = 17.32  # the torque length: the cube's half diagonal


def face(axis: int, sign: float, n: int = 3):
    """A grid of n x n points on the cube's face normal to ``axis`` at ``sign`` H, inward normals."""
    u = np.linspace(-0.6 * H, 0.6 * H, n)
    a, b = np.meshgrid(u, u)
    P = np.zeros((n * n, 3))
    others = [i for i in range(3) if i != axis]
    P[:, axis] = sign * H
    P[:, others[0]], P[:, others[1]] = a.ravel(), b.ravel()
    N = np.zeros_like(P)
    N[:, axis] = -sign
    return P, N


def wrenches(faces):
    P = np.vstack([f[0] for f in faces])
    N = np.vstack([f[1] for f in faces])
    return formclosure.frictionless_wrenches(P, N, np.zeros(3), L)


ALL = [(0, -1), (0, 1), (1, -1), (1, 1), (2, -1), (2, 1)]


def test_a_cube_held_on_two_opposite_faces_is_not_form_closure():
    W = wrenches([face(0, -1), face(0, 1)])
    assert formclosure.margin(W) == 0.0 and not formclosure.is_form_closure(W)


def test_a_cube_in_a_five_faced_pocket_leaves_through_the_open_side():
    W = wrenches([face(a, s) for a, s in ALL if (a, s) != (2, 1)])
    assert not formclosure.is_form_closure(W)  # nothing pushes it back down: it lifts out freely


def test_a_cube_enclosed_on_all_six_faces_is_form_closure():
    W = wrenches([face(a, s) for a, s in ALL])
    m = formclosure.margin(W)
    assert m > 0 and formclosure.is_form_closure(W)
    # the qhull test of the same wrenches agrees (the frictionless epsilon of the design metrics)
    assert quality.hull_epsilon(W) > 0


def test_the_pocket_closes_with_lips_over_its_open_side():
    """Five faces of a pocket and two chamfered lips pressing on the top edges at 45 deg: the lips'
    downward push closes the span, as a fingertip that wraps over the part's far side."""
    y = np.linspace(-0.6 * H, 0.6 * H, 3)
    lips = []
    for s in (-1.0, 1.0):
        P = np.column_stack([np.full(3, s * H), y, np.full(3, H)])
        N = np.tile(np.array([-s, 0.0, -1.0]) / np.sqrt(2), (3, 1))
        lips.append((P, N))
    pocket = [face(a, s) for a, s in ALL if (a, s) != (2, 1)]
    W = wrenches(pocket + lips)
    assert formclosure.is_form_closure(W) and quality.hull_epsilon(W) > 0
    # one lip is enough: to lift out past it the cube would have to tip about the other top edge,
    # which drives its far side into the pocket's wall
    assert formclosure.is_form_closure(wrenches(pocket + lips[:1]))
    # but a lip over two walls only (the two faces a parallel gripper holds) does not
    held = [face(0, -1), face(0, 1)]
    assert not formclosure.is_form_closure(wrenches(held + lips))


def _countersunk_head(sides: int | None):
    """Points on a countersunk head's 45 deg cone (radius 3 + z, z in 0..3) and on its flat top,
    over two opposite 120 deg arcs (the two fingers), with inward normals; ``sides``: the cone as a
    pyramid of that many flat facets (a tessellation's), None: the exact cone."""
    P, N = [], []
    for centre in (0.0, np.pi):
        for th in centre + np.radians(np.linspace(-60, 60, 13)):
            for z in (0.5, 1.5, 2.5):
                t = th if sides is None else (np.floor(th / (2 * np.pi / sides)) + 0.5) * 2 * np.pi / sides
                r = (3 + z) / (np.cos(th - t))  # on the facet's plane (its apothem 3 + z) where it is flat
                P.append([r * np.cos(th), r * np.sin(th), z])
                N.append(-np.array([np.cos(t), np.sin(t), -1.0]) / np.sqrt(2))
            P.append([5.5 * np.cos(th), 5.5 * np.sin(th), 3.0])
            N.append([0.0, 0.0, -1.0])
    return np.array(P), np.array(N)


def test_a_cone_turns_in_its_imprint_and_a_faceted_one_does_not():
    """A countersunk head held on its cone and its top (the M6's force-closure fingers, see
    bench/closure_twist.py): the exact cone is free to turn about its axis, so no form closure;
    its tessellation's facets lock that turn, and the LP then says form closure."""
    P, N = _countersunk_head(None)
    W = formclosure.frictionless_wrenches(P, N, np.array([0.0, 0.0, 4.0]), 6.0)
    assert formclosure.margin(W) == 0.0
    turn = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])  # about z: tangent at every point
    assert np.abs(W @ turn).max() < 1e-12
    P, N = _countersunk_head(24)
    W = formclosure.frictionless_wrenches(P, N, np.array([0.0, 0.0, 4.0]), 6.0)
    assert formclosure.margin(W) > 0.0
    assert np.abs(W @ turn).max() > 0.05


def test_fewer_than_seven_contacts_or_a_flat_set_never_close():
    P, N = face(0, 1, 2)
    assert formclosure.margin(formclosure.frictionless_wrenches(P[:6], N[:6], np.zeros(3), L)) == 0.0
    # many contacts, all on one face: rank short of 6
    P, N = face(2, -1, 5)
    assert formclosure.margin(formclosure.frictionless_wrenches(P, N, np.zeros(3), L)) == 0.0


@pytest.mark.parametrize("seed", range(5))
def test_the_lp_and_qhull_agree_on_random_contact_sets(seed):
    rng = np.random.default_rng(seed)
    faces = [face(a, s) for a, s in ALL]
    keep = [f for f in faces if rng.random() < 0.8]
    W = wrenches(keep) if keep else np.zeros((0, 6))
    e = quality.hull_epsilon(W) if len(W) >= 7 else -np.inf
    assert formclosure.is_form_closure(W) == (e > 0)


def test_closure_form_wraps_the_tips_until_the_lp_says_form_closure(tmp_path):
    """--closure form on the octagonal bar: the seed's tips hold it by friction; the wrapped tips
    reach first-order form closure, and the attempt records how far they wrapped."""
    from conftest import PARTS, run_cli

    part = PARTS / "octagon_bar.step"  # its lower slanted facets face the table
    reps = {}
    for closure in ("force", "form"):
        out = tmp_path / closure
        r = run_cli(part, "-o", out, "--closure", closure, "--no-verify", "--no-html", "--max-attempts", "2")
        assert r.returncode == 0, r.stderr
        reps[closure] = (json.loads((out / "report.json").read_text()), json.loads((out / "clash_report.json").read_text()))
    force, form = reps["force"][0]["design"], reps["form"][0]["design"]
    assert force["metrics"]["closure"] == "force" and force["metrics"]["form_closure_margin"] == 0.0
    assert form["metrics"]["closure"] == "form" and form["metrics"]["form_closure_margin"] > 0
    assert form["metrics"]["form_closure_epsilon"] > 0  # qhull agrees
    designed = next(a for a in reps["form"][1]["attempts"] if a["outcome"] == "designed")
    wraps = [n for n in designed["notes"] if n.startswith("wrap ")]
    assert wraps and wraps[-1].endswith(")") and "form closure (LP margin" in wraps[-1]
    # the wrapped tips are wider and deeper than the seed's, within the gripper's finger length
    assert form["tip_mm"]["width"] > force["tip_mm"]["width"] and form["tip_mm"]["depth_in"] > force["tip_mm"]["depth_in"]
    for f in form["fingers"]:
        assert f["length_mm"] <= reps["form"][0]["gripper"]["max_finger_length_mm"]
    # the wrapped fingers are beam-checked themselves, not left without a strength figure
    st = form["strength"]
    assert st is not None and all(s["stress_mpa"] <= s["allowable_mpa"] for s in st["fingers"])
    sec = form["section_mm"]
    assert all(s["section_mm"] == pytest.approx([sec["thickness"], sec["width"]]) for s in st["fingers"])
    assert st["grip_force_n"] > 0 and len(st["fingers"]) == len(form["fingers"])


def test_closure_form_refuses_a_cube_on_the_table_and_auto_keeps_force(tmp_path):
    """A cube on the table: nothing a two-jaw gripper's tips can reach pushes it up, so no wrap
    gives form closure (exit 7 naming the limit); auto falls back to force closure."""
    from conftest import PARTS, one_line_error, run_cli

    cube = PARTS / "cube_20.step"
    out = tmp_path / "form"
    r = run_cli(cube, "-o", out, "--closure", "form", "--no-verify", "--no-html", "--max-attempts", "1")
    line = one_line_error(r, 7, "no form closure within the stroke, the finger length and the clash check", out)
    assert "still gives force closure only" in line
    out = tmp_path / "auto"
    r = run_cli(cube, "-o", out, "--closure", "auto", "--no-verify", "--no-html", "--max-attempts", "1")
    assert r.returncode == 0, r.stderr
    rep = json.loads((out / "report.json").read_text())
    assert rep["design"]["metrics"]["closure"] == "force"
    notes = json.loads((out / "clash_report.json").read_text())["attempts"][-1]["notes"]
    assert any(n.startswith("force closure kept (--closure auto)") for n in notes)
