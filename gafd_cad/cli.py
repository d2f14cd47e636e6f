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
import time
from pathlib import Path

from . import supervise
from .cliargs import _setup_logging, build_parser, progress_line, build_rebuild_parser, build_verify_parser
from .errors import ExitCode, GafdError, UsageError
from .kinds import GraspChoice, Kernel, Method, TorsionModel
from .options import (
    DesignOptions,
    Options,
)

log = logging.getLogger("gafd_cad")

def _verify(argv: list[str]) -> int:
    args = build_verify_parser().parse_args(argv)
    _setup_logging(args.verbose, args.quiet or args.json)
    from .errors import NotVerified
    from .verify.folder import verify_folder
    from .verify.outputs import lines
    from .verify.scene import SimSettings
    from .verify.stage import VerifyOptions

    if args.use_scene and args.mu is not None:
        raise UsageError("--mu does not apply to --use-scene: the scene's friction is in its scene.xml; drop one of them")
    mm, deg = args.pose_error if args.pose_error else (None, 5.0)
    opts = VerifyOptions(trials=args.trials, pose_error_mm=mm, pose_error_deg=deg, min_success=args.min_success,
                         seed=args.seed, grip_force_n=args.grip_force, workers=args.workers,
                         reuse=not args.fresh, friction=args.mu, settings=SimSettings.of(args.sim_tips, args.timestep))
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
                           clearance_mm=args.clearance, side_clearance_mm=args.side_clearance,
                           position_error_mm=args.position_error,
                           section_mm=args.section, gap_mm=args.gap, tip_style=args.tip_style,
                           flat_tips=args.tip_style == "pad")
    return Options(
        part=args.part, gripper=args.gripper, out=args.out, points=args.points, seed=args.seed,
        grasp=GraspChoice(args.grasp), finger_material=args.finger_material, part_material=args.part_material,
        mu=args.mu, cone_edges=args.cone_edges, torsion_model=TorsionModel(args.torsion_model),
        deflection_mm=args.deflection, solid=args.solid, top_k=args.top, budget=args.budget,
        kernel=Kernel(args.kernel), workers=args.workers, force=args.force, grasp_only=args.grasp_only,
        approach=args.approach, side_approach=args.side_approach, rest=args.rest,
        table_height_mm=args.table_height, fixture=args.fixture, max_attempts=args.max_attempts, rank=args.rank, closure=args.closure,
        robust_sets=args.robust_sets, friction_sigma=args.friction_sigma, design=design,
        safety_factor=args.safety_factor, acceleration_m_s2=args.acceleration, obstacles=tuple(args.obstacle),
        html=not args.no_html, method=Method(args.method), verify=not args.no_verify, trials=args.trials,
        pose_error=args.pose_error, min_success=args.min_success, require_verified=args.require_verified,
        fresh=args.fresh, sim_tips=args.sim_tips, timestep_ms=args.timestep, grip_force_n=args.grip_force,
    )


def family_options(opts: Options, parts: list, per: dict) -> list[Options]:
    """One :class:`Options` a part: the command line's, with each part's own ``--grasp N:VALUE``
    (and its manifest row's) values."""
    from dataclasses import replace

    from . import search

    if per and max(per) > len(parts):
        raise UsageError(f"a per-part option names part {max(per)}, but {len(parts)} part(s) were given")
    out = []
    for i, (part, own) in enumerate(parts, start=1):
        vals = {**own, **per.get(i, {})}
        if "grasp" in vals and vals["grasp"] not in set(GraspChoice):
            raise UsageError(f"part {i} ({part.name}): --grasp must be {', '.join(GraspChoice)}, got {vals['grasp']!r}")
        if "grasp" in vals:
            vals["grasp"] = GraspChoice(vals["grasp"])
        out.append(replace(opts, part=part, **vals))
    if len(out) > 1 and any(search.wanted(o) for o in out):
        raise UsageError("a family of parts takes one gripper and one approach a part, not auto; name them")
    if len(out) > 1 and opts.grasp_only:
        raise UsageError("--grasp-only ranks one part's grasps; give the parts one at a time")
    return out


class _Bars:
    """Progress bars on stderr (tqdm), one per long stage; none when not asked for.  With
    ``--progress-file`` every update is also a JSON line there (``label``, ``done``, ``total``)."""

    def __init__(self, show: bool, progress_file: Path | None = None):
        self.show = show
        self.file = progress_file

    def __call__(self, label: str):
        supervise.note_stage(label)  # a --timeout's line names the stage it stopped in
        tty = self._tty(label)
        if self.file is None:
            return tty
        last = [-1.0]

        def update(done: int, total: int) -> None:
            now = time.monotonic()
            if done >= total or now - last[0] >= 0.25:  # at most four lines a second a bar
                last[0] = now
                try:
                    progress_line(self.file, label=label, done=int(done), total=max(int(total), 1))
                except OSError:
                    pass
            if tty:
                tty(done, total)

        return update

    def _tty(self, label: str):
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


def _batch(argv: list[str]) -> int:
    from .batch.cli import main as batch_main

    return batch_main(argv)


def _serve(argv: list[str]) -> int:
    from .serve.cli import main as serve_main

    return serve_main(argv)


COMMANDS = {"rebuild": _rebuild, "verify": _verify, "batch": _batch, "serve": _serve}


def _main(argv: list[str]) -> int:
    if argv[:1] and argv[0] in COMMANDS:
        return COMMANDS[argv[0]](argv[1:])
    from .cliargs import per_part_options, split_inputs

    argv, per = per_part_options(argv)
    args = build_parser().parse_intermixed_args(argv)
    parts, args.gripper = split_inputs(args.inputs)
    args.part = parts[0][0] if parts else None
    if args.list_grippers or args.list_materials:
        from .arrange.gripper import available_grippers
        from .arrange.materials import load_materials

        names = available_grippers() if args.list_grippers else sorted(load_materials().materials)
        print("\n".join(names))
        return 0
    if args.part is None:
        raise UsageError("the following arguments are required: part; see gafd-cad --help")
    _setup_logging(args.verbose, args.quiet or args.json, args.progress_file)
    family = family_options(options_from(args), parts, per)
    opts = family[0]
    show = not (args.json or args.quiet) and sys.stderr.isatty()
    from . import pipeline, search

    def work() -> int:
        with supervise.Deadline(args.timeout, watchdog=not supervised):
            if len(family) > 1:
                from . import family as fam

                modes = {"auto": ("overlaid", "side by side"), "overlaid": ("overlaid",),
                         "side-by-side": ("side by side",)}[args.family_placement]
                result = fam.run(family, progress=_Bars(show, args.progress_file), sets=args.family_sets, modes=modes)
            else:
                result = (search.run if search.wanted(opts) else pipeline.run)(opts, progress=_Bars(show, args.progress_file))
        _warn(result.report.get("warnings", []) + [w for p in result.report.get("parts", []) for w in p.get("warnings", [])])
        if args.json:
            print(json.dumps(json.loads((result.out_dir / "report.json").read_text()), indent=2))
        elif not args.quiet:
            from .output.report import summary

            print(fam.summary(result.report) if len(family) > 1 else summary(result.report))
        return 0

    supervised = bool(args.timeout) and supervise.can_supervise()
    if supervised:
        return supervise.supervise(args.timeout, work, lambda w: _guard(w, args.verbose))
    return work()
