"""Shared fixtures: paths, the shared corpus (skipped when absent), and CLI runs on the
shipped parts that several test modules read."""

from __future__ import annotations

import fcntl
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PARTS = ROOT / "parts"
CORPUS = Path(os.environ.get("GAFD_CORPUS", ROOT.parent / "shared" / "corpus"))


def corpus_files() -> list[Path]:
    if not CORPUS.is_dir():
        return []
    return sorted(p for p in CORPUS.iterdir() if p.suffix.lower() in (".step", ".stp"))


def run_cli(*args: str, cwd: Path | None = None, timeout: float = 900) -> subprocess.CompletedProcess:
    """Run ``python -m gafd_cad`` as a user would (a separate process)."""
    return subprocess.run([sys.executable, "-m", "gafd_cad", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)


def run_on_a_terminal(args, cwd=None):
    """Run the CLI with stderr on a pseudo-terminal (as a user at a shell) and collect both."""
    import pty

    master, slave = pty.openpty()
    p = subprocess.Popen([sys.executable, "-m", "gafd_cad", *map(str, args)], stdout=subprocess.PIPE,
                         stderr=slave, cwd=cwd)
    os.close(slave)
    err = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:
            break
        if not chunk:
            break
        err += chunk
    out, _ = p.communicate(timeout=600)
    os.close(master)
    return p.returncode, out.decode(), err.decode(errors="replace")


def one_line_error(r: subprocess.CompletedProcess, code: int, pattern: str, out: Path) -> str:
    """A failed run as the brief wants it: exit ``code``, one line on stderr matching
    ``pattern``, no traceback, nothing in the output folder. Returns the line."""
    assert r.returncode == code, (r.returncode, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and re.search(pattern, lines[0]), r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists() or not any(out.iterdir()), "a failed run must leave nothing in the output folder"
    return lines[0]


def session_root(tmp_path_factory) -> Path:
    """This test session's temporary folder, common to its xdist workers (each has a folder of
    its own inside it) and new for every session."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@pytest.fixture(scope="session", autouse=True)
def own_cache(tmp_path_factory):
    """A cache folder of the test session's own (XDG_CACHE_HOME, inherited by every CLI run): no
    collision geometry or simulated pick from an earlier session is reused, none is left in ~.
    One folder for every xdist worker, like the shared runs below: a worker that reads another's
    run finds its cached picks (the cache's files are written atomically)."""
    old = os.environ.get("XDG_CACHE_HOME")
    shared = session_root(tmp_path_factory) / "xdg-cache"
    shared.mkdir(exist_ok=True)
    os.environ["XDG_CACHE_HOME"] = str(shared)
    yield Path(os.environ["XDG_CACHE_HOME"])
    if old is None:
        os.environ.pop("XDG_CACHE_HOME", None)
    else:
        os.environ["XDG_CACHE_HOME"] = old


def _shared_run(tmp_path_factory, name: str, *args) -> tuple[Path, dict, subprocess.CompletedProcess]:
    """One CLI run for the whole test session, shared by the xdist workers: the first worker to
    ask runs it under a file lock in the session's common temporary folder, the others wait for it
    and read the same folder (a session fixture is otherwise made once per worker). Tests treat
    the folder as read-only (they copy it to change it)."""
    root = session_root(tmp_path_factory)
    out, done = root / f"shared-{name}" / "out", root / f"shared-{name}.json"
    with open(root / f"shared-{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.is_file():
            shutil.rmtree(out, ignore_errors=True)
            r = run_cli(*args, "-o", out)
            done.write_text(json.dumps({"args": r.args, "returncode": r.returncode, "stdout": r.stdout,
                                        "stderr": r.stderr}))
        rec = json.loads(done.read_text())
    r = subprocess.CompletedProcess(rec["args"], rec["returncode"], rec["stdout"], rec["stderr"])
    assert r.returncode == 0, r.stderr
    return out, json.loads((out / "report.json").read_text()), r


@pytest.fixture(scope="session")
def ball_run(tmp_path_factory):
    """``gafd-cad parts/ping_pong_ball.step`` with the default gripper (the README's main job)."""
    return _shared_run(tmp_path_factory, "ball", PARTS / "ping_pong_ball.step")


@pytest.fixture(scope="session")
def cap_run(tmp_path_factory):
    """``gafd-cad parts/emergency_lamp_cap.step --grasp internal``."""
    return _shared_run(tmp_path_factory, "cap", PARTS / "emergency_lamp_cap.step", "--grasp", "internal")
