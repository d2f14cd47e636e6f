"""The one orchestrator: ``run(Options) -> Result``, used by the CLI, the FreeCAD macro (through
the CLI) and the tests.  Follows the seed's Fig. 2: data arrangement (part and materials in
parallel branches), grasp (synthesis, analysis), finger design (tips, bodies, clash check with
retry), output.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np

from . import config, contact, report
from .errors import GafdError, InputError, NoForceClosure, PayloadError, UsageError
from .grasp import synthesis
from .load import Part, load_part
from .outdir import OutputFolder, inside
from .sample import PointCloud, build_cloud, select_points, torque_length
from .tolerances import TOL, Tolerances

log = logging.getLogger(__name__)

DEFAULT_PART_MATERIAL = "abs"
#: the point cloud holds at least this many points, and this many per requested sample
CLOUD_MIN_POINTS = 10000
CLOUD_PER_SAMPLE = 4
#: contacts on surfaces facing away from the approach by more than this are not offered to the design
UNDERCUT_DEG = 20.0
#: the largest --points accepted (the cloud then holds CLOUD_PER_SAMPLE times as many points)
MAX_POINTS = 50000


@dataclass(frozen=True)
class Options:
    part: Path
    gripper: str | None = None
    out: Path | None = None
    points: int = 100
    seed: int = 0
    grasp: str = "auto"  # external | internal | auto
    finger_material: str | None = None
    part_material: str | None = None
    mu: float | None = None
    cone_edges: int = 8
    torsion_model: str = "winkler"
    deflection_mm: float | None = None
    solid: int | None = None
    top_k: int = 20
    budget: int = synthesis.DEFAULT_BUDGET
    kernel: str = "fast"
    workers: int = 0
    force: bool = False
    design: bool = True
    approach: str = "+z"  # the side the gripper comes from
    table_height_mm: float | None = None  # along the approach axis; default: the part's lowest point
    max_attempts: int = 20
    tip_width_mm: float | None = None
    tip_height_mm: float | None = None
    tip_depth_mm: float | None = None
    clearance_mm: float = 0.0
    position_error_mm: float = 1.0
    section_mm: tuple[float, float] | None = None
    gap_mm: float = 1.0
    safety_factor: float = 2.0
    acceleration_m_s2: float = 0.0
    obstacles: tuple = ()  # STEP files of fixtures or neighbouring parts, in the part's frame
    html: bool = True  # write report.html
    method: str = "gafd"  # gafd | envelope

    def out_dir(self) -> Path:
        return Path(self.out) if self.out else Path("gafd_out") / Path(self.part).stem


@dataclass
class Arrangement:
    """What the data-arrangement stage hands on."""

    part: Part
    gripper: config.Gripper
    materials: config.Materials
    finger_material: config.Material
    part_material: config.Material
    cloud: PointCloud
    contact: contact.ContactModel
    mass_g: float


@dataclass
class Result:
    report: dict
    out_dir: Path
    arrangement: Arrangement | None = None
    samples: np.ndarray | None = None
    synthesis: synthesis.Synthesis | None = None
    design: object | None = None


ProgressFactory = Callable[[str, int], Callable[[int, int], None]]


def _no_progress(label: str, total: int):
    return None


def arrange(opts: Options, tol: Tolerances = TOL) -> Arrangement:
    """Data arrangement: gripper and materials (second branch of Fig. 2), then the part."""
    gripper = config.load_gripper(opts.gripper)
    materials = config.load_materials()
    finger = materials.get(opts.finger_material or gripper.default_finger_material, "finger")
    part_mat = materials.get(opts.part_material or DEFAULT_PART_MATERIAL, "part")
    if opts.mu is None:
        materials.friction_for(finger.name, part_mat.name)  # fail early on a missing pair
    part = load_part(opts.part, solid=opts.solid, tol=tol)
    probe = max(finger.patch_radius_mm, 1.0)
    # contacts keep half the patch radius from sharp edges, less on thin parts (a 3 mm nut's rim)
    clearance = max(0.25, min(0.5 * finger.patch_radius_mm, 0.1 * float(np.min(part.size_mm))))
    size = max(CLOUD_MIN_POINTS, CLOUD_PER_SAMPLE * opts.points)
    cloud = build_cloud(part, opts.deflection_mm, probe_radius_mm=probe, edge_clearance_mm=clearance, size=size,
                        tol=tol)
    L = torque_length(cloud, part.center_of_mass_mm)
    cm = contact.choose(finger, part_mat, materials, L, mu=opts.mu, cone_edges=opts.cone_edges,
                        torsion_model=opts.torsion_model)
    mass_g = part.volume_mm3 * 1e-3 * part_mat.density_g_cm3
    return Arrangement(part, gripper, materials, finger, part_mat, cloud, cm, mass_g)


def run(opts: Options, tol: Tolerances = TOL, progress: ProgressFactory = _no_progress) -> Result:
    _check_options(opts)
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    folder = OutputFolder(opts.out_dir(), force=opts.force)
    folder.check()

    t = time.perf_counter()
    log.info("data arrangement: %s", opts.part)
    arr = arrange(opts, tol)
    timings["sample"] = time.perf_counter() - t
    log.info("part: %.1f mm3, %d faces; %s contacts, mu %g, %d contacts; cloud of %d points",
             arr.part.volume_mm3, len(arr.part.faces), arr.contact.model, arr.contact.mu, arr.contact.min_contacts,
             len(arr.cloud))

    rng = np.random.default_rng(opts.seed)
    sample_idx = select_points(arr.cloud, opts.points, rng)
    pts = arr.cloud.points[sample_idx]
    inward = -arr.cloud.normals[sample_idx]
    t = time.perf_counter()
    syn = synthesis.synthesize(pts, inward, arr.part.center_of_mass_mm, arr.contact, top_k=opts.top_k,
                               budget=opts.budget, rng=rng, grasp_filter=opts.grasp, kernel=opts.kernel,
                               workers=opts.workers, tol=tol, progress=progress("grasp sets", 0))
    timings["grasp"] = time.perf_counter() - t
    log.info("grasp: %d sets, %d force closure, %d qhull calls, %.2f s", syn.sets_considered, syn.force_closure_sets,
             syn.hulls, timings["grasp"])

    rep = build_report(opts, arr, sample_idx, syn)
    warnings = rep["warnings"]
    if syn.sampled:
        warnings.append(f"C({syn.points},{syn.k}) = {syn.sets_total} sets exceed the budget of {syn.budget}: "
                        f"{syn.sets_considered} sets were sampled uniformly")
    if not syn.ranked:
        what = "" if opts.grasp == "auto" else f" {opts.grasp}"
        raise NoForceClosure(
            f"no{what} force-closure grasp among {syn.sets_considered} sets of {syn.points} points with "
            f"{arr.contact.model.replace('_', ' ')} contacts (mu {arr.contact.mu:g}); "
            + ("try --grasp auto, " if opts.grasp != "auto" else "")
            + "more --points, or a finger material with more friction (--finger-material)")

    result = Result(rep, folder.target, arr, sample_idx, syn)
    if opts.design:
        t = time.perf_counter()
        result.design = _design_stage(opts, arr, pts, inward, sample_idx, tol, progress)
        timings["design"] = time.perf_counter() - t
    # seconds are not part of the result: they go to timings_s, which a comparison leaves aside
    for key in [k for k in syn.stats if k.endswith("_s")]:
        timings[f"grasp_{key[:-2]}"] = syn.stats[key]
    with folder as tmp:
        t = time.perf_counter()
        log.info("writing the results")
        _write_grasp_outputs(tmp, arr, sample_idx, rep)
        if result.design is not None:
            _write_design_outputs(tmp, opts, arr, result.design, rep)
        timings["export"] = time.perf_counter() - t
        if opts.html:
            t = time.perf_counter()
            timings["total"] = time.perf_counter() - t_start
            rep["timings_s"] = {k: round(v, 4) for k, v in timings.items()}
            from . import htmlreport

            htmlreport.write(inside(tmp, "report.html"), arr, sample_idx, rep, result.design)
            timings["report"] = time.perf_counter() - t
        timings["total"] = time.perf_counter() - t_start
        rep["timings_s"] = {k: round(v, 4) for k, v in timings.items()}
        report.write_json(inside(tmp, "report.json"), rep)
    return result


def _design_stage(opts: Options, arr: Arrangement, pts, inward, sample_idx, tol: Tolerances, progress):
    """Finger design (seed 3.3): the feasible ranking, the design loop, the payload check."""
    from . import design, layout, payload, pose

    cm = arr.contact
    if cm.min_contacts > 3:
        raise NoForceClosure(f"{cm.model.replace('_', ' ')} contacts need {cm.min_contacts} contacts for force closure; "
                             f"a two-jaw gripper's fingertips give 2 or 3: choose a finger material with friction "
                             f"(--finger-material) or a --mu above 0")
    if arr.mass_g / 1000.0 > arr.gripper.max_payload_kg:
        raise PayloadError(f"the part weighs {arr.mass_g / 1000:.3g} kg, more than the {arr.gripper.max_payload_kg:g} kg "
                           f"payload of the {arr.gripper.name}; choose a larger gripper")
    try:
        approach = pose.parse_direction(opts.approach)
    except ValueError as e:
        raise UsageError(f"--approach: {e}") from None
    setup = pose.default_setup(arr.cloud.mesh_nodes, approach, opts.table_height_mm)
    limit = np.sin(np.radians(tol.approach_perp_deg))

    def reachable(combos: np.ndarray) -> np.ndarray:
        """The closing axis (two contacts: their line; three: lone contact to the pair's middle,
        for some split) lies within the tolerance of the plane normal to the approach."""
        P = pts[combos]
        if combos.shape[1] == 2:
            axes = [P[:, 1] - P[:, 0]]
        else:
            axes = [P[:, k] - 0.5 * (P[:, (k + 1) % 3] + P[:, (k + 2) % 3]) for k in range(3)]
        ok = np.zeros(len(combos), dtype=bool)
        for d in axes:
            ok |= np.abs(d @ setup.approach_from) <= limit * np.linalg.norm(d, axis=1) + 1e-12
        # a fingertip coming from the approach side cannot reach far under the part: no contact on
        # a surface facing away from the approach by more than UNDERCUT_DEG
        ok &= np.all(inward[combos] @ setup.approach_from <= np.sin(np.radians(UNDERCUT_DEG)), axis=1)
        return ok

    ranked = synthesis.synthesize(pts, inward, arr.part.center_of_mass_mm, cm, top_k=opts.max_attempts,
                                  budget=opts.budget, rng=np.random.default_rng(opts.seed), grasp_filter=opts.grasp,
                                  kernel=opts.kernel, workers=opts.workers, tol=tol, mask=reachable)
    candidates = _grasp_entries(arr, sample_idx, ranked)
    if not candidates:
        raise NoForceClosure(f"no force-closure grasp has its closing axis within {tol.approach_perp_deg:g} deg of the "
                             f"plane normal to the approach {opts.approach}; try another --approach or more --points")
    dopts = layout.DesignOptions(tip_width_mm=opts.tip_width_mm, tip_height_mm=opts.tip_height_mm,
                                 tip_depth_mm=opts.tip_depth_mm, clearance_mm=opts.clearance_mm,
                                 position_error_mm=opts.position_error_mm, section_mm=opts.section_mm,
                                 gap_mm=opts.gap_mm)
    obstacles = _load_obstacles(opts.obstacles, tol)
    opts_for = None
    if opts.method == "envelope":
        from . import envelope

        nodes = arr.cloud.mesh_nodes
        candidates = envelope.candidates(nodes, setup, count=opts.max_attempts)

        def opts_for(g: dict) -> layout.DesignOptions:
            return envelope.options_for(g, nodes, setup, dopts)
    d = design.design(arr, candidates, setup, dopts, opts.max_attempts, tol, progress=progress("design attempts", 0),
                      obstacles=obstacles, opts_for=opts_for)
    pl = payload.check(arr.mass_g, cm.mu, len(d.grasp["contacts"]), arr.gripper, d.grasp["type"],
                       opts.safety_factor, opts.acceleration_m_s2)
    if not pl.ok:
        raise PayloadError(f"the {arr.gripper.name} cannot hold the part: {pl.reason}; choose a stronger gripper, a "
                           f"finger material with more friction or a lower --safety-factor")
    d.payload = pl
    d.candidates = ranked
    return d


def _load_obstacles(paths, tol: Tolerances) -> list:
    """Every solid of every ``--obstacle`` STEP file, named obstacle_1, obstacle_2 ..."""
    out = []
    for path in paths:
        from .load import check_step_file
        from .occ import step, topo

        check_step_file(Path(path))
        try:
            shape = step.read_step(Path(path)).shape
        except Exception as e:  # noqa: BLE001 - OCCT raises several types on broken files
            raise InputError(f"obstacle file {path}: {e}; export it again as STEP") from None
        solids = topo.subshapes(shape, "solid")
        if not solids:
            raise InputError(f"obstacle file {path} holds no solid; export the obstacle as a solid")
        out += solids
    return [(f"obstacle_{i + 1}", s) for i, s in enumerate(out)]


def _write_design_outputs(tmp: Path, opts: Options, arr: Arrangement, d, rep: dict) -> None:
    from dataclasses import asdict

    from . import export

    fingers = export.write_fingers(tmp, d, arr.gripper, arr.finger_material.density_g_cm3, d.grasp["id"])
    export.write_assembly(tmp, d, arr)
    doc = export.params_document(d, arr, asdict(d.options))
    export.write_params(tmp, doc)
    cdoc = export.clash_document(d, d.attempts)
    export.write_clash(tmp, cdoc)
    from . import metrics

    rep["design"] = {
        "method": opts.method,
        "grasp_id": d.grasp["id"], "attempts": len(d.attempts), "grasp_type": d.grasp["type"],
        "epsilon": d.grasp["epsilon"], "fingers": fingers,
        "finger_material": arr.finger_material.name,
        "jaw_grasp_mm": d.layout["jaw_grasp_mm"], "jaw_approach_mm": d.layout["jaw_approach_mm"],
        "standoff_mm": d.layout["standoff_mm"], "approach_from": d.setup.approach_from.tolist(),
        "table_height_mm": d.setup.table_height_mm,
        "tip_mm": dict(zip(("width", "height", "depth_in"), d.layout["tip"])),
        "section_mm": dict(zip(("thickness", "width"), d.layout["section"])),
        "candidates": {"ranked": len(d.candidates.ranked), "force_closure_sets": d.candidates.force_closure_sets},
        "files": ["finger_1.step", "finger_2.step", "assembly.step", "finger_1.stl", "finger_2.stl", "params.yaml",
                  "clash_report.json", "clash_report.md"],
    }
    rep["clash"] = {"verdict": cdoc["verdict"], "pairs": len(cdoc["pairs"]), "poses": cdoc["motion"]["poses"],
                    "step_mm": cdoc["motion"]["step_mm"],
                    "min_distance_mm": {f"{p['a']}/{p['b']}": p["min_distance_mm"] for p in cdoc["pairs"]},
                    "max_interference_mm3": max(p["max_interference_mm3"] for p in cdoc["pairs"])}
    rep["payload"] = d.payload.to_dict()
    m = metrics.evaluate(arr, d)
    m["finger_volume_mm3"] = sum(f["volume_mm3"] for f in fingers)
    m["finger_mass_g"] = sum(f["mass_g"] for f in fingers)
    m["footprint_mm2"] = sum(f["footprint_mm2"] for f in fingers)
    m["required_force_n"] = d.payload.required_force_n
    rep["design"]["metrics"] = m


def _grasp_entries(arr: Arrangement, sample_idx: np.ndarray, syn) -> list[dict]:
    cloud = arr.cloud
    out = []
    for r in syn.ranked:
        contacts = []
        for s in r.samples:
            pid = int(sample_idx[s])
            contacts.append({"point_id": pid + 1, "face_id": int(cloud.face_ids[pid]),
                             "position_mm": cloud.points[pid].tolist(), "normal": cloud.normals[pid].tolist()})
        out.append({"id": f"GS-{r.set_id}", "set_id": r.set_id, "rank": r.rank, "epsilon": r.epsilon,
                    "type": r.type, "contacts": contacts})
    return out


def _check_options(opts: Options) -> None:
    if opts.points < 2:
        raise UsageError(f"--points must be at least 2, got {opts.points}")
    if opts.points > MAX_POINTS:
        raise UsageError(f"--points {opts.points} is more than the {MAX_POINTS} gafd-cad samples; use fewer points")
    if opts.grasp not in ("auto", "external", "internal"):
        raise UsageError(f"--grasp must be external, internal or auto, got {opts.grasp!r}")
    if opts.method not in ("gafd", "envelope"):
        raise UsageError(f"--method must be gafd or envelope, got {opts.method!r}")
    if opts.top_k < 1:
        raise UsageError("--top must be at least 1")
    if opts.budget < 1:
        raise UsageError("--budget must be at least 1")


def build_report(opts: Options, arr: Arrangement, sample_idx: np.ndarray, syn: synthesis.Synthesis) -> dict:
    part, cloud, cm = arr.part, arr.cloud, arr.contact
    grasps = _grasp_entries(arr, sample_idx, syn)
    g = arr.gripper
    return {
        "schema_version": report.SCHEMA_VERSION,
        "tool": "gafd-cad",
        "versions": report.versions(),
        "output": str(opts.out_dir().resolve()),
        "part": {
            "file": str(part.file),
            "solid": part.solid_index,
            "solids_in_file": part.solid_count,
            "length_units": part.length_units[0].lower() if part.length_units else "unknown",
            "converted_from": part.converted_from,
            "volume_mm3": part.volume_mm3,
            "area_mm2": part.area_mm2,
            "material": arr.part_material.name,
            "density_g_cm3": arr.part_material.density_g_cm3,
            "mass_g": arr.mass_g,
            "bbox_mm": {"min": part.bbox_mm[0].tolist(), "max": part.bbox_mm[1].tolist(),
                        "size": part.size_mm.tolist()},
            "center_of_mass_mm": part.center_of_mass_mm.tolist(),
            "faces": len(part.faces),
            "reachable_faces": len(part.reachable_face_ids),
            "healing": list(part.healing),
        },
        "gripper": {
            "name": g.name, "file": g.file, "stroke_per_jaw_mm": g.stroke_per_jaw_mm,
            "grip_force_n": [g.grip_force_min_n, g.grip_force_max_n], "max_payload_kg": g.max_payload_kg,
            "max_finger_length_mm": g.max_finger_length_mm, "unverified": list(g.unverified),
        },
        "contact": {
            "model": cm.model, "mu": cm.mu, "mu_source": cm.mu_source, "min_contacts": cm.min_contacts,
            "cone_edges": cm.cone_edges, "torque_length_mm": cm.torque_length_mm,
            "torsion_lever_mm": cm.torsion_lever_mm, "torsion_model": cm.torsion_model,
            "patch_radius_mm": cm.patch_radius_mm, "finger_material": cm.finger_material,
            "part_material": cm.part_material, "wrench_space": "L1",
            "wrenches_per_contact": cm.wrenches_per_contact,
        },
        "cloud": {"points": len(cloud), "candidates": int(np.count_nonzero(cloud.candidate)),
                  "mesh_nodes": len(cloud.mesh_nodes), "mesh_triangles": len(cloud.mesh_triangles),
                  "deflection_mm": cloud.deflection_mm, "probe_radius_mm": cloud.probe_radius_mm,
                  "edge_clearance_mm": cloud.edge_clearance_mm},
        "synthesis": {
            "points": syn.points, "seed": opts.seed, "k": syn.k, "sets": syn.sets_considered,
            "sets_total": syn.sets_total, "sampled": syn.sampled, "budget": syn.budget,
            "force_closure_sets": syn.force_closure_sets, "force_closure_by_type": syn.force_closure_by_type,
            "grasp_filter": syn.grasp_filter, "kernel": syn.kernel, "hulls": syn.hulls,
            **({"kernel_stats": {k: v for k, v in syn.stats.items() if not k.endswith("_s")}} if syn.stats else {}),
        },
        "grasps": grasps,
        "warnings": [],
    }


def _write_grasp_outputs(tmp: Path, arr: Arrangement, sample_idx: np.ndarray, rep: dict) -> None:
    c = arr.cloud
    report.write_samples(inside(tmp, "samples.csv"), sample_idx + 1, c.face_ids[sample_idx], c.points[sample_idx],
                         c.normals[sample_idx])
    report.write_grasps(inside(tmp, "grasps.csv"), rep["grasps"], arr.contact.min_contacts)


__all__ = ["Options", "Result", "arrange", "run", "replace", "GafdError"]
