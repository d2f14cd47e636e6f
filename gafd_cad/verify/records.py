"""What a simulated pick is given and what it gives back (plain, picklable records: they travel
to the worker processes and into the store of results by content hash)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class PoseError:
    dx_mm: float  # in the table plane, along the closing axis
    dy_mm: float  # in the table plane, across it
    yaw_deg: float  # about the vertical through the centre of mass

    @staticmethod
    def sample(rng: np.random.Generator, mm: float, deg: float) -> "PoseError":
        x, y, a = rng.uniform(-1.0, 1.0, 3)
        return PoseError(float(x * mm), float(y * mm), float(a * deg))


@dataclass(frozen=True)
class TrialResult:
    index: int
    error: PoseError
    #: success | not_lifted (not gripped) | dropped (gripped, then lost) | slipped | clash (the hand
    #: pushed the part on the way down) | unstable (the part rolled or toppled on the table by itself)
    outcome: str
    rise_mm: float
    slip_mm: float  # the largest displacement in the hand from the end of closing on
    slip_deg: float
    grip_force_n: float  # finger 1's mean contact force on the part along the closing axis, through the hold
    grip_force_spread: float  # (max - min) / mean of that force through the hold
    shortfall_mm: float  # the fingers stopped this far short of the designed contacts (per side)
    penetration_mm: float  # the deepest finger-part penetration through the hold
    seconds: float
    alone_mm: float = 0.0  # how far the part moved on the table before the hand first touched it
    alone_deg: float = 0.0  # and turned
    #: steps at which MuJoCo's arena was full, so it dropped contacts (or constraints): not physics then
    overflow: int = 0

    def to_dict(self) -> dict:
        d = asdict(self)
        d.update(d.pop("error"))
        return d


@dataclass(frozen=True)
class PickSpec:
    """The numbers a trial needs besides the model (picklable, for the worker processes)."""

    grasp_type: str
    jaw_grasp_mm: float
    jaw_approach_mm: float
    jaw_range_mm: tuple[float, float]
    approach_lift_mm: float
    com_C: tuple[float, float, float]
    #: the part sits in a fixture (--fixture): it keeps it still until the fingers have closed, then
    #: lets it go
    fixture: bool = False

    @staticmethod
    def of(inp) -> "PickSpec":
        return PickSpec(str(inp.grasp_type), inp.jaw_grasp_mm, inp.jaw_approach_mm, inp.jaw_range(1),
                        inp.approach_lift_mm, tuple(map(float, inp.com_C)), bool(getattr(inp, "fixture", False)))
