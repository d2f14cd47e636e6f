"""The part's exact cells where the hand comes, under the octree's rules now and before.

    python bench/part_cells.py OUT            # a finished output folder
    python bench/part_cells.py --rod          # the grooved rod of tests/test_simgeom.py

For each rule, in one process: how many cells, their error (the octree's own measure: the probed
bulge, and the depth of the piece's tessellation under each hull where that is larger) and the
seconds to build them (no cache; ratio: over the first row's), at the stage's 0.2 mm:

- now: cells down to 0.25 mm near the contacts (``pieces.MIN_CELL_NEAR_MM``), with the depth probe,
  each kept hull's facets sunk onto the concavities they span (``hulls.sink``);
- not sunk: the hulls as they are (``pieces.SINK_TOL_MM`` infinite): the same cells and error, so
  the row's time is the sinking's cost;
- 0.5 mm cells: the floor before;
- no depth probe: the hull facets' centres, edge midpoints and vertices only, which miss a groove
  that one long facet spans (its error then reads less than it is), and nothing to sink;
- before all.

The error of the rules without the depth probe is their own measure, so it can read low: the
grooved rod's one cell reads 0 with every groove filled.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def _cells(solid, regions, error_mm: float, near_mm: float, depth: bool, sunk: bool) -> tuple[int, float, float]:
    from gafd_cad.verify import pieces

    keep = pieces.MIN_CELL_NEAR_MM, pieces.facet_depths, pieces.SINK_TOL_MM
    pieces.MIN_CELL_NEAR_MM = near_mm
    if not depth:  # no depth under any facet: none is sunk either
        pieces.facet_depths = lambda *a: (lambda eq, deep: (eq, 0.0 * deep))(*keep[1](*a))
    if not sunk:
        pieces.SINK_TOL_MM = float("inf")
    try:
        t = time.perf_counter()
        n, worst = 0, 0.0
        for piece in pieces._in_regions(solid, regions):
            cells, e = pieces.octree_pieces(piece, regions, error_mm, error_mm)
            n, worst = n + len(cells), max(worst, e)
        return n, worst, time.perf_counter() - t
    finally:
        pieces.MIN_CELL_NEAR_MM, pieces.facet_depths, pieces.SINK_TOL_MM = keep


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path, nargs="?")
    ap.add_argument("--rod", action="store_true", help="the grooved rod of the tests, not a design's part")
    ap.add_argument("--error", type=float, default=0.2, help="the cells' error near the contacts, mm")
    args = ap.parse_args(argv)
    if args.rod == (args.out is not None):
        ap.error("give an output folder or --rod")
    import numpy as np

    if args.rod:
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
        from gafd_cad.occ import topo
        from test_simgeom import _threaded_rod

        solid = _threaded_rod()
        lo, hi = (np.asarray(b) for b in topo.bbox(solid))
        regions = [(lo - 1.0, hi + 1.0)]
    else:
        from gafd_cad.verify import collision
        from gafd_cad.verify.inputs import from_folder

        inp = from_folder(args.out)
        solid, regions = inp.part_solid, collision.regions(inp, (2 * inp.position_error_mm, 5.0))
    rows = [("now", 0.25, True, True), ("not sunk", 0.25, True, False), ("0.5 mm cells", 0.5, True, True),
            ("no depth probe", 0.25, False, False), ("before all", 0.5, False, False)]
    first = None
    for name, near, depth, sunk in rows:
        n, err, secs = _cells(solid, regions, args.error, near, depth, sunk)
        first = first or secs
        print(f"{name:15s} {n:6d} cells, error {err:.3f} mm, {secs:6.1f} s (ratio {secs / first:.2f})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
