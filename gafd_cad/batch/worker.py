"""One part in one process: ``python -m gafd_cad.batch.child PART ... -o DEST`` in its own session,
watched for its time and its memory, and every way it ends turned into an :class:`Outcome`.

The child runs the main command unchanged (the same code, options and exit codes as
``gafd-cad PART``), with ``--timeout`` so it stops cleanly at the deadline (exit 10, nothing
written); the watcher kills its whole session (the run, its supervised child and their worker
pools) at the deadline plus a grace, or as soon as the session's memory (the sum of its
processes' proportional set size, so pages the forked workers share count once) passes the
limit.  The watcher is also what stops the run when the batch is interrupted.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

NO_DESIGN_CODES = (6, 7, 8, 11)  #: the run read the part and found no design for it
#: a part whose run ended so gets a picture of the part alone for the index: it loads (a run that
#: stopped itself at its --timeout read it too)
PICTURE_CODES = (*NO_DESIGN_CODES, 10)
GRACE_S = 15.0  #: after the child's own --timeout (which has a 5 s grace of its own)
POLL_S = 0.25


@dataclass(frozen=True)
class Task:
    """What a worker needs to run one part (plain data: it travels to a Ray worker as it is)."""

    name: str
    argv: tuple[str, ...]  #: the main command's arguments: part, gripper, options (no -o)
    timeout_s: float | None = None
    memory_mb: int | None = None
    threads: int = 1  #: BLAS / OpenMP threads in the run (its process pools take --workers)


@dataclass
class Outcome:
    code: int | None  #: the exit code (negative: killed by that signal); None: never ran
    killed_for: str  #: "", "time", "memory", "interrupt" or "cancelled": the watcher stopped it
    seconds: float
    peak_mb: float
    worker: str
    log_tail: str


def session_pids(sid: int) -> list[int]:
    """Every live process of the session ``sid`` (the run and everything it forked)."""
    out = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat", "rb") as f:
                stat = f.read().decode(errors="replace")
        except OSError:
            continue
        fields = stat[stat.rfind(")") + 2:].split()
        if len(fields) > 3 and fields[0] != "Z" and int(fields[3]) == sid:
            out.append(int(d))
    return out


def _field_kb(path: str, key: str) -> float | None:
    """A ``Key:  N kB`` line of a /proc file, in kB."""
    try:
        with open(path) as f:
            for line in f:
                if line.startswith(key):
                    return float(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    return None


def _pss_mb(pid: int) -> float:
    """The process's proportional set size (its resident size where the kernel has no smaps_rollup)."""
    kb = _field_kb(f"/proc/{pid}/smaps_rollup", "Pss:")
    if kb is None:
        kb = _field_kb(f"/proc/{pid}/status", "VmRSS:")
    return (kb or 0.0) / 1024.0


def kill_session(sid: int, sig: int = signal.SIGKILL) -> None:
    for pid in session_pids(sid):
        try:
            os.kill(pid, sig)
        except (ProcessLookupError, PermissionError):
            pass


class Running:
    """Set on an interrupt: every worker stops its part's session and returns."""

    stopping = threading.Event()


def run(task: Task, dest: Path, log: Path, slot: str = "", cancel: threading.Event | None = None,
        cwd: Path | None = None, env: dict[str, str] | None = None) -> Outcome:
    """Run ``task`` into the folder ``dest`` (written by the main command, atomically), its
    stdout and stderr into ``log``; ``cancel`` set stops it like an interrupt (``killed_for``
    "cancelled"); ``cwd`` is the run's working folder, ``env`` variables added to its environment."""
    cmd = [sys.executable, "-m", "gafd_cad.batch.child", *task.argv, "-o", str(dest), "--force"]
    if task.timeout_s:
        cmd += ["--timeout", f"{task.timeout_s:g}"]
    n = str(max(1, task.threads))
    env = dict(os.environ, OMP_NUM_THREADS=n, OPENBLAS_NUM_THREADS=n, MKL_NUM_THREADS=n, NUMEXPR_NUM_THREADS=n,
               PYTHONUNBUFFERED="1", GAFD_BATCH_PARENT=str(os.getpid()), **(env or {}))
    worker = f"{socket.gethostname()}:{slot or os.getpid()}"
    log.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    peak, killed = 0.0, ""
    deadline = t0 + task.timeout_s + GRACE_S if task.timeout_s else None
    with open(log, "wb") as lf:
        if Running.stopping.is_set():
            return Outcome(None, "interrupt", 0.0, 0.0, worker, "")
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=lf, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True, cwd=cwd)
        try:
            while proc.poll() is None:
                pids = session_pids(proc.pid)
                mem = sum(_pss_mb(p) for p in pids)
                peak = max(peak, mem)
                if task.memory_mb and mem > task.memory_mb:
                    killed = "memory"
                elif deadline and time.monotonic() > deadline:
                    killed = "time"
                elif Running.stopping.is_set() or (cancel is not None and cancel.is_set()):
                    killed = "interrupt" if Running.stopping.is_set() else "cancelled"
                    kill_session(proc.pid, signal.SIGTERM)  # the run removes its temporary folder
                    try:
                        proc.wait(timeout=10)
                    except subprocess.TimeoutExpired:
                        pass
                if killed:
                    kill_session(proc.pid)
                    proc.wait()
                    break
                try:
                    proc.wait(timeout=POLL_S)
                except subprocess.TimeoutExpired:
                    pass
        finally:
            kill_session(proc.pid)  # workers a crash left behind
            _sweep(dest)
    if not killed and proc.returncode in PICTURE_CODES:  # the part loads: a picture of it for the index
        argv = list(task.argv)
        solid = argv[argv.index("--solid") + 1] if "--solid" in argv[:-1] else None
        thumbnail(argv[0], log.with_suffix(".png"), solid)
    return Outcome(proc.returncode, killed, time.monotonic() - t0, round(peak, 1), worker, _tail(log))


def thumbnail(part: str, png: Path, solid: str | None = None, timeout_s: float = 120.0) -> bool:
    """A picture of the part alone (for a part without a design), in a process of its own."""
    png.parent.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "gafd_cad.batch.thumb", part, str(png), *([solid] if solid else [])]
    try:
        r = subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True, timeout=timeout_s,
                           start_new_session=True)
    except subprocess.TimeoutExpired:
        return False
    return r.returncode == 0 and png.is_file()


def _sweep(dest: Path) -> None:
    """The temporary folders of a run that was killed before it could remove them itself."""
    import shutil

    for pattern in (f".{dest.name}.partial-*", f".{dest.name}.old-*"):
        for p in dest.parent.glob(pattern):
            shutil.rmtree(p, ignore_errors=True)


def _tail(log: Path, size: int = 8192) -> str:
    try:
        with open(log, "rb") as f:
            f.seek(max(0, log.stat().st_size - size))
            return f.read().decode(errors="replace")
    except OSError:
        return ""


def stop_all() -> None:
    """Ctrl-C: every running part is stopped (its temporary folder removed by itself); the
    workers return at once with ``killed_for == "interrupt"``."""
    Running.stopping.set()
