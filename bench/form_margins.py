"""Does the closure LP's verdict hold in simulation?  (issue 13)  Form closure claims that the
fingers' shape alone holds the part, whatever the friction; force closure needs friction.  So each
part is designed three ways (``--closure force``, ``--closure form``, ``--method envelope``, each
``--no-verify``), and each design's break-away margins are measured at the nominal pose (``gafd-cad
verify OUT --trials 0 --grip-force F``) twice: with the design's friction, and with ``--mu 0``, where
every newton the fingers hold along the jaw faces comes from their shape; and frictionless again with
the fingertips as exact convex cells instead of height fields (a height field along the closing axis
cannot hold a wall across it: the wall of a pocket that wraps a part's end becomes a ramp).  A form-closed design
should hold the part frictionless (lift it, and take a pull of several weights in every direction
before it moves 1 mm), a force-closed one should not.

    python bench/form_margins.py [--grip-force 20] [--mu 0] [--keep DIR] [--runs force,form] [--modes design,hfield,cells]
                                 [--timeout 900] [PART ...]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from closure_form import locate  # a part in parts/ or the corpus, by name (the bench beside this one)

ROOT = Path(__file__).resolve().parent.parent
PARTS = ["octagon_bar.step", "build123d__M6-1x12-countersunk-screw.step", "rcll__gripper_adapter_block.STP",
         "trimesh__featuretype.STEP", "occt__screw.step"]
RUNS = {"force": ["--closure", "force"], "form": ["--closure", "form"], "envelope": ["--method", "envelope"]}
#: the runs measured unless --runs says otherwise (the enveloping fingers take minutes a ramp)
DEFAULT_RUNS = ("force", "form")
DIRS = ["+x", "-x", "+y", "-y", "+z", "-z"]



def design(part: Path, extra: list[str], out: Path, timeout: float) -> tuple[int, str, dict | None, float]:
    t = time.perf_counter()
    if not (out / "report.json").is_file():
        cmd = [sys.executable, "-m", "gafd_cad", str(part), "-o", str(out), "--force", "--no-html", "-q",
               "--max-attempts", "5", "--timeout", str(timeout), "--no-verify", *extra]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            return r.returncode, r.stderr.split("gafd-cad: error: ", 1)[-1].strip()[:200], None, time.perf_counter() - t
    return 0, "", json.loads((out / "report.json").read_text()), time.perf_counter() - t


#: (label, friction: None for the design's, the fingertips' collision geometry)
MODES = [("design mu, height fields", None, "hfield"), ("mu 0, height fields", 0.0, "hfield"),
         ("mu 0, exact cells", 0.0, "cells")]
MODE_KEYS = ("design", "hfield", "cells")  # --modes' names for MODES


def margins(out: Path, force: float, mu: float | None, tips_as: str) -> dict:
    """The nominal pick and the break-away ramps of a design folder (nothing written into it)."""
    from gafd_cad.verify.inputs import from_folder
    from gafd_cad.verify.scene import SimSettings
    from gafd_cad.verify.stage import VerifyOptions, verify

    from gafd_cad.errors import GafdError

    t = time.perf_counter()
    try:
        v = verify(from_folder(out), VerifyOptions(trials=0, refine_trials=0, grip_force_n=force, friction=mu,
                                                   settings=SimSettings(tips_as=tips_as))).summary
    except GafdError as e:  # MuJoCo crashed on it (arena), or could not compile it
        return {"error": str(e)[:200], "seconds": round(time.perf_counter() - t, 1)}
    m = v["margins"]
    return {"mu": v["friction"]["mu"], "nominal": v["nominal"], "cap_n": m["force_cap_n"], "held": m["held"],
            "force_weights": m["force_weights"], "torque_weights": m["torque_weights"],
            "shortfall_mm": v["fidelity"]["shortfall_mm"], "seconds": round(time.perf_counter() - t, 1)}


def cell(x, cap_weights: float | None) -> str:
    if x is None:
        return f">= cap ({cap_weights:.0f})" if cap_weights else ">= cap"
    return f"{x:.1f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("parts", nargs="*")
    ap.add_argument("--grip-force", type=float, default=20.0)
    ap.add_argument("--mu", type=float, default=0.0, help="the low friction of the second measurement")
    ap.add_argument("--keep", type=Path, help="keep the design folders here (and reuse the ones already there)")
    ap.add_argument("--timeout", type=float, default=900.0)
    ap.add_argument("--runs", default=",".join(DEFAULT_RUNS), help="of force, form, envelope")
    ap.add_argument("--modes", default=",".join(MODE_KEYS),
                    help="of design (the design's friction, height fields), hfield and cells (--mu, height fields or "
                         "exact cells)")
    ap.add_argument("-o", "--out", type=Path, default=ROOT / "bench" / "results" / "form_margins.md")
    a = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base = a.keep or Path(tmp)
        for name in a.parts or PARTS:
            part = locate(name)
            for run in a.runs.split(","):
                extra = RUNS[run]
                out = base / f"{part.stem}-{run}"
                rc, line, rep, secs = design(part, extra, out, a.timeout)
                row = {"part": part.name, "run": run, "exit": rc, "line": line, "design_s": round(secs, 1)}
                if rep is not None:
                    m = rep["design"]["metrics"]
                    row.update(closure=m["closure"], lp=m.get("form_closure_margin"),
                               volume=m["finger_volume_mm3"], weight_n=rep["part"]["mass_g"] * 9.81e-3)
                    chosen = [m for key, m in zip(MODE_KEYS, MODES) if key in a.modes.split(",")]
                    row["modes"] = [dict(mode=label, **margins(out, a.grip_force, a.mu if mu is not None else None, tips))
                                    for label, mu, tips in chosen]
                rows.append(row)
                print(json.dumps(row), flush=True)
    cmd = "python bench/form_margins.py" + (f" --mu {a.mu:g}" if a.mu else "") + \
        (f" --grip-force {a.grip_force:g}" if a.grip_force != 20 else "") + \
        (f" --runs {a.runs}" if a.runs != ",".join(DEFAULT_RUNS) else "") + \
        (f" --modes {a.modes}" if a.modes != ",".join(MODE_KEYS) else "") + (" " + " ".join(a.parts) if a.parts else "")
    lines = [f"`{cmd}`: the nominal pick and the break-away margins at the nominal pose, grip {a.grip_force:g} N, in "
             "multiples of the part's weight (force: the pull before the part moves 1 mm in the hand; torque: over "
             "weight x L; 0 where the nominal pick did not hold the part); with the design's friction, then "
             f"mu = {a.mu:g}, with the fingertips as height fields (the stage's default) and as exact convex cells.", "",
             "| part | run | closure (LP margin) | simulated | nominal pick | fingers short of contacts mm | "
             + " | ".join(f"pull {d}" for d in DIRS) + " | least torque |", "|---|---|---|---|---|---|" + "---|" * 7]
    for r in rows:
        if r["exit"] != 0:
            lines.append(f"| {r['part']} | {r['run']} | exit {r['exit']}: {r['line'][:120]} |" + " |" * 11)
            continue
        lp = f" ({r['lp']:.3g})" if r.get("lp") else ""
        for m in r["modes"]:
            if "error" in m:
                lines.append(f"| {r['part']} | {r['run']} | {r['closure']}{lp} | {m['mode']} | {m['error'][:120]} |"
                             + " |" * 8)
                continue
            capw = m["cap_n"] / r["weight_n"] if r["weight_n"] else None
            tw = [x for x in m["torque_weights"].values() if x is not None]
            lines.append(f"| {r['part']} | {r['run']} | {r['closure']}{lp} | {m['mode']} | {m['nominal']} | "
                         f"{m['shortfall_mm']:.2f} | " + " | ".join(cell(m["force_weights"].get(d), capw) for d in DIRS)
                         + (f" | {min(tw):.1f} |" if tw else " | >= cap |"))
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text("\n".join(lines) + "\n")
    (a.out.with_suffix(".json")).write_text(json.dumps(rows, indent=1))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
