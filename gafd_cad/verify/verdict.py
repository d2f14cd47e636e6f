"""The verdict's bounds and the reasons a verification is inconclusive (its figures are not to be
trusted as physics): the fingers not reaching the designed contacts or sinking into the part, a
finer geometry or timestep moving the success rate, a full contact arena, a part that does not
rest where the design put it."""

from __future__ import annotations

import numpy as np

#: fidelity bounds at the nominal pose (mm)
MAX_SHORTFALL_MM = 0.3
MAX_PENETRATION_MM = 0.2
#: a finer geometry may move the success rate by this much before the verdict is inconclusive
MAX_REFINE_SHIFT = 0.10


def wilson_lower(k: int, n: int, z: float = 1.959964) -> float:
    """The Wilson score interval's lower end for k successes in n trials (95 %)."""
    if n == 0:
        return 0.0
    p = k / n
    return float((p + z * z / (2 * n) - z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))) / (1 + z * z / n))


def within_bounds(nominal) -> bool:
    """The nominal pick's fingers stop within the shortfall bound and sink no deeper than the
    penetration bound."""
    return abs(nominal.shortfall_mm) <= MAX_SHORTFALL_MM and nominal.penetration_mm <= MAX_PENETRATION_MM


def reasons(nominal, overlap: dict, refine: dict | None, retime: dict | None, arena_full: int,
            refine_crash: str, arena_mb: float, tips_as: str = "hfield", switched: dict | None = None,
            budget: int | None = None) -> list[str]:
    """Why the verdict is inconclusive, one clause a reason (none: the figures stand).
    ``nominal``: the nominal pick's TrialResult; ``overlap``: each finger's geometry into the
    part's at the contacts (mm); ``refine`` / ``retime``: the finer passes' records; ``arena_full``:
    the base picks whose contacts filled MuJoCo's arena of ``arena_mb`` MB, the tips given as ``tips_as``;
    ``switched``: the stage's own try of the tips as cells after their height fields overflowed it;
    ``budget``: the height fields' contact budget (a pick past it stops, counted as overflowed)."""
    stable = refine is None or abs(refine["shift"]) <= MAX_REFINE_SHIFT
    steady = retime is None or abs(retime["shift"]) <= MAX_REFINE_SHIFT
    why = []
    if nominal.outcome == "unstable":  # the fingers never met the part where it was designed to be
        why.append(f"the part does not rest on the table in the design's pose: at the nominal pose it moved "
                   f"{nominal.alone_mm:.0f} mm and turned {nominal.alone_deg:.0f} deg by itself before the hand "
                   f"touched it (it rolls, topples or falls); design for a pose it rests in (--rest stable) or, "
                   f"if a fixture holds it so, say it with --fixture")
    elif abs(nominal.shortfall_mm) > MAX_SHORTFALL_MM:
        worst = max(overlap, key=overlap.get, default=None)
        at = f"; {worst}'s collision geometry overlaps the part's {overlap[worst]:.2f} mm at the designed contacts" \
            if worst and overlap[worst] > MAX_SHORTFALL_MM else ""
        why.append(f"the fingers stop {nominal.shortfall_mm:.2f} mm from the designed contacts (bound {MAX_SHORTFALL_MM} mm"
                   f"{at})")
    if nominal.penetration_mm > MAX_PENETRATION_MM:
        why.append(f"they sink {nominal.penetration_mm:.2f} mm into the part (bound {MAX_PENETRATION_MM} mm)")
    if not stable:
        why.append(f"a twice finer geometry moves the success rate by {100 * refine['shift']:+.0f} points")
    if not steady:
        why.append(f"half the timestep ({1000 * retime['timestep_s']:g} ms, the contacts' time constant halved with it) "
                   f"moves the success rate by {100 * retime['shift']:+.0f} points; verify with --timestep "
                   f"{1000 * retime['timestep_s']:g} (and less, until a half step no longer does)")
    full = arena_full + sum(x["overflowed"] for x in (refine, retime) if x)
    if full:  # a full arena drops contacts: a part "dropped" then may only have lost them
        if switched and switched.get("kept") == "hfield":  # the stage tried the cells itself
            tried = (f"they could not be simulated ({switched['error']})" if switched.get("error") else
                     f"they overflowed it in {switched['cells_arena_full']} pick(s)")
            way = f"the tips' height fields overflowed it, and with the tips as exact cells {tried}; report the part"
        elif switched:  # the cells were kept and overflowed in a later pick
            way = ("the tips' height fields overflowed it first, so the picks ran with the tips as exact cells, which "
                   "overflowed it too; report the part")
        elif tips_as == "hfield":
            way = "a height-field tip makes up to 50 a part cell; verify with --sim-tips cells (exact tip cells make a few)"
        else:
            way = "the tips were exact cells already; report the part"
        past = f" (or the contacts passed the budget of {budget}, which stops a pick)" if budget is not None else ""
        why.append(f"MuJoCo's {arena_mb:g} MB arena was full{past} in {full} simulated pick(s), so it dropped contacts "
                   f"and their outcomes are not physics ({way})")
    if refine_crash:
        why.append("the twice finer geometry or timestep could not be simulated (MuJoCo crashed on it: its contacts "
                   f"overflow the {arena_mb:g} MB arena), so the figures of the base geometry are not confirmed")
    return why


__all__ = ["MAX_PENETRATION_MM", "MAX_REFINE_SHIFT", "MAX_SHORTFALL_MM", "reasons", "wilson_lower", "within_bounds"]
