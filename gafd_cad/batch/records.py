"""What the batch keeps of each part: the record of its run (status, exit code, reason, the
figures of its report.json), the hash of its inputs for ``--resume``, and ``summary.csv``."""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import signal
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from .. import __version__
from ..errors import ExitCode

#: the batch's own files inside OUT
STATE = ".gafd-batch"

#: exit code -> status of a part that ran to its end
STATUS = {0: "designed", 2: "bad-options", 3: "bad-input", 4: "bad-input", 5: "bad-input", 6: "no-grasp",
          7: "no-design", 8: "cannot-hold", 9: "output-error", 10: "timeout", 11: "not-verified"}


@dataclass
class PartRecord:
    """One row of summary.csv (the last three fields are not in it: they drive --resume)."""

    part: str
    file: str
    status: str = "pending"
    exit_code: int | None = None
    reason: str = ""
    grasp_set: str = ""
    epsilon: float | None = None
    verification_success: float | None = None
    verification_verdict: str = ""
    finger_volume_mm3: float | None = None
    finger_mass_g: float | None = None
    seconds: float | None = None
    worker: str = ""
    peak_memory_mb: float | None = None
    tries: int = 1
    input_hash: str = ""
    version: str = __version__

    @property
    def designed(self) -> bool:
        return self.status == "designed"


SUMMARY_COLUMNS = [f.name for f in fields(PartRecord)][:14]


def status_of(code: int | None, stderr_tail: str, killed_for_time: bool) -> str:
    """The status of a run from how it ended."""
    if killed_for_time:
        return "timeout"
    if code is None:
        return "worker-lost"
    if code < 0 or "crashed inside a library" in stderr_tail:
        return "crashed"
    if "MemoryError" in stderr_tail or "bad_alloc" in stderr_tail or "out of memory" in stderr_tail.lower():
        return "out-of-memory"
    if code == 130:
        return "interrupted"
    return STATUS.get(code, "internal-error")


def error_line(log_text: str) -> str | None:
    """The run's own one-line error (after ``gafd-cad: error:``), the last one it printed."""
    for ln in reversed([ln.strip() for ln in log_text.splitlines()]):
        for prefix in ("gafd-cad: error: ", "gafd-cad: internal error: "):
            if ln.startswith(prefix):
                return ln[len(prefix):]
    return None


def reason_of(code: int | None, stderr: str, killed_for_time: float | None, memory_mb: int | None) -> str:
    """One line saying why a run ended as it did: its own error line where it printed one."""
    if killed_for_time:
        return f"no result within --timeout-per-part {killed_for_time:g} s; the run was stopped"
    lines = [ln.strip() for ln in stderr.splitlines() if ln.strip()]
    own = error_line(stderr)
    if own is not None:  # the part's --timeout is the batch's --timeout-per-part
        return own.replace("--timeout ", "--timeout-per-part ")
    if code is not None and code < 0:
        name = signal.Signals(-code).name if -code in signal.valid_signals() else str(-code)
        hint = (f" (the kernel's OOM killer sends SIGKILL; the limit was {memory_mb} MB)"
                if -code == signal.SIGKILL and memory_mb else "")
        return f"the run was killed by {name}{hint}"
    if any(("MemoryError" in ln or "bad_alloc" in ln) for ln in lines):
        return f"out of memory (the limit is --memory-per-part {memory_mb} MB)"
    if code == 0:
        return ""
    return lines[-1][:300] if lines else f"exit code {code}"


def from_report(rec: PartRecord, report: dict) -> None:
    """The figures of a finished run's report.json on its row."""
    d = report.get("design") or {}
    rec.grasp_set = d.get("grasp_id") or ""
    gs = {g["id"]: g for g in report.get("grasps", [])}
    if rec.grasp_set in gs:
        rec.epsilon = gs[rec.grasp_set].get("epsilon")
    elif d.get("epsilon") is not None:
        rec.epsilon = d.get("epsilon")
    fingers = d.get("fingers") or []
    if fingers:
        rec.finger_volume_mm3 = sum(f.get("volume_mm3", 0.0) for f in fingers)
        rec.finger_mass_g = sum(f.get("mass_g", 0.0) for f in fingers)
    v = report.get("verification") or {}
    if v:
        rec.verification_success = v.get("success_rate")
        rec.verification_verdict = v.get("verdict") or ""


def input_hash(job_argv: list[str], part: Path, gripper_file: Path | None) -> str:
    """The content hash of a part's inputs: the part file, the gripper file (a template by its
    file), the options and the gafd-cad version."""
    h = hashlib.sha256()
    for p in (part, gripper_file):
        if p is None:
            h.update(b"-")
            continue
        try:
            with open(p, "rb") as f:
                for chunk in iter(lambda: f.read(1 << 20), b""):
                    h.update(chunk)
        except OSError as e:
            h.update(f"unreadable:{e.__class__.__name__}".encode())
    h.update(json.dumps([a for a in job_argv[1:]]).encode())
    h.update(__version__.encode())
    return h.hexdigest()


def record_path(out: Path, name: str) -> Path:
    return out / STATE / "records" / f"{name}.json"


def save(out: Path, rec: PartRecord) -> None:
    p = record_path(out, rec.part)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(asdict(rec), indent=1))
    os.replace(tmp, p)


def load(out: Path, name: str) -> PartRecord | None:
    try:
        data = json.loads(record_path(out, name).read_text())
        return PartRecord(**{k: data[k] for k in data if k in {f.name for f in fields(PartRecord)}})
    except (OSError, ValueError, TypeError):
        return None


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def summary_csv(records: list[PartRecord]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SUMMARY_COLUMNS)
    for r in records:
        d = asdict(r)
        w.writerow([_cell(d[c]) for c in SUMMARY_COLUMNS])
    return buf.getvalue()


def write_summary(out: Path, records: list[PartRecord]) -> Path:
    p = out / "summary.csv"
    tmp = out / STATE / "summary.csv.tmp"
    tmp.parent.mkdir(parents=True, exist_ok=True)
    tmp.write_text(summary_csv(records))
    os.replace(tmp, p)
    return p


def exit_name(code: int | None) -> str:
    try:
        return ExitCode(code).name.lower() if code is not None else ""
    except ValueError:
        return str(code)
