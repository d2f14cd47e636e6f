"""``--closure form|auto``: fingertips that wrap further around the part until the contact
patches reach first-order form closure (the linear program of :mod:`..grasp.formclosure` on the
patches the fingers and the part share, :func:`.metrics.closure_of`).

From the set's clash-free design, each level widens and heightens the tip blocks and deepens the
imprint, in ``LEVELS`` equal steps towards the enveloping block (the part's width across the
closing axis plus a wall, twice its height, the imprint down to the part's middle plane along the
closing axis: :mod:`.envelope`'s sizes).  Every level is laid out and built like any design: the
stroke shadow keeps the part able to enter and leave along the opening (no undercut), the layout
keeps the stroke and the finger length, the clash check runs over the whole motion.  A level
that cannot be built or clashes is tried again without widening the tips (wider tips need the
jaws to open wider to pass the part), then without deepening the imprint; the way that works is
kept for the next levels.  The first level whose patches are form closure is taken; the first
level that no way can build ends the wrap, and its reason is what limited it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..kinds import Verdict
from ..options import DesignOptions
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


#: what a wrap level grows: everything, then (when that cannot be built or clashes) all but the
#: width (wider tips need the jaws to open wider to pass the part), then all but the depth
GROWTHS = (("width", "height", "depth"), ("height", "depth"), ("width", "height"))


def level_options(d, arr, level: int, levels: int = LEVELS, grow=GROWTHS[0]) -> DesignOptions:
    """The design options of wrap ``level`` (1..levels) from the design ``d``'s own tips, growing
    the tip sizes named in ``grow``."""
    w0, h0, d0 = d.layout.tip
    nodes_C = d.pose.to_C(arr.cloud.mesh_nodes)
    span_y = float(np.ptp(nodes_C[:, 1]))
    height = float(np.ptp(nodes_C[:, 2]))
    xs = d.pose.contacts_C[:, 0]
    half = 0.5 * float(np.ptp(xs)) if len(xs) > 1 else d0
    wE, hE, dE = span_y + 2 * WALL_MM, 2.0 * height, max(d0, half - 0.5 * d.options.gap_mm)
    f = level / levels

    def size(name, v0, vE):
        return max(v0, v0 + f * (vE - v0)) if name in grow else v0
    return replace(d.options, tip_width_mm=size("width", w0, wE), tip_height_mm=size("height", h0, hE),
                   tip_depth_mm=size("depth", d0, dE))


def _try(rebuild, o: DesignOptions):
    """(the clash-free design ``rebuild(o)`` gives, "") or (None, why not)."""
    from ..occ import OCC_ERRORS

    try:
        dk = rebuild(o)
    except Infeasible as e:
        return None, str(e)
    except OCC_ERRORS as e:
        return None, f"OpenCascade failed ({str(e).strip()[:80]})"
    bad = [p for p in dk.pairs if p.verdict == Verdict.CLASH]
    if bad:
        return None, "; ".join(clash.clash_reason(p) for p in bad)
    return dk, ""


def wrap(d, arr, rebuild, closure_of, levels: int = LEVELS) -> Wrap:
    """Wrap the tips of the clash-free design ``d`` until form closure (``closure_of(design) ->
    (closure, margin)``) or a limit; ``rebuild(options)`` lays out and builds the same set with
    other design options (the loop's ``plan`` and ``build_design``)."""
    closure, _ = closure_of(d)
    if closure == "form":
        return Wrap(d, 0, closure, "")
    notes = []
    grows = GROWTHS
    for k in range(1, levels + 1):
        built, why = None, None
        for grow in grows:
            o = level_options(d, arr, k, levels, grow)
            what = (f"wrap {k}/{levels}: tips {o.tip_width_mm:.1f} x {o.tip_height_mm:.1f} mm, imprint "
                    f"{o.tip_depth_mm:.1f} mm deep")
            dk, reason = _try(rebuild, o)
            if dk is not None:
                built, grows = (dk, what), (grow,)  # the next levels grow the same way
                break
            why = why or f"{what}: {reason}"
        if built is None:
            return Wrap(None, k, closure, why, tuple(notes))
        dk, what = built
        closure, margin = closure_of(dk)
        notes.append(f"{what}: {closure} closure" + (f" (LP margin {margin:.3g})" if closure == "form" else ""))
        if closure == "form":
            return Wrap(dk, k, closure, "", tuple(notes))
    return Wrap(None, levels, closure, f"wrap {levels}/{levels} still gives {closure} "
                                       f"closure only", tuple(notes))


__all__ = ["LEVELS", "Wrap", "level_options", "wrap"]
