"""How many parts design: every corpus part and every shipped part, with the defaults and with
``--approach auto --rest stable`` (issue 16), each run a separate ``gafd-cad`` process.

    python bench/corpus_designs.py [--timeout 300] [--verify] [-o bench/results/corpus_designs]

Without ``--verify`` the runs pass ``--no-verify``: the count is of designs (fingers that are
clash-free along the approach and the stroke), not of verified ones.  Writes a CSV and a
Markdown table: per part and run, the exit code and the one line a user gets.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CORPUS = Path(os.environ.get("GAFD_CORPUS", ROOT.parent / "shared" / "corpus"))
RUNS = {"defaults": [], "auto+stable": ["--approach", "auto", "--rest", "stable"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--timeout", type=float, default=300.0)
    ap.add_argument("--verify", action="store_true")
    ap.add_argument("-o", "--out", type=Path, default=ROOT / "bench" / "results" / "corpus_designs")
    args = ap.parse_args(argv)
    parts = sorted(p for p in CORPUS.glob("*") if p.suffix.lower() in (".step", ".stp")) if CORPUS.is_dir() else []
    parts += sorted((ROOT / "parts").glob("*.step"))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for part in parts:
            for name, extra in RUNS.items():
                out = Path(tmp) / f"{part.stem}-{name}"
                cmd = [sys.executable, "-m", "gafd_cad", str(part), "-o", str(out), "--no-html", "-q",
                       "--timeout", str(args.timeout), *extra] + ([] if args.verify else ["--no-verify"])
                t = time.perf_counter()
                r = subprocess.run(cmd, capture_output=True, text=True)
                secs = time.perf_counter() - t
                err = r.stderr.split("gafd-cad: error: ", 1)[-1] if "gafd-cad: error: " in r.stderr else ""
                row = {"part": part.name, "run": name, "exit": r.returncode, "seconds": round(secs, 1),
                       "line": " / ".join(ln.strip() for ln in err.splitlines() if ln.strip())[:400]}
                if r.returncode == 0:
                    rep = json.loads((out / "report.json").read_text())
                    d = rep["design"]
                    row["line"] = (f"{d['grasp_id']} from {tuple(round(v, 3) for v in d['approach_from'])}"
                                   + (f", rest pose {rep['part']['rest']['pose']}" if rep["part"]["rest"]["pose"] else ""))
                rows.append(row)
                print(f"{part.name:45s} {name:12s} exit {r.returncode:2d} {secs:6.1f} s  {row['line'][:90]}", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out.with_suffix(".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["part", "run", "exit", "seconds", "line"])
        w.writeheader()
        w.writerows(rows)
    lines = [f"`python bench/corpus_designs.py{' --verify' if args.verify else ''} --timeout {args.timeout:g}`"
             f" ({'verified' if args.verify else '--no-verify'}; exit 0: designed)", "",
             "| part | run | exit | s | what the user gets |", "|---|---|---|---|---|"]
    lines += [f"| {r['part']} | {r['run']} | {r['exit']} | {r['seconds']} | {r['line'].replace('|', '/')} |" for r in rows]
    for name in RUNS:
        mine = [r for r in rows if r["run"] == name]
        lines.append(f"\n{name}: {sum(r['exit'] == 0 for r in mine)} of {len(mine)} parts designed")
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines[-len(RUNS):]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
