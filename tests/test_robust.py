"""Robustness of a grasp set under pose error (grasp.robust): p_fc and the 10th-percentile
epsilon against cases whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PARTS

from gafd_cad.arrange import arrange
from gafd_cad.grasp import quality, robust, wrench
from gafd_cad.occ import build, step
from gafd_cad.options import Options

Z = np.array([0.0, 0.0, 1.0])
X = np.array([1.0, 0.0, 0.0])


def _nominal(arr, P, N):
    return quality.hull_epsilon(wrench.model_wrenches(arr.contact, P, -N, arr.part.center_of_mass_mm).reshape(-1, 6))


def _robust(arr, P, N, error, seed=0):
    c = arr.cloud
    return robust.robustness(P, N, "external", (1, 2), X, Z, c.mesh_nodes, c.mesh_triangles, c.mesh_normals,
                             arr.part.center_of_mass_mm, arr.contact, error, seed)


@pytest.fixture(scope="module")
def ball():
    return arrange(Options(part=PARTS / "ping_pong_ball.step"))


def test_a_sphere_held_across_its_centre_keeps_force_closure(ball):
    P, N = np.array([[-20.0, 0, 0], [20.0, 0, 0]]), np.array([[-1.0, 0, 0], [1.0, 0, 0]])
    nominal = _nominal(ball, P, N)
    r = _robust(ball, P, N, (2.0, 5.0))
    # 2 mm off on a 20 mm sphere tilts the normals by asin(2/20) = 5.7 deg, well inside atan(0.6) = 31 deg
    assert r.p_fc == 1.0 and r.samples == robust.SAMPLES
    assert 0.5 * nominal < r.epsilon_p10 < nominal
    # no pose error: the nominal grasp, sample for sample
    assert _robust(ball, P, N, (0.0, 0.0)).epsilon_p10 == pytest.approx(nominal, rel=1e-3)
    assert _robust(ball, P, N, (2.0, 5.0)) == r  # seeded


def test_a_set_near_an_edge_loses_force_closure_when_the_part_slides(tmp_path):
    f = tmp_path / "block.step"
    step.write_step([step.Component("block", build.box(np.zeros(3), np.array([20.0, 20.0, 10.0])))], f)
    arr = arrange(Options(part=f))
    # the two side faces x = 0 and x = 20, 0.5 mm from the edge at y = 20
    P, N = np.array([[0.0, 19.5, 5.0], [20.0, 19.5, 5.0]]), np.array([[-1.0, 0, 0], [1.0, 0, 0]])
    assert _nominal(arr, P, N) > 0
    r = _robust(arr, P, N, (2.0, 5.0))
    # the fingers miss the part once it slides more than 0.5 mm towards -y: about 3/8 of the
    # +-2 mm samples, give or take the turn
    assert 0.3 < r.p_fc < 0.9 and r.epsilon_p10 == 0.0
    # the same set in the middle of the faces keeps it
    mid = _robust(arr, np.array([[0.0, 10.0, 5.0], [20.0, 10.0, 5.0]]), N, (2.0, 5.0))
    assert mid.p_fc == 1.0 and mid.epsilon_p10 > 0


def test_the_design_run_reports_its_set_under_pose_error(ball_run):
    out, rep, r = ball_run
    rb, d = rep["design"]["robustness"], rep["design"]
    # the ball's designed pair runs through its centre: it keeps force closure under +-2 mm / +-5 deg
    assert (rb["pose_error_mm"], rb["pose_error_deg"]) == (2.0, 5.0) and rb["samples"] == robust.SAMPLES
    assert rb["p_fc"] == 1.0 and 0.5 * d["epsilon"] < rb["epsilon_p10"] <= d["epsilon"]
    assert f"robust    {d['grasp_id']} under +-2 mm / +-5 deg of pose error: force closure in 100 %" in r.stdout


def test_the_ranking_is_reported_both_ways(ball_run):
    """report.json ``ranking`` and each scored row of ``grasps``, grasps.csv's columns, Table 1's
    two orders side by side, and the designed set's figures from the same pass."""
    import csv

    out, rep, r = ball_run
    rk, d = rep["ranking"], rep["design"]
    assert rk["rank"] == "robust" and rk["samples"] == robust.SAMPLES and rk["friction_sigma"] == robust.FRICTION_SIGMA
    assert rk["ray_caster"] == "embree" and 0 < rk["sets"] <= 200
    top = rk["top"]
    assert [t["robust_rank"] for t in top] == list(range(1, len(top) + 1))
    scores = [t["score"] for t in top]
    assert scores == sorted(scores, reverse=True)
    by_eps = sorted(top, key=lambda t: t["epsilon_rank"])  # each set's nominal epsilon, in its epsilon order
    assert [t["epsilon"] for t in by_eps] == sorted((t["epsilon"] for t in top), reverse=True)
    nominal = {g["id"]: g["epsilon"] for g in rep["grasps"]}
    assert all(t["epsilon"] == pytest.approx(nominal[t["id"]]) for t in top if t["id"] in nominal)
    for t in top:
        assert t["score"] == pytest.approx(t["epsilon_p10"] * t["torque_share"])
        assert 0.0 <= t["p_fc"] <= 1.0 and 0.0 < t["torque_share"] <= 1.0
    scored = [g for g in rep["grasps"] if "p_fc" in g]
    assert scored, "no set of Table 1 was scored"
    rows = {row["set_id"]: row for row in csv.DictReader((out / "grasps.csv").open())}
    for g in scored:
        row = rows[g["id"]]
        assert float(row["p_fc"]) == pytest.approx(g["p_fc"]) and int(row["robust_rank"]) == g["robust_rank"]
        assert float(row["epsilon_p10"]) == pytest.approx(g["epsilon_p10"], rel=1e-6)
    # the designed set is the robust order's first that the loop could build; its figures are the pass's
    mine = next(t for t in top if t["id"] == d["grasp_id"])
    assert d["robustness"]["p_fc"] == mine["p_fc"] and d["robustness"]["epsilon_p10"] == mine["epsilon_p10"]
    page = (out / "report.html").read_text()
    assert "By nominal epsilon (the seed's Table 1)" in page and "By robust score (realisable sets)" in page
    assert f"ranking   by robust; the robust pass scored {rk['sets']} sets" in r.stdout


def test_embree_and_the_numpy_fallback_find_the_same_hits(ball):
    """The ray caster's two engines agree: the same triangles, the same points on the ball's mesh
    (which lie on its 20 mm sphere within the tessellation's sag)."""
    c = ball.cloud
    caster = robust.Caster(c.mesh_nodes, c.mesh_triangles, c.mesh_normals)
    if caster.engine != "embree":
        pytest.skip("embreex is not installed")
    rng = np.random.default_rng(3)
    centre = ball.part.center_of_mass_mm
    dirs = rng.normal(size=(200, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    origins = centre - 60.0 * dirs + rng.uniform(-5, 5, size=(200, 3))
    p_e, n_e, hit_e = caster.first_hits(origins, dirs)
    brute = caster._brute(origins, dirs)
    caster._embree = None
    p_b, n_b, hit_b = caster.first_hits(origins, dirs)
    assert hit_e.sum() > 150 and (hit_e == hit_b).all() and (brute >= 0).sum() == hit_b.sum()
    assert np.allclose(p_e[hit_e], p_b[hit_b], atol=1e-9) and np.allclose(n_e[hit_e], n_b[hit_b], atol=1e-9)
    r = np.linalg.norm(p_b[hit_b] - centre, axis=1)
    assert np.all(np.abs(r - 20.0) < 0.2)
