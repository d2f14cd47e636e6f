"""The options of a run, and the one place their defaults are written.

The CLI reads its defaults from these dataclasses (:data:`DEFAULTS`), the FreeCAD macro passes
options through the CLI, and the library and the tests build :class:`Options` directly.
"""

from __future__ import annotations

import os
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path

from .kinds import GraspChoice, Kernel, Method, TorsionModel
from .tolerances import RULES

#: largest number of grasp sets evaluated; above it sets are sampled uniformly
DEFAULT_BUDGET = 20_000_000
DEFAULT_GRIPPER = "robotiq_2f85"
DEFAULT_PART_MATERIAL = "abs"


@dataclass(frozen=True)
class DesignOptions:
    """What shapes the fingers (the design stage's subset of :class:`Options`)."""

    tip_width_mm: float | None = None  # along y (across the closing axis); default from the part's size
    tip_height_mm: float | None = None  # along the approach
    tip_depth_mm: float | None = None  # how far the tip block reaches into the part side of the contact
    clearance_mm: float = 0.0  # offset of the imprint (0: the exact contour)
    side_clearance_mm: float = 0.0  # more offset across the closing axis: the imprint's walls along the stroke
    position_error_mm: float = 1.0  # lead-in chamfers let the part self-centre within this error
    section_mm: tuple[float, float] | None = None  # body (thickness, width)
    gap_mm: float = 1.0  # free space kept between the fingers and anything they must not touch
    jaw_reserve_mm: float = RULES.jaw_reserve_mm  # stroke kept in hand beyond the grasp
    tip_to_part_top: bool = False  # the tip blocks stop at the part's top (envelope blocks)
    flat_tips: bool = False  # flat pads at the contacts, no imprint and no lead-in (--method pads, --tip-style pad)
    tip_style: str = "imprint"  # imprint | vee (a V-groove on round contacts, design/vee.py) | pad


@dataclass(frozen=True)
class Options:
    part: Path
    gripper: str | None = None  # a template name or a YAML path; None: DEFAULT_GRIPPER
    out: Path | None = None
    points: int = 100
    seed: int = 0
    grasp: GraspChoice = GraspChoice.AUTO
    finger_material: str | None = None  # None: the gripper's default finger material
    part_material: str = DEFAULT_PART_MATERIAL
    mu: float | None = None
    cone_edges: int = 8
    torsion_model: TorsionModel = TorsionModel.WINKLER
    deflection_mm: float | None = None
    solid: int | None = None
    top_k: int = 20
    budget: int = DEFAULT_BUDGET
    kernel: Kernel = Kernel.FAST
    workers: int = 0  # 0: every core (resolve_workers)
    force: bool = False
    grasp_only: bool = False
    #: the side the gripper comes from: "above" (the file's +Z, or the resting pose's up), a
    #: direction of the part's frame (+x, -y ... or nx,ny,nz), or "auto" (the search, .search)
    approach: str = "above"
    side_approach: bool = False  # --approach auto tries the four sides too (a part in a fixture)
    #: how the part lies: "model" (the file's orientation), "stable" or "stable:I" (its I-th
    #: most likely resting pose on a table, .arrange.rest)
    rest: str = "model"
    table_height_mm: float | None = None  # along the approach axis; default: the part's lowest point
    #: the part sits in a fixture (a nest) that keeps it still until the fingers have closed on it;
    #: the verification holds it there (default: free on the table)
    fixture: bool = False
    max_attempts: int = 20
    #: the order the design loop tries the sets: "robust" (score under pose error, .design.robust_rank)
    #: or "epsilon" (the nominal Ferrari-Canny epsilon, the seed's)
    rank: str = "robust"
    #: the closure the tips aim for: force (the seed's), form (they wrap until the closure LP says
    #: form closure, or the set fails) or auto (form where reachable, else force): .design.wrap
    closure: str = "force"
    robust_sets: int = 200  # the best realisable sets by epsilon that the robust pass scores
    friction_sigma: float = 0.1  # the spread of the friction coefficient in the robust pass (Dex-Net's)
    design: DesignOptions = field(default_factory=DesignOptions)
    safety_factor: float = 2.0
    acceleration_m_s2: float = 0.0
    obstacles: tuple[Path, ...] = ()  # STEP files of fixtures or neighbouring parts, in the part's frame
    html: bool = True  # write report.html
    method: Method = Method.GAFD
    # verification (the stage after the design)
    verify: bool = True
    trials: int = 50
    pose_error: tuple[float, float] | None = None  # (mm, deg); None: twice --position-error, 5 deg
    min_success: float = 0.95
    fresh: bool = False  # simulate every pick again instead of reusing kept results
    sim_tips: str = "auto"  # the fingertips in the simulation: auto, hfield or cells (SimSettings.tips_as)
    timestep_ms: float | None = None  # the simulation's timestep (None: SimSettings.of's default)
    require_verified: bool = False  # a design that does not pass is one more infeasible attempt
    grip_force_n: float | None = None  # None: the template's minimum, or what the payload check asks if more

    def out_dir(self) -> Path:
        return Path(self.out) if self.out else Path("gafd_out") / Path(self.part).stem


def _defaults(cls) -> dict:
    out = {}
    for f in fields(cls):
        if f.default is not MISSING:
            out[f.name] = f.default
        elif f.default_factory is not MISSING:
            out[f.name] = f.default_factory()
    return out


#: every default of :class:`Options` and :class:`DesignOptions` by field name
DEFAULTS: dict = {**_defaults(Options), **_defaults(DesignOptions)}


def resolve_workers(workers: int) -> int:
    """Processes for the grasp kernel: ``workers`` when positive, every core for 0."""
    return int(workers) if workers > 0 else (os.cpu_count() or 1)


def die_with_parent() -> None:
    """Linux: the kernel kills this process when its parent dies (PR_SET_PDEATHSIG), so a worker
    of a run that is killed (a timeout, the OOM killer, kill -9) does not go on burning a core."""
    import signal
    import sys

    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))
        except (OSError, AttributeError):
            pass
