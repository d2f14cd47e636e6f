"""Reliability: more bad inputs (geometry that is not a usable solid, absurd sizes and units, a
part too big for the gripper, a face-count bomb), determinism, --timeout, validated outputs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import CORPUS, PARTS, one_line_error, run_cli

from gafd_cad.occ import build, step, topo

CUBE = PARTS / "cube_20.step"


def _compound_step(path: Path, shapes: list) -> Path:
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    comp = TopoDS_Compound()
    b = BRep_Builder()
    b.MakeCompound(comp)
    for shape in shapes:
        b.Add(comp, shape)
    step.write_step([step.Component("faces", comp)], path)
    return path


def _cube_faces():
    return topo.subshapes(build.box([0, 0, 0], [20, 20, 20]), "face")


def _scaled_cube(path: Path, size: float) -> Path:
    step.write_step([step.Component("cube", build.box([0, 0, 0], [size] * 3))], path)
    return path


def test_lone_faces_are_sewn_into_a_solid(tmp_path):
    path = _compound_step(tmp_path / "faces.step", _cube_faces())
    r = run_cli(path, "-o", tmp_path / "o", "--grasp-only", "--json")
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    assert rep["part"]["volume_mm3"] == pytest.approx(8000.0, rel=1e-6)
    assert any("sewed 6 faces" in h for h in rep["part"]["healing"])


def test_open_shell_is_refused(tmp_path):
    path = _compound_step(tmp_path / "open.step", _cube_faces()[:5])
    out = tmp_path / "o"
    one_line_error(run_cli(path, "-o", out), 4, r"do not close into a solid .* free edges", out)


def test_zero_volume_is_refused(tmp_path):
    f = _cube_faces()[0]
    path = _compound_step(tmp_path / "flat.step", [f, f.Reversed()])
    out = tmp_path / "o"
    one_line_error(run_cli(path, "-o", out), 4, r"(zero volume|encloses no volume|do not close)", out)


def test_several_solids_need_solid_option(tmp_path):
    path = tmp_path / "two.step"
    step.write_step([step.Component("a", build.box([0, 0, 0], [10, 10, 10])),
                     step.Component("b", build.box([30, 0, 0], [45, 10, 10]))], path, assembly_name="two")
    out = tmp_path / "o"
    one_line_error(run_cli(path, "-o", out), 4, r"holds 2 solids .* --solid N", out)
    r = run_cli(path, "-o", out, "--solid", "2", "--grasp-only", "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["part"]["volume_mm3"] == pytest.approx(1500.0)


@pytest.mark.parametrize("size,pattern", [(10000.0, r"m across .*larger than any gripper"),
                                          (0.1, r"too small to grip")])
def test_absurd_sizes_are_refused(tmp_path, size, pattern):
    path = _scaled_cube(tmp_path / "c.step", size)
    out = tmp_path / "o"
    one_line_error(run_cli(path, "-o", out), 4, pattern, out)


def test_inch_file_is_converted_and_reported(tmp_path):
    src = CUBE.read_text()
    inch = src.replace("( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) )",
                       "( CONVERSION_BASED_UNIT('INCH',#9001) LENGTH_UNIT() NAMED_UNIT(#9002) )")
    inch = inch.replace("ENDSEC;\nEND-ISO", "#9001=LENGTH_MEASURE_WITH_UNIT(LENGTH_MEASURE(25.4),#9003);\n"
                        "#9002=DIMENSIONAL_EXPONENTS(1.,0.,0.,0.,0.,0.,0.);\n"
                        "#9003=( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) );\nENDSEC;\nEND-ISO")
    path = tmp_path / "cube_inch.step"
    path.write_text(inch)
    r = run_cli(path, "-o", tmp_path / "o", "--grasp-only", "--json", "robotiq_2f140")
    assert r.returncode == 0, r.stderr
    part = json.loads(r.stdout)["part"]
    assert part["converted_from"] == "inch" and part["bbox_mm"]["size"] == pytest.approx([508.0] * 3, rel=1e-6)


def test_part_wider_than_the_stroke(tmp_path):
    path = _scaled_cube(tmp_path / "wide.step", 150.0)  # a 150 mm cube, 85 mm of opening
    out = tmp_path / "o"
    # the screen sets aside every set wider than the fingers span before any design is tried
    one_line_error(run_cli(path, "-o", out, "--max-attempts", "5", "--no-verify"), 7,
                   r"best force-closure sets lie wider along the closing axis than the 98.7 mm the Robotiq 2F-85's "
                   r"fingers can span .*; try a gripper with a longer stroke", out)


def test_tens_of_thousands_of_faces_are_refused_early(tmp_path):
    from gafd_cad.occ.transform import transformed

    unit = build.box([0, 0, 0], [1, 1, 1])
    boxes = []
    for i in range(3400):  # 20,400 faces
        m = np.eye(4)
        m[:3, 3] = [2.0 * (i % 60), 2.0 * (i // 60), 0.0]
        boxes.append(transformed(unit, m))
    path = _compound_step(tmp_path / "many.step", boxes)
    out = tmp_path / "o"
    one_line_error(run_cli(path, "-o", out, timeout=300), 4, r"20400 faces, more than the 20000", out)


def test_timeout_ends_cleanly(tmp_path):
    out = tmp_path / "o"
    r = run_cli(PARTS / "ping_pong_ball.step", "-o", out, "--points", "3000", "--timeout", "1")
    line = one_line_error(r, 10, r"stopped after --timeout 1 s, in (data arrangement|grasp sets); nothing was written: "
                                 r"allow more time or (a simpler part|fewer --points)$", out)
    assert ("grasp sets" in line) == line.endswith("fewer --points"), line  # the hint fits the stage
    assert not list(tmp_path.glob(".o.partial-*"))


CAMERA_MOUNT = CORPUS / "dmicroscope__Camera_Mount.step"


@pytest.mark.slow
@pytest.mark.skipif(not CAMERA_MOUNT.exists(), reason="needs ../shared/corpus")
def test_timeout_stops_a_long_opencascade_call(tmp_path):
    """The enveloping block of this part is cut in one BRepAlgoAPI_Cut of several minutes; OCP
    keeps the GIL meanwhile, so only the supervising parent process can stop it on time."""
    out = tmp_path / "o"
    t0 = time.monotonic()
    r = run_cli(CAMERA_MOUNT, "-o", out, "--method", "envelope", "--no-html", "--no-verify", "--max-attempts", "8",
                "--timeout", "30", timeout=600)
    elapsed = time.monotonic() - t0
    one_line_error(r, 10, r"stopped after --timeout 30 s, in design attempts; nothing was written: allow more time "
                          r"or fewer --max-attempts$", out)
    assert elapsed < 30 + 5 + 30, elapsed  # the deadline, the grace, start-up and a noisy machine
    assert not list(tmp_path.glob(".o.partial-*"))


def _start_and_wait_for_partial(tmp_path: Path, *args: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-m", "gafd_cad", str(PARTS / "ping_pong_ball.step"), "--no-verify", "-o",
                             str(tmp_path / "o"), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # 3000 points make 4.5 million grasp sets: about 40 s to the first file alone, and more than
    # 60 s beside the other pytest worker in CI, so wait long, but not on a run that already ended
    deadline = time.monotonic() + 400
    while time.monotonic() < deadline:
        if list(tmp_path.glob(".o.partial-*")):
            return proc
        if proc.poll() is not None:
            _, err = proc.communicate()
            raise AssertionError(f"gafd-cad ended (exit {proc.returncode}) before it started writing: {err}")
        time.sleep(0.1)
    proc.kill()
    proc.communicate()
    raise AssertionError("gafd-cad never started writing")


def _children(pid: int) -> list[int]:
    kids = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(k) for k in kids.read_text().split()] if kids.exists() else []


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="reads the process tree from /proc (Linux)")
def test_a_killed_run_is_reported_and_leaves_nothing(tmp_path):
    """The OOM killer or a crash inside OpenCascade ends the worker by a signal: with --timeout
    the supervising process reports it as an internal error and removes the partial folder."""
    proc = _start_and_wait_for_partial(tmp_path, "--points", "3000", "--timeout", "600")
    workers = _children(proc.pid)
    assert len(workers) == 1, workers
    os.kill(workers[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=120)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert proc.returncode == 1, err
    assert len(lines) == 1 and "crashed inside a library (SIGKILL); nothing was written" in lines[0], err
    assert not list(tmp_path.glob(".o.partial-*")) and not (tmp_path / "o").exists()


def test_sigterm_during_a_supervised_run_leaves_nothing(tmp_path):
    proc = _start_and_wait_for_partial(tmp_path, "--points", "3000", "--timeout", "600")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert [ln for ln in err.splitlines() if ln.strip()] == ["gafd-cad: interrupted; nothing was written"]
    assert not list(tmp_path.glob(".o.partial-*")) and not (tmp_path / "o").exists()


def _comparable_json(path: Path) -> dict:
    d = json.loads(path.read_text())
    d.pop("timings_s", None)
    d.pop("output", None)
    return d


def test_same_inputs_and_seed_give_identical_files(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for o in (a, b):
        r = run_cli(PARTS / "emergency_lamp_cap.step", "--grasp", "internal", "-o", o, "--seed", "7", "--no-html", "--no-verify")
        assert r.returncode == 0, r.stderr
    for name in ("samples.csv", "grasps.csv", "params.yaml", "finger_1.step", "finger_2.step", "assembly.step",
                 "finger_1.stl", "finger_2.stl", "clash_report.md"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert _comparable_json(a / "report.json") == _comparable_json(b / "report.json")
    # and another seed gives other samples
    c = tmp_path / "c"
    assert run_cli(PARTS / "emergency_lamp_cap.step", "--grasp", "internal", "-o", c, "--seed", "8", "--grasp-only",
                   "--no-html").returncode == 0
    assert (c / "samples.csv").read_bytes() != (a / "samples.csv").read_bytes()


def test_a_timeout_in_the_verification_names_it_and_its_options(tmp_path):
    """The deadline passes while the fingers are picked in simulation: the line says so, and what
    to shorten (the supervisor learns the stage from its child on the announce pipe)."""
    out = tmp_path / "o"
    r = run_cli(PARTS / "ping_pong_ball.step", "-o", out, "--trials", "200", "--timeout", "75", timeout=300)
    one_line_error(r, 10, r"stopped after --timeout 75 s, in (verify|collision geometry) GS-\d+; nothing was written: "
                          r"allow more time or fewer --trials \(or --no-verify, then gafd-cad verify OUT\)$", out)
