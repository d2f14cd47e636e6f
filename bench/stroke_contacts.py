"""Where a design's fingers touch the part through the last of the stroke and at the end of
closing (issue 13: a wrapped tip's walls): the collision bodies' contacts with the jaws placed
0 to 5 mm open at the grasp pose (no stepping, MuJoCo's mj_forward), then the nominal pick's
contacts at the end of closing, by body pair, with their normal forces, the jaws' shortfall and
how hard the table presses on the part.

    python bench/stroke_contacts.py OUT --sim-tips cells
    python bench/stroke_contacts.py OUT --sim-tips cells --half-timestep --jaw-speed 0.02

Contacts "across y" have normals within 25 deg of the hand's y, across the stroke: a wall along the
stroke that the part slides on.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path


def _by_pair(mujoco, m, d, only_part: bool = True) -> dict:
    """{(body, body): [contacts, normal force N, contacts across y, deepest mm]} of d's contacts."""
    import numpy as np

    out, f6 = defaultdict(lambda: [0, 0.0, 0, 0.0]), np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        pair = tuple(m.body(m.geom_bodyid[g]).name for g in (c.geom1, c.geom2))
        if only_part and "part" not in pair:
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        row = out[pair]
        row[0] += 1
        row[1] += f6[0]
        row[2] += abs(c.frame[1]) > np.cos(np.radians(25))
        row[3] = min(row[3], c.dist * 1000)
    return dict(out)


def _show(rows: dict) -> str:
    return "; ".join(f"{a}-{b} {n} contacts ({y} across y), {f:.2f} N, deepest {dd:.4f} mm"
                     for (a, b), (n, f, y, dd) in sorted(rows.items())) or "no contacts"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path)
    ap.add_argument("--sim-tips", choices=("hfield", "cells"), default="cells")
    ap.add_argument("--half-timestep", action="store_true", help="half the timestep and the contacts' time constant")
    ap.add_argument("--jaw-speed", type=float, help="the jaws' closing speed, m/s (default the stage's)")
    a = ap.parse_args(argv)
    from dataclasses import replace

    import mujoco
    import numpy as np

    from gafd_cad.verify import scene, trial
    from gafd_cad.verify.handcheck import grip_force
    from gafd_cad.verify.inputs import from_folder
    from gafd_cad.verify.stage import VerifyOptions, stage_geometry

    inp = from_folder(a.out)
    s = scene.SimSettings(tips_as=a.sim_tips)
    s = s if a.jaw_speed is None else replace(s, jaw_speed_m_s=a.jaw_speed)
    opts = VerifyOptions(trials=0, settings=s).resolved(inp.grooved)
    part, fingers = stage_geometry(inp, opts)
    s = opts.settings.halved() if a.half_timestep else opts.settings
    force, _ = grip_force(inp, opts)
    m = scene.build(inp, part, fingers, s, force).model()
    pick = trial.Pick(m, trial.PickSpec.of(inp), s, force)
    print(f"geometry error: part {part.error_mm:.3f} mm, fingers {[round(f.error_mm, 3) for f in fingers]} mm; "
          f"grip {force:g} N, timestep {s.timestep_s * 1000:g} ms, jaws {s.jaw_speed_m_s:g} m/s, mu {inp.mu:g}")
    pick.reset(trial.PoseError(0.0, 0.0, 0.0))
    d = pick.d
    d.qpos[pick.hand_q] = 0.0  # the hand at the grasp pose, the part where it was put
    ref = None
    for q in (0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0):
        pick.put_jaws(q * scene.MM)
        mujoco.mj_forward(m, d)
        ref = pick._rel()[0] if ref is None else ref  # the part's place in the hand at the grasp pose
        print(f"jaws {q:g} mm open: {_show(_by_pair(mujoco, m, d))}")
    pick.reset(trial.PoseError(0.0, 0.0, 0.0))
    sched = pick._schedule()
    pick.step_to(sched[2], pick._traj(sched, True))
    short = np.round(d.qpos[pick.jaw_q] / scene.MM, 3).tolist()
    print(f"end of closing (t {d.time:.3f} s): jaws {short} mm short, part moved "
          f"{np.round((pick._rel()[0] - ref) * 1000, 3).tolist()} mm in the hand from the grasp pose; {_show(_by_pair(mujoco, m, d))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
