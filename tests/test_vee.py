"""--tip-style vee: the V-groove's half angle against the V-block rules, and on the ball the groove's
flanks stand off the part by their gap at the nominal pose and meet a part that arrives off across
the closing axis on the flank that pushes it back."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import PARTS

from gafd_cad.design import vee
from gafd_cad.design.finger import TipParams

TIP = TipParams(contact=[0.0, 0.0, 0.0], beta=1.0, depth_in=5.0, back=10.0, width=30.0, height=20.0, z_limit=50.0,
                chamfer=1.0)


def test_the_half_angle_follows_the_v_block_rules():
    # r = 10: the width allows any angle; the depth needs r (1 - sin a) <= 4.5: a >= 33.4, so 45
    assert vee.half_angle(10.0, TIP, 0.5)[0] == pytest.approx(45.0)
    # r = 20: depth 4.5 needs sin a >= 0.775: a = 50.8 deg, below 90 - atan(0.5) - 5 = 58.4
    a, _ = vee.half_angle(20.0, TIP, 0.5)
    assert a == pytest.approx(np.degrees(np.arcsin(1 - 4.5 / 20)), abs=1e-9)
    # high friction: the part would not slide to the apex
    a, why = vee.half_angle(20.0, TIP, 1.2)
    assert a is None and "mu 1.2" in why
    # a big radius in a narrow tip: cos a <= 13.5 / 100 needs 82 deg
    a, why = vee.half_angle(100.0, replace(TIP, depth_in=100.0), 0.5)
    assert a is None and "width" in why
    # no room for the groove's bottom behind the contact
    a, why = vee.half_angle(10.0, replace(TIP, back=1.8), 0.5)
    assert a is None and "bottom" in why


def test_groove_tangent_to_the_circle():
    o = np.array([-8.0, 0.0])  # the circle's centre: c - beta r
    for back in (10.0, 3.0):  # a V, and a V with a flat bottom 1.5 mm before the tip's back
        pts = vee.groove(replace(TIP, vee_deg=50.0, vee_radius=8.0, vee_gap=0.0, back=back))
        a, p1 = pts[0], pts[1]
        d = (p1 - a) / np.linalg.norm(p1 - a)
        n = np.array([-d[1], d[0]])
        assert abs((o - a) @ n) == pytest.approx(8.0, abs=1e-9)  # the flank is tangent to the circle
        assert len(pts) == (3 if back == 10.0 else 4) and pts[0][0] <= back - 1.5 + 1e-9


@pytest.fixture(scope="module")
def ball_vee(tmp_path_factory):
    from gafd_cad import pipeline
    from gafd_cad.options import DesignOptions, Options

    out = tmp_path_factory.mktemp("vee") / "out"
    return pipeline.run(Options(part=PARTS / "ping_pong_ball.step", out=out, points=60, verify=False, html=False,
                                design=DesignOptions(tip_style="vee")))


def test_the_ball_gets_grooves_that_push_it_back(ball_vee):
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape

    from gafd_cad.occ import topo, transform

    d = ball_vee.design
    tips = [t for f in d.layout.fingers for t in f.tips]
    assert tips and all(t.vee_deg > 0 and t.vee_radius == pytest.approx(20.0, abs=1e-6) for t in tips)
    for b in d.fingers:
        assert topo.is_valid(b.solid) and topo.count(b.solid, "solid") == 1
        tip = b.params.tips[0]
        gap = topo.distance(b.solid, d.part_C)
        assert tip.vee_gap * 0.9 <= gap <= tip.vee_gap + 0.05  # off the part by the gap, nowhere into it
        o = np.asarray(tip.vee_centre)
        ca = np.cos(np.radians(tip.vee_deg))
        for delta in (0.01, -0.01, 1.0, -1.0):  # the part arrives off across the closing axis
            M = np.eye(4)
            M[1, 3] = delta
            moved = transform.transformed(d.part_C, M)
            ext = BRepExtrema_DistShapeShape(b.solid, moved)
            assert ext.IsDone()
            ys = np.array([ext.PointOnShape1(i).Y() for i in range(1, ext.NbSolution() + 1)]) - o[1]
            # it meets the flank on the side it moved to: that flank's normal force pushes it back
            assert np.all(np.sign(ys) == np.sign(delta))
            if abs(delta) < tip.vee_gap / ca:  # not yet touching: at the tangent point, r cos(a) off the centre
                assert ext.Value() == pytest.approx(tip.vee_gap - abs(delta) * ca, abs=2e-3)
                assert np.allclose(np.abs(ys), 20.0 * ca + abs(delta), atol=0.15)
