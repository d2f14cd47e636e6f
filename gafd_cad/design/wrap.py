"""``--closure form|auto``: fingertips that wrap further around the part until the contact
patches reach first-order form closure (the linear program of :mod:`..grasp.formclosure` on the
patches the fingers and the part share, :func:`.metrics.closure_of`).

From the set's clash-free design, each level widens and heightens the tip blocks and deepens the
imprint, in ``LEVELS`` equal steps towards the enveloping block (the part's width across the
closing axis plus a wall, twice its height, the imprint down to the part's middle plane along the
closing axis: :mod:`.envelope`'s sizes).  Every level is laid out and built like any design: the
stroke shadow keeps the part able to enter and leave along the opening (no undercut), the layout
keeps the stroke and the finger length, the clash check runs over the whole motion.  The first
level whose patches are form closure is taken; the first level that cannot be built or clashes
ends the wrap, and its reason is what limited it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..kinds import Verdict
from ..options import DesignOptions
from ..tolerances import TOL, Tolerances
from . import clash
from .envelope import WALL_MM
from .pose import Infeasible

#: steps from the set's own tips to the enveloping block
LEVELS = 3


@dataclass(frozen=True)
class Wrap:
    design: object | None  # the form-closed Design, or None
    levels_tried: int
    closure: str  # of the last design built: form | force | none
    limit: str  # what stopped the wrap ("" when form closure was reached)
    notes: tuple[str, ...] = ()


def level_options(d, arr, level: int, levels: int = LEVELS) -> DesignOptions:
    """The design options of wrap ``level`` (1..levels) from the design ``d``'s own tips."""
    w0, h0, d0 = d.layout.tip
    nodes_C = d.pose.to_C(arr.cloud.mesh_nodes)
    span_y = float(np.ptp(nodes_C[:, 1]))
    height = float(np.ptp(nodes_C[:, 2]))
    xs = d.pose.contacts_C[:, 0]
    half = 0.5 * float(np.ptp(xs)) if len(xs) > 1 else d0
    wE, hE, dE = span_y + 2 * WALL_MM, 2.0 * height, max(d0, half - 0.5 * d.options.gap_mm)
    f = level / levels
    return replace(d.options, tip_width_mm=max(w0, w0 + f * (wE - w0)), tip_height_mm=max(h0, h0 + f * (hE - h0)),
                   tip_depth_mm=max(d0, d0 + f * (dE - d0)))


def wrap(d, arr, setup, closure_of, tol: Tolerances = TOL, levels: int = LEVELS) -> Wrap:
    """Wrap the tips of the clash-free design ``d`` until form closure (``closure_of(design) ->
    (closure, margin)``) or a limit."""
    from ..occ import OCC_ERRORS
    from .loop import build_design, plan

    closure, _ = closure_of(d)
    if closure == "form":
        return Wrap(d, 0, closure, "")
    notes = []
    for k in range(1, levels + 1):
        o = level_options(d, arr, k, levels)
        what = f"wrap {k}/{levels}: tips {o.tip_width_mm:.1f} x {o.tip_height_mm:.1f} mm, imprint {o.tip_depth_mm:.1f} mm deep"
        try:
            pose, part_C, lay = plan(d.grasp, arr, setup, o, tol)
            dk = build_design(d.grasp, arr, setup, o, pose, part_C, lay, tol, d.payload)
        except Infeasible as e:
            return Wrap(None, k, closure, f"{what}: {e}", tuple(notes))
        except OCC_ERRORS as e:
            return Wrap(None, k, closure, f"{what}: OpenCascade failed ({str(e).strip()[:80]})", tuple(notes))
        bad = [p for p in dk.pairs if p.verdict == Verdict.CLASH]
        if bad:
            return Wrap(None, k, closure, f"{what}: " + "; ".join(clash.clash_reason(p) for p in bad), tuple(notes))
        closure, margin = closure_of(dk)
        notes.append(f"{what}: {closure} closure" + (f" (LP margin {margin:.3g})" if closure == "form" else ""))
        if closure == "form":
            return Wrap(dk, k, closure, "", tuple(notes))
    return Wrap(None, levels, closure, f"wrap {levels}/{levels} (the enveloping block's size) still gives {closure} "
                                       f"closure only", tuple(notes))


__all__ = ["LEVELS", "Wrap", "level_options", "wrap"]
