"""All-or-nothing output folders.

Results are written into a temporary sibling folder and moved into place only when every
file is complete, so a failed or interrupted run never leaves a half-written result that
looks finished.  Paths are confined to the folder.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import secrets
from pathlib import Path

from ..errors import OutputError

#: a folder holding this file is an earlier gafd-cad result
MARKER = "report.json"
#: temporary folders being written now (the --timeout watchdog removes them before it exits)
ACTIVE: set = set()
#: a pipe to the --timeout supervisor: each temporary folder's path is announced on it, so the
#: supervisor can remove it if it has to kill this process (see ``cli._supervise``)
ANNOUNCE_FD: int | None = None
#: a context manager factory guarding the commit and the removal of a temporary folder from a
#: deadline's alarm (``supervise.Deadline`` installs its own; nothing to guard otherwise)
CRITICAL = contextlib.nullcontext


def _announce(path: Path) -> None:
    if ANNOUNCE_FD is not None:
        try:
            os.write(ANNOUNCE_FD, os.fsencode(str(path)) + b"\n")
        except OSError:
            pass


class OutputFolder:
    """``with OutputFolder(out, force) as tmp: write into tmp``; committed on success."""

    def __init__(self, target: Path, force: bool = False, marker: str = MARKER):
        self.target = Path(target).resolve()
        self.force = force
        self.marker = marker
        self.tmp: Path | None = None

    def check(self) -> None:
        """Refuse early (before any work) when the target cannot be written."""
        t = self.target
        if t.exists() and not t.is_dir():
            raise OutputError(f"output path {t} is a file, not a folder; choose another -o")
        if t.is_dir() and any(t.iterdir()):
            if not (t / self.marker).exists():
                raise OutputError(f"output folder {t} is not empty and holds no gafd-cad result; "
                                  f"choose an empty or new folder with -o")
            if not self.force:
                raise OutputError(f"output folder {t} holds an earlier result; pass --force to replace it "
                                  f"or choose another folder with -o")
        parent = _existing_parent(t)
        if not os.access(parent, os.W_OK | os.X_OK):
            raise OutputError(f"cannot write to {parent} (permission denied); choose a writable folder with -o")

    def __enter__(self) -> Path:
        self.check()
        parent = self.target.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            self.tmp = self._make_tmp(parent)
        except OSError as e:
            raise OutputError(f"cannot create the output folder in {parent} ({e.strerror}); "
                              f"choose a writable folder with -o") from None
        return self.tmp

    def _make_tmp(self, parent: Path) -> Path:
        """The temporary folder, known (to ACTIVE and the supervisor) before it exists, so a
        signal landing between its creation and the ``with`` body cannot leave it behind (an
        exception in ``__enter__`` skips ``__exit__``)."""
        for _ in range(100):
            tmp = parent / f".{self.target.name}.partial-{os.getpid()}-{secrets.token_hex(4)}"
            ACTIVE.add(tmp)
            _announce(tmp)
            try:
                os.mkdir(tmp, 0o700)
                return tmp
            except FileExistsError:
                ACTIVE.discard(tmp)
            except BaseException:
                ACTIVE.discard(tmp)
                shutil.rmtree(tmp, ignore_errors=True)
                raise
        raise FileExistsError(errno.EEXIST, "no free temporary name", str(parent))

    def __exit__(self, exc_type, exc, tb) -> bool:
        assert self.tmp is not None
        with CRITICAL():
            ACTIVE.discard(self.tmp)
            if exc_type is not None:
                shutil.rmtree(self.tmp, ignore_errors=True)
                return False
            try:
                self._commit()
            except OSError as e:
                shutil.rmtree(self.tmp, ignore_errors=True)
                raise OutputError(f"cannot move the result into {self.target} ({e.strerror})") from None
        return False

    def _commit(self) -> None:
        t = self.target
        os.chmod(self.tmp, 0o755)
        if t.exists():
            if any(t.iterdir()):
                old = t.with_name(f".{t.name}.old-{os.getpid()}")
                os.replace(t, old)
                os.replace(self.tmp, t)
                shutil.rmtree(old, ignore_errors=True)
                return
            t.rmdir()
        os.replace(self.tmp, t)


def _existing_parent(p: Path) -> Path:
    p = p if p.exists() else p.parent
    while not p.exists():
        p = p.parent
    return p


def inside(folder: Path, name: str) -> Path:
    """``folder / name`` after checking that the name cannot escape the folder."""
    path = (folder / name).resolve()
    if Path(folder).resolve() not in path.parents:
        raise OutputError(f"refusing to write {name!r} outside the output folder")
    return path
