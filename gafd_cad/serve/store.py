"""The job records of ``gafd-cad serve``: one SQLite table in the data folder, so the results and
the history survive a restart of the server.

A job's files live in ``DATA/jobs/<id>/`` (the id is generated, never a user's file name):
``part.step`` (the upload), ``gripper.yaml`` (an uploaded gripper, if any), ``out/`` (the design
run's output folder), ``cache/`` (while it runs), ``run.log``, ``progress.jsonl``, ``view.glb``
and ``fingers.zip``.
"""

from __future__ import annotations

import json
import secrets
import sqlite3
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

#: what a job can be; the last four are final
STATES = ("queued", "running", "done", "failed", "cancelled")
FINAL = ("done", "failed", "cancelled")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    created REAL NOT NULL,
    part_name TEXT NOT NULL,
    settings TEXT NOT NULL,
    state TEXT NOT NULL,
    started REAL,
    finished REAL,
    exit_code INTEGER,
    message TEXT NOT NULL DEFAULT '',
    summary TEXT NOT NULL DEFAULT '{}'
)"""


@dataclass
class Job:
    id: str
    created: float
    part_name: str  #: the uploaded file's name, shown on the pages only (never a path)
    settings: dict  #: what the user chose: gripper, materials, grasp, approach, trials
    state: str = "queued"
    started: float | None = None
    finished: float | None = None
    exit_code: int | None = None
    message: str = ""  #: why it failed or was cancelled: the run's one line
    summary: dict = field(default_factory=dict)  #: the key figures of report.json once done

    def to_dict(self) -> dict:
        d = asdict(self)
        d["seconds"] = round((self.finished or time.time()) - self.started, 1) if self.started else None
        return d


def new_id() -> str:
    """An id nobody can guess or choose: 16 random hex digits."""
    return secrets.token_hex(8)


def valid_id(text: str) -> bool:
    return len(text) == 16 and all(c in "0123456789abcdef" for c in text)


class Store:
    """Thread-safe access to the jobs table (one connection, one lock)."""

    def __init__(self, data: Path):
        self.data = Path(data)
        (self.data / "jobs").mkdir(parents=True, exist_ok=True)
        self.lock = threading.Lock()
        self.db = sqlite3.connect(self.data / "jobs.sqlite3", check_same_thread=False, isolation_level=None)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute(_SCHEMA)

    def folder(self, job_id: str) -> Path:
        if not valid_id(job_id):
            raise KeyError(job_id)
        return self.data / "jobs" / job_id

    def add(self, job: Job) -> None:
        with self.lock:
            self.db.execute("INSERT INTO jobs (id, created, part_name, settings, state) VALUES (?, ?, ?, ?, ?)",
                            (job.id, job.created, job.part_name, json.dumps(job.settings), job.state))

    def get(self, job_id: str) -> Job | None:
        with self.lock:
            row = self.db.execute("SELECT * FROM jobs WHERE id = ?", (job_id,)).fetchone()
        return _job(row) if row else None

    def all(self, limit: int = 500) -> list[Job]:
        with self.lock:
            rows = self.db.execute("SELECT * FROM jobs ORDER BY created DESC LIMIT ?", (limit,)).fetchall()
        return [_job(r) for r in rows]

    def update(self, job_id: str, **fields) -> None:
        if not fields:
            return
        for k in ("settings", "summary"):
            if k in fields:
                fields[k] = json.dumps(fields[k])
        cols = ", ".join(f"{k} = ?" for k in fields)
        with self.lock:
            self.db.execute(f"UPDATE jobs SET {cols} WHERE id = ?", (*fields.values(), job_id))  # noqa: S608

    def claim(self, job_id: str) -> bool:
        """queued -> running, atomically (a job cancelled meanwhile is not started)."""
        with self.lock:
            cur = self.db.execute("UPDATE jobs SET state = 'running', started = ? WHERE id = ? AND state = 'queued'",
                                  (time.time(), job_id))
        return cur.rowcount == 1

    def unfinished(self) -> list[Job]:
        """Jobs a stopped server left queued or running, oldest first: they run again."""
        with self.lock:
            rows = self.db.execute("SELECT * FROM jobs WHERE state IN ('queued', 'running') ORDER BY created").fetchall()
        return [_job(r) for r in rows]

    def close(self) -> None:
        with self.lock:
            self.db.close()


def _job(row) -> Job:
    (id_, created, part_name, settings, state, started, finished, code, message, summary) = row
    return Job(id_, created, part_name, json.loads(settings), state, started, finished, code, message,
               json.loads(summary or "{}"))
