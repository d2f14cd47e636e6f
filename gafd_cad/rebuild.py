"""``gafd-cad rebuild params.yaml -o OUT``: regenerate the fingers from their parameters.

The parameters (``params.yaml``, written by a design run) name the workpiece, the grasp pose
and every dimension of each finger.  Edit a value (a tip size, the body path, the section,
a hole) and rebuild: the same parameters give byte-identical STEP files.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .errors import ConfigError, GafdError, UsageError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):
        raise UsageError(f"{message}; see gafd-cad rebuild --help")


def rebuild(params_path: Path, out: Path, force: bool = False) -> dict:
    from . import export
    from .config import read_yaml
    from .finger import FingerParams
    from .finger import build as build_finger
    from .load import load_part
    from .occ import transform
    from .outdir import OutputFolder, inside

    doc = read_yaml(Path(params_path), "finger parameters")
    if not isinstance(doc, dict) or doc.get("schema_version") != 1 or "fingers" not in doc:
        raise ConfigError(f"{params_path}: not a gafd-cad params.yaml (schema_version 1 with fingers)")
    try:
        fingers = [FingerParams.from_dict(f) for f in doc["fingers"]]
        R = np.array(doc["pose"]["rotation_C_to_W"], dtype=float)
        origin = np.array(doc["pose"]["origin_W_mm"], dtype=float)
        part_file = Path(doc["part"]["file"])
        solid_index = int(doc["part"].get("solid", 1))
    except (KeyError, TypeError, ValueError) as e:
        raise ConfigError(f"{params_path}: malformed finger parameters ({e.__class__.__name__}: {e}); "
                          f"start again from a params.yaml that gafd-cad wrote") from None
    if not part_file.is_absolute():
        part_file = (Path(params_path).resolve().parent / part_file).resolve()
    folder = OutputFolder(out, force=force, marker="rebuild.json")
    folder.check()
    part = load_part(part_file, solid=solid_index)
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, origin
    part_C = transform.transformed(part.solid, np.linalg.inv(M))
    grown = None
    clearance = max((t.clearance for f in fingers for t in f.tips), default=0.0)
    if clearance > 0:
        from .occ import build

        grown = build.offset_solid(part_C, clearance)
    from .config import load_materials

    try:
        density = load_materials().get(doc.get("finger_material", "pa12"), "finger").density_g_cm3
    except GafdError:
        density = 1.0
    built = []
    for f in fingers:
        solid = build_finger(f, part_C, grown)
        built.append((f, export.to_mount_frame(solid, f.mount_frame_C)))
    summary = {"schema_version": 1, "params": str(Path(params_path).resolve()), "fingers": []}
    with folder as tmp:
        for f, local in built:
            vol = export.write_finger_files(tmp, f.name, f.jaw, local, doc["gripper"]["name"], doc["grasp"]["id"])
            summary["fingers"].append({"name": f.name, "file": f"{f.name}.step", "volume_mm3": vol,
                                       "mass_g": vol * 1e-3 * density})
        inside(tmp, "params.yaml").write_text(Path(params_path).read_text())
        inside(tmp, "rebuild.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def main(argv: list[str]) -> int:
    p = _Parser(prog="gafd-cad rebuild", description="Rebuild the fingers of a params.yaml (edited or not).")
    p.add_argument("params", type=Path, help="params.yaml written by a gafd-cad design run")
    p.add_argument("-o", "--out", type=Path, required=True, help="output folder")
    p.add_argument("--force", action="store_true", help="replace an earlier rebuild in the output folder")
    p.add_argument("--json", action="store_true", help="print the rebuild summary as JSON")
    args = p.parse_args(argv)
    summary = rebuild(args.params, args.out, args.force)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        for f in summary["fingers"]:
            print(f"{f['file']}: {f['volume_mm3']:.1f} mm3, {f['mass_g']:.1f} g")
        print(f"output    {Path(args.out).resolve()}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
