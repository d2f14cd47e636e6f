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


def test_a_grooved_design_verifies_with_exact_tip_cells(ball_vee):
    """A V-groove's flanks rise round the part, so as height fields MuJoCo tests every prism under a
    part cell (94 s a pick of the ball): ``--sim-tips auto`` (the default) simulates grooved tips as
    exact convex cells at a 0.125 ms timestep (a round part in grooves drifts round its axis at
    coarser steps), says so in verification.json, and they stop at the designed contacts; the
    verdict checks the picks at half the timestep too."""
    import json

    from conftest import run_cli

    from gafd_cad.verify.scene import SimSettings

    assert SimSettings().resolved(True).tips_as == "cells" and SimSettings().resolved(False).tips_as == "hfield"
    assert SimSettings(tips_as="hfield").resolved(True).tips_as == "hfield"
    out = ball_vee.out_dir
    bad = run_cli("verify", out, "--sim-tips", "prisms")
    assert bad.returncode == 2 and "--sim-tips" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    assert not (out / "verification.json").exists()
    r = run_cli("verify", out, "--trials", "4", "--json", "--fresh", "--workers", "1")
    assert r.returncode == 0, r.stderr
    v = json.loads((out / "verification.json").read_text())
    assert v["settings"]["tips_as"] == "cells" and 'nativeccd="enable"' in (out / "sim" / "scene.xml").read_text()
    assert v["settings"]["timestep_s"] == pytest.approx(0.000125) and v["settings"]["solref"][0] == pytest.approx(0.00025)
    fingers = [b for b in v["fidelity"]["bodies"] if b["name"].startswith("finger")]
    assert len(fingers) == 2 and all(b["tips_as"] == "cells" and b["hfields"] == 0 and b["cells"] > 50 for b in fingers)
    # the part's cells 4 times finer than the fingers' (a round part rolls on its cells' facets in a V)
    part, = [b for b in v["fidelity"]["bodies"] if b["name"] == "part"]
    assert v["fidelity"]["part_error_mm"] == pytest.approx(v["fidelity"]["error_mm"] / 4) == pytest.approx(0.05)
    assert 0 < part["error_mm"] <= 0.05
    nominal = v["trial_results"][0]
    assert nominal["outcome"] == "success" and v["fidelity"]["within_bounds"]
    assert abs(nominal["shortfall_mm"]) <= 0.3 and nominal["penetration_mm"] <= 0.2
    # the same picks integrated twice finer (half the timestep and the contacts' time constant): the 2 g
    # ball is held at 20 N, some thousand times what its weight and the shake ask, and every pick holds it;
    # where the base timestep's picks do not, the verdict says the figure depends on the timestep
    t = v["fidelity"]["retimed"]
    assert t["timestep_s"] == pytest.approx(v["settings"]["timestep_s"] / 2) and t["trials"] == 4
    assert t["outcomes"] == ["success"] * 4
    sensitive = abs(t["shift"]) > 0.1 or abs(v["fidelity"]["refined"]["shift"]) > 0.1
    assert (v["verdict"] == "inconclusive") == (sensitive or not v["fidelity"]["within_bounds"])
    assert ("half the timestep" in v["inconclusive_reason"]) == (abs(t["shift"]) > 0.1)
    # a finer timestep asked for: the contacts' time constant follows it (2 timesteps)
    assert run_cli("verify", out, "--timestep", "0", "--trials", "0").returncode == 2
    r = run_cli("verify", out, "--timestep", "0.25", "--trials", "0", "--workers", "1", "-q")
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "verification.json").read_text())["settings"]
    assert s["timestep_s"] == pytest.approx(0.00025) and s["solref"][0] == pytest.approx(0.0005)
    assert 'timestep="0.00025"' in (out / "sim" / "scene.xml").read_text()
