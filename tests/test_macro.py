"""The FreeCAD macro macros/GafdDesignFingers.FCMacro, run by the real FreeCAD.

Console mode runs under ``freecadcmd`` (Debian package freecad-python3); the GUI mode runs
under ``freecad`` with Qt's "minimal" platform (no display needed) when that is installed.
FreeCAD prints its banner and progress bars on stdout: the tests read only the macro's own
lines (prefixed "GafdDesignFingers:") and the JSON lines of their checker scripts.
"""

from __future__ import annotations

import ast
import json
import os
import shutil
import signal
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from conftest import PARTS, ROOT

from gafd_cad.options import Options

TRIALS_DEFAULT = next(f.default for f in fields(Options) if f.name == "trials")

MACRO = ROOT / "macros" / "GafdDesignFingers.FCMacro"
BALL = PARTS / "ping_pong_ball.step"
FREECADCMD = shutil.which("freecadcmd")
FREECAD_GUI = shutil.which("freecad")
XVFB_RUN = shutil.which("xvfb-run")
BIN = Path(sys.executable).parent
GAFD_CAD = shutil.which("gafd-cad", path=str(BIN)) or shutil.which("gafd-cad")
PREFIX = "GafdDesignFingers:"
CHECK = "GAFD_CHECK "

needs_freecad = pytest.mark.skipif(FREECADCMD is None,
                                   reason="freecadcmd is not on PATH (Debian package freecad-python3)")
needs_gafd = pytest.mark.skipif(GAFD_CAD is None, reason=f"no gafd-cad script next to {sys.executable} or on PATH")


def macro_env(tmp: Path, **gafd: str) -> dict[str, str]:
    """The environment of a macro run: gafd-cad on PATH, FreeCAD's user settings isolated.

    HOME points into ``tmp`` so that a developer's own FreeCAD parameters (an Executable set
    for the macro, say) cannot change which gafd-cad runs, and the run writes no user.cfg;
    TMPDIR too, so that the folders the macro keeps for the user stay inside ``tmp``.
    """
    env = {k: v for k, v in os.environ.items() if not k.startswith("GAFD_")}
    home = tmp / "home"
    home.mkdir(parents=True, exist_ok=True)
    env.update(HOME=str(home), XDG_CONFIG_HOME=str(home / ".config"), XDG_DATA_HOME=str(home / ".local" / "share"),
               XDG_CACHE_HOME=str(home / ".cache"), TMPDIR=str(tmp), PATH=os.pathsep.join([str(BIN), env.get("PATH", "")]))
    env.update({f"GAFD_{k}": str(v) for k, v in gafd.items()})
    return env


def freecadcmd(script: Path, env: dict[str, str], cwd: Path, timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run([FREECADCMD, str(script)], env=env, cwd=cwd, stdin=subprocess.DEVNULL,
                          capture_output=True, text=True, errors="replace", timeout=timeout)


def macro_lines(text: str) -> list[str]:
    # FreeCAD's progress bars end in carriage returns and tabs, not newlines
    return [line.strip() for chunk in text.splitlines() for line in chunk.split("\r")
            if line.strip().startswith(PREFIX) or f" {PREFIX}" in line]


def checked(stdout: str) -> dict:
    lines = [line[len(CHECK):] for line in stdout.splitlines() if line.startswith(CHECK)]
    assert len(lines) == 1, stdout
    return json.loads(lines[0])


# --------------------------------------------------------------------------- the file itself
def test_macro_header_and_hygiene():
    """FreeCAD's macro metadata is there; no gafd_cad import, no shell, no bare except."""
    tree = ast.parse(MACRO.read_text(encoding="utf-8"))
    meta = {t.id: n.value.value for n in tree.body if isinstance(n, ast.Assign) for t in n.targets
            if isinstance(t, ast.Name) and t.id.startswith("__") and isinstance(n.value, ast.Constant)}
    for key in ("__Name__", "__Comment__", "__Author__", "__Version__", "__Date__", "__License__", "__Web__",
                "__Wiki__", "__Icon__", "__Help__", "__Status__", "__Requires__", "__Communication__", "__Files__"):
        assert isinstance(meta.get(key), str), key
    assert meta["__License__"] == "Apache-2.0"
    # no address of a web site or repository the project does not have
    assert all(not meta[k] for k in ("__Web__", "__Wiki__", "__Communication__")), meta
    assert "http" not in MACRO.read_text(encoding="utf-8")
    assert meta["__Files__"] == MACRO.name
    imported = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert "gafd_cad" not in imported
    for node in ast.walk(tree):
        assert not (isinstance(node, ast.ExceptHandler) and node.type is None), f"bare except at line {node.lineno}"
        if isinstance(node, ast.keyword) and node.arg == "shell":
            pytest.fail(f"shell= argument at line {node.value.lineno}")


# --------------------------------------------------------------------------- console mode
@pytest.fixture(scope="module")
def ball_macro(tmp_path_factory):
    """``freecadcmd GafdDesignFingers.FCMacro`` on the ping-pong ball, default gripper."""
    if FREECADCMD is None or GAFD_CAD is None:
        pytest.skip("needs freecadcmd and gafd-cad")
    tmp = tmp_path_factory.mktemp("macro_ball")
    out, save = tmp / "out", tmp / "saved" / "ball.FCStd"
    r = freecadcmd(MACRO, macro_env(tmp, PART=BALL, OUT=out, SAVE=save, ARGS="--trials 4"), cwd=tmp)
    return tmp, out, save, r


@needs_freecad
@needs_gafd
def test_console_run_saves_the_fingers(ball_macro):
    _, out, save, r = ball_macro
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr
    assert save.is_file() and save.stat().st_size > 0
    assert "Traceback" not in r.stdout + r.stderr
    report = json.loads((out / "report.json").read_text())
    d = report["design"]
    lines = macro_lines(r.stdout)
    result = [line for line in lines if "epsilon" in line]
    assert len(result) == 1, lines
    assert f"grasp {d['grasp_id']} " in result[0]
    assert f"epsilon {d['epsilon']:.6g}," in result[0]
    assert f"attempts {d['attempts']}," in result[0]
    v = report["verification"]
    assert v["trials"] == 4 and f"verification {v['verdict']} ({v['successes']}/4 simulated picks held)" in result[0]
    assert f"clash verdict {report['clash']['verdict']}" in result[0]
    assert any(line.endswith(f"saved {save}") for line in lines), lines


CHECKER = '''
import json, os, sys
import FreeCAD as App
doc = App.openDocument(os.environ["CHECK_FCSTD"])
objects = []
for o in doc.Objects:
    entry = {"label": o.Label, "type": o.TypeId, "parents": [p.Label for p in o.InList]}
    shape = getattr(o, "Shape", None)
    if shape is not None and not shape.isNull():
        entry.update(valid=shape.isValid(), shape_type=shape.ShapeType, solids=len(shape.Solids),
                     volume=shape.Volume)
    objects.append(entry)
print("GAFD_CHECK " + json.dumps(objects))
'''


@needs_freecad
@needs_gafd
def test_saved_document_holds_two_valid_fingers_and_the_workpiece(ball_macro):
    tmp, out, save, r = ball_macro
    assert r.returncode == 0 and save.is_file(), r.stderr
    checker = tmp / "check_fcstd.FCMacro"
    checker.write_text(CHECKER)
    env = macro_env(tmp)
    env["CHECK_FCSTD"] = str(save)
    c = freecadcmd(checker, env, cwd=tmp, timeout=300)
    assert c.returncode == 0, c.stdout[-3000:] + c.stderr
    objects = checked(c.stdout)
    report = json.loads((out / "report.json").read_text())

    fingers = [o for o in objects if "finger" in o["label"] and o["type"] != "App::DocumentObjectGroup"]
    assert sorted(o["label"] for o in fingers) == ["finger_1", "finger_2"], objects
    expected = {f["name"]: f["volume_mm3"] for f in report["design"]["fingers"]}
    for f in fingers:
        assert f["type"] == "Part::Feature"
        assert f["valid"] and f["shape_type"] == "Solid" and f["solids"] == 1, f
        assert f["volume"] > 100
        assert f["volume"] == pytest.approx(expected[f["label"]], rel=1e-3)
        assert f["parents"] == [f"gafd fingers {report['design']['grasp_id']}"]
    workpiece = [o for o in objects if o["label"] == "workpiece"]
    assert len(workpiece) == 1 and workpiece[0]["valid"] and workpiece[0]["solids"] == 1
    assert workpiece[0]["volume"] == pytest.approx(report["part"]["volume_mm3"], rel=1e-2)


@needs_freecad
@needs_gafd
def test_missing_part_fails_with_gafd_cads_error_and_saves_nothing(tmp_path):
    missing = tmp_path / "no_such_part.step"
    save = tmp_path / "saved.FCStd"
    r = freecadcmd(MACRO, macro_env(tmp_path, PART=missing, OUT=tmp_path / "out", SAVE=save), cwd=tmp_path)
    assert r.returncode == 3, r.stdout[-2000:] + r.stderr  # gafd-cad's "part file unreadable", passed through
    errors = [line for line in r.stderr.splitlines() if line.startswith(PREFIX)]
    assert len(errors) == 1, r.stderr
    assert "gafd-cad: error:" in errors[0] and "no_such_part.step" in errors[0] and "exit code 3" in errors[0]
    assert "Traceback" not in r.stdout + r.stderr
    assert not save.exists()
    assert not (tmp_path / "out").exists()


@needs_freecad
@pytest.mark.parametrize("case, gafd, code, words", [
    ("no part", {}, 2, ["GAFD_PART is not set"]),
    ("bad executable", {"PART": BALL, "CAD": "/nonexistent/gafd-cad"}, 2,
     ["/nonexistent/gafd-cad", "GAFD_CAD", "Executable", "PATH"]),
    ("bad timeout", {"PART": BALL, "TIMEOUT": "soon"}, 2, ["GAFD_TIMEOUT"]),
])
def test_configuration_errors_are_one_line(tmp_path, case, gafd, code, words):
    if case == "bad timeout" and GAFD_CAD is None:
        pytest.skip("needs gafd-cad")
    save = tmp_path / "saved.FCStd"
    r = freecadcmd(MACRO, macro_env(tmp_path, SAVE=save, **gafd), cwd=tmp_path, timeout=300)
    assert r.returncode == code, r.stdout[-2000:] + r.stderr
    errors = [line for line in r.stderr.splitlines() if line.startswith(PREFIX)]
    assert len(errors) == 1, r.stderr
    for word in words:
        assert word in errors[0]
    assert "Traceback" not in r.stdout + r.stderr
    assert not save.exists()


@needs_freecad
@needs_gafd
def test_timeout_stops_gafd_cad(tmp_path):
    out, save = tmp_path / "out", tmp_path / "saved.FCStd"
    r = freecadcmd(MACRO, macro_env(tmp_path, PART=BALL, OUT=out, SAVE=save, TIMEOUT="0.5"), cwd=tmp_path)
    assert r.returncode == 10, r.stdout[-2000:] + r.stderr
    errors = [line for line in r.stderr.splitlines() if line.startswith(PREFIX)]
    assert len(errors) == 1 and "did not finish within 0.5 s" in errors[0], r.stderr
    assert not save.exists() and not out.exists()
    # nothing half-written is left beside the output folder (gafd-cad removes it on SIGINT; the
    # macro removes it too, in case gafd-cad had to be killed)
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


# --------------------------------------------------------------------------- GUI mode
GUI_DRIVER = '''
import importlib.machinery, importlib.util, json, os, sys, traceback
result = {"started": True, "dialogs": [], "messages": []}
try:
    import FreeCAD as App, FreeCADGui as Gui, Part
    from PySide import QtCore, QtGui
    grippers = ["no_such_gripper", "robotiq_2f85"]  # the first run must fail, the second succeed

    def answer_dialogs():
        """Play the user: OK on the options dialog, read and close message boxes."""
        w = QtGui.QApplication.activeModalWidget()
        if w is None or isinstance(w, QtGui.QProgressDialog):
            return
        if isinstance(w, QtGui.QMessageBox):
            result["messages"].append(w.text())
            w.accept()
        elif isinstance(w, QtGui.QDialog):
            combos = w.findChildren(QtGui.QComboBox)
            result["dialogs"].append([[c.itemText(i) for i in range(c.count())] for c in combos])
            spins = w.findChildren(QtGui.QSpinBox)
            result.setdefault("trials_offered", []).extend(s.value() for s in spins)
            choice = grippers.pop(0) if grippers else ""
            if choice:
                combos[0].setCurrentText(choice)
            for s in spins:
                s.setValue(4)  # four simulated picks: the console test's --trials 4
            w.accept()

    timer = QtCore.QTimer()
    timer.timeout.connect(answer_dialogs)
    timer.start(100)
    loader = importlib.machinery.SourceFileLoader("gafd_macro", os.environ["CHECK_MACRO"])
    macro = importlib.util.module_from_spec(importlib.util.spec_from_loader("gafd_macro", loader))
    loader.exec_module(macro)  # importing must not start a run
    doc = App.newDocument("gui_test")
    ball = doc.addObject("Part::Feature", "ball")
    ball.Shape = Part.read(os.environ["CHECK_PART"])
    doc.recompute()
    for _ in range(2):
        Gui.Selection.clearSelection()
        Gui.Selection.addSelection(ball)
        macro.gui_main()
    objects = []
    for o in doc.Objects:
        entry = {"label": o.Label, "type": o.TypeId, "parents": [p.Label for p in o.InList]}
        if o.TypeId == "Part::Feature":
            entry.update(valid=o.Shape.isValid(), solids=len(o.Shape.Solids), volume=o.Shape.Volume,
                         visible=o.ViewObject.Visibility)
        objects.append(entry)
    result["objects"] = objects
    # what the user sees: the selection, the view, and a screenshot of it
    result["selection"] = [o.Label for o in Gui.Selection.getSelection()]
    view = Gui.ActiveDocument.ActiveView
    result["view_direction"] = list(view.getViewDirection())
    result["transparency"] = {o.Label: o.ViewObject.Transparency for o in doc.Objects if o.TypeId == "Part::Feature"}
    view.saveImage(os.environ["CHECK_SHOT"], 800, 600, "White")
except Exception:
    result["error"] = traceback.format_exc()
finally:
    with open(os.environ["CHECK_RESULT"], "w") as f:
        json.dump(result, f)
    os._exit(0)  # the GUI would otherwise wait for its user
'''


def run_under_xvfb(cmd: list[str], env: dict, cwd: Path, timeout: float) -> subprocess.CompletedProcess:
    """``cmd`` on a virtual X display of its own (xvfb-run picks a free one and stops its server
    when ``cmd`` ends); on a timeout the whole process group goes, the X server with it."""
    proc = subprocess.Popen([XVFB_RUN, "-a", "-s", "-screen 0 1280x1024x24", *cmd], env=env, cwd=cwd,
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            errors="replace", start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def screenshot_regions(path: Path):
    """The screenshot's pixels: (non-white fraction, part-coloured mask, finger-coloured mask).
    The part is drawn orange (PART_RGB); the selected fingers in FreeCAD's selection green, or
    in their own blue and teal."""
    from PIL import Image

    rgb = np.asarray(Image.open(path).convert("RGB")).astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    background = (r > 245) & (g > 245) & (b > 245)
    part = (r > g + 15) & (g > b + 30)  # orange, lit or shaded
    finger = ((g > r + 40) & (g >= b - 10)) | ((b > r + 60) & (b > g + 10))  # green / teal / blue
    return float(np.mean(~background)), part, finger


@pytest.mark.skipif(FREECAD_GUI is None or XVFB_RUN is None,
                    reason="no FreeCAD GUI ('freecad') or no xvfb-run on PATH (Debian packages freecad, xvfb)")
@needs_gafd
def test_gui_mode_reports_errors_and_imports_the_result(tmp_path):
    driver = tmp_path / "drive_gui.FCMacro"
    driver.write_text(GUI_DRIVER)
    result_file, shot = tmp_path / "result.json", tmp_path / "view.png"
    env = macro_env(tmp_path)
    env.pop("QT_QPA_PLATFORM", None)
    env.update(QTWEBENGINE_DISABLE_SANDBOX="1", CHECK_MACRO=str(MACRO), CHECK_PART=str(BALL),
               CHECK_RESULT=str(result_file), CHECK_SHOT=str(shot))
    r = run_under_xvfb([FREECAD_GUI, str(driver)], env, tmp_path, timeout=900)
    assert result_file.exists(), f"FreeCAD's GUI did not start under Xvfb (exit code {r.returncode}): {r.stderr[-600:]}"
    result = json.loads(result_file.read_text())
    assert "error" not in result, result.get("error")

    # the options dialog offers gafd-cad's gripper templates, the materials and grasp types
    listed = sorted(subprocess.run([GAFD_CAD, "--list-grippers"], capture_output=True, text=True,
                                   check=True).stdout.split())
    assert len(result["dialogs"]) == 2
    gripper_items, finger_items, part_items, grasp_items = result["dialogs"][0]
    assert sorted(gripper_items) == listed
    assert "rubber" in finger_items and "abs" in part_items
    assert grasp_items == ["auto", "external", "internal"]
    # the dialog offers gafd-cad's own number of simulated picks first, and remembers the last
    assert result["trials_offered"] == [TRIALS_DEFAULT, 4]

    # run 1: gafd-cad's error line reaches the user in a message box
    assert len(result["messages"]) == 1
    assert "gafd-cad: error:" in result["messages"][0] and "no_such_gripper" in result["messages"][0]
    assert "exit code 5" in result["messages"][0]

    # run 2: one group with the two fingers and the assembly at the grasp pose
    objects = result["objects"]
    groups = [o for o in objects if o["type"] == "App::DocumentObjectGroup"]
    assert len(groups) == 1 and groups[0]["label"].startswith("gafd fingers GS-")
    group = groups[0]["label"]
    loose = [o for o in objects if o["label"] in ("finger_1", "finger_2")]
    assert len(loose) == 2
    for f in loose:
        assert f["parents"] == [group] and f["valid"] and f["solids"] == 1 and f["volume"] > 100
    assembly = [o for o in objects if o["type"] == "App::Part"]
    assert len(assembly) == 1 and assembly[0]["parents"] == [group]
    posed = sorted(o["label"] for o in objects if o["parents"] == [assembly[0]["label"]]
                   and o["type"] == "Part::Feature")
    assert posed == sorted(f"{n} (grasp pose)" for n in
                           ("workpiece", "finger_1", "finger_2", "jaw_1", "jaw_2", "housing"))
    assert "Traceback" not in r.stdout + r.stderr
    # the run verified the design with the picks asked for in the dialog
    kept = list(tmp_path.glob("gafd_*/out/report.json"))
    assert len(kept) == 1, kept
    assert json.loads(kept[0].read_text())["verification"]["trials"] == 4

    # the view after the run: isometric, the gripper see-through, the new fingers selected
    assert np.allclose(np.abs(result["view_direction"]), 1 / np.sqrt(3), atol=1e-3), result["view_direction"]
    seen = result["transparency"]
    assert all(seen[f"{n} (grasp pose)"] >= 50 for n in ("jaw_1", "jaw_2", "housing"))
    assert all(seen[f"{n} (grasp pose)"] == 0 for n in ("workpiece", "finger_1", "finger_2"))
    assert sorted(result["selection"]) == ["finger_1 (grasp pose)", "finger_2 (grasp pose)"]
    assert [o["visible"] for o in loose] == [False, False]  # the loose fingers sit at the origin
    # the screenshot shows the part with a finger on either side of it, filling the view
    filled, part, finger = screenshot_regions(shot)
    assert filled > 0.15, filled
    assert part.sum() > 0.05 * part.size, part.sum()
    cols = np.nonzero(part.any(axis=0))[0]
    left, right = cols.min(), cols.max()
    assert finger[:, :left].sum() > 0.005 * finger.size and finger[:, right + 1:].sum() > 0.005 * finger.size
