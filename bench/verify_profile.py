"""Where one simulated pick spends its time: the collision geometry's build time and size, then
the nominal pick with MuJoCo's own timers (collision against the rest of the step).

    python bench/verify_profile.py OUT                 # a finished output folder
    python bench/verify_profile.py OUT --finger-cells  # the whole finger as exact cells, no height field

``--finger-cells`` builds each finger (tips included) as the octree's exact cells within 0.2 mm
near the tips (``SimSettings(tips_as="cells")``, with MuJoCo's native CCD), the alternative to a
height field; it reports the same figures, and the shortfall, to compare.  At the end of the pick
it times one collision pass, and one with the height fields' contacts off.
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

    from gafd_cad.verify import scene, trial
    from gafd_cad.verify.inputs import from_folder
    from gafd_cad.verify.stage import GROOVE_PART_FINER, geometry

    inp = from_folder(args.out)
    tips_as = "cells" if args.finger_cells else "hfield"
    t = time.perf_counter()
    part, fingers = geometry(inp, 0.2, 0.5, (2 * inp.position_error_mm, 5.0), tips_as=tips_as,
                             part_error_mm=0.2 / (GROOVE_PART_FINER if inp.grooved else 1))
    print(f"geometry {time.perf_counter() - t:.1f} s: part {len(part.pieces)} pieces; fingers "
          + ", ".join(f"{f.name} {len(f.pieces)} pieces, height fields {[h.heights.shape for h in f.hfields]} at "
                      f"{[round(h.spacing_mm, 3) for h in f.hfields]} mm" for f in fingers))
    s = scene.SimSettings(tips_as=tips_as)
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
    print(f"one collision pass at the end: {_collision_ms(mujoco, m, pick.d):.3f} ms; with the height fields' "
          f"contacts off {_collision_ms(mujoco, m, pick.d, np.nonzero(m.geom_type == mujoco.mjtGeom.mjGEOM_HFIELD)[0]):.3f} ms")
    return 0


def _collision_ms(mujoco, m, d, off=(), n: int = 100) -> float:
    keep = m.geom_contype.copy(), m.geom_conaffinity.copy()
    off = list(off)  # an index list: a[()] would be the whole array
    m.geom_contype[off], m.geom_conaffinity[off] = 0, 0
    try:
        t = time.perf_counter()
        for _ in range(n):
            mujoco.mj_collision(m, d)
        return (time.perf_counter() - t) / n * 1e3
    finally:
        m.geom_contype[:], m.geom_conaffinity[:] = keep


if __name__ == "__main__":
    sys.exit(main())
