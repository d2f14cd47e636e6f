"""``--closure form`` against the enveloping method (issue 13): on the parts both methods design
(bench/results/envelope_vs_gafd.md), GAFD's fingers with ``--closure force`` and ``--closure form``
and the enveloping fingers, each run a separate ``gafd-cad`` process: the closure the patches reach
(the LP of gafd_cad/grasp/formclosure.py), finger volume and footprint, and for a form-closure
attempt what limited the wrap.  With ``--margins`` each design is also verified (``--trials 2``) for
its break-away margins: how much force, in multiples of the part's weight, each direction takes
before the part moves 1 mm, with the grip force the same for the three designs.

    python bench/closure_form.py [--margins] [--timeout 600] [-o bench/results/closure_form] [PART ...]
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
BOTH = ["ping_pong_ball.step", "emergency_lamp_cap.step", "build123d__M6-1x12-countersunk-screw.step",
        "occt__bug32745_pmi1.stp", "occt__bug3883_xr2-ct-214_bolt.stp", "occt__bug3883_xr2-ct-214_nut.stp",
        "occt__screw.step", "rcll__gripper_adapter_block.STP", "trimesh__featuretype.STEP"]
RUNS = {"force": ["--method", "gafd", "--closure", "force"], "form": ["--method", "gafd", "--closure", "form"],
        "envelope": ["--method", "envelope"]}
FIELDS = ["part", "run", "exit", "seconds", "closure", "lp_margin", "volume_mm3", "footprint_mm2", "wrap",
          "grip_force_n", "min_force_weights", "min_torque_weights", "line"]


def locate(name: str) -> Path:
    for folder in (ROOT / "parts", CORPUS):
        if (folder / name).is_file():
            return folder / name
    return Path(name)


def run(part: Path, name: str, extra: list[str], out: Path, timeout: float, margins: bool) -> dict:
    verify = ["--trials", "2", "--grip-force", "20"] if margins else ["--no-verify"]
    cmd = [sys.executable, "-m", "gafd_cad", str(part), "-o", str(out), "--no-html", "-q", "--max-attempts", "5",
           "--timeout", str(timeout), *extra, *verify]
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    row = {"part": part.name, "run": name, "exit": r.returncode, "seconds": round(time.perf_counter() - t, 1)}
    if r.returncode != 0:
        row["line"] = r.stderr.split("gafd-cad: error: ", 1)[-1].strip()[:300]
        return row
    rep = json.loads((out / "report.json").read_text())
    m, d = rep["design"]["metrics"], rep["design"]
    designed = next((a for a in json.loads((out / "clash_report.json").read_text())["attempts"]
                     if a["outcome"] == "designed"), {})
    wraps = [n for n in designed.get("notes", []) if n.startswith("wrap ") or n.startswith("force closure kept")]
    row.update(closure=m["closure"], lp_margin=m.get("form_closure_margin"), volume_mm3=round(m["finger_volume_mm3"], 1),
               footprint_mm2=round(m["footprint_mm2"], 1), wrap=" | ".join(wraps)[:200], line=d["grasp_id"])
    v = rep.get("verification")
    if v and v.get("margins"):
        fw = [x for x in v["margins"]["force_weights"].values() if x is not None]
        tw = [x for x in v["margins"]["torque_weights"].values() if x is not None]
        cap = v["margins"]["force_cap_n"]
        row.update(grip_force_n=v["grip_force_n"], min_force_weights=round(min(fw), 2) if len(fw) == 6 else
                   f">= cap {cap:.0f} N in {6 - len(fw)} dir", min_torque_weights=round(min(tw), 2) if tw else None)
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("parts", nargs="*")
    ap.add_argument("--margins", action="store_true")
    ap.add_argument("--timeout", type=float, default=600.0)
    ap.add_argument("-o", "--out", type=Path, default=ROOT / "bench" / "results" / "closure_form")
    a = ap.parse_args(argv)
    parts = [locate(p) for p in (a.parts or BOTH)]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for part in parts:
            for name, extra in RUNS.items():
                row = run(part, name, extra, Path(tmp) / f"{part.stem}-{name}", a.timeout, a.margins)
                rows.append(row)
                print(f"{part.name:45s} {name:9s} exit {row['exit']:2d} {row['seconds']:6.1f} s "
                      f"{row.get('closure', '')} {row.get('volume_mm3', '')} {row.get('line', '')[:80]}", flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    with open(a.out.with_suffix(".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        w.writerows(rows)
    cmd = "python bench/closure_form.py" + (" --margins" if a.margins else "") + (" " + " ".join(a.parts) if a.parts else "")
    lines = [f"`{cmd}` (--max-attempts 5" + (", verified with 2 picks at 20 N for the break-away margins" if a.margins
                                              else ", --no-verify") + ")", "",
             "| part | run | exit | s | closure | LP margin | volume mm3 | footprint mm2 | "
             + ("grip N | least force margin (weights) | least torque margin | " if a.margins else "") + "wrap / why not |",
             "|---|---|---|---|---|---|---|---|" + ("---|---|---|" if a.margins else "") + "---|"]
    for r in rows:
        if r["exit"] == 0:
            lines.append(f"| {r['part']} | {r['run']} | 0 | {r['seconds']} | {r['closure']} | "
                         f"{r['lp_margin'] if r['lp_margin'] is not None else '-':.3g} | {r['volume_mm3']:g} | {r['footprint_mm2']:g} | "
                         + (f"{r.get('grip_force_n', '-')} | {r.get('min_force_weights', '-')} | {r.get('min_torque_weights', '-')} | "
                            if a.margins else "") + f"{r['wrap'] or '-'} |")
        else:
            lines.append(f"| {r['part']} | {r['run']} | {r['exit']} | {r['seconds']} | - | - | - | - | "
                         + ("- | - | - | " if a.margins else "") + f"{r['line'][:160]} |")
    by = {}
    for r in rows:
        by.setdefault(r["run"], []).append(r)
    form = {k: sum(r.get("closure") == "form" for r in v) for k, v in by.items()}
    designed = {k: sum(r["exit"] == 0 for r in v) for k, v in by.items()}
    lines += ["", "Form closure: " + ", ".join(f"{k} {form[k]} of {designed[k]} designed" for k in RUNS) + "."]
    smaller = [(f, e) for f, e in zip(by["form"], by["envelope"]) if f.get("closure") == "form" and e["exit"] == 0]
    if smaller:
        lines.append("Where --closure form reached form closure and the envelope designed: volume below the "
                     f"envelope's on {sum(f['volume_mm3'] < e['volume_mm3'] for f, e in smaller)} of {len(smaller)}, "
                     f"footprint below on {sum(f['footprint_mm2'] < e['footprint_mm2'] for f, e in smaller)} of {len(smaller)}.")
    a.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines[-2:]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
