"""Grasp kernel benchmark: the naive reference (one qhull per set, as the seed does it)
against gafd-cad's kernel, on the same sampled points of the same part, in one process.

    python bench/grasp_kernel.py                      # the ball, N = 100 300 1000 3000 5000, + 3 hard contacts at 300
    python bench/grasp_kernel.py --points 1000        # one size
    python bench/grasp_kernel.py --markdown out.md    # also write the table as Markdown

For each N it prints: sets, the naive reference's sets per second (measured on a uniform
sample of the sets, the per-set cost does not depend on N), the kernel's sets per second
counting every set considered, their ratio, the kernel's wall time, the peak memory (this
process, and its largest worker), and whether the top-k lists agree:

- ``brute``: the naive reference was run over every set and gave the same top-k and the same
  force-closure count;
- ``spot``: brute force over every set is too slow at this N; the kernel's top-k epsilons are
  recomputed by independent qhull calls and a uniform sample of force-closure sets is checked
  to lie below the k-th epsilon.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import sys
import time
from math import comb
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gafd_cad.arrange import arrange  # noqa: E402
from gafd_cad.arrange.sample import select_points  # noqa: E402
from gafd_cad.grasp import quality, sets, synthesis  # noqa: E402
from gafd_cad.options import Options  # noqa: E402


def machine() -> str:
    cpu = "unknown cpu"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def peak_mb() -> tuple[float, float]:
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return own, kids


def naive_rate(blocks: np.ndarray, n: int, k: int, rng, seconds: float = 6.0) -> float:
    """Sets per second of one qhull per set (rank check first, as everywhere in gafd-cad)."""
    combos = sets.sample_combinations(n, k, min(comb(n, k), 4000), rng)
    t0 = time.perf_counter()
    done = 0
    for c in combos:
        quality.hull_epsilon(blocks[c].reshape(-1, 6))
        done += 1
        if time.perf_counter() - t0 > seconds:
            break
    return done / (time.perf_counter() - t0)


def run(part: Path, n: int, finger: str | None, workers: int, top_k: int, brute_limit: int) -> dict:
    opts = Options(part=part, points=n, finger_material=finger, top_k=top_k)
    arr = arrange(opts)
    rng = np.random.default_rng(0)
    idx = select_points(arr.cloud, n, rng)
    P, N = arr.cloud.points[idx], -arr.cloud.normals[idx]
    com = arr.part.center_of_mass_mm
    k = arr.contact.min_contacts
    blocks = synthesis.point_blocks(P, N, com, arr.contact)
    t0 = time.perf_counter()
    fast = synthesis.synthesize(P, N, com, arr.contact, top_k=top_k, rng=np.random.default_rng(0), kernel="fast",
                                workers=workers)
    t_fast = time.perf_counter() - t0
    naive = naive_rate(blocks, n, k, np.random.default_rng(1))
    total = fast.sets_considered
    row = dict(part=part.name, model=arr.contact.model, k=k, n=n, sets=total, naive_sets_s=naive,
               kernel_sets_s=total / t_fast, ratio=(total / t_fast) / naive, kernel_s=t_fast,
               fc=fast.force_closure_sets, hulls=fast.hulls, naive_full_s=total / naive)
    if total <= brute_limit:
        t1 = time.perf_counter()
        brute = synthesis.synthesize(P, N, com, arr.contact, top_k=top_k, rng=np.random.default_rng(0),
                                     kernel="brute")
        row["brute_s"] = time.perf_counter() - t1
        same = ([r.set_id for r in fast.ranked] == [r.set_id for r in brute.ranked]
                and all(abs(a.epsilon - b.epsilon) <= 1e-9 * abs(b.epsilon) for a, b in zip(fast.ranked, brute.ranked))
                and fast.force_closure_sets == brute.force_closure_sets)
        row["agree"] = "brute: yes" if same else "brute: NO"
    else:
        ok = all(abs(quality.hull_epsilon(blocks[list(r.samples)].reshape(-1, 6)) - r.epsilon) <= 1e-9 * r.epsilon
                 for r in fast.ranked)
        kth = fast.ranked[-1].epsilon if fast.ranked else np.inf
        sample = sets.sample_combinations(n, k, 3000, np.random.default_rng(2))
        eps = np.array([quality.hull_epsilon(blocks[c].reshape(-1, 6)) for c in sample])
        ids = sets.lex_rank(sample, n)
        top = {r.set_id for r in fast.ranked}
        beaten = [i for i, e in zip(ids, eps) if e > kth and int(i) not in top]
        row["agree"] = "spot: yes" if ok and not beaten else "spot: NO"
    row["peak_mb"], row["worker_peak_mb"] = peak_mb()
    return row


def fmt(rows: list[dict]) -> str:
    head = ("| part | contacts | N | sets | naive sets/s | kernel sets/s | ratio | kernel s | naive would take s | "
            "hulls | peak MB (main / worker) | top-k |")
    lines = [head, "|" + "---|" * 12]
    for r in rows:
        lines.append(f"| {r['part']} | {r['k']} {r['model'].replace('_finger', '')} | {r['n']} | {r['sets']:,} | "
                     f"{r['naive_sets_s']:.0f} | {r['kernel_sets_s']:,.0f} | {r['ratio']:,.0f} | {r['kernel_s']:.1f} | "
                     f"{r['naive_full_s']:,.0f} | {r['hulls']} | {r['peak_mb']:.0f} / {r['worker_peak_mb']:.0f} | "
                     f"{r['agree']} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--part", type=Path, default=ROOT / "parts" / "ping_pong_ball.step")
    ap.add_argument("--points", type=int, nargs="*", default=[100, 300, 1000, 3000, 5000])
    ap.add_argument("--hard", type=int, nargs="*", default=[300], help="sizes for 3 hard contacts (aluminium)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--top", type=int, default=20)
    ap.add_argument("--brute-limit", type=int, default=50_000, help="largest set count checked by brute force")
    ap.add_argument("--markdown", type=Path)
    a = ap.parse_args()
    print(f"machine: {machine()}; workers {a.workers}", flush=True)
    rows = []
    for n in a.points:
        rows.append(run(a.part, n, None, a.workers, a.top, a.brute_limit))
        print(fmt(rows[-1:]).splitlines()[-1], flush=True)
    for n in a.hard:
        rows.append(run(a.part, n, "aluminium", a.workers, a.top, a.brute_limit))
        print(fmt(rows[-1:]).splitlines()[-1], flush=True)
    table = fmt(rows)
    print()
    print(table)
    if a.markdown:
        a.markdown.write_text(f"Machine: {machine()}; workers {a.workers}.\n\n{table}\n")


if __name__ == "__main__":
    main()
