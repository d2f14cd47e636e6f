"""Resting poses (arrange.rest): a cube, cylinders and the lamp cap against their analytic
answers, the plausibility warning for a part that cannot stand as the file has it, and
``--rest`` on the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import PARTS, one_line_error, run_cli

from gafd_cad.arrange import plausible, rest
from gafd_cad.arrange.load import load_part
from gafd_cad.arrange.sample import build_cloud
from gafd_cad.occ import build, step
from gafd_cad.tolerances import RULES


def _part(tmp_path, name, shape):
    f = tmp_path / f"{name}.step"
    step.write_step([step.Component(name, shape)], f)
    return f


def _poses(path):
    part = load_part(path)
    return part, rest.stable_poses(build_cloud(part, size=2000), part.center_of_mass_mm)


def _ups(poses):
    return np.array([p.up_W for p in poses])


def test_a_cube_rests_on_each_face_alike(tmp_path):
    _, poses = _poses(_part(tmp_path, "cube", build.box(np.zeros(3), np.full(3, 10.0))))
    assert len(poses) == 6
    assert [p.probability for p in poses] == pytest.approx([1 / 6] * 6, abs=1e-6)
    assert sorted(map(tuple, np.round(_ups(poses)).astype(int))) == sorted(
        map(tuple, np.vstack([np.eye(3), -np.eye(3)]).astype(int)))
    for p in poses:
        assert not p.rolls and p.com_height_mm == pytest.approx(5.0, abs=1e-6)
        assert p.tip_angle_deg == pytest.approx(45.0, abs=1e-3) and len(p.face_ids) == 1


def test_a_long_cylinder_lies_on_its_side_or_stands_on_an_end(tmp_path):
    r, h = 5.0, 40.0
    _, poses = _poses(_part(tmp_path, "rod", build.cylinder(np.zeros(3), np.array([0, 0, 1.0]), r, h)))
    assert len(poses) == 3
    side, ends = poses[0], poses[1:]
    # quasi-static drop: it lands on an end when the ray from the centre of mass hits that end,
    # a cone of half-angle atan(r / (h/2)) round the axis
    cap = (1 - np.cos(np.arctan(r / (h / 2)))) / 2
    assert side.rolls and abs(side.up_W[2]) < 1e-6 and side.probability == pytest.approx(1 - 2 * cap, abs=2e-3)
    assert side.com_height_mm == pytest.approx(r, abs=0.05)
    assert side.tip_angle_deg == pytest.approx(np.degrees(np.arctan((h / 2) / r)), abs=0.5)
    for p in ends:
        assert not p.rolls and abs(abs(p.up_W[2]) - 1) < 1e-9 and p.probability == pytest.approx(cap, abs=2e-3)
        assert p.tip_angle_deg == pytest.approx(np.degrees(np.arctan(r / (h / 2))), abs=0.5)


def test_a_disc_does_not_stand_on_its_rim(tmp_path):
    r, h = 20.0, 5.0
    _, poses = _poses(_part(tmp_path, "disc", build.cylinder(np.zeros(3), np.array([0, 0, 1.0]), r, h)))
    # on its rim it tips over at atan((h/2) / r) = 7.1 deg, under the rule's 10 deg: two flat poses
    assert np.degrees(np.arctan((h / 2) / r)) < RULES.rest_min_tip_deg
    assert len(poses) == 2 and np.allclose(np.abs(_ups(poses)[:, 2]), 1.0)
    assert [p.probability for p in poses] == pytest.approx([0.5, 0.5], abs=1e-6)


def test_the_lamp_cap_stands_on_its_rim_or_lies_on_a_long_side():
    part, poses = _poses(PARTS / "emergency_lamp_cap.step")
    lo, hi = part.bbox_mm
    com = part.center_of_mass_mm
    assert len(poses) == 2
    stand, side = poses
    # rim down (the file's -Z up... its open side faces +Z): the centre of mass over the rim plane
    assert np.allclose(stand.up_W, [0, 0, -1], atol=1e-6) and not stand.rolls
    assert stand.com_height_mm == pytest.approx(hi[2] - com[2], abs=1e-3)
    # the cap is 140 x 70 x 32 mm: on a long side it rolls over its rounded top from one long side
    # to the other, the centre of mass half the 70 mm width up
    assert side.rolls and np.allclose(np.abs(side.up_W), [0, 1, 0], atol=1e-6)
    assert side.com_height_mm == pytest.approx((hi[1] - lo[1]) / 2, abs=0.05)
    assert stand.probability + side.probability == pytest.approx(1.0)
    assert stand.probability > side.probability


def test_a_part_that_cannot_stand_as_the_file_has_it_is_warned_of(tmp_path):
    from gafd_cad.arrange import arrange
    from gafd_cad.options import Options

    # a 4 mm plate on its edge: it tips over at atan(2 / 20) = 5.7 deg
    plate = _part(tmp_path, "plate", build.box(np.zeros(3), np.array([60.0, 4.0, 40.0])))
    arr = arrange(Options(part=plate))
    up = np.array([0.0, 0.0, 1.0])
    warned = [w for w in plausible.warnings(arr, "auto", up, None, on_table=True) if "does not rest" in w]
    assert len(warned) == 1 and "--rest stable" in warned[0]
    assert abs(arr.rest_poses[0].up_W[1]) == pytest.approx(1.0)  # it lies on its face
    # standing on its 60 x 40 face it rests as the file has it: no warning
    flat = _part(tmp_path, "flat", build.box(np.zeros(3), np.array([60.0, 40.0, 4.0])))
    arr = arrange(Options(part=flat))
    assert not [w for w in plausible.warnings(arr, "auto", up, None, on_table=True) if "does not rest" in w]
    # a ball rolls every way: it rests whichever side is up
    arr = arrange(Options(part=PARTS / "ping_pong_ball.step"))
    assert len(arr.rest_poses) == 1 and arr.rest_poses[0].rolls and arr.rest_poses[0].tip_angle_deg is None
    for up in np.eye(3):
        assert not [w for w in plausible.warnings(arr, "auto", up, None, on_table=True) if "does not rest" in w]


def test_rest_stable_designs_the_part_as_it_lies(tmp_path):
    # a block 20 x 30 x 60 standing on its small end in the file: it most likely lies on a 30 x 60 face
    block = _part(tmp_path, "block", build.box(np.zeros(3), np.array([20.0, 30.0, 60.0])))
    out = tmp_path / "out"
    r = run_cli(block, "--rest", "stable", "--no-verify", "--no-html", "-o", out)
    assert r.returncode == 0, r.stderr
    rep = json.loads((out / "report.json").read_text())
    poses = rep["part"]["rest"]["poses"]
    assert rep["part"]["rest"]["mode"] == "stable" and rep["part"]["rest"]["pose"] == 1 and len(poses) == 6
    assert sum(p["probability"] for p in poses) == pytest.approx(1.0, abs=1e-5)
    assert abs(poses[0]["up"][0]) == pytest.approx(1.0) and poses[0]["probability"] > poses[-1]["probability"]
    # the gripper comes from that pose's up, the table at the part's lowest point along it
    assert rep["design"]["approach_from"] == pytest.approx(poses[0]["up"], abs=1e-6)
    assert rep["design"]["table_height_mm"] == pytest.approx(poses[0]["table_height_mm"], abs=1e-6)
    assert any(line.startswith("rest      pose 1 of 6 (") for line in r.stdout.splitlines()), r.stdout


@pytest.mark.parametrize("value, pattern", [("lying", r"--rest must be model, stable or stable:I"),
                                            ("stable:0", r"--rest must be model, stable or stable:I"),
                                            ("stable:7", r"--rest stable:7: the part has 6 resting pose")])
def test_a_bad_rest_is_one_line(tmp_path, value, pattern):
    cube = _part(tmp_path, "cube", build.box(np.zeros(3), np.full(3, 10.0)))
    out = tmp_path / "out"
    one_line_error(run_cli(cube, "--rest", value, "--no-verify", "-o", out), 2, pattern, out)


def test_a_part_in_a_fixture_is_held_there_until_the_fingers_close(tmp_path):
    """``--fixture``: the table 5 mm below a block that the design holds where the file has it. In the
    fixture it is welded there until the fingers have closed, off-centre too, and every pick passes;
    the hand-off records it, and the same design verified free lets the block fall those 5 mm first."""
    import shutil

    import yaml

    block = _part(tmp_path, "block", build.box(np.zeros(3), np.array([40.0, 30.0, 15.0])))
    low = float(load_part(block).bbox_mm[0][2]) - 5.0
    out = tmp_path / "out"
    r = run_cli(block, "--table-height", str(low), "--fixture", "--trials", "2", "--no-html", "-o", out)
    assert r.returncode == 0, r.stderr
    params = yaml.safe_load((out / "params.yaml").read_text())
    assert params["pose"]["fixture"] is True
    ver = json.loads((out / "verification.json").read_text())
    assert ver["fixture"] is True and ver["successes"] == ver["trials"] == 2, ver["trial_results"]
    assert all(t["alone_mm"] < 0.3 for t in ver["trial_results"])  # kept 5 mm above the table until gripped
    assert "held in a fixture until the fingers closed (--fixture)" in r.stdout, r.stdout
    free = tmp_path / "free"
    shutil.copytree(out, free)
    params["pose"]["fixture"] = False
    (free / "params.yaml").write_text(yaml.safe_dump(params))
    r = run_cli("verify", free, "--trials", "0")
    ver = json.loads((free / "verification.json").read_text())
    assert ver["fixture"] is False and ver["nominal"] == "unstable", (ver["nominal"], r.stdout)
    assert 4.0 < ver["trial_results"][0]["alone_mm"] < 6.0 and "--fixture" in ver["inconclusive_reason"]
