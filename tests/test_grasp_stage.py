"""The grasp stage as a user sees it: the CLI's samples.csv, grasps.csv and report.json on the
shipped parts, checked against an independent implementation of the reference model."""

from __future__ import annotations

import csv
import itertools
import json

import independent
import numpy as np
import pytest
from conftest import PARTS, run_cli


def read_samples(out):
    with (out / "samples.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    ids = np.array([int(r["point_id"]) for r in rows])
    P = np.array([[float(r[k]) for k in "xyz"] for r in rows])
    N = np.array([[float(r[k]) for k in ("nx", "ny", "nz")] for r in rows])
    F = np.array([int(r["face_id"]) for r in rows])
    return ids, P, N, F


def read_grasps(out):
    with (out / "grasps.csv").open() as fh:
        return list(csv.DictReader(fh))


def recompute(report, P_by_id, N_by_id, point_ids):
    c = report["contact"]
    com = report["part"]["center_of_mass_mm"]
    W = np.vstack([independent.wrenches(P_by_id[i], -N_by_id[i], com, c["model"], c["mu"], c["torque_length_mm"],
                                        c["cone_edges"], c["torsion_lever_mm"]) for i in point_ids])
    return independent.epsilon(W)


@pytest.mark.parametrize("which", ["ball", "cap"])
def test_reported_top20_epsilons_recompute_independently(which, ball_run, cap_run):
    out, rep, _ = ball_run if which == "ball" else cap_run
    ids, P, N, F = read_samples(out)
    Pd, Nd = dict(zip(ids, P)), dict(zip(ids, N))
    grasps = read_grasps(out)
    assert len(grasps) == 20 and len(rep["grasps"]) == 20
    for row, g in zip(grasps, rep["grasps"]):
        pts = [int(row[f"point_{k + 1}"][2:]) for k in range(rep["contact"]["min_contacts"])]
        assert pts == [c["point_id"] for c in g["contacts"]]
        e = recompute(rep, Pd, Nd, pts)
        assert e == pytest.approx(float(row["epsilon"]), rel=1e-6)
        assert e == pytest.approx(g["epsilon"], rel=1e-6)
    eps = [float(r["epsilon"]) for r in grasps]
    assert eps == sorted(eps, reverse=True)


def test_samples_csv_holds_every_sampled_point(ball_run):
    out, rep, _ = ball_run
    with (out / "samples.csv").open() as fh:
        header = fh.readline().strip()
    assert header == "point_id,face_id,x,y,z,nx,ny,nz"
    ids, P, N, F = read_samples(out)
    assert len(ids) == rep["synthesis"]["points"] == 100 and len(set(ids)) == 100
    assert np.allclose(np.linalg.norm(P, axis=1), 20.0, atol=1e-9)
    assert np.allclose(N, P / 20.0, atol=1e-9)  # outward unit normals of the ball


def test_ball_top_sets_are_antipodal_pairs_through_the_centre(ball_run):
    out, rep, _ = ball_run
    assert rep["contact"]["model"] == "soft_finger" and rep["contact"]["min_contacts"] == 2
    assert rep["synthesis"]["sets"] == 4950
    eps = np.array([g["epsilon"] for g in rep["grasps"]])
    for g in rep["grasps"][:5]:
        a, b = (np.array(c["position_mm"]) for c in g["contacts"])
        assert g["type"] == "external"
        # the line between the contacts passes close to the centre: nearly antipodal
        d = (b - a) / np.linalg.norm(b - a)
        miss = np.linalg.norm(np.cross(d, -a))
        assert miss < 4.0, miss
        assert np.dot(a, b) / 400 < -0.95
    # close epsilon values, as in the seed's Table 1 (12.697 ... 12.038: within 6 %)
    assert eps[4] > 0.9 * eps[0]


def test_cap_has_internal_force_closure_sets_on_its_inner_walls(cap_run):
    out, rep, _ = cap_run
    s = rep["synthesis"]
    assert s["grasp_filter"] == "internal" and s["force_closure_by_type"]["internal"] > 0
    on_walls = 0
    for g in rep["grasps"]:
        assert g["type"] == "internal"
        (p1, n1), (p2, n2) = ((np.array(c["position_mm"]), np.array(c["normal"])) for c in g["contacts"])
        for p in (p1, p2):  # inside the cavity (the wall is 2.5 mm, the cap 140 x 70 x 32)
            assert abs(p[0]) <= 67.5 + 1e-6 and abs(p[1]) <= 32.5 + 1e-6 and 2.5 - 1e-6 <= p[2] <= 32.0
        # internal: the surfaces face each other across the cavity, so the fingers push them apart
        assert np.dot(n1, p2 - p1) > 0 and np.dot(n2, p1 - p2) > 0
        walls = [abs(abs(p[1]) - 32.5) < 1e-6 and np.dot(n[:2], p[:2]) < 0 for p, n in ((p1, n1), (p2, n2))]
        on_walls += all(walls)
    assert on_walls >= 10  # most of the best sets sit on the two long inner walls


def test_brute_force_recomputation_at_60_points(tmp_path):
    out = tmp_path / "b60"
    r = run_cli(PARTS / "ping_pong_ball.step", "-o", out, "--points", "60", "--grasp-only")
    assert r.returncode == 0, r.stderr
    rep = json.loads((out / "report.json").read_text())
    ids, P, N, F = read_samples(out)
    Pd, Nd = dict(zip(ids, P)), dict(zip(ids, N))
    results = []
    for k, pair in enumerate(itertools.combinations(sorted(ids), 2)):
        e = recompute(rep, Pd, Nd, pair)
        if e > 0:
            results.append((-e, k + 1, pair))
    results.sort()
    assert rep["synthesis"]["force_closure_sets"] == len(results)
    top = results[:20]
    assert [g["set_id"] for g in rep["grasps"]] == [k for _, k, _ in top]
    for g, (e, _, pair) in zip(rep["grasps"], top):
        assert g["epsilon"] == pytest.approx(-e, rel=1e-9)
        assert tuple(c["point_id"] for c in g["contacts"]) == pair


def test_report_json_fields(ball_run):
    out, rep, proc = ball_run
    assert rep["schema_version"] == 1
    part = rep["part"]
    assert part["file"] == str((PARTS / "ping_pong_ball.step").resolve())
    assert part["volume_mm3"] == pytest.approx(4 / 3 * np.pi * (20**3 - 19.6**3), rel=1e-6)
    assert part["mass_g"] == pytest.approx(part["volume_mm3"] * 1.04e-3, rel=1e-9)
    assert part["bbox_mm"]["size"] == pytest.approx([40, 40, 40], abs=1e-3)
    c = rep["contact"]
    assert (c["model"], c["mu"], c["min_contacts"], c["cone_edges"]) == ("soft_finger", 0.6, 2, 8)
    assert c["torque_length_mm"] == pytest.approx(20.0, abs=1e-6)
    assert c["torsion_lever_mm"] == pytest.approx(1.6) and c["patch_radius_mm"] == 3.0
    assert rep["gripper"]["name"] == "Robotiq 2F-85" and rep["gripper"]["file"].endswith("robotiq_2f85.yaml")
    assert set(rep["timings_s"]) >= {"sample", "grasp", "total"}
    assert rep["synthesis"]["seed"] == 0 and rep["synthesis"]["points"] == 100
    assert rep["versions"]["gafd_cad"] and rep["versions"]["numpy"]
    g = rep["grasps"][0]
    assert g["id"] == f"GS-{g['set_id']}" and g["rank"] == 1
    assert "epsilon" in proc.stdout or "best" in proc.stdout  # the human summary
