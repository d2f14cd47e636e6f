"""The ``gafd-cad`` command line.  Only this module prints, configures logging and draws
progress bars; every stage below it logs through ``logging`` and raises GafdError."""

from __future__ import annotations

import argparse
import json
import logging
import os
import signal
import sys
import threading
import time
from pathlib import Path

from . import __version__
from .errors import ExitCode, GafdError, UsageError

log = logging.getLogger("gafd_cad")

EPILOG = """\
exit codes: 0 ok, 1 internal error (a bug), 2 bad command line, 3 part file unreadable,
4 part not a usable solid, 5 gripper/materials file problem, 6 no force-closure grasp,
7 no clash-free design, 8 gripper cannot hold the part, 9 output folder problem, 10 timeout.
See README.md for the outputs."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit code 2
        raise UsageError(f"{message}; see {self.prog} --help")


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a number >= 1, got {v}")
    return v


def _number(strict: bool):
    """An argparse type: a number > 0 (strict) or >= 0."""
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not (v > 0 if strict else v >= 0):
            raise argparse.ArgumentTypeError(f"expected a number {'>' if strict else '>='} 0, got {text}")
        return v

    return parse


_positive_float = _number(strict=True)
_nonneg_float = _number(strict=False)


def _floats(count: int):
    def parse(text: str) -> tuple:
        try:
            vals = tuple(float(x) for x in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {count} numbers separated by a comma, got {text!r}") from None
        if len(vals) != count or any(v <= 0 for v in vals):
            raise argparse.ArgumentTypeError(f"expected {count} positive numbers separated by a comma, got {text!r}")
        return vals

    return parse


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="gafd-cad",
        description="Design custom fingers for a parallel-jaw gripper from a STEP part (Generic Automated "
                    "Finger Design). Also: 'gafd-cad rebuild params.yaml -o OUT'.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("part", type=Path, help="the workpiece, a STEP file (.step/.stp)")
    p.add_argument("gripper", nargs="?", default=None,
                   help="gripper template name (see --list-grippers) or a gripper YAML file "
                        "(default: robotiq_2f85)")
    p.add_argument("-o", "--out", type=Path, help="output folder (default: ./gafd_out/<part name>/)")
    p.add_argument("--force", action="store_true", help="replace an earlier result in the output folder")
    g = p.add_argument_group("data arrangement")
    g.add_argument("--solid", type=_positive_int, help="which solid of a multi-solid STEP file (1-based)")
    g.add_argument("--part-material", help="workpiece material (default: abs); see templates/materials.yaml")
    g.add_argument("--finger-material", help="finger material (default: the gripper template's)")
    g.add_argument("--mu", type=_nonneg_float, help="override the friction coefficient of the material pair")
    g.add_argument("--deflection", type=_positive_float, metavar="MM",
                   help="mesh deflection in mm (default: 0.2%% of the part's diagonal)")
    g = p.add_argument_group("grasp")
    g.add_argument("--points", type=_positive_int, default=100, help="random sample points N (default 100)")
    g.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    g.add_argument("--grasp", choices=("external", "internal", "auto"), default="auto",
                   help="grasp type: external (jaws close on the part), internal (jaws open inside it), "
                        "auto (best of both, default)")
    g.add_argument("--cone-edges", type=_positive_int, default=8, help="friction cone edges m (default 8)")
    g.add_argument("--torsion-model", choices=("winkler", "uniform", "hertz"), default="winkler",
                   help="contact pressure model for the soft finger's torsion lever (default winkler)")
    g.add_argument("--top", type=_positive_int, default=20, help="ranked sets to report (default 20)")
    g.add_argument("--budget", type=_positive_int, default=20_000_000,
                   help="largest number of grasp sets evaluated; more are sampled uniformly (default 2e7)")
    g.add_argument("--kernel", choices=("fast", "brute"), default="fast",
                   help="grasp kernel: fast (exact, pruned) or brute (one hull per set, as the seed)")
    g.add_argument("--workers", type=int, default=0, help="processes for hulls (default: all cores)")
    g.add_argument("--grasp-only", action="store_true", help="stop after ranking the grasps (no fingers)")
    d = p.add_argument_group("finger design")
    d.add_argument("--method", choices=("gafd", "envelope"), default="gafd",
                   help="gafd (default): fingertips at the best grasp set; envelope: blocks minus the whole "
                        "part side, as Velasco and Newman 1998 and SCHUNK eGrip make them")
    d.add_argument("--approach", default="+z",
                   help="the side the gripper comes from: +z (default, from above), -x ... or nx,ny,nz")
    d.add_argument("--table-height", type=float, metavar="MM",
                   help="the table plane's position along the approach axis (default: the part's lowest point)")
    d.add_argument("--max-attempts", type=_positive_int, default=20, help="grasp sets tried before giving up (20)")
    d.add_argument("--tip-size", type=_floats(2), metavar="W,H",
                   help="fingertip width (across the closing axis) and height (along the approach), mm")
    d.add_argument("--tip-depth", type=_positive_float, metavar="MM",
                   help="how far the tip block reaches past the contact into the part's contour (mm)")
    d.add_argument("--clearance", type=_nonneg_float, default=0.0, metavar="MM",
                   help="offset of the tip's imprint from the part (default 0: the exact contour)")
    d.add_argument("--position-error", type=_nonneg_float, default=1.0, metavar="MM",
                   help="lead-in chamfers let the part self-centre within this error (default 1 mm)")
    d.add_argument("--section", type=_floats(2), metavar="T,W", help="finger body section thickness, width (mm)")
    d.add_argument("--gap", type=_positive_float, default=1.0, metavar="MM",
                   help="free space kept around the fingers (default 1 mm)")
    d.add_argument("--obstacle", type=Path, action="append", default=[], metavar="STEP",
                   help="a fixture or neighbouring part (STEP, in the part's frame) the gripper must not touch; "
                        "repeat for several")
    d.add_argument("--safety-factor", type=_positive_float, default=2.0, help="payload safety factor S (default 2)")
    d.add_argument("--acceleration", type=_nonneg_float, default=0.0, metavar="M_S2",
                   help="robot acceleration for the payload check (m/s2, default 0)")
    o = p.add_argument_group("output")
    o.add_argument("--json", action="store_true", help="print report.json on stdout (no progress bars)")
    o.add_argument("--no-html", action="store_true", help="do not render report.html (saves a few seconds)")
    o.add_argument("--timeout", type=_positive_float, metavar="SECONDS",
                   help="stop cleanly after this many seconds (exit code 10, nothing written)")
    o.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    o.add_argument("-v", "--verbose", action="store_true", help="log every step (and tracebacks of internal errors)")
    p.add_argument("--list-grippers", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--version", action="version", version=f"gafd-cad {__version__}")
    return p


class _Bar:
    """A one-line progress bar on stderr for one long stage (redrawn in place, cleared at the end)."""

    WIDTH = 30

    def __init__(self, label: str):
        self.label = label
        self.last = None
        self.t0 = time.monotonic()

    def __call__(self, done: int, total: int) -> None:
        total = max(int(total), 1)
        frac = min(max(done / total, 0.0), 1.0)
        filled = int(round(frac * self.WIDTH))
        line = (f"\rgafd-cad: {self.label} [{'#' * filled}{'.' * (self.WIDTH - filled)}] {100 * frac:3.0f}% "
                f"({done}/{total}, {time.monotonic() - self.t0:.0f} s)")
        if line != self.last:
            sys.stderr.write(line)
            sys.stderr.flush()
            self.last = line
        if done >= total:
            sys.stderr.write("\r" + " " * (len(line) + 2) + "\r")
            sys.stderr.flush()


def _bars(label: str, total: int):
    return _Bar(label)


class _deadline:
    """``--timeout`` in the process doing the work: SIGALRM raises TimeoutExpired, which unwinds
    every stage; the temporary output folder is removed on the way out, so nothing
    half-written stays.  A signal waits for a long OpenCascade call to return to Python, so the
    hard stop is :func:`_supervise` in a parent process; where there is no fork (Windows) a
    watchdog thread is the fallback, which can only act when the call releases the GIL."""

    GRACE_S = 5.0
    fired: str = ""  # the message, once the deadline has passed

    def __init__(self, seconds: float | None, watchdog: bool = True):
        self.seconds = seconds
        self.watchdog = watchdog
        self.message = timeout_message(seconds) if seconds else ""

    def __enter__(self):
        if self.seconds:
            from .errors import TimeoutExpired

            def fire(signum, frame):
                _deadline.fired = self.message
                raise TimeoutExpired(self.message)

            self.alarm = hasattr(signal, "setitimer")  # not on Windows: the watchdog alone
            if self.alarm:
                self.old = signal.signal(signal.SIGALRM, fire)
                signal.setitimer(signal.ITIMER_REAL, self.seconds)
            self.done = threading.Event()
            if self.watchdog or not self.alarm:
                threading.Thread(target=self._watchdog, daemon=True).start()
        return self

    def _watchdog(self) -> None:
        if self.done.wait(self.seconds + self.GRACE_S):
            return
        import shutil

        from . import outdir

        for tmp in list(outdir.ACTIVE):
            shutil.rmtree(tmp, ignore_errors=True)
        if _report_once():
            print(f"gafd-cad: error: {self.message}", file=sys.stderr, flush=True)
        os._exit(int(ExitCode.TIMEOUT))

    def __exit__(self, *exc):
        if self.seconds:
            self.done.set()
            if self.alarm:
                signal.setitimer(signal.ITIMER_REAL, 0)
                signal.signal(signal.SIGALRM, self.old)
        return False


def timeout_message(seconds: float) -> str:
    return f"stopped after --timeout {seconds:g} s; nothing was written: allow more time or fewer --points"


def _setup_logging(verbose: bool, quiet: bool) -> None:
    level = logging.INFO if verbose else (logging.ERROR if quiet else logging.WARNING)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("gafd-cad: %(message)s"))
    root = logging.getLogger("gafd_cad")
    root.handlers[:] = [handler]
    root.setLevel(level)
    root.propagate = False


_REPORT_LOCK = threading.Lock()
_reported = False


def _report_once() -> bool:
    """True for the first caller only: the error line is printed once, by the main thread or
    by the --timeout watchdog thread, whichever gets there first."""
    global _reported
    with _REPORT_LOCK:
        first, _reported = not _reported, True
        return first


def _terminate(signum, frame):
    """SIGTERM unwinds like Ctrl-C, so the temporary output folder is removed."""
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    verbose = "-v" in argv or "--verbose" in argv
    global _reported
    _reported, _deadline.fired = False, ""  # a run's own state, in case main() runs again in-process
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)
    return _guard(lambda: _main(argv), verbose)


def _guard(work, verbose: bool) -> int:
    """Run ``work()`` and turn every way it can end into an exit code and at most one line."""
    try:
        return work()
    except GafdError as e:
        if _report_once():
            print(f"gafd-cad: error: {e}", file=sys.stderr)
        return int(e.exit_code)
    except KeyboardInterrupt:
        print("gafd-cad: interrupted; nothing was written", file=sys.stderr)
        return 130
    except Exception as e:  # noqa: BLE001 - the one place that turns bugs into exit code 1
        if _deadline.fired:  # the alarm came inside an import or a C call and was re-raised as another type
            if _report_once():
                print(f"gafd-cad: error: {_deadline.fired}", file=sys.stderr)
            return int(ExitCode.TIMEOUT)
        if verbose:
            import traceback

            traceback.print_exc()
        print(f"gafd-cad: internal error: {e.__class__.__name__}: {str(e).splitlines()[0] if str(e) else ''} "
              f"(a bug; please report it with the input files, --verbose shows the traceback)", file=sys.stderr)
        return int(ExitCode.INTERNAL)


def _die_with_parent() -> None:
    """Linux: the kernel kills this process if its parent dies (PR_SET_PDEATHSIG)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))
        except (OSError, AttributeError):
            pass


def _supervise(seconds: float, work, verbose: bool) -> int:
    """``--timeout``'s hard stop: run ``work()`` in a forked child and wait for it.

    OCP keeps the GIL during an OpenCascade call, so neither SIGALRM nor a watchdog thread can
    stop a boolean that runs for minutes.  The parent only waits: at the deadline plus a grace
    period it kills the child's process group (the child and the grasp kernel's workers),
    removes the temporary folders the child announced on a pipe, prints the one line and
    returns exit code 10.  SIGINT and SIGTERM are passed on to the child, with the same grace;
    a child killed by a signal (a crash inside OpenCascade) is reported as an internal error.
    """
    import select
    import shutil

    from . import outdir

    read_fd, write_fd = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # the child does the work, under its own SIGALRM deadline
        code = int(ExitCode.INTERNAL)
        try:
            os.close(read_fd)
            os.setpgid(0, 0)
            _die_with_parent()
            outdir.ANNOUNCE_FD = write_fd
            code = _guard(work, verbose)
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os._exit(code)
    os.close(write_fd)
    try:
        os.setpgid(pid, pid)  # also here, so the group exists before any killpg
    except OSError:
        pass
    announced = bytearray()
    signalled: list[float] = []

    def forward(signum, frame):
        signalled.append(time.monotonic())
        try:
            os.killpg(pid, signum)
        except (ProcessLookupError, PermissionError):
            pass

    old = {sig: signal.signal(sig, forward) for sig in (signal.SIGINT, signal.SIGTERM)}
    stop_at = time.monotonic() + seconds + _deadline.GRACE_S
    why = ""
    try:
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                break
            now = time.monotonic()
            if signalled and now > signalled[0] + _deadline.GRACE_S:
                why = "interrupted"
            elif now > stop_at:
                why = "timeout"
            if why:
                try:
                    os.killpg(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                _, status = os.waitpid(pid, 0)
                break
            ready, _, _ = select.select([read_fd], [], [], 0.1)
            if ready:
                announced += os.read(read_fd, 65536)
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
    while True:  # what the child announced last
        ready, _, _ = select.select([read_fd], [], [], 0)
        chunk = os.read(read_fd, 65536) if ready else b""
        if not chunk:
            break
        announced += chunk
    os.close(read_fd)
    code = os.waitstatus_to_exitcode(status)
    if why or code < 0:
        try:
            os.killpg(pid, signal.SIGKILL)  # workers left behind by a crash
        except (ProcessLookupError, PermissionError):
            pass
        for line in bytes(announced).splitlines():
            shutil.rmtree(os.fsdecode(line), ignore_errors=True)
    if why == "timeout":
        print(f"gafd-cad: error: {timeout_message(seconds)}", file=sys.stderr, flush=True)
        return int(ExitCode.TIMEOUT)
    if why == "interrupted":
        print("gafd-cad: interrupted; nothing was written", file=sys.stderr, flush=True)
        return 130
    if code < 0:
        name = signal.Signals(-code).name if -code in signal.valid_signals() else str(-code)
        print(f"gafd-cad: internal error: the run crashed inside a library ({name}); nothing was written "
              f"(a bug; please report it with the input files)", file=sys.stderr, flush=True)
        return int(ExitCode.INTERNAL)
    return code


def _main(argv: list[str]) -> int:
    if argv[:1] == ["--list-grippers"]:
        from .config import available_grippers

        print("\n".join(available_grippers()))
        return 0
    if argv[:1] == ["rebuild"]:
        from .rebuild import main as rebuild_main

        return rebuild_main(argv[1:])
    args = build_parser().parse_intermixed_args(argv)
    _setup_logging(args.verbose, args.quiet or args.json)
    from . import pipeline

    opts = pipeline.Options(
        part=args.part, gripper=args.gripper, out=args.out, points=args.points, seed=args.seed, grasp=args.grasp,
        finger_material=args.finger_material, part_material=args.part_material, mu=args.mu,
        cone_edges=args.cone_edges, torsion_model=args.torsion_model, deflection_mm=args.deflection,
        solid=args.solid, top_k=args.top, budget=args.budget, kernel=args.kernel,
        workers=args.workers if args.workers > 0 else (os.cpu_count() or 1), force=args.force,
        design=not args.grasp_only, approach=args.approach, table_height_mm=args.table_height,
        max_attempts=args.max_attempts, tip_width_mm=args.tip_size[0] if args.tip_size else None,
        tip_height_mm=args.tip_size[1] if args.tip_size else None, tip_depth_mm=args.tip_depth,
        clearance_mm=args.clearance, position_error_mm=args.position_error, section_mm=args.section,
        gap_mm=args.gap, safety_factor=args.safety_factor, acceleration_m_s2=args.acceleration,
        obstacles=tuple(args.obstacle), html=not args.no_html, method=args.method,
    )
    show = not (args.json or args.quiet) and sys.stderr.isatty()
    from . import design, htmlreport, occ  # noqa: F401 - the heavy imports before the clock starts
    from .occ import build, mesh, step  # noqa: F401

    supervised = bool(args.timeout) and hasattr(os, "fork") and threading.current_thread() is threading.main_thread()

    def work() -> int:
        with _deadline(args.timeout, watchdog=not supervised):
            result = pipeline.run(opts, progress=_bars if show else pipeline._no_progress)
        if args.json:
            print(json.dumps(json.loads((result.out_dir / "report.json").read_text()), indent=2))
        elif not args.quiet:
            from .report import summary

            print(summary(result.report))
        return 0

    if supervised:
        return _supervise(args.timeout, work, args.verbose)
    return work()
