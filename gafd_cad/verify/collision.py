"""The collision bodies of a verification: where the part's geometry must be exact (the boxes the
hand sweeps on the way in, grown by the pose error), and the part's and the fingers' bodies."""

from __future__ import annotations

import numpy as np

from . import pieces
from .inputs import SimInputs


def regions(inp: SimInputs, error=(2.0, 5.0), margin: float = 1.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Where the part's geometry must be exact (C, lo-hi boxes): what the fingertips and the jaws
    sweep on the way in (down from the approach's start, then along the stroke), grown by the
    pose ``error`` (mm, deg) and a margin; elsewhere nothing of the hand comes near the part."""
    out = []
    lift = inp.approach_lift_mm + 5.0
    stroke = inp.jaw_approach_mm - inp.jaw_grasp_mm  # how much further open the jaws come in
    boxes = [(f.jaw, lo, hi) for f in inp.fingers for t in f.tips for lo, hi in [t.box()]]
    boxes += [(int(b.name[-1]), b.lo, b.hi) for b in inp.boxes if b.name.startswith("jaw_")]
    mm, deg = error
    for jaw, lo, hi in boxes:
        dx = (-1.0 if jaw == 1 else 1.0) * stroke
        lo2 = np.minimum(lo, lo + np.array([dx, 0.0, -lift]))
        hi2 = np.maximum(hi, hi + np.array([dx, 0.0, -lift]))
        # the part turned by the pose error about its centre of mass moves by r sin(deg) there
        r = float(np.max(np.linalg.norm(np.array([[x, y] for x in (lo2[0], hi2[0]) for y in (lo2[1], hi2[1])])
                                        - inp.com_C[:2], axis=1)))
        grow = margin + mm + r * np.sin(np.radians(deg))
        out.append((lo2 - grow, hi2 + grow))
    return out


def geometry(inp: SimInputs, error_mm: float, coarse_error_mm: float, pose_error, step=None, *, tips_as: str,
             part_error_mm: float | None = None):
    """The collision bodies of the part and the fingers (``tips_as``: "hfield" or "cells", a
    resolved :class:`SimSettings`'s; the part's cells within ``part_error_mm``, None:
    ``error_mm``, see ``VerifyOptions.resolved``); ``step()`` after each (a progress bar: on a
    machined part each can take a minute)."""
    if tips_as not in pieces.TIPS_AS:
        raise ValueError(f"tips_as {tips_as!r}: resolve 'auto' first (VerifyOptions.resolved)")
    part = pieces.part_body("part", inp.part_solid, regions(inp, pose_error),
                            error_mm if part_error_mm is None else part_error_mm)
    if step:
        step()
    fingers = []
    for f in inp.fingers:
        fingers.append(pieces.finger_body(f.name, f.solid, f.tips, f.plate, error_mm, coarse_error_mm,
                                           "cells" if tips_as == "cells" else "hfield"))
        if step:
            step()
    return part, fingers


__all__ = ["geometry", "regions"]
