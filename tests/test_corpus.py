"""Every real STEP file of ../shared/corpus (17 files from CATIA, NX, SolidWorks, Pro/E,
Onshape and OCC exporters) ends with fingers, or one line of reason and a documented exit
code; never a traceback.  Skips when the corpus folder is absent (a user's clone has no
../shared)."""

from __future__ import annotations

import csv
import json

import pytest
from conftest import CORPUS, corpus_files, run_cli

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not corpus_files(), reason=f"no STEP corpus at {CORPUS} (set GAFD_CORPUS)")]

#: every corpus file is a usable solid, so a run on it designs or says why the grasp or the gripper
#: cannot: exit 3 or 4 (an unreadable or unusable part) would be gafd-cad's fault here (the camera
#: mount's exit 4, "finger_1.stl is not watertight", passed a looser set of codes unnoticed)
REFUSALS = {6, 7, 8, 10}


@pytest.mark.parametrize("path", corpus_files(), ids=lambda p: p.name)
def test_corpus_file_gives_fingers_or_one_line_of_reason(path, tmp_path):
    from gafd_cad.occ import build, step, topo
    from gafd_cad.output.export import stl_is_watertight

    out = tmp_path / "out"
    r = run_cli(path, "-o", out, "--no-verify")
    assert "Traceback" not in r.stderr
    assert r.returncode in {0} | REFUSALS, r.stderr
    if r.returncode != 0:
        assert len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert not out.exists()
        return
    rows = list(csv.DictReader((out / "grasps.csv").open()))
    rep = json.loads((out / "report.json").read_text())
    assert len(rows) == len(rep["grasps"]) >= 1
    eps = [float(x["epsilon"]) for x in rows]
    assert eps == sorted(eps, reverse=True) and eps[-1] > 0
    assert rep["clash"]["verdict"] == "clear"
    parts = dict(step.read_step_names(out / "assembly.step"))
    for f in rep["design"]["fingers"]:
        solids = topo.subshapes(step.read_step(out / f["file"]).shape, "solid")
        assert len(solids) == 1 and topo.is_valid(solids[0])
        assert stl_is_watertight(out / f["stl"])[0]
        assert build.common_volume(parts[f["name"]], parts["workpiece"]) < 0.01
