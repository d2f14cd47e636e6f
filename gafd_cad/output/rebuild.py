"""``gafd-cad rebuild params.yaml -o OUT``: regenerate the fingers from their parameters.

The parameters (``params.yaml``, written by a design run) name the workpiece, the grasp pose,
the finger material and every dimension of each finger.  Edit a value (a tip size, the body
path, the section, a hole) and rebuild: the same parameters give byte-identical STEP files.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..arrange.load import load_part
from ..arrange.materials import load_materials
from ..arrange.yamlio import read_yaml
from ..design.finger import FingerParams
from ..design.finger import build as build_finger
from ..errors import ConfigError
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
    built = [(f, export.to_mount_frame(build_finger(f, part_C, grown).solid, f.mount_frame_C)) for f in fingers]
    summary = {"schema_version": 1, "params": str(Path(params_path).resolve()), "finger_material": material,
               "fingers": []}
    with folder as tmp:
        for f, local in built:
            vol = export.write_finger_files(tmp, f.name, f.jaw, local, doc["gripper"]["name"], doc["grasp"]["id"])
            summary["fingers"].append({"name": f.name, "file": f"{f.name}.step", "volume_mm3": vol,
                                       "mass_g": vol * 1e-3 * density})
        inside(tmp, "params.yaml").write_text(Path(params_path).read_text())
        inside(tmp, "rebuild.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
