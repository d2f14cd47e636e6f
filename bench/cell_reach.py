"""How far each body's collision cells reach into the other body's exact solid at the designed
pose, near the designed contacts: where two outer approximations overlap, closing fingers stop
short of the contacts (issue 12).

    python bench/cell_reach.py OUT                # the stage's cells (tips as cells too), hulls sunk
    python bench/cell_reach.py OUT --not-sunk     # the hulls as they are (the rule before)

The fingers' and the part's cells are built as the stage builds them with ``--sim-tips cells``
at 0.2 mm (cached by content, the rule in the key); every cell whose centre lies within
``--radius`` mm of a designed contact is probed at 30 random points a hull facet and its
centres, and each probe inside the other body's exact solid (tessellated at 0.02 mm) counts at
its distance to that solid's surface.  It prints, per finger, the deepest reaches both ways.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path)
    ap.add_argument("--not-sunk", action="store_true", help="the cells' hulls not sunk onto their concavities")
    ap.add_argument("--radius", type=float, default=4.0, help="probe the cells this near a designed contact, mm")
    args = ap.parse_args(argv)
    import numpy as np
    from scipy.spatial import ConvexHull

    from gafd_cad.meshquery import MeshQuery
    from gafd_cad.occ import mesh
    from gafd_cad.verify import pieces
    from gafd_cad.verify.inputs import from_folder
    from gafd_cad.verify.scene import SimSettings
    from gafd_cad.verify.stage import VerifyOptions, stage_geometry

    if args.not_sunk:
        pieces.SINK_TOL_MM = float("inf")
    e = 0.2
    inp = from_folder(args.out)
    t = time.perf_counter()
    opts = VerifyOptions(error_mm=e, coarse_error_mm=2.5 * e, settings=SimSettings(tips_as="cells"))
    part, fingers = stage_geometry(inp, opts.resolved(inp.grooved))
    print(f"{'not sunk' if args.not_sunk else 'sunk'}: geometry {time.perf_counter() - t:.1f} s; part "
          f"{len(part.pieces)} cells, " + ", ".join(f"{f.name} {len(f.pieces)}" for f in fingers), flush=True)
    contacts = np.asarray(inp.contacts_C)
    rng = np.random.default_rng(0)

    def probes(P):
        tri = P[ConvexHull(P).simplices]
        w = rng.dirichlet([1.0, 1.0, 1.0], size=(len(tri), 30))
        return np.vstack([np.einsum("tkj,tjd->tkd", w, tri).reshape(-1, 3), tri.mean(axis=1)])

    def reach(cells, other_solid, words):
        V, F = mesh.shape_mesh(other_solid, 0.02)
        q = MeshQuery(V, F)
        near = [P for P in cells if np.linalg.norm(contacts - P.mean(axis=0), axis=1).min() < args.radius]
        if not near:
            print(f"{words}: no cell within {args.radius} mm of the contacts")
            return
        X = [probes(P) for P in near]
        owner = np.concatenate([[i] * len(x) for i, x in enumerate(X)])
        X = np.vstack(X)
        d = q.distances(X, 2.0)
        close = np.isfinite(d)
        inside = np.zeros(len(X), bool)
        inside[close] = q.contains(X[close])
        depth = np.where(inside, d, 0.0)
        top = np.argsort(-depth)[:3]
        print(f"{words}: {len(near)} cells within {args.radius} mm of the contacts, {len(set(owner[inside]))} reach "
              f"in, deepest " + "; ".join(f"{depth[k]:.3f} mm at {np.round(X[k], 2).tolist()}" for k in top), flush=True)

    for f, body in zip(inp.fingers, fingers):
        reach(body.pieces, inp.part_solid, f"{f.name}'s cells into the exact part")
        reach(part.pieces, f.solid, f"the part's cells into the exact {f.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
