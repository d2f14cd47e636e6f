"""Peak memory of a whole gafd-cad run (the process and its workers), on the largest corpus
parts and the shipped parts, against the 2 GB limit.

    python bench/memory.py                 # the largest corpus files by size and by face count
    python bench/memory.py PART.step ...   # any parts

Each part runs as a user runs it (``python -m gafd_cad PART -o TMP``) in a child process; the
peak resident set of that child and of its largest grandchild (the kernel's workers) come from
``getrusage``.  The ratio column is peak / 2048 MB.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CORPUS = ROOT.parent / "shared" / "corpus"
LIMIT_MB = 2048.0

PEAK = r"""
import resource, runpy, sys
sys.argv = ["gafd-cad"] + sys.argv[1:]
try:
    runpy.run_module("gafd_cad", run_name="__main__")
except SystemExit as e:
    code = e.code
else:
    code = 0
own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
print(f"PEAK {own:.1f} {kids:.1f} {code}", file=sys.stderr)
"""


def largest() -> list[Path]:
    if not CORPUS.is_dir():
        return [ROOT / "parts" / "emergency_lamp_cap.step"]
    files = [p for p in CORPUS.iterdir() if p.suffix.lower() in (".step", ".stp")]
    by_size = max(files, key=lambda p: p.stat().st_size)
    faces = {}
    import csv

    manifest = CORPUS / "MANIFEST.csv"
    if manifest.exists():
        for row in csv.DictReader(manifest.open()):
            faces[row["file"]] = int(row["faces"])
    by_faces = max(files, key=lambda p: faces.get(p.name, 0))
    return sorted({by_size, by_faces, ROOT / "parts" / "emergency_lamp_cap.step"})


def main() -> None:
    parts = [Path(a) for a in sys.argv[1:]] or largest()
    print("| part | MB | exit | main peak MB | largest worker MB | peak / 2 GB | seconds |")
    print("|---|---|---|---|---|---|---|")
    for part in parts:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            r = subprocess.run([sys.executable, "-c", PEAK, str(part), "-o", os.path.join(tmp, "o"), "-q"],
                               capture_output=True, text=True)
            dt = time.perf_counter() - t0
            line = [ln for ln in r.stderr.splitlines() if ln.startswith("PEAK ")]
            own, kids, code = line[-1].split()[1:] if line else ("nan", "nan", str(r.returncode))
            peak = max(float(own), float(kids))
            print(f"| {part.name} | {part.stat().st_size / 1e6:.2f} | {code} | {float(own):.0f} | {float(kids):.0f} | "
                  f"{peak / LIMIT_MB:.2f} | {dt:.1f} |", flush=True)


if __name__ == "__main__":
    main()
