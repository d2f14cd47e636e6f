"""The batch driver: plan every part (its task, its input hash, whether ``--resume`` skips it),
run the tasks on a local pool of processes or on Ray, and keep summary.csv and index.html
current as each part finishes."""

from __future__ import annotations

import json
import logging
import shutil
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path

from . import index, records, worker
from .inputs import PartJob
from .records import PartRecord

log = logging.getLogger("gafd_cad.batch")


@dataclass
class Plan:
    job: PartJob
    task: worker.Task
    hash: str
    previous: PartRecord | None = None

    @property
    def skip(self) -> bool:
        return self.previous is not None


@dataclass
class BatchSettings:
    out: Path
    jobs: int = 1
    timeout_s: float | None = None
    memory_mb: int | None = None
    resume: bool = False
    ray: str | None = None  #: None: the local pool; "local" or a cluster's address
    common: tuple[str, ...] = field(default=())
    gripper: str | None = None


def _gripper_file(name: str | None) -> Path | None:
    """The file a gripper argument stands for (a template's file), for the input hash."""
    from ..arrange.gripper import resolve_gripper_path
    from ..errors import GafdError

    try:
        return resolve_gripper_path(name or None)
    except GafdError:  # the part's own run reports a bad gripper on its row
        return Path(name) if name else None


def plan(jobs: list[PartJob], s: BatchSettings) -> list[Plan]:
    out = []
    for j in jobs:
        argv = j.argv(s.common, s.gripper)
        task = worker.Task(j.name, tuple(argv), s.timeout_s, s.memory_mb, threads=1)
        h = records.input_hash(argv, j.path, _gripper_file(j.gripper or s.gripper))
        prev = None
        if s.resume:
            r = records.load(s.out, j.name)
            ok = r is not None and r.input_hash == h and r.status not in RETRY_STATUS
            if ok and r.status in ("designed", "ranked") and not (s.out / j.name / "report.json").is_file():
                ok = False  # its folder was deleted since
            prev = r if ok else None
        out.append(Plan(j, task, h, prev))
    return out


#: statuses --resume runs again: the part did not get to its end
RETRY_STATUS = {"timeout", "crashed", "out-of-memory", "worker-lost", "interrupted", "internal-error", "pending"}


def finish(s: BatchSettings, p: Plan, o: worker.Outcome, tries: int = 1) -> PartRecord:
    """The record of a finished run; a design folder left from earlier inputs goes when the new
    run has none (the row and the folder always agree)."""
    rec = PartRecord(p.job.name, str(p.job.path), input_hash=p.hash, tries=tries, worker=o.worker,
                     seconds=round(o.seconds, 2), peak_memory_mb=o.peak_mb or None)
    rec.exit_code = o.code
    if o.killed_for == "memory":
        rec.status = "out-of-memory"
        rec.reason = (f"the run used more than --memory-per-part {s.memory_mb} MB (proportional set size of its "
                      f"processes) and was stopped; allow more memory or fewer --points")
    elif o.killed_for == "interrupt":
        rec.status, rec.reason = "interrupted", "the batch was interrupted before this part finished"
    else:
        rec.status = records.status_of(o.code, o.log_tail, o.killed_for == "time")
        rec.reason = records.reason_of(o.code, o.log_tail, s.timeout_s if o.killed_for == "time" else None,
                                       s.memory_mb)
    folder = s.out / p.job.name
    if rec.status == "designed":  # exit code 0
        try:
            rec_report = json.loads((folder / "report.json").read_text())
            records.from_report(rec, rec_report)
            if not rec_report.get("design"):
                rec.status = "ranked"  # --grasp-only: grasps.csv and report.json, no fingers
        except (OSError, ValueError) as e:
            rec.status, rec.reason = "internal-error", f"the run ended 0 but its report.json is unreadable: {e}"
    if rec.status not in ("designed", "ranked", "interrupted") and folder.is_dir():
        shutil.rmtree(folder, ignore_errors=True)
    return rec


class Progress:
    """A progress bar over the parts with the ETA (tqdm, on a terminal only)."""

    def __init__(self, total: int, show: bool, done: int = 0):
        self.bar = None
        if show:
            import sys

            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=done, desc="gafd-cad batch", unit="part", file=sys.stderr, ncols=88,
                            nrows=24, dynamic_ncols=False, mininterval=0.5)

    def step(self, rec: PartRecord) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(f"{rec.part[:24]}: {rec.status}", refresh=False)
            self.bar.update(1)
        else:
            log.info("%s: %s %s", rec.part, rec.status, rec.reason)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _local(todo: list[Plan], s: BatchSettings, done) -> None:
    """The local pool: ``--jobs`` threads, each driving one part's process at a time."""
    slots = list(range(s.jobs))
    with ThreadPoolExecutor(max_workers=s.jobs, thread_name_prefix="gafd-batch") as ex:
        pending = list(todo)
        running = {}
        try:
            while pending or running:
                while pending and slots:
                    p, slot = pending.pop(0), slots.pop(0)
                    f = ex.submit(worker.run, p.task, s.out / p.job.name, s.out / "logs" / f"{p.job.name}.log",
                                  f"local-{slot + 1}")
                    running[f] = (p, slot)
                finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
                for f in finished:
                    p, slot = running.pop(f)
                    slots.append(slot)
                    done(finish(s, p, f.result()))
        except KeyboardInterrupt:
            worker.stop_all()
            for f, (p, _) in running.items():
                f.result()
            raise


def execute(jobs: list[PartJob], s: BatchSettings, show_progress: bool, ray=None) -> tuple[list[PartRecord], float, int]:
    """Run the batch (on Ray when ``ray``, connected by :func:`.rayrun.connect`, is given);
    summary.csv and index.html are rewritten after every part."""
    t0 = time.monotonic()
    s.out.mkdir(parents=True, exist_ok=True)
    plans = plan(jobs, s)
    recs: dict[str, PartRecord] = {}
    for p in plans:
        recs[p.job.name] = p.previous or PartRecord(p.job.name, str(p.job.path), input_hash=p.hash)
    todo = [p for p in plans if not p.skip]
    # the largest files first: the longest runs start early, so the pool does not wait on one at the end
    todo.sort(key=lambda p: -(p.job.path.stat().st_size if p.job.path.is_file() else 0))
    order = [p.job.name for p in plans]
    prog = Progress(len(plans), show_progress, done=len(plans) - len(todo))

    def publish() -> None:
        rows = [recs[n] for n in order]
        records.write_summary(s.out, rows)
        index.write(s.out, rows)

    def done(rec: PartRecord) -> None:
        recs[rec.part] = rec
        if rec.status != "interrupted":
            records.save(s.out, rec)
        prog.step(rec)
        publish()

    publish()
    try:
        if ray is not None:
            from . import rayrun

            rayrun.run(ray, todo, s, done, finish)
        else:
            _local(todo, s, done)
    except KeyboardInterrupt:
        for n in order:
            if recs[n].status == "pending":
                recs[n].status, recs[n].reason = "interrupted", "the batch was interrupted before this part finished"
        publish()
        raise
    finally:
        prog.close()
    return [recs[n] for n in order], time.monotonic() - t0, len(plans) - len(todo)
