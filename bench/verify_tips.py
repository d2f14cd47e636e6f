"""The fingertips' collision geometry in the simulation: MuJoCo's height field (``hfield``, the
default) against exact convex cells (``cells``, with MuJoCo's native CCD), on the same designs
and the same picks: each pick's outcome, slip, grip force, shortfall and penetration, and the
time of the picks over the height field's (same process, one core).

    python bench/verify_tips.py DESIGN_FOLDER...            # output folders of gafd-cad runs
    python bench/verify_tips.py --k 4 --out bench/results /tmp/tips/*

Writes verify_tips.md.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folders", nargs="+", type=Path)
    ap.add_argument("--k", type=int, default=4, help="displaced picks besides the nominal one")
    ap.add_argument("--modes", default="hfield,cells")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results")
    args = ap.parse_args(argv)

    from gafd_cad.verify.inputs import from_folder
    from gafd_cad.verify.scene import build
    from gafd_cad.verify.stage import VerifyOptions, _error_mm, _errors, geometry
    from gafd_cad.verify.trial import Pick, PickSpec

    modes = args.modes.split(",")
    lines = [f"`python bench/verify_tips.py --k {args.k} {' '.join(f.name for f in args.folders)}` "
             f"(each design's nominal pick and its first {args.k} seeded pose errors; one process, one core)", "",
             "| design | tips | pieces (part / fingers) | geometry s | pick | outcome | slip mm | slip deg | grip N "
             "| shortfall mm | penetration mm | s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    totals = []
    for folder in args.folders:
        inp = from_folder(folder)
        base = VerifyOptions(trials=args.k).resolved(inp.grooved)  # the stage's timestep and part cells for this design
        force = max(inp.grip_force_min_n, inp.payload_force_n)
        jobs = list(enumerate(_errors(base, inp)))
        times = {}
        for mode in modes:
            s = replace(base.settings, tips_as=mode)
            t = time.perf_counter()
            part, fingers = geometry(inp, base.error_mm, base.coarse_error_mm, (_error_mm(base, inp), 5.0),
                                     tips_as=mode, part_error_mm=base.part_error_mm)
            t_geom = time.perf_counter() - t
            pick = Pick(build(inp, part, fingers, s, force).model(), PickSpec.of(inp), s, force)
            t = time.perf_counter()
            for i, err in jobs:
                r = pick.run(i, err)
                lines.append(f"| {folder.name} | {mode} | {len(part.pieces)} / {sum(len(f.pieces) for f in fingers)} "
                             f"| {t_geom:.1f} | {i} | {r.outcome} | {r.slip_mm:.2f} | {r.slip_deg:.2f} | "
                             f"{r.grip_force_n:.2f} | {r.shortfall_mm:.3f} | {r.penetration_mm:.3f} | {r.seconds:.1f} |")
                print(lines[-1], flush=True)
            times[mode] = time.perf_counter() - t
        ratio = {m: times[m] / times[modes[0]] for m in modes}
        totals.append((folder.name, times, ratio))
        print(f"{folder.name}: " + ", ".join(f"{m} {times[m]:.1f} s (x{ratio[m]:.2f})" for m in modes), flush=True)
    lines += ["", "| design | " + " | ".join(f"{m} s" for m in modes) + " | " +
              " | ".join(f"{m} / {modes[0]}" for m in modes[1:]) + " |",
              "|---" * (1 + 2 * len(modes) - 1) + "|"]
    for name, times, ratio in totals:
        lines.append(f"| {name} | " + " | ".join(f"{times[m]:.1f}" for m in modes) + " | " +
                     " | ".join(f"{ratio[m]:.2f}" for m in modes[1:]) + " |")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "verify_tips.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines[-len(totals) - 2:]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
