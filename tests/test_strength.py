"""The fingers' beam check against cantilever formulas, the materials' strength table, and a thin
section refused or thickened in a real design run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

from gafd_cad.arrange.materials import load_materials
from gafd_cad.design import strength
from gafd_cad.design.finger import BodyParams, FingerParams, PlateParams, TipParams

ROOT = Path(__file__).resolve().parents[1]
BALL = ROOT / "parts" / "ping_pong_ball.step"


def _finger(path, t=4.0, w=10.0, contact=(0.0, 0.0, 50.0)) -> FingerParams:
    tip = TipParams(contact=list(contact), beta=1.0, depth_in=1.0, back=5.0, width=10, height=10, z_limit=1e3)
    frame = np.eye(4)
    frame[:3, 3] = [0.0, 0.0, 0.0]
    return FingerParams("finger_1", 1, [tip], BodyParams(path=path, y=0.0, thickness=t, width=w, bend_radius=t),
                        PlateParams(lo=[-1, -5, -3], hi=[0, 5, 3]), frame.tolist())


def test_straight_cantilever_matches_the_textbook():
    mat = load_materials().strength_for("pla")
    L, t, w, F = 50.0, 4.0, 10.0, 30.0
    f = strength.finger_strength(_finger([[0, 0], [0, L]], t, w), mat, F, 0.0, (0.0, 0.0))
    assert f.stress_mpa == pytest.approx(6 * F * L / (w * t * t), rel=1e-6)  # 56.25 MPa
    I = w * t ** 3 / 12
    assert f.deflection_mm == pytest.approx(F * L ** 3 / (3 * mat.modulus_mpa * I), rel=1e-3)
    assert f.at == "at the plate" and not f.ok
    assert f.max_grip_force_n == pytest.approx(mat.allowable_mpa * w * t * t / 6 / L, abs=0.01)
    assert f.jaw_moment_nm == pytest.approx(F * L / 1000, rel=1e-6)


def test_a_dog_leg_takes_the_weight_on_its_horizontal_run():
    mat = load_materials().strength_for("aluminium")
    # down 10, across 30, down 40: the contact 50 below and 30 beside the root
    path = [[0, 0], [0, 10], [30, 10], [30, 50]]
    F, W = 10.0, 4.0
    f = strength.finger_strength(_finger(path, contact=(30.0, 0.0, 50.0)), mat, F, W, (0.0, 0.0))
    assert f.moment_nm == pytest.approx((F * 50 + W * 30) / 1000, rel=1e-6)
    # the deflection integral along the three runs: int dz^2 ds = 10*(50^2+50*40+40^2)/3 + 30*40^2 + 40^3/3
    integral = 10 * (50 ** 2 + 50 * 40 + 40 ** 2) / 3 + 30 * 40 ** 2 + 40 ** 3 / 3
    assert f.deflection_mm == pytest.approx(F * integral / (mat.modulus_mpa * 10 * 4 ** 3 / 12), rel=1e-3)
    assert f.length_mm == pytest.approx(80.0)


def test_a_rubber_finger_is_checked_as_its_backing_and_every_finger_material_has_figures():
    mats = load_materials()
    r = mats.strength_for("rubber")
    assert r.material == "pa12" and r.backing_of == "rubber" and r.allowable_mpa == 25
    for name in ("abs", "pla", "pa12", "pom", "aluminium", "steel", "brass", "tpu", "silicone", "ptfe"):
        s = mats.strength_for(name)
        assert s.allowable_mpa > 0 and s.modulus_mpa > 0 and s.source


def test_thickness_needed_brings_the_stress_within_the_allowable():
    mat = load_materials().strength_for("pla")
    sc = strength.check([_finger([[0, 0], [0, 50]], 2.0, 6.0)], mat, "pla", 20.0, 0.0, 0.0)
    assert not sc.ok and "overstressed" in sc.reason() and "25 MPa" in sc.reason()
    t = strength.thickness_needed(sc)
    again = strength.check([_finger([[0, 0], [0, 50]], t, 6.0)], mat, "pla", 20.0, 0.0, 0.0)
    assert again.ok and t > 2.0


def test_a_long_thin_section_is_refused_with_its_stress(tmp_path):
    out = tmp_path / "thin"
    r = run_cli(BALL, "robotiq_2f85", "--out", out, "--no-verify", "--section", "2,6", "--points", "60")
    assert r.returncode not in (0, 1), r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert "overstressed" in line and "MPa of bending" in line and "2 x 6 mm" in line, line
    assert not (out / "finger_1.step").exists()


def test_the_ball_reports_its_fingers_strength(ball_run):
    out, rep, r = ball_run
    st = rep["design"]["strength"]
    assert st["ok"] and st["checked_as"] == "pa12" and st["grip_force_n"] >= 20.0
    for f in st["fingers"]:
        assert 0 < f["stress_mpa"] < f["allowable_mpa"] and f["max_grip_force_n"] > st["grip_force_n"]
    assert "strength" in r.stdout and "Finger strength" in (out / "report.html").read_text()
