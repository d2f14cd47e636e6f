"""The verification stage: its physics against hand calculations, that it tells good fingers from
weak ones, that cavities survive the collision geometry, its outputs and its bad inputs."""

from __future__ import annotations

import json
import re
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import CORPUS, PARTS, one_line_error, run_cli
from simparts import box_grasp

from gafd_cad.verify import outputs, scene, trial
from gafd_cad.verify.handcheck import grip_force
from gafd_cad.verify.stage import VerifyOptions, geometry
from gafd_cad.verify.verdict import wilson_lower

mujoco = pytest.importorskip("mujoco")


def _pick(inp, force, tips_as="hfield"):
    part, fingers = geometry(inp, 0.2, 0.5, (0.0, 0.0), tips_as=tips_as)
    s = scene.SimSettings(tips_as=tips_as)
    sc = scene.build(inp, part, fingers, s, force)
    return trial.Pick(sc.model(), trial.PickSpec.of(inp), s, force)


def test_a_full_arena_makes_the_verdict_inconclusive():
    """Once its arena is full MuJoCo drops contacts and goes on, so the outcome is not physics (the
    corpus machined block's picks made 18,000 contacts and overflowed 256 MB): a pick counts the
    steps it overflowed and the verdict says its figures cannot be trusted; where MuJoCo stops
    instead (its stack in the arena), one line names it, not a traceback."""
    from gafd_cad.errors import GeometryError
    from gafd_cad.verify.stage import VerifyOptions, verify

    inp = box_grasp(size=(20.0, 100.0, 40.0), tip=(60.0, 30.0), mu=0.5)  # wide pads flat on the box: many contacts
    opts = VerifyOptions(trials=0, refine_trials=0, margins=False, grip_force_n=3.0, reuse=False, workers=1)
    ok = verify(inp, opts)
    assert ok.summary["arena_full"] == 0 and ok.trials[0].overflow == 0 and "arena" not in ok.summary["inconclusive_reason"]
    assert ok.summary["verdict"] in ("pass", "fail")
    assert ok.summary["fidelity"]["tips_switched"] is None
    full = verify(inp, replace(opts, settings=scene.SimSettings(tips_as="hfield", arena_mb=1)))
    assert full.trials[0].overflow > 0 and full.summary["arena_full"] == 1 and full.summary["verdict"] == "inconclusive"
    assert "1 MB arena was full in 1 simulated pick" in full.summary["inconclusive_reason"]
    assert "--sim-tips cells" in full.summary["inconclusive_reason"]
    assert full.summary["fidelity"]["tips_switched"] is None  # the user asked for height fields
    # at 2 MB the part is held, on contacts dropped while closing: every ramp starts from that hold, so every
    # break-away figure is flagged (at 3 MB none overflows and the pads let the box go at 1.4-6.6 N)
    ramps = verify(inp, replace(opts, margins=True, workers=2, settings=scene.SimSettings(tips_as="hfield", arena_mb=2)))
    m = ramps.summary["margins"]
    assert ramps.summary["nominal"] in ("success", "slipped") and m["held"], ramps.summary["nominal"]
    assert sorted(m["arena_full"]) == sorted(f"{k} {s}{a}" for k in ("force", "torque") for s in "+-" for a in "xyz")
    assert "MuJoCo's arena was full in the break-away ramp(s) force +x, force -x" in " ".join(outputs.lines(ramps.summary))
    assert outputs._svg_margins(m).count("(arena full)") == 12  # every bar of the margins chart says so
    # left to the stage (tips "auto"), it tries the tips as exact cells itself; on these wide pads the cells make
    # more contacts than the height fields (at 2 MB both overflow), so the height fields' picks stand, and it says so;
    # the pick its contact budget stopped runs again to its end without it: the same pick as the user's own hfield's
    tried = verify(inp, replace(opts, settings=scene.SimSettings(arena_mb=2, contact_budget=20)))
    switch = tried.summary["fidelity"]["tips_switched"]
    assert switch["first_overflow"] == 0 and switch["arena_full"] == 1 and switch["cells_arena_full"] == 1, switch
    assert switch["kept"] == "hfield" and switch["rerun_without_budget"] == 1
    assert tried.summary["settings"]["tips_as"] == "hfield" and tried.summary["verdict"] == "inconclusive"
    assert tried.summary["settings"]["contact_budget"] is None
    assert (tried.trials[0].outcome, tried.trials[0].overflow) == (ramps.trials[0].outcome, ramps.trials[0].overflow)
    assert "first in pick 0, and as exact cells they filled it in 1 pick(s); so the height fields' picks stand, those " \
           "that passed the budget run again without it: the arena was full in 1 pick(s)" in " ".join(outputs.lines(tried.summary))
    assert "with the tips as exact cells they overflowed it in 1 pick" in tried.summary["inconclusive_reason"]
    with pytest.raises(GeometryError, match=r"MuJoCo crashed .* stops \(mj_stackAlloc: out of memory.* 0.1 MB arena"):
        verify(inp, replace(opts, settings=scene.SimSettings(arena_mb=0.1)))


def test_a_pick_past_the_contact_budget_stops_there_and_the_stage_simulates_the_tips_as_cells():
    """Each step's cost grows with the contacts' square (the corpus ring's tips made 1,337 contacts in
    a displaced pick's shake, 0.16 s a step, for 10 minutes before they filled the 256 MB arena):
    a height-field pick whose contacts pass the settings' budget stops at that step and counts as
    overflowed, so the stage (tips "auto") simulates the tips as exact cells, without the budget;
    a user's own choice of tips runs without it."""
    from gafd_cad.verify.stage import VerifyOptions, verify

    inp = box_grasp(size=(20.0, 100.0, 40.0), tip=(60.0, 30.0), mu=0.5)  # wide pads flat on the box: many contacts
    part, fingers = geometry(inp, 0.2, 0.5, (0.0, 0.0), tips_as="hfield")
    s = scene.SimSettings(tips_as="hfield", contact_budget=20)
    pick = trial.Pick(scene.build(inp, part, fingers, s, 3.0).model(), trial.PickSpec.of(inp), s, 3.0)
    r = pick.run(0, trial.PoseError(0.0, 0.0, 0.0))
    sched = pick._schedule()
    assert pick.halted and r.overflow == 1 and pick.d.ncon > 20, (pick.halted, r.overflow, pick.d.ncon)
    assert sched[0] < pick.d.time < sched[3], (pick.d.time, sched)  # stopped while closing or lifting, not run on
    free = trial.Pick(pick.m, pick.inp, replace(s, contact_budget=None), 3.0)
    assert free.run(0, trial.PoseError(0.0, 0.0, 0.0)).overflow == 0 and not free.halted
    assert free.d.time > sched[4]  # the same pick without the budget runs to its end
    assert replace(s, tips_as="hfield").resolved(False).contact_budget is None  # --sim-tips hfield: no budget
    assert scene.SimSettings(contact_budget=20).resolved(False).contact_budget == 20  # auto: height fields with it
    opts = VerifyOptions(trials=0, refine_trials=0, margins=False, grip_force_n=3.0, reuse=False, workers=1,
                         settings=scene.SimSettings(contact_budget=20))
    v = verify(inp, opts)
    switch = v.summary["fidelity"]["tips_switched"]
    assert switch["first_overflow"] == 0 and switch["contact_budget"] == 20 and switch["kept"] == "cells", switch
    assert v.summary["settings"]["tips_as"] == "cells" and v.summary["settings"]["contact_budget"] is None
    assert v.summary["arena_full"] == 0 and v.trials[0].overflow == 0
    assert "filled MuJoCo's arena, or made more than 20 contacts, in 1 pick(s)" in " ".join(outputs.lines(v.summary))


def test_a_cached_pick_that_stops_the_pool_stops_it_once_the_picks_before_it_are_in():
    """pool.simulate's stop: a cached trial after one still to simulate stops the pool as soon as
    that one is in, not after every other pick has run (the tips' switch to cells starts then)."""
    from gafd_cad.verify import memo
    from gafd_cad.verify.pool import simulate
    from gafd_cad.verify.stage import VerifyOptions, _scene
    from gafd_cad.verify.trial import PickSpec, PoseError

    inp = box_grasp()
    opts = VerifyOptions(trials=0, refine_trials=0, margins=False, reuse=False).resolved(inp.grooved)
    spec = PickSpec.of(inp)
    sc, _, _ = _scene(inp, opts, 3.0, spec, None)
    jobs = [(i, PoseError(0.1 * i, 0.0, 0.0)) for i in range(8)]
    store = memo.Store(None)  # in memory
    simulate(sc, spec, opts.settings, 3.0, 1, jobs[1:2], [], store)  # trial 1 kept, as an earlier verify would
    res, breaks, ran = simulate(sc, spec, opts.settings, 3.0, 1, jobs, [], store, stop=lambda r: r.index == 1)
    assert res[0] is not None and res[1] is not None and res[1].index == 1 and breaks == []
    # trial 0 simulated, then trial 1 from the store stops it: the rest dropped (any already running thrown away)
    assert ran == 1 and all(r is None for r in res[2:]), (ran, [r is None for r in res])


MACHINED_BLOCK = CORPUS / "trimesh__featuretype.STEP"


@pytest.mark.slow
@pytest.mark.skipif(not MACHINED_BLOCK.is_file(), reason=f"no {MACHINED_BLOCK.name} in the corpus at {CORPUS}")
def test_tips_whose_height_fields_fill_the_arena_are_simulated_as_cells(tmp_path):
    """The corpus machined block: a flat face of the part lies across finger_2's fine height field,
    50 contacts a part cell, 16,000 in all, and MuJoCo's 256 MB arena is full, so the stage
    simulates the tips as exact cells instead (the nominal pick first, before the rest run on the
    height fields), says so, and the verdict no longer rests on dropped contacts."""
    out = tmp_path / "out"
    r = run_cli(MACHINED_BLOCK, "-o", out, "--trials", "0")
    assert r.returncode == 0, r.stderr
    v = json.loads((out / "verification.json").read_text())
    switch = v["fidelity"]["tips_switched"]
    assert switch["first_overflow"] == 0 and switch["arena_full"] == 1 and switch["cells_arena_full"] == 0, switch
    assert switch["kept"] == "cells"
    assert v["settings"]["tips_as"] == "cells" and v["arena_full"] == 0 and v["trials"] == 0
    assert v["nominal"] != "unstable" and "arena" not in v["inconclusive_reason"]
    assert "<hfield" not in (out / "sim" / "scene.xml").read_text()  # the scene a user opens is the one simulated
    assert "their height fields filled MuJoCo's arena, or made more than 1000 contacts, in 1 pick(s), so the picks " \
           "were simulated with them as exact cells" in r.stdout
    assert "tips as cells" in (out / "report.html").read_text()


@pytest.mark.parametrize("tips_as", ["hfield", "cells"])
def test_pads_at_the_centre_of_mass_slip_at_weight_over_two_mu(tips_as):
    """Hand physics: two flat pads hold a box by friction alone until 2 mu F < m g, with the
    fingertips as height fields (the default) or as exact convex cells (native CCD)."""
    inp = box_grasp(mu=0.5)
    expect = inp.weight_n / (2 * inp.mu)
    pick = _pick(inp, 2.5 * expect, tips_as)
    found = pick.grip_ramp(2.5 * expect, 0.2 * expect)
    assert abs(found / expect - 1) < 0.10, (found, expect)


def test_small_tips_off_the_centre_of_mass_turn_at_the_torsional_threshold():
    """Held 20 mm off its centre of mass by small tips, the weight's torque about the closing
    axis must be carried by torsional friction: per contact (f/mu N)^2 + (tau/(mu gamma N))^2 = 1,
    so it turns below N = (m g / 2 mu) sqrt(1 + (d / gamma)^2)."""
    d, gamma = 20.0, 5.0
    inp = box_grasp(contact_y=d, tip=(2.0, 2.0), torsion_lever_mm=gamma, mu=0.5)
    expect = inp.weight_n / (2 * inp.mu) * np.sqrt(1 + (d / gamma) ** 2)
    pick = _pick(inp, 2.5 * expect)
    found = pick.grip_ramp(2.5 * expect, 0.2 * expect)
    assert abs(found / expect - 1) < 0.10, (found, expect)


def test_grip_force_stays_at_its_setting_through_the_hold_and_shake():
    inp = box_grasp()
    pick = _pick(inp, 3.0)
    r = pick.run(0, trial.PoseError(0.0, 0.0, 0.0))
    assert r.outcome == "success", r
    assert abs(r.grip_force_n / 3.0 - 1) < 0.05 and r.grip_force_spread < 0.05, r
    assert r.rise_mm > 95.0 and r.slip_mm < 2.0


def test_the_stage_grips_with_the_most_any_check_asks_within_the_template():
    """The template's minimum, the payload check's force and the shake's: the most of them, capped
    at the template's maximum; ``--grip-force`` over all of them."""
    inp = box_grasp(grip_force_n=3.0)  # no contact normals: no shake force
    opts = VerifyOptions().resolved(False)
    assert grip_force(inp, opts) == (3.0, None)
    assert grip_force(replace(inp, payload_force_n=12.5), opts)[0] == 12.5
    assert grip_force(replace(inp, payload_force_n=80.0), opts)[0] == 30.0  # the maximum, 10 x 3 N
    assert grip_force(inp, replace(opts, grip_force_n=7.0))[0] == 7.0
    s = scene.SimSettings().halved()
    assert s.timestep_s == pytest.approx(0.00025) and s.solref == pytest.approx((0.0005, 1.0))


def test_the_shake_sorts_grips_by_hand_physics():
    """Pads at the centre of mass, shaken 2 g peak along the vertical: friction 2 mu F must carry
    up to 3 m g.  Above 3 x m g / (2 mu) the part holds; at 2.3 x it slides in the hand in the
    shake's peaks but stays (slipped); at 1.5 x it slides out of the hand (dropped)."""
    inp = box_grasp(mu=0.5)
    thr = inp.weight_n / (2 * inp.mu)
    got = {k: _pick(inp, k * thr).run(0, trial.PoseError(0.0, 0.0, 0.0)) for k in (3.2, 2.3, 1.5)}
    assert got[3.2].outcome == "success" and got[3.2].slip_mm < 1.0, got[3.2]
    assert got[2.3].outcome == "slipped" and 2.0 < got[2.3].slip_mm < 20.0, got[2.3]
    assert got[1.5].outcome == "dropped", got[1.5]


def test_too_little_grip_drops_the_part():
    inp = box_grasp()
    force = 0.5 * inp.weight_n / (2 * inp.mu)
    r = _pick(inp, force).run(0, trial.PoseError(0.0, 0.0, 0.0))
    assert r.outcome in ("dropped", "slipped", "not_lifted"), r


def test_wilson_lower_bound():
    assert wilson_lower(50, 50) == pytest.approx(0.92865, abs=1e-4)  # 50/50: z^2 / (n + z^2) below 1
    assert wilson_lower(0, 10) == 0.0
    assert wilson_lower(25, 50) == pytest.approx(0.3664, abs=1e-3)


# --------------------------------------------------------------------------- the shipped parts
def test_lamp_cap_run_writes_a_verification(cap_run):
    out, rep, r = cap_run
    v = rep["verification"]
    assert v["trials"] >= 50 and len(json.loads((out / "verification.json").read_text())["trial_results"]) == v["trials"] + 1
    assert 0.0 <= v["wilson_lower_95"] <= v["success_rate"] <= 1.0
    assert v["verdict"] in ("pass", "fail", "inconclusive")
    assert set(v["margins"]["force_n"]) == {"+x", "-x", "+y", "-y", "+z", "-z"}
    assert set(v["margins"]["torque_n_m"]) == {"+x", "-x", "+y", "-y", "+z", "-z"}
    assert v["margins"]["arena_full"] == [] and v["arena_full"] == 0  # no figure rests on dropped contacts
    f = v["fidelity"]
    assert f["shortfall_mm"] is not None and f["penetration_mm"] >= 0.0
    # each finger's collision geometry at the designed contacts: within the bound where the B-rep touches
    assert {"finger_1", "finger_2"} <= set(f["overlap_at_contacts_mm"])
    assert all(0.0 <= x <= f["max_shortfall_mm"] for x in f["overlap_at_contacts_mm"].values()), f
    assert re.search(r"verify +(PASS|FAIL|INCONCLUSIVE): \d+/50 picks held", r.stdout), r.stdout
    assert "Verification in simulation" in (out / "report.html").read_text()
    # the model a user opens: MuJoCo loads it from the folder and steps it
    m = mujoco.MjModel.from_xml_path(str(out / "sim" / "scene.xml"))
    d = mujoco.MjData(m)
    z0 = d.xpos[m.body("part").id][2]
    for _ in range(200):
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos)) and abs(d.xpos[m.body("part").id][2] - z0) < 1e-3  # it rests on the table


def test_designed_fingers_pass_and_weak_pads_fail(ball_run, tmp_path):
    """The stage discriminates: the ball's designed fingers at the template's force pass; flat pads at
    the same contacts with a grip too small for the ball's weight drop it (a brass ball of the same
    shape, 16 g: a 2 g ball's threshold, 16 mN, would be below what a jaw's servo moves in time)."""
    _, rep, _ = ball_run
    assert rep["verification"]["verdict"] == "pass", rep["verification"]
    out = tmp_path / "pads"
    brass = 1970.7e-9 * 8500 * 9.81  # N: the ball's volume (mm3) in brass
    weak = brass / (2 * 0.65) * 0.3
    r = run_cli(PARTS / "ping_pong_ball.step", "-o", out, "--method", "pads", "--grip-force", f"{weak:.6f}",
                "--part-material", "brass", "--trials", "4", "--no-html")
    assert r.returncode == 0, r.stderr
    v = json.loads((out / "report.json").read_text())["verification"]
    assert v["verdict"] == "fail" and v["successes"] == 0, v
    assert v["failures"]["dropped"] + v["failures"]["slipped"] + v["failures"]["not_lifted"] == v["trials"]


def _probe_clear(xml_path, centre_world, radius, geoms):
    """The smallest distance from a probe sphere to any of ``geoms`` (collision geoms only)."""
    xml = xml_path.read_text().replace(
        "<worldbody>", f'<worldbody><body name="probe" pos="{" ".join(map(str, centre_world))}">'
                       f'<geom name="probe" type="sphere" size="{radius}" contype="0" conaffinity="0"/></body>', 1)
    m = mujoco.MjModel.from_xml_string(xml, {f"meshes/{p.name}": p.read_bytes()
                                             for p in (xml_path.parent / "meshes").iterdir()})
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    probe = m.geom("probe").id
    best = np.inf
    for g in range(m.ngeom):
        name = m.geom(g).name
        if any(name.startswith(p) for p in geoms) and m.geom_contype[g] & 1:  # what the hand and the part collide with (not the support hull, not visuals)
            best = min(best, mujoco.mj_geomDistance(m, d, probe, g, 0.05, None))
    return best


def _c2w(p):
    return np.array([p[0], -p[1], -p[2]]) * 1e-3


def test_cavities_survive_the_collision_geometry(cap_run, ball_run):
    """A probe in the lamp cap's cavity (away from the fingers) touches no part geometry; a probe
    inside the ball's imprint on a fingertip touches no finger geometry (hulls would fill both)."""
    from scipy.spatial import Delaunay

    from gafd_cad.meshquery import MeshQuery
    from gafd_cad.occ import mesh, topo
    from gafd_cad.verify.inputs import from_folder

    out, _, _ = cap_run
    inp = from_folder(out)
    V, F = mesh.shape_mesh(inp.part_solid, 0.1)
    part, hull = MeshQuery(V, F), Delaunay(V[np.unique(F)])
    lo, hi = topo.bbox(inp.part_solid)
    g = np.stack(np.meshgrid(*[np.linspace(a, b, 14) for a, b in zip(lo, hi)]), -1).reshape(-1, 3)
    fingers = [MeshQuery(*mesh.shape_mesh(f.solid, 0.1)) for f in inp.fingers]
    # in the cavity: inside the part's hull (a hull decomposition would fill it), outside the part,
    # and the farthest there from the part and the fingers
    cand = g[(hull.find_simplex(g) >= 0) & ~part.contains(g)]
    clear = np.min([part.distances(cand, 50.0)] + [f.distances(cand, 50.0) for f in fingers], axis=0)
    assert clear.max() > 3.0
    p = cand[int(np.argmax(clear))]
    assert _probe_clear(out / "sim" / "scene.xml", _c2w(p), 0.001, ["part_", "finger_"]) > 0.0
    out, _, _ = ball_run
    inp = from_folder(out)
    tip = inp.fingers[0].tips[0]
    # 1.5 mm inside the ball from the contact: inside the imprint, where the ball's material is
    centre = inp.com_C
    contact = np.asarray(tip.contact, float)
    p = contact + (centre - contact) / np.linalg.norm(centre - contact) * 1.5
    assert _probe_clear(out / "sim" / "scene.xml", _c2w(p), 0.0005, ["finger_"]) > 0.0


# --------------------------------------------------------------------------- gafd-cad verify OUT
@pytest.fixture(scope="module")
def verified(ball_run, tmp_path_factory):
    src, _, _ = ball_run
    out = tmp_path_factory.mktemp("verify") / "ball"
    shutil.copytree(src, out)
    return out


def test_verify_subcommand_reuses_the_cached_geometry_and_picks(verified):
    first = {t["index"]: t for t in json.loads((verified / "verification.json").read_text())["trial_results"]}
    r = run_cli("verify", verified, "--trials", "4", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["trials"] == 4 and all(b["cached"] for b in s["fidelity"]["bodies"]), s["fidelity"]["bodies"]
    # the first 4 seeded errors are the design run's first 4: every pick and ramp comes from it
    assert s["simulated"] == 0 and s["reused"] == 5 + 12, s
    # simulated again, they come out the same: the runs are deterministic, reusing them is sound
    r = run_cli("verify", verified, "--trials", "4", "--json", "--fresh")
    assert r.returncode == 0, r.stderr
    s2 = json.loads(r.stdout)
    assert s2["simulated"] == 5 + 12 and s2["reused"] == 0, s2
    again = json.loads((verified / "verification.json").read_text())["trial_results"]
    assert [(t["outcome"], t["slip_mm"], t["rise_mm"]) for t in again] == \
        [(first[t["index"]]["outcome"], first[t["index"]]["slip_mm"], first[t["index"]]["rise_mm"]) for t in again]
    assert s2["margins"] == s["margins"]
    rep = json.loads((verified / "report.json").read_text())
    assert rep["verification"]["trials"] == 4
    assert json.loads((verified / "verification.json").read_text())["trials"] == 4
    assert (verified / "report.html").read_text().count("Verification in simulation") == 1


def test_verify_a_folder_with_no_design(tmp_path):
    out = tmp_path / "empty"
    out.mkdir()
    one_line_error(run_cli("verify", out), 3, r"holds no finished design .*params\.yaml", out)


def test_verify_a_corrupt_scene(verified, tmp_path):
    out = tmp_path / "corrupt"
    shutil.copytree(verified, out)
    (out / "sim" / "scene.xml").write_text("<mujoco><worldbody><geom type='nonsense'/></worldbody>")
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    r = run_cli("verify", out, "--use-scene")
    assert r.returncode == 5, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "scene.xml is not a MuJoCo model" in lines[0] and "Traceback" not in r.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before  # nothing half-written
    assert not list(out.glob(".verify-*"))


def test_an_older_scene_keeps_the_timestep_it_was_written_with(verified, tmp_path):
    """A pick.json from before the grooves' own timestep has no groove_timestep_s: --use-scene runs its
    scene at the timestep written there, grooved tips or not (the default would have said 0.125 ms)."""
    from gafd_cad.verify.folder import load_scene

    out = tmp_path / "older"
    shutil.copytree(verified, out)
    doc = json.loads((out / "sim" / "pick.json").read_text())
    doc["settings"].pop("groove_timestep_s", None)
    (out / "sim" / "pick.json").write_text(json.dumps(doc))
    _, _, _, s = load_scene(out)
    assert s.groove_timestep_s is None
    for grooved in (False, True):
        assert s.resolved(grooved).timestep_s == pytest.approx(doc["settings"]["timestep_s"])
        assert s.resolved(grooved).solref[0] == pytest.approx(doc["settings"]["solref"][0])


def test_verify_a_part_too_heavy_for_the_gripper(verified, tmp_path):
    out = tmp_path / "heavy"
    shutil.copytree(verified, out)
    params = yaml.safe_load((out / "params.yaml").read_text())
    g = yaml.safe_load(open(params["gripper"]["file"]).read())
    g["max_payload_kg"] = 0.0005  # the ball weighs 2 g
    (tmp_path / "tiny.yaml").write_text(yaml.safe_dump(g))
    params["gripper"]["file"] = str(tmp_path / "tiny.yaml")
    (out / "params.yaml").write_text(yaml.safe_dump(params))
    before = (out / "verification.json").read_bytes()
    r = run_cli("verify", out)
    assert r.returncode == 8, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and re.search(r"weighs .* more than the 0.0005 kg payload", lines[0]), r.stderr
    assert (out / "verification.json").read_bytes() == before


def test_require_verified_moves_on_and_says_why(tmp_path):
    """A grip far too small for any set: every clash-free design fails its verification, exit 11."""
    out = tmp_path / "o"
    r = run_cli(PARTS / "ping_pong_ball.step", "-o", out, "--require-verified", "--grip-force", "0.001",
                "--trials", "2", "--max-attempts", "2", "--no-html")
    one_line_error(r, 11, r"pass the verification; 2 were clash-free but failed it", out)


def test_verify_a_folder_whose_files_do_not_fit(verified, tmp_path):
    """params.yaml without its layout (a hand edit gone wrong): one line, exit 5, nothing written."""
    out = tmp_path / "damaged"
    shutil.copytree(verified, out)
    params = yaml.safe_load((out / "params.yaml").read_text())
    del params["layout"]
    (out / "params.yaml").write_text(yaml.safe_dump(params))
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    r = run_cli("verify", out)
    assert r.returncode == 5, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "do not fit together" in lines[0] and "Traceback" not in r.stderr, r.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


def test_require_verified_without_verification_is_refused(tmp_path):
    out = tmp_path / "o"
    r = run_cli(PARTS / "ping_pong_ball.step", "-o", out, "--require-verified", "--no-verify")
    one_line_error(r, 2, r"--require-verified needs the verification that --no-verify skips", out)


def _children(pid: int) -> set[int]:
    out = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out |= {int(c) for c in (task / "children").read_text().split()}
        except OSError:
            pass
    return out


def _workers(pid: int) -> set[int]:
    """The children forked from ``pid`` (pool workers share its command line; multiprocessing's
    resource tracker, say, does not)."""
    try:
        me = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return set()
    out = set()
    for k in _children(pid):
        try:
            if Path(f"/proc/{k}/cmdline").read_bytes() == me:
                out.add(k)
        except OSError:
            pass
    return out


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] not in "ZX"
    except (OSError, IndexError):
        return False


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
@pytest.mark.parametrize("sig", ["SIGKILL", "SIGTERM"])
def test_a_killed_run_leaves_no_worker(ball_run, tmp_path, sig):
    """kill -9 of a verification (the OOM killer, a CI timeout) while its process pool works: the
    workers go with it, none goes on burning a core.  SIGTERM (a service manager, ``kill``): the
    run stops within seconds (leaving the pool's map cancels the queued picks), with exit code 130
    and the folder as it was.  ``gafd-cad verify --fresh`` on a
    copy of a design: its only pool is the simulation's."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "v"
    shutil.copytree(ball_run[0], out)
    p = subprocess.Popen([sys.executable, "-m", "gafd_cad", "verify", str(out), "--trials", "40", "--fresh", "-q"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline, kids = time.monotonic() + 300, set()
        while time.monotonic() < deadline and p.poll() is None and not kids:
            kids = _workers(p.pid)
            time.sleep(0.1)
        assert kids, "the verification started no worker processes"
        time.sleep(1.0)  # the simulation workers at work
        before = {f.name: f.stat().st_mtime_ns for f in out.rglob("*") if f.is_file()}
        t_sig = time.monotonic()
        p.send_signal(getattr(signal, sig))
        p.wait(timeout=60)
        if sig == "SIGTERM":
            # it stops within seconds; had it gone on with the 40 picks it would take 20 picks a worker
            # (about 1.2 s each on the ball, quiet): the bound leaves room for a loaded CI machine, where one
            # run took 6.5 s to stop
            assert time.monotonic() - t_sig < 20.0, "the verification ran on after SIGTERM"
            assert p.returncode == 130, p.returncode
            assert {f.name: f.stat().st_mtime_ns for f in out.rglob("*") if f.is_file()} == before
        end = time.monotonic() + 10
        while time.monotonic() < end and any(_alive(k) for k in kids):
            time.sleep(0.1)
        assert not any(_alive(k) for k in kids), [k for k in kids if _alive(k)]
    finally:
        if p.poll() is None:
            p.kill()


def test_a_part_that_does_not_stay_where_it_was_put_is_unstable_not_a_clash():
    """The part must rest where the design put it: one left 5 mm above the table falls before
    anything of the hand touches it, and the pick says so (``unstable``, how far it went) rather
    than blaming the fingers; on the table it stays within a fraction of a millimetre."""

    inp = box_grasp()
    still = _pick(inp, 5.0).run(0, trial.PoseError(0.0, 0.0, 0.0))
    assert still.outcome == "success" and still.alone_mm < 0.3 and still.alone_deg < 0.5, still
    fall = _pick(replace(inp, table_z_C=inp.table_z_C + 5.0), 5.0).run(0, trial.PoseError(0.0, 0.0, 0.0))
    assert fall.outcome == "unstable" and 4.5 < fall.alone_mm < 5.5, fall


def test_a_fixture_holds_the_part_until_the_fingers_close_and_still_sees_a_clash():
    """A part that does not rest as the design holds it is kept by a fixture until the fingers
    have closed (here: 5 mm above the table, it is gripped there and lifted); fingers that come
    down into it clash, pushed part or not."""
    from dataclasses import replace

    inp = replace(box_grasp(), table_z_C=box_grasp().table_z_C + 5.0, fixture=True)
    held = _pick(inp, 5.0).run(0, trial.PoseError(0.0, 0.0, 0.0))
    assert held.outcome == "success" and held.alone_mm < 0.3 and held.rise_mm > 95.0, held
    # off-centre in the fixture, the coupled jaws meet one side first; let go, it is taken to the grip
    off = _pick(inp, 5.0).run(0, trial.PoseError(1.5, -1.0, 3.0))
    assert off.outcome == "success" and off.rise_mm > 95.0 and off.alone_mm < 0.3, off
    for fixture in (True, False):  # the fingers open 3 mm less than the part is wide: they land on it
        hit = replace(box_grasp(), jaw_approach_mm=box_grasp().jaw_grasp_mm - 3.0, fixture=fixture)
        r = _pick(hit, 5.0).run(0, trial.PoseError(0.0, 0.0, 0.0))
        assert r.outcome == "clash", (fixture, r)


def test_a_friction_study_drops_what_friction_alone_held():
    """``gafd-cad verify --mu``: flat pads hold the box by friction only, so at the design's mu and a
    grip well past the shake's 3 m g / (2 mu) it holds, and frictionless the same grip lets it fall;
    the summary names the friction it ran with."""
    from gafd_cad.verify.stage import VerifyOptions, verify

    inp = box_grasp(mu=0.5)
    force = 4 * inp.weight_n / (2 * inp.mu)
    opts = VerifyOptions(trials=0, refine_trials=0, margins=False, grip_force_n=force, reuse=False, workers=1)
    held = verify(inp, opts).summary
    assert held["nominal"] == "success" and held["friction"] == {"mu": 0.5, "design_mu": 0.5, "source": "design"}
    slick = verify(inp, replace(opts, friction=0.0, margins=True)).summary
    assert slick["nominal"] in ("dropped", "not_lifted"), slick["nominal"]
    assert slick["friction"]["mu"] == 0.0 and slick["friction"]["design_mu"] == 0.5
    # a part the grip does not hold has no break-away margin (the ramps would push it about the table)
    m = slick["margins"]
    assert m["held"] is False and set(m["force_n"].values()) == {0.0} and set(m["torque_n_m"].values()) == {0.0}


def test_verify_mu_is_checked(tmp_path):
    out = tmp_path / "o"
    one_line_error(run_cli("verify", out, "--mu", "-0.2"), 2, r"--mu: expected a number >= 0", out)
    one_line_error(run_cli("verify", out, "--mu", "0", "--use-scene"), 2, r"--mu does not apply to --use-scene", out)


def test_the_design_run_verifies_the_fingers_its_step_files_hold(tmp_path):
    """The design run verifies its fingers as ``gafd-cad verify OUT`` will read them from their
    STEP files: the same collision geometry's key (the solid's signature) and mass, so a later
    verify of the folder reuses the run's geometry and picks.  On the cube the fingers in memory
    and read back differ (STEP keeps poles to about 1e-7 mm): the signature then differed."""
    from gafd_cad import cli, cliargs, pipeline
    from gafd_cad.verify.fingerprint import signature
    from gafd_cad.verify.inputs import from_design, from_folder

    out = tmp_path / "cube"
    args = cliargs.build_parser().parse_intermixed_args([str(PARTS / "cube_20.step"), "--no-verify", "--no-html",
                                                         "-q", "-o", str(out)])
    parts, args.gripper = cliargs.split_inputs(args.inputs)
    args.part = parts[0][0]
    r = pipeline.run(cli.options_from(args))
    a = from_design(r.arrangement, r.design, r.arrangement.finger_material.density_g_cm3)
    b = from_folder(out)
    assert [f.name for f in a.fingers] == [f.name for f in b.fingers] == ["finger_1", "finger_2"]
    for x, y in zip(a.fingers, b.fingers):
        assert signature(x.solid) == signature(y.solid)
        assert x.mass_kg == y.mass_kg
    assert signature(a.part_solid) == signature(b.part_solid) and a.mass_kg == b.mass_kg
