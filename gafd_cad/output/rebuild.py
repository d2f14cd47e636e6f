"""``gafd-cad rebuild params.yaml -o OUT``: regenerate the fingers from their parameters.

The parameters (``params.yaml``, written by a design run) name the workpiece, the gripper, the
grasp pose, the finger material and every dimension of each finger.  Edit a value (a tip size,
the body path, the section, a hole) and rebuild: the same parameters give byte-identical STEP
files.  The rebuilt fingers go through the design run's clash and interference check (the
approach, the stroke and the grasp pose, with the part, the jaws, the housing, the table and
the run's obstacles); the clash report is written beside them, and a clash ends the command with
exit code 7 naming the pair.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..arrange.gripper import load_gripper
from ..arrange.load import load_obstacles, load_part
from ..arrange.materials import load_materials
from ..arrange.yamlio import read_yaml, templates_dir
from ..design import clash
from ..design.finger import FingerParams
from ..design.finger import build as build_finger
from ..design.finger import grown
from ..design.jaws import gripper_boxes
from ..errors import ConfigError, RebuiltClash
from ..kinds import Verdict
from ..tolerances import TOL
from . import export
from .outdir import OutputFolder, inside


def rebuild(params_path: Path, out: Path, force: bool = False) -> dict:
    """Rebuild and write the fingers of ``params_path`` into ``out``; returns the summary."""
    from ..occ import OCC_ERRORS, build, transform

    doc = read_yaml(Path(params_path), "finger parameters")
    if not isinstance(doc, dict) or doc.get("schema_version") != 1 or "fingers" not in doc:
        raise ConfigError(f"{params_path}: not a gafd-cad params.yaml (schema_version 1 with fingers)")
    try:
        fingers = [FingerParams.from_dict(f) for f in doc["fingers"]]
        R = np.array(doc["pose"]["rotation_C_to_W"], dtype=float)
        origin = np.array(doc["pose"]["origin_W_mm"], dtype=float)
        part_file = Path(doc["part"]["file"])
        solid_index = int(doc["part"].get("solid", 1))
        material = str(doc["finger_material"])
    except (KeyError, TypeError, ValueError) as e:
        raise ConfigError(f"{params_path}: malformed finger parameters ({e.__class__.__name__}: {e}); "
                          f"start again from a params.yaml that gafd-cad wrote") from None
    density = load_materials().get(material, "finger").density_g_cm3
    gripper = _gripper(doc, params_path)
    if not part_file.is_absolute():
        part_file = (Path(params_path).resolve().parent / part_file).resolve()
    folder = OutputFolder(out, force=force, marker="rebuild.json")
    folder.check()
    part = load_part(part_file, solid=solid_index)
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, origin
    part_C = transform.transformed(part.solid, np.linalg.inv(M))
    clearance = max((t.clearance for f in fingers for t in f.tips), default=0.0)
    grown = None
    if clearance > 0:
        try:
            grown = build.offset_solid(part_C, clearance)
        except OCC_ERRORS:
            grown = None  # each finger grows the part near its tips, as the design run did
    members = _members(doc, params_path)
    solids_C = [build_finger(f, part_C, grown, [_member_tool(m, f, clearance) for m in members]).solid
                for f in fingers]
    built = [(f, transform.into_frame(s, f.mount_frame_C)) for f, s in zip(fingers, solids_C)]
    check = _clash_check(doc, params_path, gripper, fingers, solids_C, part_C, M)
    clash_doc = export.motion_document(doc["grasp"]["id"], check, [])
    clashing = [p for p in check.pairs if p.verdict == Verdict.CLASH]
    for m in members:  # a family: every other part with the same fingers at its own pose and jaw positions
        moved = [_shift(s, _family_dx(m, f)) for f, s in zip(fingers, solids_C)]
        mdoc = {**doc, "pose": {**doc["pose"], **m["pose"]}, "layout": m["layout"]}
        mc = _clash_check(mdoc, params_path, gripper, fingers, moved, m["part_C"], m["M"])
        clashing += [p for p in mc.pairs if p.verdict == Verdict.CLASH]
    summary = {"schema_version": 1, "params": str(Path(params_path).resolve()), "finger_material": material,
               "fingers": [], "clash": {"verdict": clash_doc["verdict"], "pairs": [clash.clash_reason(p) for p in clashing]}}
    with folder as tmp:
        for f, local in built:
            vol = export.write_finger_files(tmp, f.name, f.jaw, local, doc["gripper"]["name"], doc["grasp"]["id"])
            summary["fingers"].append({"name": f.name, "file": f"{f.name}.step", "volume_mm3": vol,
                                       "mass_g": vol * 1e-3 * density})
        export.write_clash(tmp, clash_doc)
        inside(tmp, "params.yaml").write_text(Path(params_path).read_text())
        inside(tmp, "rebuild.json").write_text(json.dumps(summary, indent=2) + "\n")
    if clashing:
        more = f" (and {len(clashing) - 1} more pair(s))" if len(clashing) > 1 else ""
        raise RebuiltClash(f"clash: {clash.clash_reason(clashing[0])}{more}; the fingers and clash_report.md are in "
                           f"{out}; change the finger's dimensions in {params_path} and rebuild")
    return summary


def _family_dx(m: dict, f: FingerParams) -> float:
    """How far finger ``f`` stands from the reference's place for family member ``m`` (along x of C)."""
    return (-1.0 if f.jaw == 1 else 1.0) * float(m["jaw_offset_mm"])


def _shift(shape, dx: float):
    from ..occ import transform

    return transform.translated(shape, (dx, 0.0, 0.0))


def _members(doc: dict, params_path: Path) -> list[dict]:
    """A family's other parts (params.yaml ``family[1:]``), each loaded and placed in its moved frame."""
    from ..occ import transform

    out = []
    for m in (doc.get("family") or [])[1:]:
        try:
            R = np.array(m["pose"]["rotation_C_to_W"], dtype=float)
            M = np.eye(4)
            M[:3, :3], M[:3, 3] = R, np.array(m["pose"]["origin_W_mm"], dtype=float)
            f = Path(m["part"]["file"])
            f = f if f.is_absolute() else (Path(params_path).resolve().parent / f).resolve()
            part = load_part(f, solid=int(m["part"].get("solid", 1)))
            out.append({**m, "M": M, "part_C": transform.transformed(part.solid, np.linalg.inv(M))})
        except (KeyError, TypeError, ValueError) as e:
            raise ConfigError(f"{params_path}: malformed family entry ({e.__class__.__name__}: {e}); "
                              f"start again from a params.yaml that gafd-cad wrote") from None
    return out


def _member_tool(m: dict, f: FingerParams, clearance: float):
    """Family member ``m`` where it sits against finger ``f`` (the reference's frame), grown by the clearance."""
    return grown(_shift(m["part_C"], -_family_dx(m, f)), clearance, f.tips)


def _gripper(doc: dict, params_path: Path):
    """The gripper of the params: its file, else the template of that file's name."""
    g = doc["gripper"]
    path = Path(g.get("file") or "")
    if g.get("file") and path.is_file():
        return load_gripper(path)
    if g.get("file") and (templates_dir() / "grippers" / path.name).is_file():
        return load_gripper(templates_dir() / "grippers" / path.name)
    raise ConfigError(f"{params_path}: the gripper file {g.get('file')!r} of {g.get('name')!r} does not exist; "
                      f"set gripper.file to the gripper's YAML")


def _clash_check(doc: dict, params_path: Path, gripper, fingers, solids_C, part_C, M: np.ndarray) -> clash.MotionCheck:
    """The design run's clash check on the rebuilt fingers, at the params' pose and jaw positions."""
    from ..occ import transform

    try:
        lay, pose = doc["layout"], doc["pose"]
        s_g, s_a = float(lay["jaw_grasp_mm"]), float(lay["jaw_approach_mm"])
        standoff, gap = float(lay["standoff_mm"]), float(lay.get("gap_mm", 0.0))
        approach = np.asarray(pose["approach_from"], dtype=float)
        table_z_C = float(M[:3, 3] @ approach - float(pose["table_height_mm"]))
        obstacle_files = [Path(p) for p in doc.get("obstacles") or []]
    except (KeyError, TypeError, ValueError) as e:
        raise ConfigError(f"{params_path}: malformed layout or pose ({e.__class__.__name__}: {e}); "
                          f"start again from a params.yaml that gafd-cad wrote") from None
    W_to_C = np.linalg.inv(M)
    obstacles = [(o.name, transform.transformed(o.solid, W_to_C)) for o in load_obstacles(obstacle_files)]
    thinnest = min(min(f.thinnest_mm() for f in fingers), gripper.plate_thickness_mm)
    return clash.check_motion([(f.name, f.jaw, s) for f, s in zip(fingers, solids_C)], part_C,
                              gripper_boxes(gripper, s_g, standoff), s_g, s_a, table_z_C, thinnest, TOL, obstacles, gap,
                              gripper.jaw.face_z_at if gripper.jaw.path == "arc" else None)
