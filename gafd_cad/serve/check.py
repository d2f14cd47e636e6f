"""An upload checked before its job is queued, with the command line's own one-line messages:
``python -m gafd_cad.serve.check PART.step [--gripper FILE] [--max-faces N] [--solid N]`` prints one JSON
line, ``{"ok": true, "faces": .., "volume_mm3": .., "size_mm": [..]}`` or ``{"ok": false,
"code": exit code, "message": the line}`` (run by the server in a process of its own, with a
timeout, so a file that hangs or crashes OpenCascade never reaches the server's process)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def check(part: Path, gripper: Path | None = None, max_faces: int | None = None, solid: int | None = None) -> dict:
    from ..errors import GafdError, GeometryError

    try:
        if gripper is not None:
            from ..arrange.gripper import load_gripper

            load_gripper(gripper)
        from ..arrange.load import load_part

        p = load_part(part, solid)
        faces = len(p.faces)
        if max_faces is not None and faces > max_faces:
            raise GeometryError(f"the part has {faces} faces, more than the {max_faces} this server accepts "
                                f"(gafd-cad serve --max-faces); simplify the part or run gafd-cad on it directly")
        return {"ok": True, "faces": faces, "volume_mm3": round(float(p.volume_mm3), 3),
                "size_mm": [round(float(x), 3) for x in p.size_mm]}
    except GafdError as e:
        return {"ok": False, "code": int(e.exit_code), "message": str(e)}


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m gafd_cad.serve.check")
    ap.add_argument("part", type=Path)
    ap.add_argument("--gripper", type=Path)
    ap.add_argument("--max-faces", type=int)
    ap.add_argument("--solid", type=int)
    a = ap.parse_args(argv)
    print(json.dumps(check(a.part, a.gripper, a.max_faces, a.solid)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
