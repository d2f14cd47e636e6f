"""Where one simulated pick spends its time: the collision geometry's build time and size, then
the nominal pick with MuJoCo's own timers (collision against the rest of the step).

    python bench/verify_profile.py OUT                 # a finished output folder
    python bench/verify_profile.py OUT --finger-cells  # the whole finger as exact cells, no height field

``--finger-cells`` builds each finger (tips included) as the octree's exact cells within 0.2 mm
near the tips, the alternative to a height field for large fingertips; it reports the same
figures, and the shortfall, to compare.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path)
    ap.add_argument("--finger-cells", action="store_true")
    args = ap.parse_args(argv)

    import mujoco
    import numpy as np

    from gafd_cad.occ import build
    from gafd_cad.verify import pieces, scene, trial
    from gafd_cad.verify.inputs import from_folder
    from gafd_cad.verify.stage import geometry, regions

    inp = from_folder(args.out)
    t = time.perf_counter()
    if args.finger_cells:
        part = pieces.part_body("part", inp.part_solid, regions(inp, (2 * inp.position_error_mm, 5.0)), 0.2)
        fingers = []
        for f in inp.fingers:
            near = [(np.asarray(lo) - 1.0, np.asarray(hi) + 1.0) for lo, hi in (tip.box() for tip in f.tips)]
            cells, err = pieces.octree_pieces(build.fuse(f.solid, build.box(*f.plate)), near, 0.2, 0.5)
            fingers.append(pieces.Body(f.name, tuple(cells), (), err))
    else:
        part, fingers = geometry(inp, 0.2, 0.5, (2 * inp.position_error_mm, 5.0))
    print(f"geometry {time.perf_counter() - t:.1f} s: part {len(part.pieces)} pieces; fingers "
          + ", ".join(f"{f.name} {len(f.pieces)} pieces, height fields {[h.heights.shape for h in f.hfields]} at "
                      f"{[round(h.spacing_mm, 3) for h in f.hfields]} mm" for f in fingers))
    s = scene.SimSettings()
    force = max(inp.grip_force_min_n, inp.payload_force_n)
    m = scene.build(inp, part, fingers, s, force).model()
    pick = trial.Pick(m, trial.PickSpec.of(inp), s, force)
    t = time.perf_counter()
    r = pick.run(0, trial.PoseError(0.0, 0.0, 0.0))
    secs = time.perf_counter() - t
    timer = {k: pick.d.timer[getattr(mujoco.mjtTimer, f"mjTIMER_{k}")] for k in ("STEP", "POS_COLLISION")}
    print(f"nominal pick {secs:.1f} s ({r.outcome}, shortfall {r.shortfall_mm:.3f} mm, penetration "
          f"{r.penetration_mm:.4f} mm); {timer['STEP'].number} steps, collision {timer['POS_COLLISION'].duration:.1f} s "
          f"of {timer['STEP'].duration:.1f} s stepping; {pick.d.ncon} contacts at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
