"""How much the robust ranking (issue 13) depends on its own settings: the friction sigma, the
number of pose samples and the seed.  For each part the data arrangement and the grasp sets are
made once (the defaults, ``--rank epsilon`` so the sets come in the seed's order), then the robust
pass (``design/robust_rank.rank``, the best ``--robust-sets`` 200) is run again under each setting.
Against the default (25 samples, sigma 0.1, seed 0) each row gives the top set, where the default's
top set lands, the overlap of the two top-10s, Kendall's tau over the default's top 20, and the top
set's p_fc and epsilon_p10.

    python bench/robust_sensitivity.py [-o bench/results/robust_sensitivity.md] [PART ...]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from closure_form import locate  # a part in parts/ or the corpus, by name (the bench beside this one)

from scipy.stats import kendalltau

ROOT = Path(__file__).resolve().parent.parent
PARTS = ["ping_pong_ball.step", "emergency_lamp_cap.step", "flange_hub.step", "occt__bug3883_xr2-ct-214_nut.stp",
         "occt__OCC2368.stp"]
#: (samples, friction sigma, seed); the first is the default
SETTINGS = [(25, 0.1, 0), (25, 0.1, 1), (25, 0.1, 2), (25, 0.1, 3), (100, 0.1, 0), (25, 0.0, 0), (25, 0.05, 0),
            (25, 0.2, 0), (100, 0.2, 0)]



def prepared(part: Path):
    from gafd_cad import pipeline
    from gafd_cad.cli import options_from
    from gafd_cad.cliargs import build_parser, split_inputs

    args = build_parser().parse_args([str(part), "-o", "/nonexistent", "--no-verify", "--rank", "epsilon", "-q"])
    parts, args.gripper = split_inputs(args.inputs)
    args.part = parts[0][0]
    opts = options_from(args)
    return opts, pipeline.prepare(opts)


def main(argv=None) -> int:
    from gafd_cad.design import robust_rank
    from gafd_cad.options import resolve_workers
    from gafd_cad.pipeline import pose_error
    from gafd_cad.verify.scene import SimSettings

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("parts", nargs="*")
    ap.add_argument("-o", "--out", type=Path, default=ROOT / "bench" / "results" / "robust_sensitivity.md")
    a = ap.parse_args(argv)
    lines = ["`python bench/robust_sensitivity.py" + (" " + " ".join(a.parts) if a.parts else "") + "`: the robust "
             "pass over the best 200 sets by nominal epsilon, run again under each setting; against the default "
             "(25 samples, friction sigma 0.1, seed 0): its top set, where the default's top set lands, the "
             "shared sets of the two top-10s, Kendall's tau over the default's top 20.", "",
             "| part | samples | sigma | seed | top set | its p_fc | its epsilon_p10 | default's top at | "
             "top-10 shared | tau (top 20) | s |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name in a.parts or PARTS:
        part = locate(name)
        opts, prep = prepared(part)
        offered = list(prep.ranking.offered)
        base = None
        for samples, sigma, seed in SETTINGS:
            t = time.perf_counter()
            rk = robust_rank.rank(prep.arr, offered, prep.setup, pose_error(opts), by="robust", sets=opts.robust_sets,
                                  seed=seed, samples=samples, friction_sigma=sigma,
                                  workers=resolve_workers(opts.workers), shake_g=SimSettings().shake_g)
            secs = time.perf_counter() - t
            order = list(rk.robust_order)
            if base is None:
                base = order
            top = order[0]
            f = rk.figures[top]
            pos = {g: i for i, g in enumerate(order)}
            tau = kendalltau(range(20), [pos[g] for g in base[:20]]).statistic
            row = (f"| {part.name} | {samples} | {sigma:g} | {seed} | {top} | {f.p_fc:.2f} | {f.epsilon_p10:.4g} | "
                   f"{pos[base[0]] + 1} | {len(set(order[:10]) & set(base[:10]))}/10 | {tau:.2f} | {secs:.1f} |")
            lines.append(row)
            print(row, flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
