"""The finger layout (design/layout.py, clip.py, jaws.py) on parts whose answer is known: the
exact slab clipping, free offsets, where the tips, jaws and gripper go for a cube, and the
reasons a layout is refused."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PARTS

from gafd_cad.arrange.gripper import load_gripper
from gafd_cad.arrange.load import load_part
from gafd_cad.design.clip import PartMesh, clip_range, free_offset
from gafd_cad.design.jaws import finger_length, gripper_boxes
from gafd_cad.design.layout import lay_out
from gafd_cad.design.loop import part_in_C
from gafd_cad.design.pose import Infeasible, default_setup, place
from gafd_cad.kinds import GraspType
from gafd_cad.occ import mesh
from gafd_cad.options import DesignOptions


def test_clip_range_of_a_triangle_in_a_slab():
    tri = np.array([[[0.0, 0, 0], [10, 0, 10], [0, 10, 0]]])  # z = x on this triangle
    lo, hi, ok = clip_range(tri, 1, (0.0, 1.0), 0, (2.0, 4.0), 2)  # y in [0, 1], x in [2, 4]
    assert ok[0] and lo[0] == pytest.approx(2.0) and hi[0] == pytest.approx(4.0)
    _, _, ok = clip_range(tri, 1, (20.0, 21.0), 0, (2.0, 4.0), 2)  # misses the triangle
    assert not ok[0]


def test_free_offset_skips_intervals_and_keeps_the_gap():
    iv = np.array([[0.0, 2.0], [4.0, 5.0]])
    assert free_offset(iv, 0.0, 1.2, 0.5) == pytest.approx(5.5)  # [2.5, 3.7] comes too close to the second
    assert free_offset(iv, 0.0, 1.0, 0.5) == pytest.approx(2.5)  # [2.5, 3.5] keeps the gap to both
    assert free_offset(np.empty((0, 2)), 1.0, 3.0, 0.5) == 1.0


@pytest.fixture(scope="module")
def cube():
    part = load_part(PARTS / "cube_20.step")
    V, F = mesh.shape_mesh(part.solid, 0.05)
    return part, V, F


def cube_layout(cube, gripper: str, opts=DesignOptions(), z=10.0):
    part, V, F = cube
    P = np.array([[-10.0, 0, z], [10.0, 0, z]])
    N = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    setup = default_setup(V, np.array([0.0, 0, 1]))
    pose = place(P, N, GraspType.EXTERNAL, setup)
    g = load_gripper(gripper)
    return g, pose, lay_out(pose, g, PartMesh(pose.to_C(V), F, part_in_C(part.solid, pose)), part.size_mm, opts)


@pytest.mark.parametrize("gripper", ["robotiq_2f85", "schunk_pgn_plus_p_80"])
def test_cube_layout_puts_tips_on_the_contacts_within_the_stroke(cube, gripper):
    g, pose, lay = cube_layout(cube, gripper)
    for f in lay.fingers:
        tip = f.tips[0]
        lo, hi = tip.box()
        c = np.asarray(tip.contact)
        assert np.all(lo - 1e-9 <= c) and np.all(c <= hi + 1e-9)  # the block holds its contact
        assert abs(c[0]) == pytest.approx(10.0)
    reserve = max(1.0, 0.02 * g.stroke_per_jaw_mm)
    assert g.jaw.position_closed_mm + reserve - 1e-9 <= lay.jaw_grasp_mm <= g.jaw.position_open_mm
    if g.jaw.path == "arc":  # a linkage's pads rise as they open: open as far as passing the part needs
        assert lay.jaw_approach_mm == pytest.approx(min(g.jaw.position_open_mm,
                                                        lay.jaw_grasp_mm + lay.opening_needed_mm + lay.gap_mm))
    else:
        assert lay.jaw_approach_mm == g.jaw.position_open_mm  # an external grasp comes in wide open
    assert lay.opening_needed_mm <= g.stroke_per_jaw_mm
    # the housing and jaws stay a gap above the cube's top (z = 0 in C is the contacts' height:
    # the cube's top is 10 mm above them)
    for box in gripper_boxes(g, lay.jaw_grasp_mm, lay.standoff_mm):
        inside_xy = box.lo[0] < 10 and box.hi[0] > -10 and box.lo[1] < 10 and box.hi[1] > -10
        if inside_xy:
            assert box.hi[2] <= -10.0 - lay.gap_mm + 1e-6, box.name
    assert all(0 < L <= g.max_finger_length_mm for L in (finger_length(g, f, lay.standoff_mm, lay.jaw_grasp_mm) for f in lay.fingers))


def test_a_larger_tip_request_is_honoured(cube):
    _, _, lay = cube_layout(cube, "robotiq_2f85", DesignOptions(tip_width_mm=12.0, tip_height_mm=9.0))
    assert lay.tip[:2] == (12.0, 9.0)
    assert all(t.width == 12.0 and t.height == 9.0 for f in lay.fingers for t in f.tips)


def test_contacts_at_the_table_are_refused(cube):
    with pytest.raises(Infeasible, match="table"):
        cube_layout(cube, "robotiq_2f85", z=0.3)


def test_a_part_wider_than_the_stroke_is_refused():
    from gafd_cad.occ import build

    solid = build.box([-75, -75, 0], [75, 75, 150])
    V, F = mesh.shape_mesh(solid, 0.1)
    P = np.array([[-75.0, 0, 75], [75.0, 0, 75]])
    N = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    pose = place(P, N, GraspType.EXTERNAL, default_setup(V, np.array([0.0, 0, 1])))
    with pytest.raises(Infeasible, match=r"150.0 mm apart, wider than the 98.7 mm the fingers can span"):
        lay_out(pose, load_gripper("robotiq_2f85"), PartMesh(pose.to_C(V), F), np.array([150.0] * 3), DesignOptions())


def test_a_stroke_too_short_names_the_figures_and_the_library_grippers_that_open_far_enough(cube):
    """The refusal gives the opening a jaw needs against the stroke, and the templates whose jaws
    travel that far (each checked against its own stroke)."""
    import dataclasses
    import re

    from gafd_cad.arrange.gripper import available_grippers
    from gafd_cad.design.pose import Infeasible

    part, V, F = cube
    g = load_gripper("robotiq_2f85")
    short = dataclasses.replace(g, stroke_per_jaw_mm=3.6,
                                jaw=dataclasses.replace(g.jaw, position_open_mm=g.jaw.position_closed_mm + 3.6))
    P = np.array([[-10.0, 0, 10.0], [10.0, 0, 10.0]])
    N = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    pose = place(P, N, GraspType.EXTERNAL, default_setup(V, np.array([0.0, 0, 1])))
    with pytest.raises(Infeasible) as e:
        lay_out(pose, short, PartMesh(pose.to_C(V), F, part_in_C(part.solid, pose)), part.size_mm,
                DesignOptions(gap_mm=4.0))  # a 4 mm gap: the fingers must open 4.5 mm a jaw to pass the cube
    m = re.search(r"the fingers need ([\d.]+) mm of opening a jaw to pass the part and ([\d.]+) mm to squeeze, "
                  r"([\d.]+) mm against the jaw's stroke of 3.6 mm: the stroke is too short \(the library's grippers "
                  r"that do: (.+)\)$", str(e.value))
    assert m, str(e.value)
    need = float(m.group(3))
    assert need == pytest.approx(float(m.group(1)) + float(m.group(2)), abs=0.11) and need > 3.6
    named = dict(re.findall(r"(\w+) \(([\d.]+) mm\)", m.group(4)))
    everyone = {n: load_gripper(n).stroke_per_jaw_mm for n in available_grippers()}
    assert named and set(named) == {n for n, s in everyone.items() if s >= need}
    assert all(float(s) == pytest.approx(everyone[n]) for n, s in named.items())


def test_a_stroke_no_template_has_hints_the_gripper_auto_but_not_in_a_run_that_tried_them_all(cube):
    """A gap wider than any template's stroke: the refusal says no template travels that far and
    to try the gripper auto; the search's failure lines (gripper auto) leave that hint out."""
    from pathlib import Path

    from gafd_cad.design.layout import TRY_AUTO
    from gafd_cad.options import Options
    from gafd_cad.search import Tried, _failure_lines

    part, V, F = cube
    P = np.array([[-10.0, 0, 10.0], [10.0, 0, 10.0]])
    N = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    pose = place(P, N, GraspType.EXTERNAL, default_setup(V, np.array([0.0, 0, 1]), table_height_mm=-200.0))  # clear of the gap
    with pytest.raises(Infeasible) as e:
        lay_out(pose, load_gripper("robotiq_2f140"), PartMesh(pose.to_C(V), F, part_in_C(part.solid, pose)),
                part.size_mm, DesignOptions(gap_mm=75.0))  # 75 mm a jaw: more than the library's longest stroke, 70
    reason = str(e.value)
    assert "no template's jaws travel that far" in reason and reason.endswith(TRY_AUTO + ")"), reason
    tried = [Tried("robotiq_2f140", "above", "above (+Z)", 6, reason)]
    named = _failure_lines(Options(part=Path("cube.step"), gripper="robotiq_2f140"), tried)
    every = _failure_lines(Options(part=Path("cube.step"), gripper="auto"), tried)
    assert TRY_AUTO in named[1] and "auto" not in every[1]
    assert every[1].endswith("no template's jaws travel that far, but another gripper's jaws and fingers may need less)")
