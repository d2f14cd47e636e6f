"""Where one simulated pick spends its time: the collision geometry's build time and size, then
the nominal pick with MuJoCo's own timers (collision against the rest of the step).

    python bench/verify_profile.py OUT                 # a finished output folder
    python bench/verify_profile.py OUT --finger-cells  # the whole finger as exact cells, no height field
    python bench/verify_profile.py OUT --contacts      # and where the pick's contacts peak, by pair
    python bench/verify_profile.py OUT --error 0.1 --ledge-baseline  # the refine pass's geometry, both grid rules
    python bench/verify_profile.py OUT --trial 27 --contacts         # the stage's seeded trial 27, not the nominal pick
    python bench/verify_profile.py OUT --trial 27 --budget-baseline  # that pick with and without the contact budget
    python bench/verify_profile.py OUT --cell-baseline   # the part's cells to 0.25 mm near the contacts, and 0.5 mm
    python bench/verify_profile.py OUT --trial 14 --budget 0 --noslip 0  # MuJoCo's noslip pass off
    python bench/verify_profile.py OUT --finger-cells --sink-baseline  # the cells' hulls sunk or not

``--finger-cells`` builds each finger (tips included) as the octree's exact cells within 0.2 mm
near the tips (``SimSettings(tips_as="cells")``, with MuJoCo's native CCD), the alternative to a
height field; it reports the same figures, and the shortfall, to compare.  At the end of the pick
it times one collision pass, and one with the height fields' contacts off.

``--contacts`` counts the contacts after every step of the pick and, at their peak, groups them by
the two bodies and the hand's geom type, with how many of the part's cells take part (MuJoCo makes
at most 50 contacts a geom pair; a full arena drops the rest, TrialResult.overflow).  It makes the
pick slower; its time is not the stage's.

``--error MM`` builds the geometry to that error (0.2 the stage's, 0.1 its refine pass's; the
coarse parts and the part's cells scale with it).  ``--ledge-baseline`` then profiles the same pick
a second time with the tips' grids refined on through a ledge (``pieces.CONVERGED`` off, the rule
before it) and prints the ratio of the two picks' times.

The height-field pick runs with the stage's contact budget (``SimSettings.contact_budget``, which
the stage's ``--sim-tips auto`` uses: a pick past it stops and the stage runs the tips as cells);
``--budget N`` sets it (0: none), ``--budget-baseline`` runs the pick again without it and prints
the ratio of the two picks' times.

``--cell-baseline`` profiles the pick a second time with the octree's cells no smaller than
0.5 mm near the contacts too (``pieces.MIN_CELL_NEAR_MM``, the rule before 0.25 mm; the cache key
holds it), and prints the ratio.  ``--sink-baseline`` does the same with the cells' hulls as they
are (``pieces.SINK_TOL_MM`` infinite: no facet sunk onto the concavity it spans, the rule before;
the cache key holds it).  ``--noslip N`` sets MuJoCo's noslip iterations (the stage's 3).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path)
    ap.add_argument("--finger-cells", action="store_true")
    ap.add_argument("--contacts", action="store_true", help="count the contacts step by step, grouped at the peak")
    ap.add_argument("--error", type=float, default=0.2, help="the collision geometry's error near the contacts, mm")
    baseline = ap.add_mutually_exclusive_group()
    baseline.add_argument("--ledge-baseline", action="store_true",
                    help="the same pick again with the grids refined through ledges (the rule before), and the ratio")
    ap.add_argument("--trial", type=int, default=0,
                    help="profile the stage's trial N (its seeded pose error, --seed 0, the design's pose error) instead "
                         "of the nominal pick (0)")
    ap.add_argument("--budget", type=int, default=None,
                    help="the height fields' contact budget (default the stage's; 0: none)")
    ap.add_argument("--noslip", type=int, default=None, help="MuJoCo's noslip iterations (default the stage's)")
    baseline.add_argument("--budget-baseline", action="store_true",
                    help="the same pick again without the contact budget, and the ratio")
    baseline.add_argument("--cell-baseline", action="store_true",
                          help="the same pick again with the octree's cells 0.5 mm at least near the contacts too "
                               "(the rule before), and the ratio")
    baseline.add_argument("--sink-baseline", action="store_true",
                          help="the same pick again with the cells' hulls as they are, not sunk onto the concavities "
                               "they span (the rule before), and the ratio")
    args = ap.parse_args(argv)
    # each baseline: its words, the bench's arguments it changes, and the pieces constant it sets (the rule before)
    baselines = {"ledge_baseline": ("with the grids refined through ledges", {}, ("CONVERGED", float("inf"))),
                 "budget_baseline": ("without the contact budget", {"budget": 0}, None),
                 "cell_baseline": ("with 0.5 mm cells near the contacts too", {}, ("MIN_CELL_NEAR_MM", 0.5)),
                 "sink_baseline": ("with the cells' hulls not sunk", {}, ("SINK_TOL_MM", float("inf")))}
    chosen = [b for name, b in baselines.items() if getattr(args, name)]
    ours = _profile(args)
    if not chosen:
        return 0
    from gafd_cad.verify import pieces

    words, changes, rule = chosen[0]
    keep = getattr(pieces, rule[0]) if rule else None
    if rule:
        setattr(pieces, rule[0], rule[1])
    try:
        print(f"baseline: the same pick {words}")
        before = _profile(argparse.Namespace(**{**vars(args), **changes}))
    finally:
        if rule:
            setattr(pieces, rule[0], keep)
    which = "nominal pick" if args.trial == 0 else f"trial {args.trial}"
    print(f"{which}: {ours:.1f} s against {before:.1f} s {words} (ratio {ours / before:.2f})")
    return 0


def _profile(args) -> float:
    """Build and profile one pick (the nominal one, or the stage's trial ``--trial``); its seconds."""

    import mujoco
    import numpy as np

    from gafd_cad.verify import overlap, scene, trial
    from gafd_cad.verify.inputs import from_folder
    from gafd_cad.verify.stage import VerifyOptions, _errors, stage_geometry

    inp = from_folder(args.out)
    tips_as = "cells" if args.finger_cells else "hfield"
    t = time.perf_counter()
    e = args.error
    opts = VerifyOptions(error_mm=e, coarse_error_mm=2.5 * e, settings=scene.SimSettings(tips_as=tips_as))
    part, fingers = stage_geometry(inp, opts.resolved(inp.grooved))
    print(f"geometry {time.perf_counter() - t:.1f} s: part {len(part.pieces)} pieces; fingers "
          + ", ".join(f"{f.name} {len(f.pieces)} pieces, height fields {[h.heights.shape for h in f.hfields]} at "
                      f"{[round(h.spacing_mm, 3) for h in f.hfields]} mm" for f in fingers))
    s = scene.SimSettings(tips_as=tips_as)
    budget = s.contact_budget if args.budget is None else (args.budget or None)
    s = replace(s, contact_budget=budget if tips_as == "hfield" else None)  # as the stage: on height fields only
    if args.noslip is not None:
        s = replace(s, noslip_iterations=args.noslip)
    force = max(inp.grip_force_min_n, inp.payload_force_n)
    m = scene.build(inp, part, fingers, s, force).model()
    pick = trial.Pick(m, trial.PickSpec.of(inp), s, force)
    print("overlap at the designed contacts (mm): " + ", ".join(f"{k} {v:.3f}" for k, v in overlap.at_contacts(pick).items()))
    counting = _Counting(mujoco, m) if args.contacts else None
    if counting:
        pick.mj = counting  # the pick steps through it
    t = time.perf_counter()
    err = _errors(VerifyOptions(trials=args.trial), inp)[args.trial]
    r = pick.run(args.trial, err)
    secs = time.perf_counter() - t
    timer = {k: pick.d.timer[getattr(mujoco.mjtTimer, f"mjTIMER_{k}")] for k in ("STEP", "POS_COLLISION")}
    which = "nominal pick" if args.trial == 0 else (f"trial {args.trial} (dx {err.dx_mm:.2f} mm, dy {err.dy_mm:.2f} mm, "
                                                  f"yaw {err.yaw_deg:.1f} deg)")
    print(f"{which} {secs:.1f} s ({r.outcome}, shortfall {r.shortfall_mm:.3f} mm, penetration "
          f"{r.penetration_mm:.4f} mm); {timer['STEP'].number} steps, collision {timer['POS_COLLISION'].duration:.1f} s "
          f"of {timer['STEP'].duration:.1f} s stepping; {pick.d.ncon} contacts at the end")
    if pick.halted:
        print(f"stopped at t = {pick.d.time:.3f} s: its {pick.d.ncon} contacts passed the budget of {s.contact_budget} "
              "(the stage then simulates the tips as cells)")
    print(f"one collision pass at the end: {_collision_ms(mujoco, m, pick.d):.3f} ms; with the height fields' "
          f"contacts off {_collision_ms(mujoco, m, pick.d, np.nonzero(m.geom_type == mujoco.mjtGeom.mjGEOM_HFIELD)[0]):.3f} ms")
    if counting:
        print(f"contacts: peak {counting.peak} at t = {counting.at:.3f} s, mean {counting.total / max(counting.steps, 1):.0f} "
              f"over {counting.steps} steps; the arena was full at {r.overflow} steps")
        for (b1, b2, kind), (n, cells) in sorted(counting.groups.items(), key=lambda kv: -kv[1][0])[:8]:
            print(f"  {n:6d}  {b1} x {b2} ({kind}), {cells} geom pairs")
    return secs


class _Counting:
    """MuJoCo's module with ``mj_step`` counting the contacts after each step, the peak grouped."""

    def __init__(self, mujoco, m):
        self._mj, self._m = mujoco, m
        self.peak, self.at, self.total, self.steps, self.groups = 0, 0.0, 0, 0, {}
        self._t0 = time.perf_counter()

    def __getattr__(self, name):
        return getattr(self._mj, name)

    def mj_step(self, m, d):
        self._mj.mj_step(m, d)
        n = int(d.ncon)
        self.total, self.steps = self.total + n, self.steps + 1
        if self.steps % 1000 == 0:  # a long pick shows how it goes
            print(f"  t = {d.time:.3f} s: {n} contacts, {time.perf_counter() - self._t0:.1f} s so far", flush=True)
        if n > self.peak:
            self.peak, self.at = n, float(d.time)
            if n >= 1.1 * getattr(self, "_grouped_at", 0):  # regroup as the peak grows by a tenth
                self._grouped_at = n
                self.groups = self._group(d, n)

    def _group(self, d, n):
        import numpy as np

        m, mj = self._m, self._mj
        geoms = np.asarray(d.contact.geom[:n]).reshape(-1, 2)
        bodies = m.geom_bodyid[geoms]
        out: dict = {}
        for (g1, g2), (b1, b2) in zip(geoms.tolist(), bodies.tolist()):
            if b1 > b2:
                g1, g2, b1, b2 = g2, g1, b2, b1
            name1, name2 = mj.mj_id2name(m, mj.mjtObj.mjOBJ_BODY, b1), mj.mj_id2name(m, mj.mjtObj.mjOBJ_BODY, b2)
            kind = "/".join(mj.mjtGeom(int(m.geom_type[g])).name[7:].lower() for g in (g1, g2))
            key = (name1 or f"body {b1}", name2 or f"body {b2}", kind)
            cnt, pairs = out.get(key, (0, set()))
            pairs.add((g1, g2))
            out[key] = (cnt + 1, pairs)
        return {k: (c, len(p)) for k, (c, p) in out.items()}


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
