"""report.html (self-contained, every picture loads in headless Chromium), progress bars on a
terminal, and the quiet / verbose / JSON modes."""

from __future__ import annotations

import csv
import re
import shutil
import subprocess

import numpy as np
import pytest
from conftest import PARTS, run_cli, run_on_a_terminal

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.parametrize("which", ["ball", "cap"])
def test_report_html_is_self_contained_with_the_seed_figures(which, ball_run, cap_run):
    out, rep, _ = ball_run if which == "ball" else cap_run
    page = (out / "report.html").read_text()
    imgs = re.findall(r'<img src="([^"]+)"', page)
    assert len(imgs) >= 7  # samples, best sets, 4 finger views, clash scene
    assert all(src.startswith("data:image/png;base64,") for src in imgs)
    assert not re.search(r'(src|href)="https?://', page)  # opens offline
    for heading in ("point cloud (seed Fig. 4c, 5)", "best grasp sets (seed Fig. 6)", "Table 1",
                    "grasp pose (seed Fig. 8)", "Collision detection (seed Fig. 9)", "Payload check", "Timings"):
        assert heading in page
    # Table 1: every reported grasp set is a row
    for g in rep["grasps"]:
        assert f"<td>{g['id']}</td>" in page


@pytest.mark.skipif(not CHROMIUM, reason="no chromium on PATH (Debian package 'chromium')")
@pytest.mark.parametrize("which", ["ball", "cap"])
def test_every_image_loads_in_headless_chromium(which, ball_run, cap_run, tmp_path):
    out = (ball_run if which == "ball" else cap_run)[0]
    r = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                        "--disable-background-networking", "--disable-component-update", "--disable-sync",
                        f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=10000", "--dump-dom",
                        (out / "report.html").as_uri()], capture_output=True, text=True, timeout=120)
    m = re.search(r'data-images="(\d+)/(\d+)"', r.stdout)
    assert m, r.stderr[-2000:]
    loaded, total = map(int, m.groups())
    assert total >= 7 and loaded == total


def test_progress_bars_on_a_terminal_only(tmp_path):
    code, out, err = run_on_a_terminal([PARTS / "ping_pong_ball.step", "-o", tmp_path / "t", "--no-html"], tmp_path)
    assert code == 0
    assert "gafd-cad: grasp sets" in err and "gafd-cad: design attempts" in err
    # the verification: a bar over the collision bodies (part, fingers, then the finer pass), then the picks
    assert "gafd-cad: collision geometry GS-" in err and "gafd-cad: verify GS-" in err
    # not a terminal (the pipe of run_cli): no bars
    r = run_cli(PARTS / "ping_pong_ball.step", "-o", tmp_path / "p", "--no-html", "--no-verify")
    assert r.returncode == 0 and "grasp sets" not in r.stderr


def test_quiet_and_verbose(tmp_path):
    r = run_cli(PARTS / "ping_pong_ball.step", "-o", tmp_path / "q", "--grasp-only", "-q")
    assert r.returncode == 0 and r.stdout == "" and r.stderr == ""
    r = run_cli(PARTS / "ping_pong_ball.step", "-o", tmp_path / "v", "--grasp-only", "-v")
    assert r.returncode == 0
    assert "data arrangement" in r.stderr and "grasp:" in r.stderr and "part      ping_pong_ball.step" in r.stdout


def _tilt_deg(a, b, approach=(0.0, 0.0, 1.0)):
    d = np.asarray(b, float) - np.asarray(a, float)
    return float(np.degrees(np.arcsin(abs(d @ np.asarray(approach)) / np.linalg.norm(d))))


def test_the_ball_says_why_the_best_sets_were_not_designed(ball_run):
    """GS-3373 tops Table 1 but the design is another set: the summary, report.json and
    report.html name the rule, with the set's own tilt recomputed here from its contacts."""
    out, rep, proc = ball_run
    best, designed = rep["grasps"][0], rep["design"]["grasp_id"]
    assert best["id"] != designed
    ranks = {g["id"]: g["rank"] for g in rep["grasps"]}
    above = [g for g in rep["grasps"] if g["rank"] < ranks[designed]]
    aside = rep["set_aside"]
    assert [a["grasp_id"] for a in aside] == [g["id"] for g in above] and aside[0]["grasp_id"] == best["id"]
    limit = 15.0
    for g, a in zip(above, aside):
        tilt = _tilt_deg(*(c["position_mm"] for c in g["contacts"]))
        assert a["rule"] == "gripper" and g["realisable"] is False
        assert tilt > limit
        m = re.search(r"closing axis ([\d.]+) deg out of the plane normal to the approach \(limit 15 deg\)", a["reason"])
        assert m and float(m.group(1)) == pytest.approx(tilt, abs=0.06)
    # the realisable marks of Table 1 agree with the tilt rule for every set (undercuts do not occur on a ball's equator band)
    for g in rep["grasps"]:
        tilt = _tilt_deg(*(c["position_mm"] for c in g["contacts"]))
        assert g["realisable"] == (tilt <= limit) or "facing away" in g.get("not_realisable", "")
    assert next(g for g in rep["grasps"] if g["id"] == designed)["realisable"] is True
    assert f"{best['id']} (rank 1): the gripper cannot realise it: closing axis" in proc.stdout
    page = (out / "report.html").read_text()
    assert f"<li>{best['id']} (rank 1): the gripper cannot realise it: closing axis" in page
    assert "gripper can realise" in page and "<td>designed</td>" in page
    rows = list(csv.DictReader((out / "grasps.csv").open()))
    assert [r["realisable"] for r in rows] == ["yes" if g["realisable"] else "no" for g in rep["grasps"]]
