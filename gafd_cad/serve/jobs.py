"""The server's job queue: N worker threads, each running one job at a time in a process of its
own through the batch machinery (:func:`gafd_cad.batch.worker.run`: its own session, a time and
a memory limit, the whole session killed when it is cancelled or overruns), then the web view
(``view.glb``) and the download zip in processes and threads of their own.

A job's process is given only its own folder: its working folder is the job's folder, its input
files are the job's own copies, its cache (collision geometry, simulated picks) is the job's
``cache/`` and its output goes to the job's ``out/``.
"""

from __future__ import annotations

import json
import logging
import os
import queue
import shutil
import subprocess
import sys
import threading
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

from ..batch import records, worker
from .store import Job, Store

log = logging.getLogger("gafd_cad.serve")


@dataclass(frozen=True)
class Limits:
    timeout_s: float = 1800.0  #: a job's time limit (the run's --timeout; its session killed after a grace)
    memory_mb: int | None = 6000  #: a job's memory limit (its session's proportional set size)
    workers_per_job: int = 1  #: the run's --workers (its process pools)


def job_argv(job: Job, folder: Path, limits: Limits) -> list[str]:
    """The main command's arguments for ``job`` (everything the user chose was checked against
    its list of choices before the job was made; the files are the job's own)."""
    s = job.settings
    gripper = str(folder / "gripper.yaml") if s.get("gripper") == "upload" else s["gripper"]
    argv = [str(folder / "part.step"), gripper, "--grasp", s["grasp"], "--approach", s["approach"],
            "--part-material", s["part_material"], "--trials", str(s["trials"]),
            "--workers", str(limits.workers_per_job), "--progress-file", str(folder / "progress.jsonl")]
    if s.get("finger_material"):
        argv += ["--finger-material", s["finger_material"]]
    if s.get("solid"):
        argv += ["--solid", str(s["solid"])]
    if s.get("rest", "model") != "model":
        argv += ["--rest", s["rest"]]
    if s.get("fixture"):
        argv.append("--fixture")
    if not s.get("verify", True):
        argv.append("--no-verify")
    return argv


def error_line(log_text: str, replace: dict[str, str]) -> str:
    """The run's own one-line error, with the server's paths replaced by what the user knows."""
    text = records.error_line(log_text)
    if text is None:
        lines = [ln.strip() for ln in log_text.splitlines() if ln.strip()]
        return lines[-1][:300] if lines else ""
    for a, b in replace.items():
        text = text.replace(a, b)
    return text


def summary_of(report: dict) -> dict:
    """The key figures of a finished design for the job list and the result page."""
    d, v, p = report.get("design") or {}, report.get("verification") or {}, report.get("payload") or {}
    return {
        "gripper": (report.get("gripper") or {}).get("name"),
        "grasp_id": d.get("grasp_id"), "epsilon": d.get("epsilon"), "grasp_type": d.get("grasp_type"),
        "attempts": d.get("attempts"),
        "fingers": [{k: f.get(k) for k in ("name", "volume_mm3", "mass_g", "length_mm")} for f in d.get("fingers", [])],
        "clash": (report.get("clash") or {}).get("verdict"),
        "payload_ok": p.get("ok"), "required_force_n": p.get("required_force_n"),
        "gripper_force_n": p.get("gripper_force_n"),
        "verdict": v.get("verdict") if v else "not run",
        "success_rate": v.get("success_rate"), "successes": v.get("successes"), "trials": v.get("trials"),
        "warnings": report.get("warnings", []),
    }


class Queue:
    """``submit`` a job; N threads run them in order; ``cancel`` one; ``stop`` them all."""

    def __init__(self, store: Store, workers: int, limits: Limits):
        self.store = store
        self.workers = max(1, workers)
        self.limits = limits
        self.pending: queue.Queue = queue.Queue()
        self.cancels: dict[str, threading.Event] = {}
        self.lock = threading.Lock()
        self.stopping = threading.Event()
        self.threads: list[threading.Thread] = []

    def start(self) -> None:
        for job in self.store.unfinished():  # what a stopped server left: run again, oldest first
            self.store.update(job.id, state="queued", started=None)
            self.pending.put(job.id)
        for i in range(self.workers):
            t = threading.Thread(target=self._loop, args=(i,), name=f"gafd-job-{i}", daemon=True)
            t.start()
            self.threads.append(t)

    def submit(self, job: Job) -> None:
        self.store.add(job)
        self.pending.put(job.id)

    def position(self, job_id: str) -> int | None:
        """How many queued jobs are ahead of this one (None: not queued)."""
        queued = [j for j in reversed(self.store.all()) if j.state == "queued"]
        ids = [j.id for j in queued]
        return ids.index(job_id) if job_id in ids else None

    def cancel(self, job_id: str) -> bool:
        job = self.store.get(job_id)
        if job is None or job.state not in ("queued", "running"):
            return False
        with self.lock:
            ev = self.cancels.get(job_id)
        if ev is not None:
            ev.set()  # the worker kills the run's session and records the cancel
        else:
            self.store.update(job_id, state="cancelled", finished=time.time(), message="cancelled before it started")
        return True

    def stop(self, wait_s: float = 30.0) -> None:
        """The server stops: running jobs are killed and left queued, so the next start runs them."""
        self.stopping.set()
        with self.lock:
            for ev in self.cancels.values():
                ev.set()
        for _ in self.threads:
            self.pending.put(None)
        end = time.monotonic() + wait_s
        for t in self.threads:
            t.join(max(0.0, end - time.monotonic()))

    def _loop(self, slot: int) -> None:
        while not self.stopping.is_set():
            job_id = self.pending.get()
            if job_id is None or self.stopping.is_set():
                return
            if not self.store.claim(job_id):  # cancelled while it waited
                continue
            ev = threading.Event()
            with self.lock:
                self.cancels[job_id] = ev
            try:
                self._run(self.store.get(job_id), slot, ev)
            except Exception as e:  # noqa: BLE001 - a bug in the server's own step: the job says so
                log.exception("job %s", job_id)
                self.store.update(job_id, state="failed", finished=time.time(), exit_code=1,
                                  message=f"internal error in the server: {e.__class__.__name__}: {e}")
            finally:
                with self.lock:
                    self.cancels.pop(job_id, None)

    def _run(self, job: Job, slot: int, cancel: threading.Event) -> None:
        folder = self.store.folder(job.id)
        for stale in ("progress.jsonl", "view.glb", "fingers.zip"):
            (folder / stale).unlink(missing_ok=True)
        shutil.rmtree(folder / "cache", ignore_errors=True)
        task = worker.Task(job.id, tuple(job_argv(job, folder, self.limits)), timeout_s=self.limits.timeout_s,
                           memory_mb=self.limits.memory_mb, threads=1)
        # the job's own cache (its collision geometry and picks): nothing shared with another job
        out = worker.run(task, folder / "out", folder / "run.log", slot=f"serve-{slot}", cancel=cancel, cwd=folder,
                         env={"XDG_CACHE_HOME": str(folder / "cache")})
        shutil.rmtree(folder / "cache", ignore_errors=True)  # the result holds what a user needs of it
        now = time.time()
        if out.killed_for == "cancelled" and self.stopping.is_set():
            self.store.update(job.id, state="queued", started=None)  # the server stopped: it runs again
            return
        if out.killed_for == "cancelled":
            self.store.update(job.id, state="cancelled", finished=now, exit_code=out.code,
                              message="cancelled while it ran; nothing was kept")
            return
        if out.killed_for in ("time", "memory"):
            limit = (f"the server's job time limit ({self.limits.timeout_s:g} s, gafd-cad serve --job-timeout)"
                     if out.killed_for == "time" else
                     f"the server's job memory limit ({self.limits.memory_mb} MB, gafd-cad serve --job-memory)")
            self.store.update(job.id, state="failed", finished=now, exit_code=out.code,
                              message=f"stopped at {limit}; nothing was kept")
            return
        text = (folder / "run.log").read_text(errors="replace") if (folder / "run.log").exists() else ""
        if out.code != 0:
            msg = error_line(text, {str(folder / "part.step"): job.part_name, "part.step": job.part_name,
                                    str(folder) + os.sep: "", "--timeout ": "the server's --job-timeout "})
            if out.code is not None and out.code < 0:
                msg = f"the run crashed (signal {-out.code}); nothing was kept (a bug: please report it with the part)"
            self.store.update(job.id, state="failed", finished=now, exit_code=out.code,
                              message=msg or f"the run ended with exit code {out.code}")
            return
        report = json.loads((folder / "out" / "report.json").read_text())
        self._extras(folder)
        self.store.update(job.id, state="done", finished=time.time(), exit_code=0, summary=summary_of(report))

    def _extras(self, folder: Path) -> None:
        """view.glb (in a process of its own) and fingers.zip (the whole output folder)."""
        try:
            subprocess.run([sys.executable, "-m", "gafd_cad.serve.glb", str(folder / "out"), str(folder / "view.glb")],
                           stdin=subprocess.DEVNULL, capture_output=True, timeout=300, start_new_session=True,
                           cwd=folder)
        except subprocess.TimeoutExpired:
            log.warning("the 3D view of %s took over 300 s; the page shows the pictures only", folder.name)
        tmp = folder / "fingers.zip.tmp"
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            for p in sorted((folder / "out").rglob("*")):
                if p.is_file():
                    z.write(p, Path("gafd_out") / p.relative_to(folder / "out"))
        tmp.replace(folder / "fingers.zip")
