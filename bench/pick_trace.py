"""The part's pose in the hand through one simulated pick, step by step: when and about which axis
it turned or moved the most (issue 12).  A pick counts as slipped on its worst step, so a
transient of the contact solver (a few steps, then back) and a real slip read the same in the
outcome; this tells them apart, and ``--half-timestep`` says whether the model's timestep made it.

    python bench/pick_trace.py OUT                                  # the stage's settings
    python bench/pick_trace.py OUT --mu 0 --sim-tips cells --half-timestep

It builds the stage's collision geometry (cached), runs the nominal pick (or ``--trial N``'s
seeded pose error) and prints, from the end of closing on, the largest turn and shift relative to
the hand, how many of its readings (every 4th step) passed 1 deg, and the readings around the worst one.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path)
    ap.add_argument("--mu", type=float, default=None, help="simulate with this friction (default the design's)")
    ap.add_argument("--sim-tips", choices=("hfield", "cells"), default="hfield")
    ap.add_argument("--half-timestep", action="store_true", help="half the timestep and the contacts' time constant")
    ap.add_argument("--grip-force", type=float, default=None,
                    help="N (default the stage's: the template's minimum, the payload's or the shake's force)")
    ap.add_argument("--trial", type=int, default=0, help="the stage's trial N (--seed 0) instead of the nominal pick")
    a = ap.parse_args(argv)
    import numpy as np
    from scipy.spatial.transform import Rotation

    from gafd_cad.verify import scene, trial
    from gafd_cad.verify.inputs import from_folder
    from gafd_cad.verify.handcheck import grip_force
    from gafd_cad.verify.stage import VerifyOptions, _errors, stage_geometry

    inp = from_folder(a.out)
    inp = inp if a.mu is None else replace(inp, mu=a.mu)
    opts = VerifyOptions(trials=a.trial, grip_force_n=a.grip_force,
                         settings=scene.SimSettings(tips_as=a.sim_tips)).resolved(inp.grooved)
    part, fingers = stage_geometry(inp, opts)
    s = opts.settings.halved() if a.half_timestep else opts.settings
    force, _ = grip_force(inp, opts)
    pick = trial.Pick(scene.build(inp, part, fingers, s, force).model(), trial.PickSpec.of(inp), s, force)
    log, rel = [], pick._rel

    def logged():  # the pick reads the part's pose in the hand every 4th step from the end of closing on
        p, R = rel()
        log.append((pick.d.time, p.copy(), R.copy()))
        return p, R
    pick._rel = logged
    r = pick.run(a.trial, _errors(opts, inp)[a.trial])
    t = np.array([x[0] for x in log])
    p0, R0 = log[0][1], log[0][2]
    turn = np.array([Rotation.from_matrix(R0.T @ R).as_rotvec() for _, _, R in log])
    deg = np.degrees(np.linalg.norm(turn, axis=1))
    mm = np.array([np.linalg.norm(p - p0) * 1000 for _, p, _ in log])
    k = int(deg.argmax())
    sched = np.round(pick._schedule(), 3).tolist()
    print(f"timestep {s.timestep_s * 1000:g} ms, mu {inp.mu:g}, grip {force:g} N, tips {a.sim_tips}: {r.outcome} (slip {r.slip_mm:.3f} mm, "
          f"{r.slip_deg:.2f} deg; shortfall {r.shortfall_mm:.3f} mm); schedule (s) {sched}, the shake after the last")
    print(f"largest turn {deg[k]:.2f} deg at t {t[k]:.4f} s about {np.round(turn[k] / max(np.linalg.norm(turn[k]), 1e-12), 2)} "
          f"(hand frame); largest shift {mm.max():.3f} mm at t {t[mm.argmax()]:.4f} s; {int((deg > 1).sum())} of "
          f"{len(deg)} readings (every 4th step, as the pick watches) past 1 deg; at the end {deg[-1]:.2f} deg, {mm[-1]:.3f} mm")
    j = int(mm.argmax())
    print(f"the largest shift as a vector in the hand frame (mm): {np.round((log[j][1] - p0) * 1000, 3).tolist()}")
    marks = [x for x in sched if t[0] <= x <= t[-1]] + [t[-1]]
    print("at each phase's end: " + "; ".join(
        f"t {x:.3f} s {deg[i]:.2f} deg {np.round((log[i][1] - p0) * 1000, 2).tolist()} mm"
        for x in marks for i in [int(np.searchsorted(t, x, side="right")) - 1]))
    for j in range(max(0, k - 5), min(len(log), k + 6)):
        print(f"  t {t[j]:.4f} s  {deg[j]:5.2f} deg  {mm[j]:.3f} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
