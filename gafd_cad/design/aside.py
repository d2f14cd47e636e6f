"""Why the sets ranked above the designed one were not designed.

Table 1 ranks every force-closure set by epsilon; the design loop tries only the sets the
gripper can realise from the approach side (:func:`.pose.screen`) and that the grip force can
hold (:mod:`.payload`), and takes the next one when a set fails.  For each set of the ranking
this module names what happened to it: realisable or not (the screen's rule), and, for the sets
above the designed one, the rule that set it aside.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..grasp.ranking import RankedSet
from ..tolerances import RULES, TOL, DesignRules, Tolerances
from .loop import Attempt
from .pose import Infeasible, Setup, place, screen, screen_reason

GRIPPER, PAYLOAD, ATTEMPT, ROBUST, NOT_TRIED = "gripper", "payload", "attempt", "robust rank", "not tried"


@dataclass(frozen=True)
class SetAside:
    """A set ranked above the designed one, and the rule that kept it from being designed."""

    grasp_id: str
    rank: int  # in Table 1
    epsilon: float
    rule: str  # GRIPPER, PAYLOAD, ATTEMPT or NOT_TRIED
    reason: str

    def to_dict(self) -> dict:
        return {"grasp_id": self.grasp_id, "rank": self.rank, "epsilon": self.epsilon, "rule": self.rule,
                "reason": self.reason}


def realisable(ranked: Sequence[RankedSet], points: np.ndarray, inward: np.ndarray, setup: Setup,
               tol: Tolerances = TOL, rules: DesignRules = RULES) -> list[str | None]:
    """For each ranked set, None when the gripper can realise it from the approach side, else
    why not: the screen decides, the grasp pose's own check words it with the set's figures."""
    if not ranked:
        return []
    combos = np.array([r.samples for r in ranked], dtype=np.int64)
    codes = screen(points, inward, combos, setup, tol, rules)
    out: list[str | None] = []
    for r, c, idx in zip(ranked, codes, combos):
        if c == 0:
            out.append(None)
            continue
        try:
            place(points[idx], inward[idx], r.type, setup, tol, rules)
            out.append(screen_reason(c, tol, rules, setup.max_span_mm))
        except Infeasible as e:
            out.append(str(e))
    return out


def set_aside(ranked: Sequence[RankedSet], screened: Sequence[str | None], designed_id: str | None,
              attempts: Sequence[Attempt], payload_reasons: dict, robust_below: dict | None = None) -> list[SetAside]:
    """The sets of ``ranked`` above the designed one (all of them when none was designed), each
    with its rule.  ``payload_reasons``: set id (``GS-n``) -> the payload check's reason where the grip
    force cannot hold that set; ``robust_below``: set id -> why the robust ranking put it after the
    designed set (``--rank robust``)."""
    tried = {a.grasp_id: a for a in attempts}
    out = []
    for r, why in zip(ranked, screened):
        gid = f"GS-{r.set_id}"
        if gid == designed_id:
            break
        a = tried.get(gid)
        if why is not None:
            rule, reason = GRIPPER, f"the gripper cannot realise it: {why}"
        elif a is not None:
            rule, reason = ATTEMPT, f"design attempt {a.outcome}: {a.reason}"
        elif gid in payload_reasons:
            rule, reason = PAYLOAD, f"the grip force cannot hold it: {payload_reasons[gid]}"
        elif robust_below and gid in robust_below:
            rule, reason = ROBUST, robust_below[gid]
        else:
            rule, reason = NOT_TRIED, "not tried: the design loop stopped before it (--max-attempts)"
        out.append(SetAside(gid, r.rank, r.epsilon, rule, reason))
    return out


def summary_lines(aside: Sequence[SetAside], shown: int = 4) -> list[str]:
    """The first ``shown`` sets with their reasons, then a count of the rest by rule."""
    lines = [f"{s.grasp_id} (rank {s.rank}): {s.reason}" for s in aside[:shown]]
    rest = aside[shown:]
    if rest:
        counts: dict[str, int] = {}
        for s in rest:
            counts[s.rule] = counts.get(s.rule, 0) + 1
        lines.append(f"and {len(rest)} more (" + ", ".join(f"{n} {rule}" for rule, n in counts.items())
                     + "; report.json set_aside lists them)")
    return lines


__all__ = ["ATTEMPT", "GRIPPER", "NOT_TRIED", "PAYLOAD", "SetAside", "realisable", "set_aside", "summary_lines"]
