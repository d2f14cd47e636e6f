"""The ``gafd-cad`` command line.  Only this module prints, configures logging and draws
progress bars; every stage below it logs through ``logging`` and raises GafdError.

``gafd-cad PART [GRIPPER] ...`` designs fingers; ``gafd-cad rebuild params.yaml -o OUT`` rebuilds
them from edited parameters.  Heavy libraries (OpenCascade, VTK) load only once the command
line is parsed, so ``--help`` and a bad command line answer at once.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import threading
from pathlib import Path

from . import __version__, supervise
from .cliargs import (
    _floats,
    _nonneg_float,
    _Parser,
    _positive_float,
    _positive_int,
    _verify_arguments,
    build_rebuild_parser,
    build_verify_parser,
)
from .errors import ExitCode, GafdError, UsageError
from .kinds import GraspChoice, Kernel, Method, TorsionModel
from .options import (
    DEFAULT_GRIPPER,
    DEFAULT_PART_MATERIAL,
    DEFAULTS,
    DesignOptions,
    Options,
)

log = logging.getLogger("gafd_cad")

EPILOG = """\
examples:
  gafd-cad parts/ping_pong_ball.step                       the seed's ball, default gripper (Robotiq 2F-85)
  gafd-cad parts/emergency_lamp_cap.step --grasp internal  fingers that open inside the cap
  gafd-cad part.step schunk_pgn_plus_p_80 -o fingers/      another gripper of the library, own folder
  gafd-cad part.step auto --rest stable --approach auto    every gripper, the part as it lies, the best side

other commands:
  gafd-cad rebuild params.yaml -o OUT   rebuild the fingers from an edited params.yaml
  gafd-cad verify OUT                   verify a finished design in simulation again (see gafd-cad verify -h)

exit codes: 0 ok, 1 internal error (a bug), 2 bad command line, 3 part file unreadable,
4 part not a usable solid, 5 gripper/materials file problem, 6 no force-closure grasp,
7 no clash-free design, 8 gripper cannot hold the part, 9 output folder problem, 10 timeout,
11 no design passed the verification (--require-verified).
See README.md for the outputs."""


def build_parser() -> argparse.ArgumentParser:
    D = DEFAULTS
    p = _Parser(
        prog="gafd-cad",
        description="Design custom fingers for a parallel-jaw gripper from a STEP part (Generic Automated "
                    "Finger Design).",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("part", type=Path, nargs="?", help="the workpiece, a STEP file (.step/.stp)")
    p.add_argument("gripper", nargs="?", default=None,
                   help=f"gripper template name (see --list-grippers), a gripper YAML file, or auto: design with every "
                        f"template and keep the first whose design passes (default: {DEFAULT_GRIPPER})")
    p.add_argument("-o", "--out", type=Path, help="output folder (default: ./gafd_out/<part name>/)")
    p.add_argument("--force", action="store_true", help="replace an earlier result in the output folder")
    p.add_argument("--list-grippers", action="store_true", help="print the gripper templates and exit")
    p.add_argument("--list-materials", action="store_true", help="print the materials of materials.yaml and exit")
    g = p.add_argument_group("data arrangement")
    g.add_argument("--solid", type=_positive_int, help="which solid of a multi-solid STEP file (1-based)")
    g.add_argument("--part-material", default=D["part_material"],
                   help=f"workpiece material (default: {DEFAULT_PART_MATERIAL}); see --list-materials")
    g.add_argument("--finger-material", help="finger material (default: the gripper template's)")
    g.add_argument("--mu", type=_nonneg_float, help="override the friction coefficient of the material pair")
    g.add_argument("--deflection", type=_positive_float, metavar="MM",
                   help="mesh deflection in mm (default: 0.2%% of the part's diagonal)")
    g = p.add_argument_group("grasp")
    g.add_argument("--points", type=_positive_int, default=D["points"],
                   help=f"random sample points N (default {D['points']})")
    g.add_argument("--seed", type=int, default=D["seed"], help=f"random seed (default {D['seed']})")
    g.add_argument("--grasp", choices=list(GraspChoice), default=D["grasp"],
                   help="grasp type: external (jaws close on the part), internal (jaws open inside it), "
                        "auto (best of both, default)")
    g.add_argument("--cone-edges", type=_positive_int, default=D["cone_edges"],
                   help=f"friction cone edges m (default {D['cone_edges']})")
    g.add_argument("--torsion-model", choices=list(TorsionModel), default=D["torsion_model"],
                   help=f"contact pressure model for the soft finger's torsion lever (default {D['torsion_model']})")
    g.add_argument("--top", type=_positive_int, default=D["top_k"], help=f"ranked sets to report (default {D['top_k']})")
    g.add_argument("--budget", type=_positive_int, default=D["budget"],
                   help=f"largest number of grasp sets evaluated; more are sampled uniformly (default {D['budget']:.0e})")
    g.add_argument("--kernel", choices=list(Kernel), default=D["kernel"],
                   help="grasp kernel: fast (exact, pruned) or brute (one hull per set, as the seed)")
    g.add_argument("--workers", type=int, default=D["workers"], help="processes for hulls (default 0: all cores)")
    g.add_argument("--grasp-only", action="store_true", help="stop after ranking the grasps (no fingers)")
    d = p.add_argument_group("finger design")
    d.add_argument("--method", choices=list(Method), default=D["method"],
                   help="gafd (default): fingertips at the best grasp set; envelope: blocks minus the whole "
                        "part side, as Velasco and Newman 1998 and SCHUNK eGrip make them")
    d.add_argument("--approach", default=D["approach"],
                   help="the side the gripper comes from: above (default: the file's +Z, or the resting pose's up "
                        "with --rest stable), a direction of the part's frame (+x, -y ... or nx,ny,nz), or auto: "
                        "design from above, and from the four sides with --side-approach, and keep the best")
    d.add_argument("--side-approach", action="store_true",
                   help="with --approach auto, try the four sides too (a part held in a fixture open at the side)")
    d.add_argument("--rest", default=D["rest"], metavar="model|stable[:I]",
                   help="how the part lies on the table: model (default, the file's orientation) or stable[:I], its "
                        "I-th most likely resting pose (1 when I is left out; report.json lists them)")
    d.add_argument("--table-height", type=float, metavar="MM",
                   help="the table plane's position along the approach axis (default: the part's lowest point)")
    d.add_argument("--max-attempts", type=_positive_int, default=D["max_attempts"],
                   help=f"grasp sets tried before giving up ({D['max_attempts']})")
    d.add_argument("--rank", choices=("robust", "epsilon"), default=D["rank"],
                   help="the order the design loop tries the grasp sets: robust (default: epsilon_p10 under "
                        "--pose-error and friction spread, weighed by the torque about the contacts) or epsilon "
                        "(the nominal Ferrari-Canny epsilon, the seed's); Table 1 shows both")
    d.add_argument("--closure", choices=("force", "form", "auto"), default=D["closure"],
                   help="force (default): the tips hold by friction at the contacts; form: they wrap further round the "
                        "part (wider, taller tips, a deeper imprint, towards an enveloping block) until the patches they "
                        "share with it hold it without friction, or the set fails; auto: form where reachable")
    d.add_argument("--robust-sets", type=_positive_int, default=D["robust_sets"], metavar="M",
                   help=f"the best realisable sets by epsilon scored under pose error (default {D['robust_sets']})")
    d.add_argument("--friction-sigma", type=_nonneg_float, default=D["friction_sigma"], metavar="S",
                   help=f"spread of the friction coefficient in that score (default {D['friction_sigma']:g})")
    d.add_argument("--tip-size", type=_floats(2), metavar="W,H",
                   help="fingertip width (across the closing axis) and height (along the approach), mm")
    d.add_argument("--tip-depth", type=_positive_float, metavar="MM",
                   help="how far the tip block reaches past the contact into the part's contour (mm)")
    d.add_argument("--clearance", type=_nonneg_float, default=D["clearance_mm"], metavar="MM",
                   help="offset of the tip's imprint from the part (default 0: the exact contour)")
    d.add_argument("--position-error", type=_nonneg_float, default=D["position_error_mm"], metavar="MM",
                   help=f"lead-in chamfers let the part self-centre within this error (default {D['position_error_mm']:g} mm)")
    d.add_argument("--section", type=_floats(2), metavar="T,W", help="finger body section thickness, width (mm)")
    d.add_argument("--gap", type=_positive_float, default=D["gap_mm"], metavar="MM",
                   help=f"free space kept around the fingers (default {D['gap_mm']:g} mm)")
    d.add_argument("--obstacle", type=Path, action="append", default=[], metavar="STEP",
                   help="a fixture or neighbouring part (STEP, in the part's frame) the gripper must not touch; "
                        "repeat for several")
    d.add_argument("--safety-factor", type=_positive_float, default=D["safety_factor"],
                   help=f"payload safety factor S (default {D['safety_factor']:g})")
    d.add_argument("--acceleration", type=_nonneg_float, default=D["acceleration_m_s2"], metavar="M_S2",
                   help="robot acceleration for the payload check (m/s2, default 0)")
    v = p.add_argument_group("verification (MuJoCo: pick, lift, hold, shake under pose error)")
    v.add_argument("--no-verify", action="store_true", help="skip the verification stage")
    v.add_argument("--require-verified", action="store_true",
                   help="a design that does not pass the verification is one more failed attempt: try the next set")
    _verify_arguments(v, D)
    o = p.add_argument_group("output")
    o.add_argument("--json", action="store_true", help="print report.json on stdout (no progress bars)")
    o.add_argument("--no-html", action="store_true", help="do not render report.html (saves a few seconds)")
    o.add_argument("--timeout", type=_positive_float, metavar="SECONDS",
                   help="stop cleanly after this many seconds (exit code 10, nothing written)")
    o.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    o.add_argument("-v", "--verbose", action="store_true", help="log every step (and tracebacks of internal errors)")
    p.add_argument("--version", action="version", version=f"gafd-cad {__version__}")
    return p


def _verify(argv: list[str]) -> int:
    args = build_verify_parser().parse_args(argv)
    _setup_logging(args.verbose, args.quiet or args.json)
    from .errors import NotVerified
    from .verify.folder import verify_folder
    from .verify.outputs import lines
    from .verify.stage import VerifyOptions

    mm, deg = args.pose_error if args.pose_error else (None, 5.0)
    opts = VerifyOptions(trials=args.trials, pose_error_mm=mm, pose_error_deg=deg, min_success=args.min_success,
                         seed=args.seed, grip_force_n=args.grip_force, workers=args.workers,
                         reuse=not args.fresh)
    show = not (args.json or args.quiet) and sys.stderr.isatty()
    bars = _Bars(show)
    v = verify_folder(args.out, opts, args.use_scene, bars("verify"), bars("collision geometry"))
    if args.json:
        print(json.dumps(v.summary, indent=2, default=str))
    elif not args.quiet:
        print("\n".join(lines(v.summary)))
        print(f"output    {Path(args.out).resolve() / 'verification.json'}")
    if args.strict and v.summary["verdict"] != "pass":
        raise NotVerified(f"the verdict is {v.summary['verdict']}, not pass ({v.summary['successes']}/"
                          f"{v.summary['trials']} picks held); see {Path(args.out) / 'verification.json'}")
    return 0


def options_from(args: argparse.Namespace) -> Options:
    """The run's :class:`Options` from the parsed command line."""
    tip = args.tip_size or (None, None)
    design = DesignOptions(tip_width_mm=tip[0], tip_height_mm=tip[1], tip_depth_mm=args.tip_depth,
                           clearance_mm=args.clearance, position_error_mm=args.position_error,
                           section_mm=args.section, gap_mm=args.gap)
    return Options(
        part=args.part, gripper=args.gripper, out=args.out, points=args.points, seed=args.seed,
        grasp=GraspChoice(args.grasp), finger_material=args.finger_material, part_material=args.part_material,
        mu=args.mu, cone_edges=args.cone_edges, torsion_model=TorsionModel(args.torsion_model),
        deflection_mm=args.deflection, solid=args.solid, top_k=args.top, budget=args.budget,
        kernel=Kernel(args.kernel), workers=args.workers, force=args.force, grasp_only=args.grasp_only,
        approach=args.approach, side_approach=args.side_approach, rest=args.rest,
        table_height_mm=args.table_height, max_attempts=args.max_attempts, rank=args.rank, closure=args.closure,
        robust_sets=args.robust_sets, friction_sigma=args.friction_sigma, design=design,
        safety_factor=args.safety_factor, acceleration_m_s2=args.acceleration, obstacles=tuple(args.obstacle),
        html=not args.no_html, method=Method(args.method), verify=not args.no_verify, trials=args.trials,
        pose_error=args.pose_error, min_success=args.min_success, require_verified=args.require_verified,
        fresh=args.fresh,
        grip_force_n=args.grip_force,
    )


class _Bars:
    """Progress bars on stderr (tqdm), one per long stage; none when not asked for."""

    def __init__(self, show: bool):
        self.show = show

    def __call__(self, label: str):
        if not self.show:
            return None
        from tqdm import tqdm

        state: dict = {}

        def update(done: int, total: int) -> None:
            bar = state.get("bar")
            if bar is None:
                # an explicit size: on a pseudo-terminal without one tqdm would hide the bar (0 rows)
                bar = state["bar"] = tqdm(total=max(int(total), 1), desc=f"gafd-cad: {label}", file=sys.stderr,
                                          ncols=88, nrows=24, leave=False, mininterval=0.2,
                                          bar_format="{desc}: {percentage:3.0f}%|{bar}| {n}/{total} [{elapsed}]")
            bar.total = max(int(total), 1)
            bar.n = min(int(done), bar.total)
            bar.refresh()
            if done >= total:
                bar.close()

        return update


def _warn(warnings) -> None:
    """A finished run's warnings, one line each on stderr (a failed run's one line is its error)."""
    for w in warnings:
        logging.getLogger("gafd_cad").warning("warning: %s", w)


def _setup_logging(verbose: bool, quiet: bool) -> None:
    level = logging.INFO if verbose else (logging.ERROR if quiet else logging.WARNING)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("gafd-cad: %(message)s"))
    root = logging.getLogger("gafd_cad")
    root.handlers[:] = [handler]
    root.setLevel(level)
    root.propagate = False


def _terminate(signum, frame):
    """SIGTERM unwinds like Ctrl-C, so the temporary output folder is removed."""
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    verbose = "-v" in argv or "--verbose" in argv
    supervise.reset()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)
    return _guard(lambda: _main(argv), verbose)


def _guard(work, verbose: bool) -> int:
    """Run ``work()`` and turn every way it can end into an exit code and at most one line."""
    try:
        return work()
    except GafdError as e:
        if supervise.report_once():
            print(f"gafd-cad: error: {e}", file=sys.stderr)
        return int(e.exit_code)
    except KeyboardInterrupt:
        print("gafd-cad: interrupted; nothing was written", file=sys.stderr)
        return 130
    except Exception as e:  # noqa: BLE001 - the one place that turns bugs into exit code 1
        if supervise.Deadline.fired:  # the alarm came inside an import or a C call and was re-raised as another type
            if supervise.report_once():
                print(f"gafd-cad: error: {supervise.Deadline.fired}", file=sys.stderr)
            return int(ExitCode.TIMEOUT)
        if verbose:
            import traceback

            traceback.print_exc()
        print(f"gafd-cad: internal error: {e.__class__.__name__}: {str(e).splitlines()[0] if str(e) else ''} "
              f"(a bug; please report it with the input files, --verbose shows the traceback)", file=sys.stderr)
        return int(ExitCode.INTERNAL)


def _rebuild(argv: list[str]) -> int:
    args = build_rebuild_parser().parse_args(argv)
    _setup_logging(args.verbose, args.quiet or args.json)
    from .output.rebuild import rebuild

    summary = rebuild(args.params, args.out, args.force)
    if args.json:
        print(json.dumps(summary, indent=2))
    elif not args.quiet:
        for f in summary["fingers"]:
            print(f"{f['file']}: {f['volume_mm3']:.1f} mm3, {f['mass_g']:.1f} g")
        print(f"clash     {summary['clash']['verdict']} (clash_report.md)")
        print(f"output    {Path(args.out).resolve()}")
    return 0


COMMANDS = {"rebuild": _rebuild, "verify": _verify}


def _main(argv: list[str]) -> int:
    if argv[:1] and argv[0] in COMMANDS:
        return COMMANDS[argv[0]](argv[1:])
    args = build_parser().parse_intermixed_args(argv)
    if args.list_grippers or args.list_materials:
        from .arrange.gripper import available_grippers
        from .arrange.materials import load_materials

        names = available_grippers() if args.list_grippers else sorted(load_materials().materials)
        print("\n".join(names))
        return 0
    if args.part is None:
        raise UsageError("the following arguments are required: part; see gafd-cad --help")
    _setup_logging(args.verbose, args.quiet or args.json)
    opts = options_from(args)
    show = not (args.json or args.quiet) and sys.stderr.isatty()
    from . import pipeline, search

    def work() -> int:
        with supervise.Deadline(args.timeout, watchdog=not supervised):
            result = (search.run if search.wanted(opts) else pipeline.run)(opts, progress=_Bars(show))
        _warn(result.report.get("warnings", []))
        if args.json:
            print(json.dumps(json.loads((result.out_dir / "report.json").read_text()), indent=2))
        elif not args.quiet:
            from .output.report import summary

            print(summary(result.report))
        return 0

    supervised = bool(args.timeout) and supervise.can_supervise()
    if supervised:
        return supervise.supervise(args.timeout, work, lambda w: _guard(w, args.verbose))
    return work()
