"""How much the verification's figures depend on its model settings: the same picks (the
nominal one and the first K seeded pose errors) under the default settings and under one
changed setting at a time (timestep, noslip iterations, a twice finer collision geometry).

    python bench/verify_sensitivity.py                 # the lamp cap, internal grasp, K = 4
    python bench/verify_sensitivity.py --part parts/ping_pong_ball.step --grasp external --k 6

Prints, per variant and pick, the outcome and the slip in the hand (mm, deg), and per variant
its time over the default's (same process, same picks).  Writes verify_sensitivity.md.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--part", type=Path, default=ROOT / "parts" / "emergency_lamp_cap.step")
    ap.add_argument("--grasp", default="internal")
    ap.add_argument("--k", type=int, default=4, help="displaced picks besides the nominal one")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results")
    args = ap.parse_args(argv)

    from gafd_cad.verify import memo
    from gafd_cad.verify.inputs import from_folder
    from gafd_cad.verify.scene import build
    from gafd_cad.verify.stage import VerifyOptions, _error_mm, _errors, _simulate, geometry
    from gafd_cad.verify.trial import PickSpec

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "design"
        r = subprocess.run([sys.executable, "-m", "gafd_cad", str(args.part), "--grasp", args.grasp, "--no-verify",
                            "--no-html", "-q", "-o", str(out)], capture_output=True, text=True)
        if r.returncode != 0:
            print(r.stderr.strip(), file=sys.stderr)
            return r.returncode
        inp = from_folder(out)
    base = VerifyOptions(trials=args.k)
    force = max(inp.grip_force_min_n, inp.payload_force_n)
    spec = PickSpec.of(inp)
    jobs = list(enumerate(_errors(base, inp)))
    pe = (_error_mm(base, inp), base.pose_error_deg)
    s0 = base.settings
    variants = [
        ("default", s0, base.error_mm),
        ("timestep 1 ms", replace(s0, timestep_s=0.001, solref=(0.002, 1.0)), base.error_mm),
        ("noslip 20", replace(s0, noslip_iterations=20), base.error_mm),
        ("noslip 0", replace(s0, noslip_iterations=0), base.error_mm),
        ("geometry error 0.1 mm", s0, base.error_mm / 2),
    ]
    rows, t_base = [], None
    for name, s, err in variants:
        part, fingers = geometry(inp, err, base.coarse_error_mm * err / base.error_mm, pe)
        sc = build(inp, part, fingers, s, force)
        t = time.perf_counter()
        res, _, _ = _simulate(sc, spec, s, force, 2, jobs, [], memo.Store(None))
        secs = time.perf_counter() - t
        t_base = t_base or secs
        for rr in res:
            rows.append((name, rr.index, rr.outcome, rr.slip_mm, rr.slip_deg, rr.grip_force_n))
        print(f"{name:24s} time x{secs / t_base:.2f}  " + "  ".join(
            f"{rr.outcome}:{rr.slip_mm:.2f}mm/{rr.slip_deg:.2f}deg" for rr in res), flush=True)
        rows.append((name, "time over default", f"{secs / t_base:.2f}", "", "", ""))
    lines = [f"`python bench/verify_sensitivity.py --part {args.part.relative_to(ROOT) if args.part.is_relative_to(ROOT) else args.part} "
             f"--grasp {args.grasp} --k {args.k}` (grip {force:.3g} N, pose error +-{pe[0]:g} mm / +-{pe[1]:g} deg)", "",
             "| variant | pick | outcome | slip mm | slip deg | grip N |", "|---|---|---|---|---|---|"]
    for row in rows:
        lines.append("| " + " | ".join(f"{x:.3f}" if isinstance(x, float) else str(x) for x in row) + " |")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "verify_sensitivity.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
