"""Check a finished batch folder: every summary.csv row against its part's report.json (grasp set,
epsilon, finger volume and mass, verification success rate and verdict; a part without a design
has no folder), and OUT/index.html loaded in headless Chromium with every thumbnail present.

    python bench/batch_check.py OUT            # e.g. after gafd-cad batch ../shared/corpus -o OUT --jobs 2
    python bench/batch_check.py OUT --md bench/results/batch_corpus_verified.md

Exits 1 when a row disagrees or a thumbnail is missing.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path


def check_row(out: Path, r: dict) -> list[str]:
    """What in the row disagrees with its report.json (an empty list when it all agrees)."""
    f = out / r["part"] / "report.json"
    if r["status"] not in ("designed", "not-verified"):
        return ["a folder is left for a part without a design"] if f.exists() else []
    rep = json.loads(f.read_text())
    d, v = rep["design"], rep.get("verification") or {}
    bad = []
    if r["grasp_set"] != d["grasp_id"]:
        bad.append(f"grasp set {r['grasp_set']} != {d['grasp_id']}")
    if abs(float(r["epsilon"]) - d["epsilon"]) > 1e-5 * abs(d["epsilon"]):
        bad.append(f"epsilon {r['epsilon']} != {d['epsilon']}")
    for col, key in (("finger_volume_mm3", "volume_mm3"), ("finger_mass_g", "mass_g")):
        want = sum(x[key] for x in d["fingers"])
        if abs(float(r[col]) - want) > 1e-4 * want:
            bad.append(f"{col} {r[col]} != {want}")
    if r["verification_verdict"] != (v.get("verdict") or ""):
        bad.append(f"verdict {r['verification_verdict']} != {v.get('verdict')}")
    if v and abs(float(r["verification_success"]) - v["success_rate"]) > 1e-6:
        bad.append(f"success {r['verification_success']} != {v['success_rate']}")
    return bad


def thumbnails(out: Path) -> tuple[int, int] | None:
    """(loaded, rows) as index.html counts them in headless Chromium; None without Chromium."""
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if not browser:
        return None
    with tempfile.TemporaryDirectory() as profile:
        d = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                            "--disable-background-networking", "--disable-component-update", "--disable-sync",
                            f"--user-data-dir={profile}", "--virtual-time-budget=10000", "--dump-dom",
                            (out / "index.html").resolve().as_uri()], capture_output=True, text=True, timeout=180)
    m = re.search(r'data-images="(\d+)/(\d+)"', d.stdout)
    return (int(m.group(1)), int(m.group(2))) if m else (0, -1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", type=Path)
    ap.add_argument("--md", type=Path, help="also write the table as Markdown here")
    args = ap.parse_args(argv)
    rows = list(csv.DictReader(open(args.out / "summary.csv", newline="")))
    lines = ["| part | status | exit | grasp set | verified | verdict | s | peak MB | row vs report.json | reason |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    disagree = 0
    for r in rows:
        bad = check_row(args.out, r)
        disagree += bool(bad)
        lines.append(f"| {r['part']} | {r['status']} | {r['exit_code']} | {r['grasp_set']} | "
                     f"{r['verification_success']} | {r['verification_verdict']} | {r['seconds']} | "
                     f"{r['peak_memory_mb']} | {'agrees' if not bad else '; '.join(bad)} | {r['reason'][:90]} |")
    thumbs = thumbnails(args.out)
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    tail = [f"{len(rows)} rows ({', '.join(f'{n} {k}' for k, n in sorted(counts.items()))}), {disagree} disagree "
            f"with their report.json; index.html in headless Chromium: "
            + ("no Chromium here" if thumbs is None else f"{thumbs[0]} of {thumbs[1]} thumbnails loaded")]
    print("\n".join(lines + [""] + tail))
    if args.md:
        args.md.parent.mkdir(parents=True, exist_ok=True)
        args.md.write_text("\n".join(lines + [""] + tail) + "\n")
    ok = disagree == 0 and (thumbs is None or thumbs[0] == thumbs[1] > 0)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
