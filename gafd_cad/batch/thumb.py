"""The picture of a part that got no design, for its row of the batch's index.html:
``python -m gafd_cad.batch.thumb PART OUT.png [SOLID]`` (run in a process of its own, with a
timeout, like every part)."""

from __future__ import annotations

import sys
from pathlib import Path


def render_part(part_file: Path, png: Path, solid: int | None = None, title: str = "") -> Path:
    import numpy as np

    from ..arrange.load import load_part
    from ..occ import mesh
    from ..output import render
    from ..output.export import PART_RGB

    part = load_part(part_file, solid)
    size = float(np.linalg.norm(part.size_mm))
    V, F = mesh.shape_mesh(part.solid, max(0.02, size * 2e-3))
    return render.render(render.Scene([render.MeshItem(V, F, PART_RGB, 1.0, True)]),
                         render.View(title=title), png, size=(320, 236))


if __name__ == "__main__":
    from ..errors import GafdError

    try:
        render_part(Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3]) if len(sys.argv) > 3 else None,
                    "the part (no design)")
    except GafdError as e:
        print(f"gafd-cad: error: {e}", file=sys.stderr)
        sys.exit(int(e.exit_code))
