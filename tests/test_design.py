"""The finger design stage: exported fingers, the fingertip's fit at the contact, clearance on
the approach, length, the clash check and its retry, the payload check and the rebuild."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import yaml
from conftest import PARTS, one_line_error, run_cli

from gafd_cad.arrange.gripper import load_gripper
from gafd_cad.occ import build, step, topo


@pytest.fixture(scope="module", params=["ball", "cap"])
def run(request, ball_run, cap_run):
    return ball_run if request.param == "ball" else cap_run


def test_design_ends_clear_with_the_expected_grasp_type(ball_run, cap_run):
    for (out, rep, _), kind in ((ball_run, "external"), (cap_run, "internal")):
        assert rep["clash"]["verdict"] == "clear"
        d = rep["design"]
        assert d["grasp_type"] == kind and d["attempts"] >= 1
        assert set(rep["timings_s"]) >= {"sample", "grasp", "design", "export", "total"}
        for name in ("finger_1.step", "finger_2.step", "assembly.step", "finger_1.stl", "finger_2.stl",
                     "params.yaml", "clash_report.json", "clash_report.md"):
            assert (out / name).stat().st_size > 0


def test_finger_step_reimports_as_one_valid_solid_in_its_mounting_frame(run):
    out, rep, _ = run
    params = yaml.safe_load((out / "params.yaml").read_text())
    for f in rep["design"]["fingers"]:
        shape = step.read_step(out / f["file"]).shape
        solids = topo.subshapes(shape, "solid")
        assert len(solids) == 1 and topo.is_valid(solids[0])
        vol, _ = topo.volume_props(solids[0])
        assert vol == pytest.approx(f["volume_mm3"], rel=1e-6) and vol > 100
        assert f["valid"]
        # the mounting face lies on z = 0 and the plate behind it fills z in [0, thickness]
        # (for an internal grasp the tips may reach past the mounting face, below the jaw)
        fp = next(p for p in params["fingers"] if p["name"] == f["name"])
        frame = np.asarray(fp["mount_frame_C"])
        lo, hi = np.asarray(fp["plate"]["lo"]), np.asarray(fp["plate"]["hi"])
        corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        z = (np.linalg.inv(frame) @ corners.T)[2]
        assert z.min() == pytest.approx(0.0, abs=1e-6)
        assert z.max() == pytest.approx(load_gripper(params["gripper"]["file"]).plate_thickness_mm, abs=1e-6)
        box = topo.bbox(solids[0])
        assert box[0][2] <= 1e-6 and box[1][2] >= z.max() - 1e-6
        names = dict(step.read_step_names(out / f["file"]))
        assert f["name"] in names


def _assembly(out):
    return dict(step.read_step_names(out / "assembly.step"))


def test_assembly_components_are_named(run):
    out, _, _ = run
    assert set(_assembly(out)) == {"workpiece", "finger_1", "finger_2", "jaw_1", "jaw_2", "housing"}


def test_independent_boolean_finds_no_interference(run):
    out, _, _ = run
    a = _assembly(out)
    for x, y in (("finger_1", "workpiece"), ("finger_2", "workpiece"), ("finger_1", "finger_2")):
        assert build.common_volume(a[x], a[y]) < 0.01, (x, y)


def test_fingertip_meets_the_workpiece_at_the_contact(run):
    out, rep, _ = run
    a = _assembly(out)
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape
    from OCP.gp import gp_Pnt

    grasp = next((g for g in rep["grasps"] if g["id"] == rep["design"]["grasp_id"]), None)
    params = yaml.safe_load((out / "params.yaml").read_text())
    contacts = [c["position_mm"] for c in params["grasp"]["contacts"]]
    if grasp:
        assert [c["position_mm"] for c in grasp["contacts"]] == contacts
    for p in contacts:
        v = BRepBuilderAPI_MakeVertex(gp_Pnt(*p)).Vertex()
        d = min(BRepExtrema_DistShapeShape(v, a[f]).Value() for f in ("finger_1", "finger_2"))
        assert d < 0.05, d  # the imprint passes through the contact point


def test_fingers_clear_the_part_with_the_jaws_open(run):
    out, rep, _ = run
    clash = json.loads((out / "clash_report.json").read_text())
    assert clash["verdict"] == "clear"
    approach = [p for p in clash["poses"] if p["phase"] == "approach"]
    assert len(approach) >= 3 and approach[0]["lift_mm"] > 0
    # the step is at most half the thinnest finger feature
    sizes = rep["design"]["tip_mm"], rep["design"]["section_mm"]
    thinnest = min(min(sizes[0]["width"], sizes[0]["height"]), min(sizes[1].values()))
    assert clash["motion"]["step_mm"] <= thinnest / 2 + 1e-9
    pairs = {(p["a"], p["b"]): p for p in clash["pairs"]}
    for f in ("finger_1", "finger_2"):
        assert pairs[(f, "workpiece")]["max_interference_mm3"] < 0.01
        assert pairs[(f, "table")]["verdict"] == "clear"
    assert pairs[("finger_1", "finger_2")]["min_distance_mm"] > 0.5


def test_finger_length_within_the_gripper_maximum(run):
    out, rep, _ = run
    for f in rep["design"]["fingers"]:
        assert 0 < f["length_mm"] <= rep["gripper"]["max_finger_length_mm"]
        assert f["mass_g"] == pytest.approx(f["volume_mm3"] * 1.2e-3, rel=1e-9)  # rubber
        assert f["footprint_mm2"] > 0


def test_stl_is_watertight_in_mm(run):
    from gafd_cad.output.export import stl_is_watertight

    out, rep, _ = run
    for f in rep["design"]["fingers"]:
        ok, n = stl_is_watertight(out / f["stl"])
        assert ok and n > 12


def test_payload_is_reported(ball_run):
    pl = ball_run[1]["payload"]
    m = pl["mass_kg"]
    # the vendor's slip rule, and the torque-aware check of the set: the ball's pair passes through
    # its centre, so no more than the slip rule up to the limit surface's inscription
    assert pl["vendor_rule_force_n"] == pytest.approx(m * 9.81 * 2 / (0.6 * 2), rel=1e-9)
    assert pl["vendor_rule_force_n"] <= pl["required_force_n"] <= 1.15 * pl["vendor_rule_force_n"]
    assert pl["com_to_axis_mm"] < 0.5
    # the verification's shake by the same model (2 g along each hand axis and the rotary shake on
    # top of the weight, S 1): at least the 3 g of the linear shake up, at most 6 g (the rotary
    # shake's 10 deg at 3 Hz with the ball some 20 cm below the flange: about 4 g)
    shake = ball_run[1]["verification"]["grip_force_shake_n"]
    assert 2.9 * pl["required_force_n"] / 2 <= shake <= 6.0 * pl["required_force_n"] / 2
    assert pl["ok"] and pl["gripper_force_n"] == 235


def test_rebuild_round_trip_gives_the_same_step(tmp_path, ball_run):
    out = ball_run[0]
    r = run_cli("rebuild", out / "params.yaml", "-o", tmp_path / "rb")
    assert r.returncode == 0, r.stderr
    for f in ("finger_1.step", "finger_2.step"):
        assert (tmp_path / "rb" / f).read_bytes() == (out / f).read_bytes()
    # the rebuild re-runs the design run's clash check: the same poses, the same distances
    ran, again = (json.loads((d / "clash_report.json").read_text()) for d in (out, tmp_path / "rb"))
    assert again["verdict"] == "clear" and "clash     clear" in r.stdout
    assert again["motion"] == ran["motion"]
    assert {(p["a"], p["b"]): p["min_distance_mm"] for p in again["pairs"]} == \
        pytest.approx({(p["a"], p["b"]): p["min_distance_mm"] for p in ran["pairs"]}, abs=1e-9)


def test_rebuild_reports_a_tip_that_reaches_into_the_other_finger(tmp_path, ball_run):
    """finger_1's tip raised above the ball and made 46 mm deep, so that it reaches over the ball
    into finger_2: the rebuild writes the fingers and the clash report, and exits 7 naming the pair."""
    out = ball_run[0]
    doc = yaml.safe_load((out / "params.yaml").read_text())
    tip1, tip2 = doc["fingers"][0]["tips"][0], doc["fingers"][1]["tips"][0]
    tip1["contact"][2] = -27.0  # C's z points down: the ball (radius 20) spans z -20 .. 20 about its centre at 0
    tip1["depth_in"] = 46.0
    assert tip1["contact"][2] + tip1["height"] / 2 < -20.0  # wholly above the ball
    reach = tip1["contact"][0] - tip1["beta"] * tip1["depth_in"]  # where the block now ends along x
    assert reach > tip2["contact"][0] + 1.0  # past the other finger's contact face
    p = tmp_path / "edited.yaml"
    p.write_text(yaml.safe_dump(doc))
    rb = tmp_path / "rb"
    r = run_cli("rebuild", p, "-o", rb)
    assert r.returncode == 7, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in r.stderr
    assert re.search(r"^gafd-cad: error: clash: finger_1 vs finger_2: ", lines[0]), lines[0]
    report = json.loads((rb / "clash_report.json").read_text())
    assert report["verdict"] == "clash"
    pair = next(q for q in report["pairs"] if (q["a"], q["b"]) == ("finger_1", "finger_2"))
    assert pair["verdict"] == "clash" and pair["min_distance_mm"] < pair["gap_mm"]
    assert (rb / "finger_1.step").is_file() and (rb / "clash_report.md").read_text().startswith("# Clash report: clash")
    assert json.loads((rb / "rebuild.json").read_text())["clash"]["verdict"] == "clash"


def test_edited_parameter_rebuilds_a_different_finger(tmp_path, ball_run):
    out = ball_run[0]
    doc = yaml.safe_load((out / "params.yaml").read_text())
    doc["fingers"][0]["body"]["width"] += 4.0
    doc["fingers"][0]["plate"]["holes"] = []
    p = tmp_path / "edited.yaml"
    p.write_text(yaml.safe_dump(doc))
    r = run_cli("rebuild", p, "-o", tmp_path / "rb2")
    assert r.returncode == 0, r.stderr
    before = topo.volume_props(step.read_step(out / "finger_1.step").shape)[0]
    after = topo.volume_props(step.read_step(tmp_path / "rb2" / "finger_1.step").shape)[0]
    assert after > before  # wider body, no holes


def test_deliberate_clash_is_detected_and_the_next_set_tried(tmp_path, ball_run):
    """A fixture block put where the first design's finger_1 sits: the clash check (fcl, then the
    exact boolean) must see it, and the design loop must move on to another grasp set."""
    out, rep, _ = ball_run
    a = _assembly(out)
    box = topo.bbox(a["finger_1"])
    centre = (box[0] + box[1]) / 2
    centre[2] = box[1][2] - 5.0  # the top of the finger (its plate), well clear of the ball
    fixture = build.box(centre - 3.0, centre + 3.0)
    assert build.common_volume(fixture, a["workpiece"]) == 0.0
    obstacle = tmp_path / "fixture.step"
    step.write_step([step.Component("fixture", fixture)], obstacle)
    o2 = tmp_path / "with_fixture"
    r = run_cli(PARTS / "ping_pong_ball.step", "-o", o2, "--obstacle", obstacle, "--no-verify")
    assert r.returncode == 0, r.stderr
    clash = json.loads((o2 / "clash_report.json").read_text())
    first = clash["attempts"][0]
    assert first["grasp_id"] == rep["design"]["grasp_id"]
    assert first["outcome"] == "clash" and "obstacle_1" in first["reason"]
    assert clash["attempts"][-1]["outcome"] == "designed" and len(clash["attempts"]) >= 2
    assert clash["verdict"] == "clear" and clash["grasp_id"] != first["grasp_id"]
    obstacle_pairs = [p for p in clash["pairs"] if p["b"] == "obstacle_1"]
    assert obstacle_pairs and all(p["verdict"] == "clear" for p in obstacle_pairs)


def test_clash_check_sees_interference_and_containment():
    """The broad phase plus containment, confirmed by the exact boolean, on real solids."""
    from gafd_cad.design import clash as cl

    big = build.box([0, 0, 0], [20, 20, 20])
    inner = build.box([5, 5, 5], [8, 8, 8])  # wholly inside: fcl sees no triangle crossing
    beside = build.box([19, 5, 5], [25, 8, 8])  # 1 x 3 x 3 = 9 mm3 inside
    solids = [cl.mesh_solid(name, "x", moves, shape, 0.1)
              for name, shape, moves in (("workpiece", big, "static"), ("finger_1", inner, "jaw1"),
                                         ("finger_2", beside, "jaw2"))]
    scene = cl.Scene(solids, jaw_grasp_mm=10.0)
    pose = [cl.Pose("grasp pose", "grasp", 0.0, 10.0)]
    res = {(p.a, p.b): p for p in scene.check([("finger_1", "workpiece", False), ("finger_2", "workpiece", False)], pose)}
    assert res[("finger_1", "workpiece")].verdict == "clash"
    assert res[("finger_1", "workpiece")].max_interference_mm3 == pytest.approx(27.0, rel=1e-9)
    assert res[("finger_2", "workpiece")].verdict == "clash"
    assert res[("finger_2", "workpiece")].max_interference_mm3 == pytest.approx(9.0, rel=1e-9)
    # moving jaw 2 out by 2 mm frees finger_2
    far = [cl.Pose("open", "closing", 0.0, 12.0)]
    r2 = scene.check([("finger_2", "workpiece", False)], far)[0]
    assert r2.verdict == "clear" and r2.min_distance_mm == pytest.approx(1.0, abs=1e-6)


def test_payload_failure_is_a_clear_error(tmp_path):
    r = run_cli(PARTS / "cube_20.step", "-o", tmp_path / "o", "--no-verify", "--part-material", "steel", "--finger-material",
                "rubber", "--safety-factor", "2000")
    one_line_error(r, 8, "cannot hold the part", tmp_path / "o")
    assert not (tmp_path / "o").exists()


def test_a_clearance_keeps_the_contacts_the_metrics_see(tmp_path, ball_run):
    """With --clearance the imprint stands off the part by that much, and the faces the fingers
    close on are still their contacts: the same set, its patches, closure and epsilon as without
    (the metrics read no contact at all, closure "none", when they looked only 0.05 mm out)."""
    out = tmp_path / "c"
    r = run_cli(PARTS / "ping_pong_ball.step", "-o", out, "--clearance", "0.1", "--no-verify", "-q")
    assert r.returncode == 0, r.stderr
    rep, rep0 = json.loads((out / "report.json").read_text()), ball_run[1]
    m, m0 = rep["design"]["metrics"], rep0["design"]["metrics"]
    assert rep["design"]["grasp_id"] == rep0["design"]["grasp_id"]
    assert m["closure"] == m0["closure"] == "force"
    for n, n0 in zip(m["contact_points"], m0["contact_points"]):
        assert n >= 0.9 * n0 > 0
    assert m["patch_epsilon"] == pytest.approx(m0["patch_epsilon"], rel=0.05)
