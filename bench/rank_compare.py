"""--rank epsilon against --rank robust (issue 13): for every corpus part and every shipped part,
a design run with each ranking and the verification of its design (``--trials``, default 20,
under the default +-2 mm / +-5 deg), each run a separate ``gafd-cad`` process.  When both rankings
design the same set the second verification comes from the cache (the same fingers, the same
picks).

    python bench/rank_compare.py [--trials 20] [--timeout 900] [-o bench/results/rank_compare] [PART ...]
    python bench/rank_compare.py --options "--rest stable" PART ...     # the parts as they rest on a table

Writes a CSV and a Markdown table: per part and ranking, the designed set, its robust figures, the
centre of mass's distance from its contact line, the grip force simulated, the verified successes
and the verdict; then the count of parts where robust ranking raised, kept or lowered the rate.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CORPUS = Path(os.environ.get("GAFD_CORPUS", ROOT.parent / "shared" / "corpus"))
FIELDS = ["part", "rank", "exit", "seconds", "grasp", "epsilon", "p_fc", "epsilon_p10", "torque_share",
          "com_to_axis_mm", "grip_force_n", "successes", "trials", "rate", "verdict", "why", "line"]


def run(part: Path, rank: str, out: Path, trials: int, timeout: float, extra: tuple[str, ...] = ()) -> dict:
    cmd = [sys.executable, "-m", "gafd_cad", str(part), *extra, "-o", str(out), "--no-html", "-q", "--rank", rank,
           "--trials", str(trials), "--timeout", str(timeout)]
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    row = {"part": part.name, "rank": rank, "exit": r.returncode, "seconds": round(time.perf_counter() - t, 1)}
    if r.returncode != 0:
        err = r.stderr.split("gafd-cad: error: ", 1)[-1]
        row["line"] = " / ".join(ln.strip() for ln in err.splitlines() if ln.strip())[:300]
        return row
    rep = json.loads((out / "report.json").read_text())
    d, v, rb = rep["design"], rep.get("verification") or {}, rep["design"]["robustness"]
    row.update(grasp=d["grasp_id"], epsilon=round(d["epsilon"], 6), p_fc=rb["p_fc"], epsilon_p10=round(rb["epsilon_p10"], 6),
               torque_share=rb.get("torque_share"), com_to_axis_mm=rep["payload"].get("com_to_axis_mm"),
               grip_force_n=round(v.get("grip_force_n", 0.0), 2), successes=v.get("successes"), trials=v.get("trials"),
               rate=v.get("success_rate"), verdict=v.get("verdict"), why=v.get("inconclusive_reason") or "")
    return row


def write(rows: list[dict], a) -> None:
    a.out.parent.mkdir(parents=True, exist_ok=True)
    with open(a.out.with_suffix(".csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        w.writeheader()
        w.writerows(rows)
    by = {}
    for r in rows:
        by.setdefault(r["part"], {})[r["rank"]] = r
    opts = f" --options \"{a.options}\"" if a.options else ""
    lines = [f"`python bench/rank_compare.py --trials {a.trials} --timeout {a.timeout:g}{opts}` (each design verified "
             f"under the default +-2 mm / +-5 deg; grip force: the template's minimum, the payload check's or what the "
             f"shake needs by hand physics, whichever is most)", "",
             "| part | rank | exit | s | set | p_fc | eps p10 | torque share | COM-line mm | grip N | held | verdict |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["exit"] == 0:
            lines.append(f"| {r['part']} | {r['rank']} | 0 | {r['seconds']} | {r['grasp']} | {r['p_fc']:.2f} | "
                         f"{r['epsilon_p10']:.4g} | {r['torque_share']:.2f} | {r['com_to_axis_mm']:.1f} | "
                         f"{r['grip_force_n']:g} | {r['successes']}/{r['trials']} | {r['verdict']}"
                         + (f" ({r['why']})" if r.get("why") else "") + " |")
        else:
            lines.append(f"| {r['part']} | {r['rank']} | {r['exit']} | {r['seconds']} | {r.get('line', '')[:120]} "
                         f"| | | | | | | |")
    raised = kept = lowered = same_set = compared = 0
    for part, rr in by.items():
        e, b = rr.get("epsilon"), rr.get("robust")
        if not e or not b or e["exit"] or b["exit"] or e.get("rate") is None or b.get("rate") is None:
            continue
        compared += 1
        same_set += e["grasp"] == b["grasp"]
        if b["rate"] > e["rate"]:
            raised += 1
        elif b["rate"] < e["rate"]:
            lowered += 1
        else:
            kept += 1
    mean = {k: [r["rate"] for r in rows if r["rank"] == k and r["exit"] == 0 and r.get("rate") is not None]
            for k in ("epsilon", "robust")}
    lines += ["", f"{compared} parts verified with both rankings ({same_set} designed the same set): robust ranking "
              f"raised the success rate on {raised}, kept it on {kept}, lowered it on {lowered}."]
    for k, v in mean.items():
        if v:
            lines.append(f"mean success rate, --rank {k}: {100 * sum(v) / len(v):.1f} % over {len(v)} verified designs")
    a.out.with_suffix(".md").write_text("\n".join(lines) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("parts", nargs="*", type=Path)
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--timeout", type=float, default=900.0)
    ap.add_argument("-o", "--out", type=Path, default=ROOT / "bench" / "results" / "rank_compare")
    ap.add_argument("--options", default="", help="more gafd-cad arguments for every run, right after the part "
                                                  "(a gripper, --rest stable, --approach auto ...)")
    a = ap.parse_args(argv)
    extra = tuple(shlex.split(a.options))
    parts = a.parts or ((sorted(p for p in CORPUS.glob("*") if p.suffix.lower() in (".step", ".stp"))
                         if CORPUS.is_dir() else []) + sorted((ROOT / "parts").glob("*.step")))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for part in parts:
            for rank in ("epsilon", "robust"):
                row = run(part, rank, Path(tmp) / f"{part.stem}-{rank}", a.trials, a.timeout, extra)
                rows.append(row)
                print(f"{part.name:45s} {rank:8s} exit {row['exit']:2d} {row['seconds']:6.1f} s  "
                      + (f"{row['grasp']} p_fc {row['p_fc']:.2f} share {row['torque_share']:.2f} "
                         f"{row['successes']}/{row['trials']} {row['verdict']} {row['why'][:80]}" if row["exit"] == 0
                         else row["line"][:90]),
                      flush=True)
            write(rows, a)  # after every part: an interrupted run keeps what it measured
    return 0


if __name__ == "__main__":
    sys.exit(main())
