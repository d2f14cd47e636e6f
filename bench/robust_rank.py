"""The robust ranking's cost (issue 13: 200 sets at 25 samples within 10 s on the ball at 1000
points): the grasp synthesis of the part, then the robust pass over the best realisable sets, in
the same process; the pass printed in seconds and as a ratio against the synthesis it follows, and
the same pass with the ray casts done by numpy (Moller-Trumbore over every triangle, the caster's
fallback without embreex) on a few sets, per set, as a ratio.

    python bench/robust_rank.py [PART.step] [--points N] [--sets M] [--workers W]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("part", nargs="?", default=str(ROOT / "parts" / "ping_pong_ball.step"))
    ap.add_argument("--points", type=int, default=1000)
    ap.add_argument("--sets", type=int, default=200)
    ap.add_argument("--workers", type=int, default=0)
    a = ap.parse_args(argv)

    from gafd_cad import pipeline
    from gafd_cad.arrange import arrange
    from gafd_cad.arrange.sample import select_points
    from gafd_cad.design import pose, robust_rank
    from gafd_cad.grasp import robust, synthesis
    from gafd_cad.grasp.ranking import candidates
    from gafd_cad.options import Options, resolve_workers

    opts = Options(part=Path(a.part), points=a.points, workers=a.workers)
    arr = arrange(opts)
    rng = np.random.default_rng(opts.seed)
    idx = select_points(arr.cloud, opts.points, rng)
    pts, inward = arr.cloud.points[idx], -arr.cloud.normals[idx]
    setup = pipeline._setup(opts, arr)
    t = time.perf_counter()
    syn = synthesis.synthesize(pts, inward, arr.part.center_of_mass_mm, arr.contact, rng=rng, workers=a.workers,
                               mask=lambda c: pose.screen(pts, inward, c, setup) == 0, mask_top_k=a.sets)
    t_syn = time.perf_counter() - t
    offered = list(candidates(syn.feasible, idx, arr.cloud))
    workers = resolve_workers(a.workers)
    t = time.perf_counter()
    rr = robust_rank.rank(arr, offered, setup, pipeline.pose_error(opts), sets=a.sets, workers=workers)
    t_rob = time.perf_counter() - t
    print(f"{Path(a.part).name}: {a.points} points, {len(offered)} realisable sets ranked, caster {rr.engine}, "
          f"{workers} worker(s)")
    print(f"synthesis              {t_syn:8.2f} s")
    print(f"robust pass ({len(rr.figures)} sets x {robust.SAMPLES} samples) {t_rob:8.2f} s   "
          f"ratio to the synthesis {t_rob / t_syn:6.2f}   {'within' if t_rob <= 10 else 'OVER'} the 10 s goal")
    few = offered[:4]
    t = time.perf_counter()
    robust_rank.rank(arr, few, setup, pipeline.pose_error(opts), sets=len(few), workers=1)
    t_fast = (time.perf_counter() - t) / len(few)
    c = arr.cloud
    caster = robust.Caster(c.mesh_nodes, c.mesh_triangles, c.mesh_normals)
    caster._embree = None  # the numpy fallback
    t = time.perf_counter()
    for g in few:
        p = pose.place(g.points, g.inward, g.type, setup)
        robust.robustness(g.points, g.normals, g.type, p.jaw_of_contact, p.R[:, 0], setup.approach_from,
                          c.mesh_nodes, c.mesh_triangles, c.mesh_normals, arr.part.center_of_mass_mm, arr.contact,
                          pipeline.pose_error(opts), caster=caster, friction_sigma=robust.FRICTION_SIGMA)
    t_slow = (time.perf_counter() - t) / len(few)
    print(f"per set, one worker: embree {t_fast:.3f} s, numpy rays {t_slow:.3f} s, ratio {t_slow / t_fast:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
