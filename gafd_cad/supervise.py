"""``--timeout``: a run that stops cleanly at its deadline, even inside a long OpenCascade call.

Two layers.  In the process doing the work, :class:`Deadline` raises TimeoutExpired from
SIGALRM, which unwinds every stage and removes the temporary output folder; while the output
folder is being committed or removed (:data:`gafd_cad.output.outdir.CRITICAL`) the alarm only
marks the deadline, so it never interrupts that cleanup half-way.  A signal waits for a long
OpenCascade call to return to Python (OCP keeps the GIL), so the hard stop is
:func:`supervise`: the work runs in a forked child, and the parent kills it at the deadline
plus a grace period.  Where there is no fork, a watchdog thread is the fallback, which can only
act when the call releases the GIL.
"""

from __future__ import annotations

import contextlib
import os
import select
import shutil
import signal
import sys
import threading
import time

from .errors import ExitCode, TimeoutExpired
from .options import die_with_parent
from .output import outdir

GRACE_S = 5.0
PARENT_AFTER_S = 1.0  #: the supervisor's hard stop comes this long after the child's watchdog

_REPORT_LOCK = threading.Lock()
_reported = False


def reset() -> None:
    """A run's own state, in case the CLI runs again in the same process."""
    global _reported
    _reported = False
    Deadline.fired = ""
    Deadline.stage = ""


def report_once() -> bool:
    """True for the first caller only: the error line is printed once, by the main thread or
    by the watchdog thread, whichever gets there first."""
    global _reported
    with _REPORT_LOCK:
        first, _reported = not _reported, True
        return first


#: the stage a run is in (its progress bar's or its log's name for it) -> what makes it shorter
_HINTS = (("data arrangement", "a simpler part"), ("grasp", "fewer --points"), ("design", "fewer --max-attempts"),
          ("verif", "fewer --trials (or --no-verify, then gafd-cad verify OUT)"),
          ("collision geometry", "fewer --trials (or --no-verify, then gafd-cad verify OUT)"))


def timeout_message(seconds: float, stage: str = "") -> str:
    """The one line of a run stopped at its deadline, naming the stage it was in."""
    hint = next((h for key, h in _HINTS if stage.startswith(key)), "fewer --points")
    where = f", in {stage}" if stage else ""
    return f"stopped after --timeout {seconds:g} s{where}; nothing was written: allow more time or {hint}"


def note_stage(text: str) -> None:
    """The run enters a stage (a progress bar starts, or the pipeline logs one): a deadline's
    message names it, and a supervised child tells its supervisor on the announce pipe."""
    text = " ".join(text.split())[:120]
    Deadline.stage = text
    if outdir.ANNOUNCE_FD is not None:
        try:
            os.write(outdir.ANNOUNCE_FD, STAGE_PREFIX + text.encode(errors="replace") + b"\n")
        except OSError:
            pass


STAGE_PREFIX = b"\0stage "  #: on the announce pipe, a stage line (the others are temporary folders)


class Deadline:
    """``with Deadline(seconds):`` the work, in the process doing it."""

    fired: str = ""  # the message, once the deadline has passed
    stage: str = ""  # the stage the run is in (:func:`note_stage`)

    def __init__(self, seconds: float | None, watchdog: bool = True):
        self.seconds = seconds
        self.watchdog = watchdog
        self.critical_depth = 0

    @property
    def message(self) -> str:
        return timeout_message(self.seconds, Deadline.stage) if self.seconds else ""

    @contextlib.contextmanager
    def critical(self):
        """While the output folder is committed or removed the alarm does not raise."""
        self.critical_depth += 1
        try:
            yield
        finally:
            self.critical_depth -= 1

    def _fire(self, signum, frame):
        Deadline.fired = self.message
        if self.critical_depth == 0:
            if _in_import(frame):  # an import half-done would fail later in another way: once it is done
                signal.setitimer(signal.ITIMER_REAL, RETRY_S)
                return
            raise TimeoutExpired(Deadline.fired)

    def _unraisable(self, u) -> None:
        """The alarm raised inside a callback Python ignores exceptions of (a weakref's, a
        ``__del__``): silently, and again a moment later, outside it."""
        if isinstance(u.exc_value, TimeoutExpired):
            signal.setitimer(signal.ITIMER_REAL, RETRY_S)
            return
        self.old_unraisable(u)

    def __enter__(self):
        if self.seconds:
            self.alarm = hasattr(signal, "setitimer")  # not on Windows: the watchdog alone
            if self.alarm:
                self.old = signal.signal(signal.SIGALRM, self._fire)
                self.old_unraisable, sys.unraisablehook = sys.unraisablehook, self._unraisable
                signal.setitimer(signal.ITIMER_REAL, self.seconds)
            self.done = threading.Event()
            if self.watchdog or not self.alarm:
                threading.Thread(target=self._watchdog, daemon=True).start()
            self.old_critical, outdir.CRITICAL = outdir.CRITICAL, self.critical
        return self

    def _watchdog(self) -> None:
        if self.done.wait(self.seconds + GRACE_S):
            return
        for tmp in list(outdir.ACTIVE):
            shutil.rmtree(tmp, ignore_errors=True)
        if report_once():
            print(f"gafd-cad: error: {self.message}", file=sys.stderr, flush=True)
        os._exit(int(ExitCode.TIMEOUT))

    def __exit__(self, *exc):
        if self.seconds:
            self.done.set()
            outdir.CRITICAL = self.old_critical
            if self.alarm:
                signal.setitimer(signal.ITIMER_REAL, 0)
                signal.signal(signal.SIGALRM, self.old)
                sys.unraisablehook = self.old_unraisable
        return False


RETRY_S = 0.05  #: the alarm again after an import or an ignored callback it fell into


def _in_import(frame, depth: int = 60) -> bool:
    """The alarm came while Python's import machinery runs (its frames are ``<frozen importlib...>``)."""
    while frame is not None and depth > 0:
        if frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame, depth = frame.f_back, depth - 1
    return False


def can_supervise() -> bool:
    return hasattr(os, "fork") and threading.current_thread() is threading.main_thread()


def supervise(seconds: float, work, guard) -> int:
    """Run ``guard(work)`` in a forked child and wait for it, ``seconds`` plus a grace at most.

    At the deadline plus the grace the parent kills the child's process group (the child and
    the grasp kernel's workers), removes the temporary folders the child announced on a pipe,
    prints the one line and returns exit code 10.  SIGINT and SIGTERM are passed on to the
    child, with the same grace; a child killed by a signal (a crash inside OpenCascade) is
    reported as an internal error.
    """
    read_fd, write_fd = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # the child does the work, under its own SIGALRM deadline
        code = int(ExitCode.INTERNAL)
        try:
            os.close(read_fd)
            os.setpgid(0, 0)
            die_with_parent()
            outdir.ANNOUNCE_FD = write_fd
            code = guard(work)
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
    # a moment after the child's own watchdog (seconds + GRACE_S from its start): where that can run, the
    # child says it and exits itself, and the two never both print the line
    stop_at = time.monotonic() + seconds + GRACE_S + PARENT_AFTER_S
    why = ""
    try:
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                break
            now = time.monotonic()
            if signalled and now > signalled[0] + GRACE_S:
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
            if not line.startswith(STAGE_PREFIX):
                shutil.rmtree(os.fsdecode(line), ignore_errors=True)
    if why == "timeout":
        if code == int(ExitCode.TIMEOUT):  # the child's watchdog got there first, and said so
            return code
        stages = [ln[len(STAGE_PREFIX):] for ln in bytes(announced).splitlines() if ln.startswith(STAGE_PREFIX)]
        stage = stages[-1].decode(errors="replace") if stages else ""
        print(f"gafd-cad: error: {timeout_message(seconds, stage)}", file=sys.stderr, flush=True)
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
