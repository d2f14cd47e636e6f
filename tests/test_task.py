"""The grip force against the part's weight and its torque about the contacts (grasp.task, the
payload check, the robust ranking's torque share), against hand physics."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PARTS

from gafd_cad.arrange import arrange
from gafd_cad.design import payload, pose, robust_rank
from gafd_cad.grasp import robust, task, wrench
from gafd_cad.options import Options

MU, GAMMA, L = 0.5, 1.6, 20.0
MASS = 0.081  # kg, the flange
W = MASS * 9.81


def _pair(d: float, soft: bool = True):
    """Two contacts across x at y = -d from the centre of mass (the origin): the weight along -z
    turns the part about the contact line with the lever d."""
    P = np.array([[-10.0, -d, 0.0], [10.0, -d, 0.0]])
    N = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    model = "soft_finger" if soft else "hard_finger"
    return P, wrench.contact_wrenches(P, N, np.zeros(3), model, mu=MU, torque_length=L, torsion_lever=GAMMA)


def coupled(d: float) -> float:
    """Hand rule, two soft contacts on the elliptic limit surface: W / (2 mu) sqrt(1 + (d / gamma)^2)."""
    return W / (2 * MU) * np.sqrt(1.0 + (d / GAMMA) ** 2)


@pytest.mark.parametrize("d", [0.0, 1.0, 5.0, 23.0])
def test_the_grip_force_against_the_weight_matches_the_hand_rule(d):
    _, B = _pair(d)
    F = task.grip_force(B, task.weight_and_shake(MASS, [0, 0, -1]), [1, 2])[0]
    # the LP's limit surface (20 samples) is inscribed in the ellipsoid: never below the hand rule,
    # at most 15 % above it
    assert coupled(d) * (1 - 1e-9) <= F <= 1.15 * coupled(d)
    if d == 0.0:
        assert F == pytest.approx(W / (2 * MU), rel=1e-6)  # the vendor rule, mu n F >= m g
    if d == 23.0:  # the flange of issue 13: the torque asks for 14 times the slip rule's force
        assert F > 14 * W / (2 * MU)


def test_a_hard_pair_cannot_hold_a_weight_off_its_line_and_a_lone_contact_holds_nothing():
    _, B = _pair(5.0, soft=False)
    assert np.isinf(task.grip_force(B, task.weight_and_shake(MASS, [0, 0, -1]), [1, 2])[0])
    _, B = _pair(0.0, soft=False)  # on the line, the hard pair holds by friction alone
    assert task.grip_force(B, task.weight_and_shake(MASS, [0, 0, -1]), [1, 2])[0] == pytest.approx(W / (2 * MU), rel=0.1)
    _, B = _pair(0.0)
    assert np.isinf(task.grip_force(B[:1], task.weight_and_shake(MASS, [0, 0, -1]))[0])


def test_an_acceleration_adds_its_force_on_top_of_the_weight():
    _, B = _pair(0.0)
    D = task.weight_and_shake(MASS, [0, 0, -1], 9.81, np.eye(3))
    assert D.shape == (7, 6)
    F = task.grip_force(B, D, [1, 2])
    # accelerating up at 1 g doubles the weight: twice the force; sideways along the contact line
    # the jaws themselves push: no more than the weight alone
    assert F.max() == pytest.approx(2 * W / (2 * MU), rel=0.1)
    assert F[0] == pytest.approx(W / (2 * MU), rel=1e-6)


def test_the_payload_check_asks_for_the_torque_and_says_so():
    P, B = _pair(23.0)

    class Gripper:
        name, grip_force_max_n, grip_force_opening_max_n, grip_force_min_n, max_payload_kg = "g", 10.0, 10.0, 5.0, 1.0

    geo = payload.SetGeometry(B, (1, 2), np.array([0.0, 0.0, -1.0]), np.eye(3), 23.0)
    pl = payload.check(MASS * 1000, MU, 2, Gripper, "external", 2.0, 0.0, geo)
    assert pl.vendor_rule_force_n == pytest.approx(2 * W / (2 * MU))
    assert pl.required_force_n == pytest.approx(2 * task.grip_force(B, task.weight_and_shake(MASS, [0, 0, -1]),
                                                                    [1, 2])[0])
    assert not pl.ok and pl.required_force_n > 10.0
    assert "its centre of mass 23.0 mm from the contacts' line" in pl.reason and "10 N closing force" in pl.reason
    # an acceleration of 2 g: up to three times the weight, three times its torque
    up = payload.check(MASS * 1000, MU, 2, Gripper, "external", 2.0, 2 * 9.81, geo)
    assert up.required_force_n == pytest.approx(3 * pl.required_force_n, rel=0.1)
    # without the set's geometry, the vendor rule as before
    assert payload.check(MASS * 1000, MU, 2, Gripper, "external", 2.0).required_force_n == pl.vendor_rule_force_n


def test_the_torque_share_is_the_slip_rule_over_the_coupled_rule():
    P, _ = _pair(0.0)
    down = np.array([[0.0, 0.0, -1.0]])
    assert robust.torque_share(P, np.zeros(3), down, GAMMA) == 1.0
    for d in (1.0, 5.0, 23.0):
        P, _ = _pair(d)
        assert robust.torque_share(P, np.zeros(3), down, GAMMA) == pytest.approx(W / (2 * MU) / coupled(d))
    # a centre of mass straight above the line: no torque from the weight, but from a sideways shake
    P = np.array([[-10.0, 0.0, -10.0], [10.0, 0.0, -10.0]])
    assert robust.torque_share(P, np.zeros(3), down, GAMMA) == 1.0
    shake = np.array([[0.0, 0.0, -1.0], [0.0, -2.0, -1.0]])
    assert robust.torque_share(P, np.zeros(3), shake, GAMMA) == pytest.approx(
        1 / np.sqrt(1 + (10 * 2 / np.sqrt(5) / GAMMA) ** 2))


def test_the_robust_ranking_takes_the_flange_nearer_its_centre_of_mass():
    """The flange of parts/: its epsilon's best sets grip the hub well above the centre of mass,
    which the disc holds low; the robust score weighs the torque the shake puts about them."""
    from gafd_cad import pipeline
    from gafd_cad.arrange.sample import select_points
    from gafd_cad.grasp import synthesis
    from gafd_cad.grasp.ranking import candidates

    opts = Options(part=PARTS / "flange_hub.step")
    arr = arrange(opts)
    rng = np.random.default_rng(opts.seed)
    idx = select_points(arr.cloud, opts.points, rng)
    pts, inward = arr.cloud.points[idx], -arr.cloud.normals[idx]
    setup = pipeline._setup(opts, arr)
    syn = synthesis.synthesize(pts, inward, arr.part.center_of_mass_mm, arr.contact, rng=rng,
                               mask=lambda c: pose.screen(pts, inward, c, setup) == 0, mask_top_k=200)
    offered = list(candidates(syn.feasible, idx, arr.cloud))
    by = {k: robust_rank.rank(arr, offered, setup, (2.0, 5.0), by=k, sets=60) for k in ("epsilon", "robust")}
    com = arr.part.center_of_mass_mm

    def off_axis(g):
        e = (g.points[1] - g.points[0]) / np.linalg.norm(g.points[1] - g.points[0])
        r = com - g.points.mean(axis=0)
        return float(np.linalg.norm(r - (r @ e) * e))
    first = {k: r.offered[0] for k, r in by.items()}
    assert first["epsilon"].id == offered[0].id  # --rank epsilon keeps the seed's order
    assert off_axis(first["robust"]) < 0.5 * off_axis(first["epsilon"])
    rb = by["robust"].figures
    assert rb[first["robust"].id].score > rb[first["epsilon"].id].score
    assert rb[first["robust"].id].torque_share > rb[first["epsilon"].id].torque_share
    # the same sets, the same figures, whichever order the loop takes them in (seeded)
    assert by["epsilon"].figures == rb and set(by["epsilon"].robust_order) == set(by["robust"].robust_order)


def test_the_flange_holds_at_the_torque_aware_force_and_drops_at_the_slip_rule(tmp_path):
    """Hand physics against the simulation on the flange: the verification's own shake needs, by the
    payload check's model (the weight's and the shake's torque about the contacts included), a
    grip force well above the slip rule's; the nominal pick holds just above it and drops at the
    slip rule's force, which ignores the torque."""
    import json

    from conftest import run_cli

    out = tmp_path / "flange"
    r = run_cli(PARTS / "flange_hub.step", "-o", out, "--no-verify", "--no-html")
    assert r.returncode == 0, r.stderr
    pl = json.loads((out / "report.json").read_text())["payload"]
    assert pl["com_to_axis_mm"] > 1.0 and pl["required_force_n"] > pl["vendor_rule_force_n"]

    def pick(*args):
        r = run_cli("verify", out, "--trials", "0", "--json", *args)
        assert r.returncode == 0, r.stderr
        return json.loads(r.stdout)
    v = pick()
    hand = v["grip_force_shake_n"]
    # the template's 20 N minimum is above what the shake needs: the stage grips with it
    assert 2 * pl["vendor_rule_force_n"] < hand < v["grip_force_n"] == 20.0 and v["nominal"] == "success"
    held = pick("--grip-force", f"{1.05 * hand:.3f}")
    slip = pick("--grip-force", f"{pl['vendor_rule_force_n'] / pl['safety_factor']:.3f}")
    assert held["nominal"] == "success", held["nominal"]
    assert slip["nominal"] != "success", slip["nominal"]
