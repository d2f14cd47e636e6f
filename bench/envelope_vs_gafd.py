"""The seed's section-5 benchmark: GAFD fingers against the enveloping method (Velasco and
Newman 1998, SCHUNK eGrip), measured side by side on the seed's two parts and every file of
the shared corpus, with the same gripper, materials and clash check.

    python bench/envelope_vs_gafd.py                 # writes bench/results/envelope_vs_gafd.{csv,md}
    python bench/envelope_vs_gafd.py --out DIR --gripper robotiq_2f85

Each method runs as a user would run it (``gafd-cad PART --method M --json``).  The metrics
come from report.json's ``design.metrics`` (see gafd_cad/design/metrics.py for their definitions):
total finger volume and mass, footprint on the plane normal to the approach, approach space
(free floor in a 20 mm ring around the part), epsilon over the contact patch points, form or
force closure, and the required grip force.  Ratios are envelope / gafd.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CORPUS = ROOT.parent / "shared" / "corpus"

#: a run that takes longer counts as "no design" (exit 10)
TIMEOUT_S = 240

METRICS = [("finger_volume_mm3", "volume mm3"), ("finger_mass_g", "mass g"), ("footprint_mm2", "footprint mm2"),
           ("approach_space_mm2", "approach space mm2"), ("patch_epsilon", "patch epsilon"),
           ("closure", "closure"), ("required_force_n", "required force N")]


def run(part: Path, method: str, gripper: str, extra: list[str], out: Path) -> dict:
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "gafd_cad", str(part), gripper, "--method", method, "--json", "--no-html",
           "-o", str(out), "--force", "--timeout", str(TIMEOUT_S), *extra]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    row = {"seconds": time.perf_counter() - t0, "exit": r.returncode}
    if r.returncode != 0:
        row["reason"] = r.stderr.strip().splitlines()[-1][:240] if r.stderr.strip() else f"exit {r.returncode}"
        return row
    rep = json.loads(r.stdout)
    row.update(rep["design"]["metrics"])
    row["grasp"] = rep["design"]["grasp_id"]
    row["verdict"] = rep["clash"]["verdict"]
    return row


def parts(include_corpus: bool) -> list[tuple[Path, list[str]]]:
    out = [(ROOT / "parts" / "ping_pong_ball.step", []),
           (ROOT / "parts" / "emergency_lamp_cap.step", ["--grasp", "internal"])]
    if include_corpus and CORPUS.is_dir():
        out += [(p, []) for p in sorted(CORPUS.iterdir()) if p.suffix.lower() in (".step", ".stp")]
    return out


def fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results")
    ap.add_argument("--gripper", default="robotiq_2f85")
    ap.add_argument("--no-corpus", action="store_true")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for part, extra in parts(not a.no_corpus):
            res = {}
            for method in ("gafd", "envelope"):
                # the envelope method grasps from outside: the cap's internal grasp is GAFD's choice
                ex = extra if method == "gafd" else ["--max-attempts", "8"]
                res[method] = run(part, method, a.gripper, ex, Path(tmp) / f"{part.stem}_{method}")
                print(f"{part.name:45s} {method:8s} exit {res[method]['exit']} {res[method]['seconds']:.1f} s "
                      f"{res[method].get('reason', '')}", flush=True)
            rows.append((part.name, res))
    with (a.out / "envelope_vs_gafd.csv").open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["part", "method", "exit", "grasp", "verdict", *[k for k, _ in METRICS], "seconds", "reason"])
        for name, res in rows:
            for method, r in res.items():
                w.writerow([name, method, r["exit"], r.get("grasp", ""), r.get("verdict", ""),
                            *[fmt(r.get(k, "")) for k, _ in METRICS], f"{r['seconds']:.1f}", r.get("reason", "")])
    lines = ["| part | method | " + " | ".join(h for _, h in METRICS) + " |",
             "|---|---|" + "---|" * len(METRICS)]
    wins = {k: {"gafd": 0, "envelope": 0} for k, _ in METRICS if k != "closure"}
    better_low = {"finger_volume_mm3", "finger_mass_g", "footprint_mm2", "required_force_n"}
    both = 0
    for name, res in rows:
        for method, r in res.items():
            cells = [fmt(r.get(k, "-")) if r["exit"] == 0 else ("-" if k != METRICS[0][0] else f"no design: {r.get('reason', '')[:80]}")
                     for k, _ in METRICS]
            lines.append(f"| {name} | {method} | " + " | ".join(cells) + " |")
        g, e = res["gafd"], res["envelope"]
        if g["exit"] == 0 and e["exit"] == 0:
            both += 1
            ratio = " | ".join(fmt(e[k] / g[k]) if isinstance(g.get(k), float) and g[k] else "-" for k, _ in METRICS)
            lines.append(f"| {name} | envelope / gafd | {ratio} |")
            for k in wins:
                if isinstance(g.get(k), float) and isinstance(e.get(k), float) and g[k] != e[k]:
                    gafd_better = (g[k] < e[k]) if k in better_low else (g[k] > e[k])
                    wins[k]["gafd" if gafd_better else "envelope"] += 1
    designed = {m: sum(1 for _, res in rows if res[m]["exit"] == 0) for m in ("gafd", "envelope")}
    closure = {m: {c: sum(1 for _, res in rows if res[m].get("closure") == c) for c in ("form", "force", "none")}
               for m in ("gafd", "envelope")}
    summary = [f"Parts: {len(rows)}; designed by GAFD {designed['gafd']}, by envelope {designed['envelope']}, by both {both}.",
               f"Closure of the designed fingers: GAFD {closure['gafd']}, envelope {closure['envelope']}.",
               "Wins on the parts both methods designed (lower volume, mass, footprint, force; higher approach "
               "space, epsilon): " + "; ".join(f"{k}: GAFD {v['gafd']}, envelope {v['envelope']}" for k, v in wins.items())]
    (a.out / "envelope_vs_gafd.md").write_text("\n".join(lines) + "\n\n" + "\n\n".join(summary) + "\n")
    print("\n".join(lines))
    print("\n".join(summary))


if __name__ == "__main__":
    main()
