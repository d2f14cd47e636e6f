"""Designed fingertips against factory pads, in simulation: GAFD, enveloping blocks and flat pads
(``--method pads``, flat rectangular pads at the GAFD contacts) on the seed's two parts and the
corpus parts where they design, each verified by the same stage (MuJoCo pick, lift, hold and
shake under pose error).

    python bench/verify_methods.py                       # every part, 50 trials
    python bench/verify_methods.py --trials 20 --corpus 4 --out bench/results

For each part and method: the verdict, the success rate and its Wilson 95 % lower bound, the
weakest break-away force (as multiples of the weight), the time of the collision geometry, per
trial and in all; then a second ``gafd-cad verify`` of the same folder, whose time over the
first's is the cache ratio (geometry and simulated picks from the cache), and a third with
``--fresh`` (geometry from the cache, every pick simulated again: its ratio, and whether it
gives the same success rate, i.e. whether the runs are deterministic).  Writes verify_methods.{csv,md}.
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
METHODS = ("gafd", "envelope", "pads")
TIMEOUT_S = 900


def _run(cmd: list[str], cache: Path, timeout: float = TIMEOUT_S) -> tuple[subprocess.CompletedProcess, float]:
    t0 = time.perf_counter()
    env = {**os.environ, "XDG_CACHE_HOME": str(cache)}  # a cold cache for the first verify of each design
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env, start_new_session=True)
    except subprocess.TimeoutExpired:
        r = subprocess.CompletedProcess(cmd, 10, "", f"timeout: more than {timeout:g} s for the design and its verification")
    return r, time.perf_counter() - t0


def one(part: Path, extra: list[str], method: str, trials: int, out: Path, fresh: bool = True,
        timeout: float = TIMEOUT_S) -> dict:
    cmd = [sys.executable, "-m", "gafd_cad", str(part), *extra, "--method", method, "--trials", str(trials),
           "--no-html", "-q", "-o", str(out), "--force"]
    r, secs = _run(cmd, out.parent / f"{out.name}-cache", timeout)
    row = {"part": part.stem, "method": method, "exit": r.returncode, "run_s": round(secs, 1)}
    if r.returncode != 0:
        row["verdict"] = "timeout" if r.returncode == 10 else "no design"
        row["reason"] = (r.stderr.strip().splitlines() or [""])[-1][:120]
        return row
    v = json.loads((out / "report.json").read_text())["verification"]
    fw = [x for x in v["margins"]["force_weights"].values() if x is not None] if v.get("margins") else []
    row.update(verdict=v["verdict"], success=round(v["success_rate"], 3), bound=round(v["wilson_lower_95"], 3),
               failures=" ".join(f"{k}:{n}" for k, n in v["failures"].items() if n),
               weakest_pull_weights=round(min(fw), 1) if fw else "held", shortfall_mm=round(v["fidelity"]["shortfall_mm"], 3),
               geometry_s=v["seconds"]["geometry"], per_trial_s=v["seconds"]["per_trial"], verify_s=v["seconds"]["total"])
    r2, secs2 = _run([sys.executable, "-m", "gafd_cad", "verify", str(out), "--trials", str(trials), "--json"],
                     out.parent / f"{out.name}-cache")
    if r2.returncode == 0:
        s2 = json.loads(r2.stdout)
        row["second_verify_s"] = s2["seconds"]["total"]
        row["second_over_first"] = round(s2["seconds"]["total"] / max(v["seconds"]["total"], 1e-9), 2)
    if not fresh:
        return row
    r3, _ = _run([sys.executable, "-m", "gafd_cad", "verify", str(out), "--trials", str(trials), "--json", "--fresh"],
                 out.parent / f"{out.name}-cache")
    if r3.returncode == 0:
        s3 = json.loads(r3.stdout)
        row["fresh_verify_s"] = s3["seconds"]["total"]
        row["fresh_over_first"] = round(s3["seconds"]["total"] / max(v["seconds"]["total"], 1e-9), 2)
        row["fresh_same_rate"] = s3["success_rate"] == v["success_rate"]
    return row


def _write(args, rows: list[dict], left: list[str], secs: float) -> str:
    args.out.mkdir(parents=True, exist_ok=True)
    keys = sorted({k for r in rows for k in r}, key=lambda k: list(rows[0]).index(k) if k in rows[0] else 99)
    with open(args.out / "verify_methods.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, keys)
        w.writeheader()
        w.writerows(rows)
    cols = ["part", "method", "verdict", "reason", "success", "bound", "failures", "weakest_pull_weights", "geometry_s",
            "per_trial_s", "verify_s", "second_over_first", "fresh_over_first", "fresh_same_rate"]
    lines = [f"`python bench/verify_methods.py --trials {args.trials} --corpus {args.corpus} "
             f"--fresh-parts {args.fresh_parts} --timeout {args.timeout:g}" + (" --skip-shipped" if args.skip_shipped else "")
             + (f" --methods {args.methods}" if args.methods != ",".join(METHODS) else "")
             + (f" --minutes {args.minutes:g}" if args.minutes else "")
             + f"` ({secs / 60:.0f} min)", "",
             "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(str(r.get(c, "")) for c in cols) + " |" for r in rows]
    if left:
        lines += ["", f"Not run (the --minutes limit): {', '.join(left)}."]
    text = "\n".join(lines) + "\n"
    (args.out / "verify_methods.md").write_text(text)
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=50)
    ap.add_argument("--corpus", type=int, default=100, help="at most this many corpus parts (in name order)")
    ap.add_argument("--methods", default=",".join(METHODS), help=f"comma-separated, of {', '.join(METHODS)}")
    ap.add_argument("--skip-shipped", action="store_true", help="the corpus parts only, not the ball and the lamp cap")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results")
    ap.add_argument("--minutes", type=float, default=0.0,
                    help="start no new part after this many minutes (0: no limit); the table names the parts left out")
    ap.add_argument("--timeout", type=float, default=TIMEOUT_S, help="seconds for one design run with its verification")
    ap.add_argument("--fresh-parts", type=int, default=2,
                    help="the --fresh verify (every pick simulated again) on the first this many parts only")
    args = ap.parse_args(argv)
    parts = [(ROOT / "parts" / "ping_pong_ball.step", []), (ROOT / "parts" / "emergency_lamp_cap.step",
                                                            ["--grasp", "internal"])]
    if args.skip_shipped:
        parts = []
    if not CORPUS.is_dir():
        print(f"no corpus at {CORPUS} (set GAFD_CORPUS): the shipped parts only", file=sys.stderr)
    else:
        parts += [(p, []) for p in sorted(CORPUS.iterdir()) if p.suffix.lower() in (".step", ".stp")][:args.corpus]
    rows, t0, left = [], time.perf_counter(), []
    with tempfile.TemporaryDirectory() as tmp:
        for i, (part, extra) in enumerate(parts):
            if args.minutes and time.perf_counter() - t0 > 60 * args.minutes:
                left = [p.stem for p, _ in parts[i:]]
                break
            for m in args.methods.split(","):
                row = one(part, extra, m, args.trials, Path(tmp) / f"{part.stem}-{m}", i < args.fresh_parts,
                          args.timeout)
                rows.append(row)
                print(json.dumps(row), flush=True)
            _write(args, rows, left, time.perf_counter() - t0)
    print(_write(args, rows, left, time.perf_counter() - t0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
