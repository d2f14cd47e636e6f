"""The checks of a run's :class:`~.options.Options` before anything is loaded: one line naming
the bad option and what it takes (exit 2)."""

from __future__ import annotations

from .arrange import rest
from .design import pose
from .errors import UsageError
from .kinds import GraspChoice, Method
from .options import Options
from .tolerances import RULES


def check_options(opts: Options) -> None:
    if opts.points < 2:
        raise UsageError(f"--points must be at least 2, got {opts.points}")
    if opts.points > RULES.max_points:
        raise UsageError(f"--points {opts.points} is more than the {RULES.max_points} gafd-cad samples; use fewer points")
    for name, kind in (("grasp", GraspChoice), ("method", Method)):
        value = getattr(opts, name)
        if value not in set(kind):
            raise UsageError(f"--{name} must be {', '.join(kind)}, got {value!r}")
    if opts.require_verified and not opts.verify:
        raise UsageError("--require-verified needs the verification that --no-verify skips; drop one of them")
    if opts.trials < 0:
        raise UsageError(f"--trials must be 0 or more, got {opts.trials}")
    if not 0.0 <= opts.min_success <= 1.0:
        raise UsageError(f"--min-success must lie in [0, 1], got {opts.min_success:g}")
    if opts.pose_error is not None and (opts.pose_error[0] < 0 or opts.pose_error[1] < 0):
        raise UsageError(f"--pose-error takes MM,DEG of 0 or more, got {opts.pose_error}")
    if opts.grip_force_n is not None and opts.grip_force_n <= 0:
        raise UsageError(f"--grip-force must be above 0 N, got {opts.grip_force_n:g}")
    rest.parse_rest(opts.rest)
    if opts.side_approach and opts.approach != "auto":
        raise UsageError("--side-approach chooses the sides --approach auto tries; add --approach auto or drop it")
    if opts.approach == "auto" or opts.gripper == "auto":
        raise UsageError("--approach auto and the gripper auto run several designs: use gafd_cad.search.run")
    if opts.approach != "above":
        try:
            pose.parse_direction(opts.approach)
        except ValueError:
            raise UsageError(f"--approach must be above, +x, -y, +z ... or three numbers nx,ny,nz not all zero, got "
                             f"{opts.approach!r}") from None
    if opts.closure not in ("force", "form", "auto"):
        raise UsageError(f"--closure must be force, form or auto, got {opts.closure!r}")
    if opts.rank not in ("robust", "epsilon"):
        raise UsageError(f"--rank must be robust or epsilon, got {opts.rank!r}")
    if opts.robust_sets < 1:
        raise UsageError("--robust-sets must be at least 1")
    if opts.friction_sigma < 0:
        raise UsageError(f"--friction-sigma must be 0 or more, got {opts.friction_sigma:g}")
    if opts.top_k < 1:
        raise UsageError("--top must be at least 1")
    if opts.budget < 1:
        raise UsageError("--budget must be at least 1")
