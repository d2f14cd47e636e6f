"""One finger pair for several parts (``gafd-cad A.step B.step``): the shared fingers serve every
part at its own pose (an independent boolean on each part's assembly, its contacts on the
finger read back from the files), params.yaml rebuilds them with every part's imprint, and a
family that cannot share a pair ends with exit 7 naming the part."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from conftest import CORPUS, PARTS, one_line_error, run_cli

from gafd_cad.cli import family_options
from gafd_cad.cliargs import per_part_options, read_manifest, split_inputs
from gafd_cad.errors import UsageError
from gafd_cad.kinds import GraspChoice
from gafd_cad.options import Options

BALL, CYL = PARTS / "ping_pong_ball.step", PARTS / "cylinder_d30_h60.step"


@pytest.fixture(scope="module")
def family_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("family") / "out"
    r = run_cli(BALL, CYL, "-o", out, "--no-verify", "--family-sets", "1")
    assert r.returncode == 0, r.stderr
    return out, json.loads((out / "report.json").read_text()), r


def _contacts_W(part: dict) -> list[tuple[np.ndarray, int]]:
    """The designed set's contacts (the part's frame, the assembly's world) with the jaw each is on."""
    d = part["design"]
    g = next((g for g in part["grasps"] if g["id"] == d["grasp_id"]), None)
    if g is not None:  # Table 1 lists the best sets only
        assert np.allclose([c["position_mm"] for c in g["contacts"]], [c["position_mm"] for c in d["contacts"]])
    return [(np.array(c["position_mm"]), int(c["jaw"])) for c in d["contacts"]]


@pytest.mark.xdist_group("family")
def test_ball_and_cylinder_share_one_pair(family_run):
    from gafd_cad.occ import build, step, topo

    out, rep, r = family_run
    names = [p["name"] for p in rep["parts"]]
    assert names == ["ping_pong_ball", "cylinder_d30_h60"]
    assert "family    2 parts on one finger pair" in r.stdout
    for f in ("finger_1.step", "finger_2.step", "finger_1.stl", "finger_2.stl", "params.yaml", "report.html",
              "family.png"):
        assert (out / f).is_file(), f
    fingers = {f["name"]: f for f in rep["fingers"]}
    for p in rep["parts"]:
        n = p["name"]
        assert p["clash"]["verdict"] == "clear"
        assert json.loads((out / f"clash_report_{n}.json").read_text())["verdict"] == "clear"
        a = dict(step.read_step_names(out / f"assembly_{n}.step"))
        assert set(a) == {"workpiece", "finger_1", "finger_2", "jaw_1", "jaw_2", "housing"}
        for k in ("finger_1", "finger_2"):
            # the same finger in every part's assembly, and nothing of it inside that part
            assert topo.volume_props(a[k])[0] == pytest.approx(fingers[k]["volume_mm3"], rel=1e-6)
            assert build.common_volume(a[k], a["workpiece"]) < 0.01, (n, k)
        # every contact of this part lies on the finger of its jaw, read back from the files
        for c, jaw in _contacts_W(p):
            assert topo.point_distance(a[f"finger_{jaw}"], c) < 0.05, (n, c)
        assert max(p["design"]["contact_gaps_mm"]) < 0.05
    # the two parts stand at different jaw positions, and the pair is lighter than two pairs
    jaws = [p["design"]["jaw_grasp_mm"] for p in rep["parts"]]
    assert abs(jaws[0] - jaws[1]) > 1.0
    fam = rep["family"]
    assert fam["shared_volume_mm3"] == pytest.approx(sum(f["volume_mm3"] for f in rep["fingers"]), rel=1e-6)
    assert fam["shared_volume_mm3"] < fam["separate_volume_mm3"]
    assert fam["combinations"] and fam["combinations"][-1]["outcome"] == "shared"
    assert all(s in (out / "report.html").read_text() for s in ('id="ping_pong_ball"', 'id="cylinder_d30_h60"'))


@pytest.mark.xdist_group("family")
def test_params_rebuild_the_shared_fingers_with_every_imprint(family_run, tmp_path):
    out, rep, _ = family_run
    r = run_cli("rebuild", out / "params.yaml", "-o", tmp_path / "rb", "--json")
    assert r.returncode == 0, r.stderr
    vols = {f["name"]: f["volume_mm3"] for f in json.loads(r.stdout)["fingers"]}
    for f in rep["fingers"]:
        assert vols[f["name"]] == pytest.approx(f["volume_mm3"], rel=1e-6)
    # without the family's other part the imprint of the cylinder is missing: more material
    doc = yaml.safe_load((out / "params.yaml").read_text())
    assert [m["name"] for m in doc["family"]] == ["ping_pong_ball", "cylinder_d30_h60"]
    doc.pop("family")
    alone = tmp_path / "alone.yaml"
    alone.write_text(yaml.safe_dump(doc))
    r = run_cli("rebuild", alone, "-o", tmp_path / "rb2", "--json")
    single = {f["name"]: f["volume_mm3"] for f in json.loads(r.stdout)["fingers"]}
    assert sum(single.values()) > sum(vols.values()) + 1.0


@pytest.mark.xdist_group("family")
def test_verify_names_a_family_folder(family_run):
    out, _, _ = family_run
    r = run_cli("verify", out, "--trials", "1")
    assert r.returncode == 3 and "Traceback" not in r.stderr
    assert r.stderr.strip().count("\n") == 0 and "one finger pair for several parts" in r.stderr


@pytest.mark.xdist_group("family")
def test_contact_check_measures_the_gap_to_the_finger(family_run):
    """The check that keeps one part's imprint from cutting another's contacts: the distance from a
    contact to its finger, 0 on the surface and the offset when moved off it into the air."""
    from gafd_cad.occ import step, topo

    out, rep, _ = family_run
    p = rep["parts"][1]
    a = dict(step.read_step_names(out / f"assembly_{p['name']}.step"))
    c, jaw = _contacts_W(p)[0]
    centre = np.array(p["part"]["center_of_mass_mm"])
    away = (c - centre) / np.linalg.norm(c - centre)  # outwards from the cylinder's axis region
    finger = a[f"finger_{jaw}"]
    assert topo.point_distance(finger, c) < 0.05
    # 1.5 mm towards the part's centre: inside the part, off the finger by about that much
    assert topo.point_distance(finger, c - 1.5 * away) == pytest.approx(1.5, abs=0.3)


@pytest.mark.xdist_group("family")
def test_side_by_side_gives_each_part_its_own_region(family_run, tmp_path):
    """--family-placement side-by-side: the cylinder sits beside the ball along the jaw's width
    (past the ball's side, plus the air between them), its own imprint on the wider tips."""
    from gafd_cad.occ import build, step, topo

    out = tmp_path / "out"
    r = run_cli(BALL, CYL, "-o", out, "--no-verify", "--no-html", "--family-sets", "1", "--family-placement", "side-by-side")
    assert r.returncode == 0, r.stderr
    rep = json.loads((out / "report.json").read_text())
    assert rep["family"]["mode"] == "side by side"
    ball, cyl = rep["parts"]
    dy = cyl["design"]["placement"]["frame_shift_mm"][1]
    assert dy >= 20.0 + 15.0 + 3.0 - 0.5  # the ball's radius, the cylinder's, the air
    assert rep["family"]["shared_volume_mm3"] > family_run[1]["family"]["shared_volume_mm3"]  # wider tips than overlaid
    for p in rep["parts"]:
        a = dict(step.read_step_names(out / f"assembly_{p['name']}.step"))
        for k in ("finger_1", "finger_2"):
            assert build.common_volume(a[k], a["workpiece"]) < 0.01
        for c, jaw in _contacts_W(p):
            assert topo.point_distance(a[f"finger_{jaw}"], c) < 0.05


def test_a_part_wider_than_the_stroke_ends_the_family_with_exit_7(tmp_path):
    """The ball with a 150 x 150 x 5 mm plate lying on the table: from above every chord of the
    plate is wider than the 2F-85 can span; the one line names the plate and the stroke."""
    import cadquery as cq

    plate = tmp_path / "plate_150.step"
    cq.exporters.export(cq.Workplane("XY").box(150, 150, 5), str(plate))
    out = tmp_path / "out"
    r = run_cli(BALL, plate, "-o", out, "--no-verify", "--family-sets", "1")
    one_line_error(r, 7, r"^gafd-cad: error: plate_150: .*wider along the closing axis than the 98.7 mm", out)


def test_per_part_options_and_the_manifest(tmp_path):
    argv, per = per_part_options(["a.step", "--grasp", "2:internal", "--approach=1:+x", "--grasp", "external",
                                  "--part-material", "2:aluminium"])
    assert argv == ["a.step", "--grasp", "external"]
    assert per == {2: {"grasp": "internal", "part_material": "aluminium"}, 1: {"approach": "+x"}}
    csv = tmp_path / "family.csv"
    csv.write_text(f"part,grasp,approach\n{BALL},,\nsub/cap.step,internal,+z\n")
    parts, gripper = split_inputs([str(csv), "robotiq_2f85"])
    assert gripper == "robotiq_2f85" and [p.name for p, _ in parts] == ["ping_pong_ball.step", "cap.step"]
    assert parts[1][0] == tmp_path / "sub" / "cap.step" and parts[1][1] == {"grasp": "internal", "approach": "+z"}
    opts = family_options(Options(part=BALL), parts, {1: {"grasp": "internal"}})
    assert [o.grasp for o in opts] == [GraspChoice.INTERNAL, GraspChoice.INTERNAL]
    assert opts[1].approach == "+z" and opts[0].approach == "above"
    with pytest.raises(UsageError, match="part 3"):
        family_options(Options(part=BALL), parts, {3: {"grasp": "internal"}})
    bad = tmp_path / "bad.csv"
    bad.write_text("part,colour\na.step,red\n")
    with pytest.raises(UsageError, match="unknown manifest column"):
        read_manifest(bad)


def test_bad_per_part_values_get_one_line_and_exit_2(tmp_path):
    out = tmp_path / "out"
    r = run_cli(BALL, CYL, "--grasp", "2:sideways", "-o", out)
    one_line_error(r, 2, r"part 2 \(cylinder_d30_h60.step\): --grasp must be", out)
    r = run_cli(BALL, CYL, "robotiq_2f85", "onrobot_rg2", "-o", out)
    one_line_error(r, 2, "one gripper for the family", out)


FAMILIES = [("build123d__M6-1x12-countersunk-screw.step", "pyoccdemos__M8X30MM_ALLEN_KEY_SCREW.STEP"),
            ("occt__bug3883_xr2-ct-214_bolt.stp", "occt__bug3883_xr2-ct-214_nut.stp")]


@pytest.mark.skipif(not CORPUS.is_dir(), reason="the shared corpus is not on this machine")
@pytest.mark.parametrize("a,b", FAMILIES, ids=["screws", "bolt-nut"])
def test_corpus_families_share_a_pair(a, b, tmp_path):
    from gafd_cad.occ import build, step, topo

    out = tmp_path / "out"
    r = run_cli(CORPUS / a, CORPUS / b, "-o", out, "--no-verify", "--no-html", "--family-sets", "1")
    assert r.returncode == 0, r.stderr
    rep = json.loads((out / "report.json").read_text())
    assert rep["family"]["shared_volume_mm3"] < rep["family"]["separate_volume_mm3"]
    for p in rep["parts"]:
        a_ = dict(step.read_step_names(out / f"assembly_{p['name']}.step"))
        for k in ("finger_1", "finger_2"):
            assert topo.is_valid(a_[k]) and build.common_volume(a_[k], a_["workpiece"]) < 0.01
        for c, jaw in _contacts_W(p):
            assert topo.point_distance(a_[f"finger_{jaw}"], c) < 0.05


def test_one_part_keeps_todays_outputs(ball_run):
    """A single part is not a family: the same files as ever, no family section."""
    out, rep, _ = ball_run
    assert (out / "assembly.step").is_file() and (out / "clash_report.json").is_file()
    assert "family" not in rep and "parts" not in rep
