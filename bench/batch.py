"""gafd-cad batch on the corpus: --jobs 1 against --jobs 2 (speed-up), Ray local against the local
pool (overhead), and a --resume rerun of a finished batch (its share of the batch's time).

    python bench/batch.py [--corpus ../shared/corpus] [--scratch DIR] [-- PART OPTIONS...]

Every figure is a ratio of runs made here, one after the other, by the same command; the part
options default to ``--no-verify`` (the verification's 50 picks a part would make the three runs
take an hour; the unit of work, one part in one process, is the same with it).  Writes
bench/results/batch.md and .csv.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def batch(inputs: Path, out: Path, *args: str) -> tuple[float, subprocess.CompletedProcess]:
    t = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "gafd_cad", "batch", str(inputs), "-o", str(out), *args],
                       capture_output=True, text=True)
    dt = time.monotonic() - t
    if r.returncode != 0:
        sys.exit(f"batch {args} failed ({r.returncode}): {r.stderr[-2000:]}")
    return dt, r


def rows(out: Path) -> list[dict]:
    with open(out / "summary.csv", newline="") as f:
        return list(csv.DictReader(f))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--corpus", type=Path, default=HERE.parent.parent / "shared" / "corpus")
    ap.add_argument("--scratch", type=Path, default=None)
    ap.add_argument("part_options", nargs="*", default=["--no-verify"])
    a = ap.parse_args()
    scratch = a.scratch or Path(tempfile.mkdtemp(prefix="gafd-bench-batch-"))
    opts = a.part_options
    print(f"corpus {a.corpus}, part options {' '.join(opts)}, scratch {scratch}", flush=True)
    t1, _ = batch(a.corpus, scratch / "jobs1", "--jobs", "1", *opts)
    print(f"--jobs 1: {t1:.1f} s", flush=True)
    t2, _ = batch(a.corpus, scratch / "jobs2", "--jobs", "2", *opts)
    print(f"--jobs 2: {t2:.1f} s  speed-up {t1 / t2:.2f}x", flush=True)
    tr, _ = batch(a.corpus, scratch / "ray", "--jobs", "2", "--ray", "local", *opts)
    print(f"--jobs 2 --ray local: {tr:.1f} s  overhead {100 * (tr / t2 - 1):+.1f} % against the local pool",
          flush=True)
    tres, res = batch(a.corpus, scratch / "jobs2", "--jobs", "2", "--resume", *opts)
    print(f"--resume of the finished --jobs 2 batch: {tres:.2f} s = {100 * tres / t2:.1f} % of its time; "
          f"{res.stdout.splitlines()[0]}", flush=True)

    r1, r2, rr = rows(scratch / "jobs1"), rows(scratch / "jobs2"), rows(scratch / "ray")
    keep = ("status", "exit_code", "grasp_set", "epsilon", "finger_volume_mm3")
    same = [{k: x[k] for k in keep} for x in r1] == [{k: x[k] for k in keep} for x in r2] \
        == [{k: x[k] for k in keep} for x in rr]
    secs = [float(x["seconds"]) for x in r1]
    mem = [float(x["peak_memory_mb"]) for x in r1 if x["peak_memory_mb"]]
    statuses = {}
    for x in r1:
        statuses[x["status"]] = statuses.get(x["status"], 0) + 1
    lines = [
        "# gafd-cad batch on the corpus",
        "",
        f"`python bench/batch.py` ({len(r1)} parts of {a.corpus.name}/, part options `{' '.join(opts)}`, this "
        f"2-core machine, the runs one after the other):",
        "",
        "| run | seconds | ratio |",
        "|---|---|---|",
        f"| `--jobs 1` | {t1:.1f} | 1 |",
        f"| `--jobs 2` | {t2:.1f} | speed-up {t1 / t2:.2f}x |",
        f"| `--jobs 2 --ray local` | {tr:.1f} | {100 * (tr / t2 - 1):+.1f} % against `--jobs 2` |",
        f"| `--resume` of the finished `--jobs 2` batch | {tres:.2f} | {100 * tres / t2:.1f} % of its time |",
        "",
        f"Outcomes: {', '.join(f'{n} {k}' for k, n in sorted(statuses.items()))}; the three summaries agree on "
        f"status, exit code, grasp set, epsilon and finger volume: {'yes' if same else 'NO'}.",
        f"Per part (`--jobs 1`): median {statistics.median(secs):.1f} s, max {max(secs):.1f} s; peak memory "
        f"(proportional set size of the part's processes) median {statistics.median(mem):.0f} MB, max "
        f"{max(mem):.0f} MB.",
        "",
    ]
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "batch.md").write_text("\n".join(lines))
    with open(HERE / "results" / "batch.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["part", "status", "seconds_jobs1", "seconds_jobs2", "seconds_ray", "peak_memory_mb"])
        for x, y, z in zip(r1, r2, rr):
            w.writerow([x["part"], x["status"], x["seconds"], y["seconds"], z["seconds"], x["peak_memory_mb"]])
    print("\n".join(lines))


if __name__ == "__main__":
    main()
