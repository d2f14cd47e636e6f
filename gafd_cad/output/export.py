"""Output of the finger design stage: editable STEP fingers in their jaw's mounting frame, the
XCAF assembly at the grasp pose, watertight STL for printing, ``params.yaml`` for rebuilds,
and the clash report (JSON and Markdown).  Every file is checked before it is written: the
STEP re-imports as one valid closed solid of the same volume, the STL is watertight.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import yaml

from .. import __version__
from ..design.clash import MotionCheck, verdict
from ..design.metrics import footprint
from ..errors import OccError
from ..kinds import plain
from ..tolerances import TOL
from .outdir import inside

#: the colours of the assembly, the pictures and the web view
FINGER_RGB = {1: (0.20, 0.45, 0.80), 2: (0.15, 0.60, 0.45)}
PART_RGB = (0.95, 0.62, 0.20)
JAW_RGB = (0.55, 0.55, 0.58)
HOUSING_RGB = (0.35, 0.36, 0.40)


def footprint_mm2(vertices: np.ndarray, triangles: np.ndarray) -> float:
    """Area of the projection on the plane normal to the approach (C's xy plane)."""
    return float(footprint(vertices, triangles).area)


def stl_is_watertight(path: Path) -> tuple[bool, int]:
    """Every edge of the STL's triangles (nodes merged) is shared by exactly two triangles."""
    from ..occ.mesh import weld

    data = path.read_bytes()
    n = int(np.frombuffer(data[80:84], dtype="<u4")[0])
    rec = np.frombuffer(data[84:84 + 50 * n], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    V = rec["v"].reshape(-1, 3).astype(float)
    F = np.arange(len(V)).reshape(-1, 3)
    V, F = weld(V, F, 1e-4)
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return bool(np.all(counts == 2)), n


def check_step(path: Path, volume: float) -> None:
    """Re-import a single-part STEP: one valid closed solid of the expected volume."""
    from ..occ import step, topo

    shape = step.read_step(path).shape
    solids = topo.subshapes(shape, "solid")
    if len(solids) != 1 or not topo.is_valid(solids[0]):
        raise OccError(f"{path.name} does not re-import as one valid solid")
    v, _ = topo.volume_props(solids[0])
    if abs(v - volume) > 1e-5 * max(volume, 1.0):  # STEP stores B-spline poles to ~1e-7 mm
        raise OccError(f"{path.name} re-imports with volume {v:.6g} mm3 instead of {volume:.6g} mm3")


def write_finger_files(tmp: Path, name: str, jaw: int, local, gripper_name: str, grasp_id: str) -> float:
    """``<name>.step`` and ``<name>.stl`` of a finger in its mounting frame, both checked; returns
    the volume (mm^3).  The design run and ``gafd-cad rebuild`` write the same bytes."""
    from ..occ import build, step, topo

    p = inside(tmp, f"{name}.step")
    step.write_step([step.Component(name, local, FINGER_RGB.get(jaw, (0.5, 0.5, 0.5)))], p,
                    description=f"gafd-cad {__version__}: {name} for jaw {jaw} of {gripper_name}, "
                                f"grasp {grasp_id}; mm, mounting face on z = 0")
    vol, _ = topo.volume_props(local)
    check_step(p, vol)
    s = inside(tmp, f"{name}.stl")
    # BRepMesh can leave a crack along a sliver face that the booleans left (0.0001 mm2 ones on the
    # camera mount's finger): the mesh is made again finer, up to 8 times, before giving up
    for k in range(4):
        build.write_stl(local, s, deflection=TOL.stl_deflection_mm / 2 ** k)
        ok, _ = stl_is_watertight(s)
        if ok:
            return vol
    raise OccError(f"{s.name} is not watertight even meshed at {TOL.stl_deflection_mm / 8:g} mm (its STEP is "
                   f"valid); report the part")


def write_fingers(tmp: Path, design, gripper, density: float, tol_mm3: float = TOL.clash_volume_mm3) -> list[dict]:
    """Each finger's STEP and STL in its mounting frame, after the last checks (one valid solid,
    no interference with the part); returns the report's finger entries."""
    from ..occ import build, mesh, topo, transform

    out = []
    lengths = design.layout.lengths(gripper)
    for (params, solid), length in zip(((b.params, b.solid) for b in design.fingers), lengths):
        if not topo.is_valid(solid) or len(topo.subshapes(solid, "solid")) != 1:
            raise OccError(f"{params.name} is not one valid solid")
        overlap = build.common_volume(solid, design.part_C)
        if overlap > tol_mm3:
            raise OccError(f"{params.name} interferes with the workpiece by {overlap:.3g} mm3")
        local = transform.into_frame(solid, params.mount_frame_C)
        name = params.name
        vol = write_finger_files(tmp, name, params.jaw, local, gripper.name, design.grasp.id)
        p, s = inside(tmp, f"{name}.step"), inside(tmp, f"{name}.stl")
        V, F = mesh.shape_mesh(solid, 0.05)
        box = topo.bbox(local)
        out.append({"name": name, "file": p.name, "stl": s.name, "jaw": params.jaw, "volume_mm3": vol,
                    "mass_g": vol * 1e-3 * density, "length_mm": length,
                    "footprint_mm2": footprint_mm2(V, F), "bbox_mm": (box[1] - box[0]).tolist(),
                    "valid": bool(topo.is_valid(local))})
    return out


def write_assembly(tmp: Path, design, arr, name: str = "assembly.step") -> Path:
    from ..occ import build, step, transform

    M = design.pose.matrix_C_to_W()
    comps = [step.Component("workpiece", arr.part.solid, PART_RGB)]
    for b in design.fingers:
        params = b.params
        local = transform.into_frame(b.solid, params.mount_frame_C)
        comps.append(step.Component(params.name, local, FINGER_RGB[params.jaw], M @ np.asarray(params.mount_frame_C)))
    for box in design.layout.boxes(arr.gripper):
        centre = (box.lo + box.hi) / 2
        if box.mesh is not None:  # the vendor's mesh, as a solid
            shift = np.eye(4)
            shift[:3, 3] = -centre
            shape = transform.transformed(box.solid_C(), shift)
        else:
            shape = build.box(box.lo - centre, box.hi - centre)
        T = np.eye(4)
        T[:3, 3] = centre
        comps.append(step.Component(box.name, shape, HOUSING_RGB if box.name == "housing" else JAW_RGB, M @ T))
    order = {"workpiece": 0, "finger_1": 1, "finger_2": 2, "jaw_1": 3, "jaw_2": 4, "housing": 5}
    comps.sort(key=lambda c: order[c.name])
    p = inside(tmp, name)
    step.write_step(comps, p, assembly_name="gafd_assembly",
                    description=f"gafd-cad {__version__}: workpiece, fingers, jaws and housing at the grasp pose, mm")
    return p


def params_document(design, arr, obstacles=()) -> dict:
    """Everything ``gafd-cad rebuild`` needs to make the same fingers again (params.yaml); its
    ``interface`` names the screws, their length and how they are tightened (for the reader)."""
    from dataclasses import asdict

    from ..design import interface

    g, lay = design.grasp, design.layout
    return {
        "schema_version": 1,
        "gafd_cad": __version__,
        "units": "mm",
        "part": {"file": str(arr.part.file), "solid": arr.part.solid_index},
        "gripper": {"name": arr.gripper.name, "file": arr.gripper.file},
        "finger_material": arr.finger_material.name,
        "grasp": {"id": g.id, "type": g.type, "epsilon": g.epsilon,
                  "contacts": [{"point_id": c["point_id"], "face_id": c["face_id"], "position_mm": c["position_mm"],
                                "normal": c["normal"]} for c in g.to_dict()["contacts"]]},
        "pose": {"rotation_C_to_W": design.pose.R.tolist(), "origin_W_mm": design.pose.origin_W.tolist(),
                 "approach_from": design.setup.approach_from.tolist(),
                 "table_height_mm": design.setup.table_height_mm, "fixture": bool(design.setup.fixture)},
        "layout": {"jaw_grasp_mm": lay.jaw_grasp_mm, "jaw_approach_mm": lay.jaw_approach_mm,
                   "standoff_mm": lay.standoff_mm, "gap_mm": lay.gap_mm},
        "obstacles": [str(Path(o).resolve()) for o in obstacles],
        "options": asdict(design.options),
        "fingers": [b.params.to_dict() for b in design.fingers],
        "interface": interface.document(arr.gripper, design.access),
    }


def write_params(tmp: Path, doc: dict) -> Path:
    p = inside(tmp, "params.yaml")
    head = ("# gafd-cad finger parameters (mm, grasp frame C: x closing axis, z approach towards the part).\n"
            "# Edit a value and run: gafd-cad rebuild params.yaml -o OUT\n")
    p.write_text(head + yaml.safe_dump(plain(doc), sort_keys=False, default_flow_style=None, width=100))
    return p


def clash_document(design) -> dict:
    """clash_report.json: every pair over every pose, and every grasp set the loop tried."""
    check = MotionCheck(design.scene, design.pairs, design.poses, design.step_mm, design.lift_mm,
                        design.layout.jaw_grasp_mm, design.layout.jaw_approach_mm)
    return motion_document(design.grasp.id, check, [a.to_dict() for a in design.attempts])


def _rise(check: MotionCheck, pose) -> float:
    """How far along the approach the jaws are from their grasp pose at ``pose`` (an arc's rise)."""
    sc = check.scene
    if sc is None or sc.face_z_at is None:
        return 0.0
    return round(float(sc.face_z_at(pose.jaw_mm) - sc.face_z_at(sc.s_g)), 6)


def motion_document(grasp_id: str, check: MotionCheck, attempts: list[dict]) -> dict:
    """clash_report.json of one :class:`~gafd_cad.design.clash.MotionCheck`."""
    return {
        "schema_version": 1,
        "verdict": verdict(list(check.pairs)),
        "grasp_id": grasp_id,
        "tolerance_mm3": check.scene.tol.clash_volume_mm3 if check.scene else None,
        "method": "python-fcl broad phase on tessellations + containment test (winding number), "
                  "OpenCascade BRepAlgoAPI_Common volume for every hit",
        "motion": {"step_mm": check.step_mm, "approach_lift_mm": check.lift_mm,
                   "jaw_approach_mm": check.jaw_approach_mm, "jaw_grasp_mm": check.jaw_grasp_mm,
                   "poses": len(check.poses)},
        "jaw_path": "arc" if check.scene is not None and check.scene.face_z_at is not None else "line",
        "gripper_geometry": {} if check.scene is None else
        {n: ("box" if v.box is not None else "vendor mesh") for n, v in check.scene.solids.items()
         if v.kind in ("housing", "jaw")},
        "poses": [{"label": p.label, "phase": p.phase, "lift_mm": p.lift_mm, "jaw_mm": p.jaw_mm,
                   "jaw_rise_mm": _rise(check, p)} for p in check.poses],
        "pairs": [p.to_dict() for p in check.pairs],
        "attempts": attempts,
    }


def clash_markdown(doc: dict) -> str:
    lines = [f"# Clash report: {doc['verdict']}", "",
             f"Grasp set {doc['grasp_id']}; {doc['motion']['poses']} poses: the approach from "
             f"{doc['motion']['approach_lift_mm']:.1f} mm above with the jaws at {doc['motion']['jaw_approach_mm']:.2f} mm, "
             f"the stroke to {doc['motion']['jaw_grasp_mm']:.2f} mm, the grasp pose; step "
             f"{doc['motion']['step_mm']:.2f} mm. Interference tolerance {doc['tolerance_mm3']} mm3.", "",
             f"Method: {doc['method']}.", "",
             "| pair | contact allowed | poses | min distance (mm) | at | broad-phase hits | exact checks | "
             "max interference (mm3) | verdict |",
             "|---|---|---|---|---|---|---|---|---|"]
    for p in doc["pairs"]:
        d = "-" if p["min_distance_mm"] is None else f"{p['min_distance_mm']:.3f}"
        lines.append(f"| {p['a']} / {p['b']} | {'yes' if p['allowed_contact'] else 'no'} | {p['checked_poses']} | {d} | "
                     f"{p['min_distance_pose']} | {p['broad_hits']} | {p['exact_checks']} | "
                     f"{p['max_interference_mm3']:.4g} | {p['verdict']} |")
    lines += ["", "## Attempts", "", "| grasp set | rank among realisable | epsilon | outcome | reason |", "|---|---|---|---|---|"]
    for a in doc["attempts"]:
        lines.append(f"| {a['grasp_id']} | {a['rank']} | {a['epsilon']:.6g} | {a['outcome']} | {a['reason']} |")
    return "\n".join(lines) + "\n"


def write_clash(tmp: Path, doc: dict, stem: str = "clash_report") -> None:
    inside(tmp, f"{stem}.json").write_text(json.dumps(plain(doc, json_floats=True), indent=2) + "\n")
    inside(tmp, f"{stem}.md").write_text(clash_markdown(doc))
