"""Where the closure LP says force closure, which motion is free?  (issue 13)  It designs a part
with the LP's inputs recorded (``gafd-cad PART -o OUT ARGS``, in this process), and for the design
it wrote: the frictionless wrenches of the points the LP took (the cloud's, with their exact
normals), their singular values, and a twist no contact resists (W xi >= 0 at every point, a
linear program), as a rotation axis through a point and a pitch, or a translation.  The same on
the part's tessellation (triangle centres and facet normals within 0.05 mm of a finger): a
faceted surface of revolution is not one, so its facets lock the turn the exact surface allows,
as the simulation's collision geometry does.

    python bench/closure_twist.py ../shared/corpus/build123d__M6-1x12-countersunk-screw.step OUT --no-verify
"""

from __future__ import annotations

import sys
from pathlib import Path


def free_twist(W, L: float) -> str:
    import numpy as np
    from scipy.optimize import linprog

    _, s, Vt = np.linalg.svd(W, full_matrices=False)
    head = f"{len(W)} points, singular values / largest {np.round(s / s[0], 4).tolist()}"
    if s[5] <= 1e-9 * s[0]:  # a twist tangent at every point: W xi = 0
        xi = Vt[5]
    else:  # one that moves some points away from their contacts and none into them
        res = linprog(-W.sum(axis=0), A_ub=-W, b_ub=np.zeros(len(W)), bounds=[(-1, 1)] * 6, method="highs")
        if res.status != 0 or np.abs(res.x).max() < 1e-9:
            return head + "; no free twist (the LP's form closure)"
        xi = res.x
    v, w = xi[:3], xi[3:] / L
    tangent = int((np.abs(W @ xi) < 1e-6).sum())
    if np.linalg.norm(w) < 1e-9:
        return head + f"; free: a translation along {np.round(v / np.linalg.norm(v), 3).tolist()}, tangent at {tangent}"
    wn = np.linalg.norm(w)
    through = np.cross(w, v) / wn ** 2  # the axis's point nearest the centre of mass, relative to it
    return (head + f"; free: a turn about {np.round(w / wn, 3).tolist()} through the centre of mass + "
            f"{np.round(through, 2).tolist()} mm, pitch {float(v @ w) / wn ** 2:.4f} mm/rad, tangent at {tangent} points")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) < 2:
        print(__doc__)
        return 2
    import numpy as np

    import gafd_cad.design.metrics as M
    from gafd_cad.cli import main as cli
    from gafd_cad.grasp import formclosure
    from gafd_cad.occ import mesh
    from gafd_cad.verify.inputs import from_folder

    calls, orig = [], M._closure

    def recorded(arr, P, N, com_C):
        r = orig(arr, P, N, com_C)
        calls.append((P.copy(), N.copy(), com_C.copy(), arr.contact.torque_length_mm, r))
        return r
    M._closure = recorded
    rc = cli([argv[0], "-o", argv[1], "--force", "-q", *argv[2:]])
    if rc not in (0, None) or not calls:
        print(f"gafd-cad exit {rc}")
        return 1
    P, N, com, L, (closure, lp) = calls[-1]  # the design written is the last one evaluated
    print(f"the design's closure: {closure} (LP margin {lp:.3g}), over the cloud's points on the shared faces")
    print("  " + free_twist(formclosure.frictionless_wrenches(P, -N, com, L), L))
    inp = from_folder(Path(argv[1]))
    V, F = mesh.shape_mesh(inp.part_solid, 0.005)
    tri = V[F]
    c, n = tri.mean(axis=1), np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    a = np.linalg.norm(n, axis=1)
    c, n = c[a > 1e-12], n[a > 1e-12] / a[a > 1e-12, None]
    near = np.unique(np.concatenate(M.contact_points(c, [f.solid for f in inp.fingers], deflection=0.005)))
    W = formclosure.frictionless_wrenches(c[near], -n[near], inp.com_C, inp.torque_length_mm)
    print(f"the part's tessellation at 0.005 mm (facet normals): LP margin {formclosure.margin(W):.3g}")
    print("  " + free_twist(W, inp.torque_length_mm))
    return 0


if __name__ == "__main__":
    sys.exit(main())
