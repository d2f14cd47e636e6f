"""The design loop (design/loop.py, seed Fig. 2): an OpenCascade failure inside one attempt
makes that set infeasible and the loop goes on; the clash check keeps the --gap."""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest
import yaml
from conftest import PARTS, run_cli

from gafd_cad.arrange import arrange
from gafd_cad.arrange.load import Obstacle
from gafd_cad.arrange.sample import select_points
from gafd_cad.design import loop, pose
from gafd_cad.grasp.ranking import candidates
from gafd_cad.grasp.synthesis import synthesize
from gafd_cad.kinds import Outcome
from gafd_cad.occ import build, step, topo, transform
from gafd_cad.options import DesignOptions, Options

BALL = PARTS / "ping_pong_ball.step"


@pytest.fixture(scope="module")
def ball():
    arr = arrange(Options(part=BALL))
    idx = select_points(arr.cloud, 100, np.random.default_rng(0))
    pts, inward = arr.cloud.points[idx], -arr.cloud.normals[idx]
    setup = pose.default_setup(arr.cloud.mesh_nodes, np.array([0.0, 0, 1]))
    syn = synthesize(pts, inward, arr.part.center_of_mass_mm, arr.contact, rng=np.random.default_rng(0), workers=1,
                     mask=lambda c: pose.screen(pts, inward, c, setup) == 0, mask_top_k=20)
    offered = candidates(syn.feasible, idx, arr.cloud)
    first = loop.run(arr, offered, setup, DesignOptions(), 20)
    assert first.design is not None
    return arr, offered, setup, first.design


def _brittle_box(lo, hi, tolerance: float):
    """A box whose faces, edges and vertices carry a tolerance half its size: OpenCascade's
    booleans refuse such a solid (BRepAlgoAPI reports errors)."""
    from OCP.BRep import BRep_Builder
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_VERTEX
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    shape = build.box(lo, hi)
    b = BRep_Builder()
    for kind, update, cast in ((TopAbs_FACE, b.UpdateFace, TopoDS.Face_s), (TopAbs_EDGE, b.UpdateEdge, TopoDS.Edge_s),
                               (TopAbs_VERTEX, b.UpdateVertex, TopoDS.Vertex_s)):
        e = TopExp_Explorer(shape, kind)
        while e.More():
            update(cast(e.Current()), tolerance)
            e.Next()
    return shape


def test_an_opencascade_failure_in_one_attempt_moves_the_loop_on(ball):
    arr, offered, setup, first = ball
    # a fixture in finger_1's plate at the first pose of the clash check (the top of the approach);
    # its exact boolean with the finger fails inside OpenCascade (checked here first)
    M = first.pose.matrix_C_to_W()
    shift = np.eye(4)
    shift[:3, 3] = first.scene.offset(first.scene.solids["finger_1"], first.poses[0])
    finger_W = transform.transformed(first.fingers[0].solid, M @ shift)
    plate = first.fingers[0].params.plate
    centre = (np.asarray(plate.lo) + np.asarray(plate.hi)) / 2 + shift[:3, 3]
    centre[0] = plate.lo[0] + shift[0, 3]  # straddling the plate's outer face
    bad = transform.transformed(_brittle_box(centre - 3.0, centre + 3.0, 3.0), M)
    with pytest.raises(Exception, match="boolean common failed"):
        build.common_volume(finger_W, bad)
    arr2 = dataclasses.replace(arr, obstacles=(Obstacle("obstacle_1", bad),))
    res = loop.run(arr2, offered, setup, DesignOptions(), 20)
    a0 = res.attempts[0]
    assert a0.grasp_id == first.grasp.id and a0.outcome == Outcome.INFEASIBLE
    assert "OpenCascade failed on this grasp set (boolean common failed)" in a0.reason
    assert res.design is not None and res.design.grasp.id != first.grasp.id
    assert res.attempts[-1].outcome == Outcome.DESIGNED


def test_an_obstacle_inside_the_gap_is_a_clash(tmp_path, ball_run):
    """A fixture 0.5 mm beside finger_1 (no interference) with --gap 1: a clash, and the loop
    takes the next set."""
    out, rep, _ = ball_run
    params = yaml.safe_load((out / "params.yaml").read_text())
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = np.array(params["pose"]["rotation_C_to_W"]), np.array(params["pose"]["origin_W_mm"])
    fingers = dict(step.read_step_names(out / "assembly.step"))
    f_C = topo.bbox(transform.transformed(fingers["finger_1"], np.linalg.inv(M)))
    lo = np.array([f_C[0][0] + 1, f_C[1][1] + 0.5, f_C[0][2] + 1])
    hi = np.array([f_C[1][0] - 1, f_C[1][1] + 4.5, f_C[1][2] - 1])
    fixture = transform.transformed(build.box(lo, hi), M)
    assert build.common_volume(fixture, fingers["finger_1"]) == 0.0
    assert topo.distance(fixture, fingers["finger_1"]) == pytest.approx(0.5, abs=1e-6)
    path = tmp_path / "fixture.step"
    step.write_step([step.Component("fixture", fixture)], path)
    o2 = tmp_path / "o"
    r = run_cli(BALL, "-o", o2, "--obstacle", path, "--gap", "1", "--no-html", "--no-verify")
    assert r.returncode == 0, r.stderr
    clash = json.loads((o2 / "clash_report.json").read_text())
    a0 = clash["attempts"][0]
    assert a0["grasp_id"] == rep["design"]["grasp_id"] and a0["outcome"] == "clash"
    m = re.search(r"finger_1 vs obstacle_1: ([0-9.]+) mm apart at .*, closer than the 1 mm gap", a0["reason"])
    assert m and 0.5 - 1e-6 <= float(m.group(1)) < 1.0, a0["reason"]
    assert clash["verdict"] == "clear" and clash["grasp_id"] != a0["grasp_id"]
    pair = next(p for p in clash["pairs"] if (p["a"], p["b"]) == ("finger_1", "obstacle_1"))
    assert pair["gap_mm"] == 1.0 and (pair["exact_distance_mm"] is None or pair["exact_distance_mm"] >= 1.0)


def test_set_aside_names_each_rule_in_rank_order():
    """Five ranked sets, the fourth designed: one the gripper cannot realise, one that clashed,
    one the grip force cannot hold; the fifth (below the design) is not listed."""
    from gafd_cad.design import aside
    from gafd_cad.grasp.ranking import RankedSet
    from gafd_cad.kinds import GraspType

    ext, inn = GraspType.EXTERNAL, GraspType.INTERNAL
    ranked = [RankedSet(1, 10, (0, 1), 0.9, ext), RankedSet(2, 11, (2, 3), 0.8, ext),
              RankedSet(3, 12, (4, 5), 0.7, inn), RankedSet(4, 13, (6, 7), 0.6, ext),
              RankedSet(5, 14, (8, 9), 0.5, ext)]
    screened = ["closing axis 40.0 deg out of the plane", None, None, None, None]
    attempts = [loop.Attempt("GS-11", 1, 0.8, Outcome.CLASH, "finger_1 vs housing: 3 mm3 at grasp pose"),
                loop.Attempt("GS-13", 2, 0.6, Outcome.DESIGNED, "clear")]
    payload = {"GS-12": "it needs 90 N of opening force, more than 60 N"}
    out = aside.set_aside(ranked, screened, "GS-13", attempts, payload)
    assert [(s.grasp_id, s.rank, s.rule) for s in out] == [("GS-10", 1, aside.GRIPPER), ("GS-11", 2, aside.ATTEMPT),
                                                           ("GS-12", 3, aside.PAYLOAD)]
    assert "closing axis 40.0 deg" in out[0].reason and "clash: finger_1 vs housing" in out[1].reason
    assert "90 N of opening force" in out[2].reason
    # nothing designed: every ranked set is listed, the untried one as such
    none = aside.set_aside(ranked, screened, None, attempts[:1], payload)
    assert [s.rule for s in none] == [aside.GRIPPER, aside.ATTEMPT, aside.PAYLOAD, aside.NOT_TRIED, aside.NOT_TRIED]
    # --rank robust: a set the robust score put after the designed one says so
    robust = aside.set_aside(ranked, [None] * 5, "GS-13", attempts, {}, {"GS-12": "ranked after it by robust score"})
    assert [(s.grasp_id, s.rule) for s in robust] == [("GS-10", aside.NOT_TRIED), ("GS-11", aside.ATTEMPT),
                                                       ("GS-12", aside.ROBUST)]
    lines = aside.summary_lines(none, shown=2)
    assert len(lines) == 3 and lines[2] == "and 3 more (1 payload, 2 not tried; report.json set_aside lists them)"


def test_a_fingertip_whose_shadow_outlasts_its_budget_gets_the_convex_sweep(ball, monkeypatch):
    """A thread's exact shadow can take OpenCascade minutes a tip (each cut leaves more faces for the
    next): past RULES.shadow_budget_s (0 s here) each tip is cut with the convex sweep instead, the
    design says so in its notes, and its fingers still clear the part (the clash check)."""
    arr, offered, setup, first = ball
    monkeypatch.setattr(loop, "RULES", dataclasses.replace(loop.RULES, shadow_budget_s=0.0))
    res = loop.run(arr, offered, setup, DesignOptions(), 3)
    assert res.design is not None and res.design.grasp.id == first.grasp.id
    swept = [n for n in res.design.notes if "convex sweep of the part there" in n]
    assert len(swept) == len(first.fingers), res.design.notes  # one tip a finger
    assert not any("convex sweep" in n for n in first.notes)  # the default budget: the exact shadow
    from gafd_cad.design.finger import FingerParams
    from gafd_cad.design.finger import build as build_finger

    for f in res.design.fingers:
        assert topo.is_valid(f.solid) and build.common_volume(f.solid, res.design.part_C) < 1e-3
        # params.yaml records the sweep, so a rebuild (no budget) makes the same finger
        again = FingerParams.from_dict(json.loads(json.dumps(f.params.to_dict())))
        assert [t.shadow for t in again.tips] == ["hull"]
        rebuilt = build_finger(again, res.design.part_C).solid
        assert topo.volume_props(rebuilt)[0] == pytest.approx(topo.volume_props(f.solid)[0], rel=1e-9)
