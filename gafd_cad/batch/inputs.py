"""The batch's parts: folders searched for STEP files, STEP files, or a CSV manifest with a row per
part and optional per-part columns; each becomes a :class:`PartJob` with a unique folder name."""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError, UsageError

STEP_SUFFIXES = {".step", ".stp"}
#: manifest column -> the main command's option (``part`` is the file, required)
COLUMNS = {"gripper": None, "grasp": "--grasp", "approach": "--approach", "part_material": "--part-material",
           "points": "--points", "rest": "--rest", "fixture": "--fixture"}
#: manifest columns that switch an option on or off (yes / no) rather than give it a value
SWITCHES = {"fixture"}
_YES, _NO = {"yes", "y", "true", "1", "on", "x"}, {"no", "n", "false", "0", "off", ""}


@dataclass(frozen=True)
class PartJob:
    """One part of the batch: its file, its output folder's name, its gripper and its own options
    (after the batch's common ones, so they win)."""

    name: str
    path: Path
    gripper: str | None = None
    options: tuple[str, ...] = field(default=())

    def argv(self, common: tuple[str, ...], default_gripper: str | None) -> list[str]:
        """The main command's arguments for this part (no output folder)."""
        g = self.gripper or default_gripper
        return [str(self.path), *([g] if g else []), *common, *self.options]


def is_step(p: Path) -> bool:
    return p.suffix.lower() in STEP_SUFFIXES


def _manifest(path: Path) -> list[PartJob]:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(f"cannot read the manifest {path}: {e.__class__.__name__}; give a UTF-8 CSV file") from None
    rows = list(csv.DictReader(text.splitlines()))
    head = [h.strip().lower().replace(" ", "_") for h in (csv.reader(text.splitlines()[:1]).__next__() if text.strip()
                                                          else [])]
    if "part" not in head:
        raise UsageError(f"the manifest {path} has no 'part' column; its first row names the columns: part and any of "
                         f"{', '.join(COLUMNS)}")
    unknown = [h for h in head if h and h != "part" and h not in COLUMNS]
    if unknown:
        raise UsageError(f"the manifest {path} has the unknown column(s) {', '.join(unknown)}; the columns are part, "
                         f"{', '.join(COLUMNS)}")
    jobs = []
    for n, row in enumerate(rows, start=2):
        row = {k.strip().lower().replace(" ", "_"): (v or "").strip() for k, v in row.items() if k}
        if not row.get("part"):
            raise UsageError(f"the manifest {path} has no part on line {n}; give the STEP file's path (relative to "
                             f"the manifest)")
        part = Path(row["part"])
        part = part if part.is_absolute() else path.parent / part
        opts: list[str] = []
        for col, flag in COLUMNS.items():
            if col in SWITCHES:
                v = row.get(col, "").lower()
                if v not in _YES | _NO:
                    raise UsageError(f"the manifest {path} has {col} {row[col]!r} on line {n}; write yes or no "
                                     f"(or leave it empty)")
                opts += [flag] if v in _YES else []
            elif flag and row.get(col):
                opts += [flag, row[col]]
        jobs.append(PartJob("", part, row.get("gripper") or None, tuple(opts)))
    return jobs


def collect(inputs: list[str]) -> list[PartJob]:
    """Every part of the inputs, in order, each with a unique folder name.  A folder is searched
    recursively for .step/.stp files (any case); a .csv file is a manifest; anything else must be
    a STEP file (a part that cannot be read is the part's own row, not the batch's error)."""
    jobs: list[PartJob] = []
    for text in inputs:
        p = Path(text)
        if p.is_dir():
            found = sorted(q for q in p.rglob("*") if q.is_file() and is_step(q))
            if not found:
                raise InputError(f"no .step or .stp files in the folder {p}; give a folder of STEP files, STEP files "
                                 f"or a CSV manifest")
            jobs += [PartJob("", q) for q in found]
        elif p.suffix.lower() == ".csv":
            if not p.is_file():
                raise InputError(f"the manifest {p} does not exist; check the path")
            jobs += _manifest(p)
        elif p.exists() or is_step(p):
            jobs.append(PartJob("", p))
        else:
            raise InputError(f"{p} does not exist; give folders, .step/.stp files or a CSV manifest")
    if not jobs:
        raise InputError("no parts to design; give folders, .step/.stp files or a CSV manifest")
    return _named(jobs)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("._") or "part"


def _named(jobs: list[PartJob]) -> list[PartJob]:
    """Folder names: the file's stem; where stems repeat, with as many of its parent folders as
    tell the files apart (and a counter where even they do not, e.g. one file listed twice)."""
    stems = [_slug(j.path.stem).lower() for j in jobs]
    names = []
    for j, s in zip(jobs, stems):
        same = [k.path.resolve() for k, t in zip(jobs, stems) if t == s]
        depth, name = 0, _slug(j.path.stem)
        while len(set(same)) > 1 and depth < len(j.path.resolve().parts) - 1:
            depth += 1
            mine = j.path.resolve().parent.parts[-depth:]
            if sum(1 for q in set(same) if q.parent.parts[-depth:] == mine) == 1:
                break
        if depth:
            name = _slug("__".join([*j.path.resolve().parent.parts[-depth:], j.path.stem]))
        names.append(name)
    out, seen = [], {}
    for j, name in zip(jobs, names):
        k = seen.get(name.lower(), 0)
        seen[name.lower()] = k + 1
        out.append(PartJob(name if k == 0 else f"{name}__{k + 1}", j.path, j.gripper, j.options))
    return out
