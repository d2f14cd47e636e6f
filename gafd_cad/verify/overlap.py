"""The collision geometry where the design puts it: the hand at the grasp pose, the jaws at the
designed contacts, the part at its nominal pose, nothing moving.  The exact fingers touch the
part there (within the design's clearance), so any depth MuJoCo finds between a finger's
geometry and the part's is that geometry's own error at the contacts.  The fingers' stop in a
pick mixes it with the part's motion; this names the finger whose geometry is at fault."""

from __future__ import annotations

from .records import PoseError
from .scene import MM


def at_contacts(pick) -> dict[str, float]:
    """The deepest overlap (mm) of each finger's collision geometry with the part's, at the
    designed contacts (0 where they only touch); keyed by the finger's name (the gripper's own
    jaws too, as "the gripper's jaw1": at the grasp pose they should not reach the part at all)."""
    m, d, mj = pick.m, pick.d, pick.mj
    pick.reset(PoseError(0.0, 0.0, 0.0))
    d.qpos[pick.hand_q] = 0.0
    pick.put_jaws(0.0)
    mj.mj_forward(m, d)
    names = {}
    for g in pick.finger_geoms:
        name = mj.mj_id2name(m, mj.mjtObj.mjOBJ_GEOM, g) or ""
        names[g] = name.rsplit("_", 1)[0] if name.startswith("finger") else f"the gripper's {m.body(m.geom_bodyid[g]).name}"
    out = {n: 0.0 for n in sorted(set(names.values()))}
    for c in d.contact[:d.ncon]:
        for a, b in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
            if a in pick.part_geoms and b in names:
                out[names[b]] = max(out[names[b]], -float(c.dist) / MM)
    pick.reset(PoseError(0.0, 0.0, 0.0))
    return {n: round(v, 4) for n, v in out.items()}
