"""How much the verification's figures depend on its model settings: the same picks (the
nominal one and the first K seeded pose errors) under the default settings and under one
changed setting at a time (timestep, contact time constant, noslip iterations, impratio, solimp
width, MuJoCo's libccd instead of its native CCD, a twice finer collision geometry, the part's
cells alone finer or coarser).

    python bench/verify_sensitivity.py                 # the lamp cap, internal grasp, K = 4
    python bench/verify_sensitivity.py --part parts/ping_pong_ball.step --grasp external --k 6
    python bench/verify_sensitivity.py --part BOLT.stp --grasp auto --extra "--tip-style vee" --k 11 \
        --variants "timestep 0.5 ms,timestep 0.25 ms,timestep 0.125 ms" --name vee_bolt
    python bench/verify_sensitivity.py --part parts/cylinder_d30_h60.step --grasp auto --extra "--tip-style vee" \
        --k 11 --variants "part error 0.2 mm,part error 0.05 mm" --name vee_cylinder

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
    ap.add_argument("--extra", default="", help="more design options, e.g. '--tip-style vee'")
    ap.add_argument("--variants", help="comma-separated variant names to run (default: all)")
    ap.add_argument("--name", default="", help="suffix of the table's file name")
    ap.add_argument("--timestep", type=float, help="the default variant's timestep in ms (the contacts' time "
                                                   "constant at 2 steps; default: the stage's own for this design)")
    args = ap.parse_args(argv)

    from gafd_cad.verify import memo
    from gafd_cad.verify.inputs import from_folder
    from gafd_cad.verify.scene import build
    from gafd_cad.verify.pool import simulate
    from gafd_cad.verify.stage import VerifyOptions, _error_mm, _errors, geometry
    from gafd_cad.verify.trial import PickSpec

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "design"
        r = subprocess.run([sys.executable, "-m", "gafd_cad", str(args.part), "--grasp", args.grasp, "--no-verify",
                            "--no-html", "-q", "-o", str(out), *args.extra.split()], capture_output=True, text=True)
        if r.returncode != 0:
            print(r.stderr.strip(), file=sys.stderr)
            return r.returncode
        inp = from_folder(out)
    base = VerifyOptions(trials=args.k)
    force = max(inp.grip_force_min_n, inp.payload_force_n)
    spec = PickSpec.of(inp)
    jobs = list(enumerate(_errors(base, inp)))
    pe = (_error_mm(base, inp), base.pose_error_deg)
    r0 = base.resolved(inp.grooved)  # the stage's own settings for this design
    s0, e0, p0 = r0.settings, r0.error_mm, r0.part_error_mm

    def step(ms):
        return replace(s0, timestep_s=ms * 1e-3, solref=(2 * ms * 1e-3, 1.0))

    if args.timestep:
        s0 = step(args.timestep)

    # (name, settings, the fingers' and the part's cells' error in mm)
    variants = [
        ("default", s0, e0, p0),
        ("timestep 1 ms", step(1.0), e0, p0),
        ("timestep 0.5 ms", step(0.5), e0, p0),
        ("timestep 0.25 ms", step(0.25), e0, p0),
        ("timestep 0.125 ms", step(0.125), e0, p0),
        ("time constant 2 ms", replace(s0, solref=(0.002, 1.0)), e0, p0),
        ("noslip 20", replace(s0, noslip_iterations=20), e0, p0),
        ("noslip 0", replace(s0, noslip_iterations=0), e0, p0),
        ("impratio 1", replace(s0, impratio=1.0), e0, p0),
        ("impratio 100", replace(s0, impratio=100.0), e0, p0),
        ("solimp width 0.1 mm", replace(s0, solimp=(*s0.solimp[:2], 0.0001)), e0, p0),
        ("libccd", replace(s0, native_ccd=False), e0, p0),
        ("geometry error 0.1 mm", s0, e0 / 2, p0 / 2),
        ("part error 0.2 mm", s0, e0, 0.2),
        ("part error 0.05 mm", s0, e0, 0.05),
    ]
    if args.variants:
        names = args.variants.split(",")
        unknown = sorted(set(names) - {v[0] for v in variants})
        if unknown:
            print(f"no variant {', '.join(unknown)}; the variants are: {', '.join(v[0] for v in variants)}",
                  file=sys.stderr)
            return 2
        variants = [v for v in variants if v[0] in names]
    rows, t_base = [], None
    for name, s, err, perr in variants:
        part, fingers = geometry(inp, err, base.coarse_error_mm * err / e0, pe, tips_as=s.tips_as, part_error_mm=perr)
        sc = build(inp, part, fingers, s, force)
        t = time.perf_counter()
        res, _, _ = simulate(sc, spec, s, force, 2, jobs, [], memo.Store(None))
        secs = time.perf_counter() - t
        t_base = t_base or secs
        for rr in res:
            rows.append((name, rr.index, rr.outcome, rr.slip_mm, rr.slip_deg, rr.grip_force_n))
        print(f"{name:24s} time x{secs / t_base:.2f}  " + "  ".join(
            f"{rr.outcome}:{rr.slip_mm:.2f}mm/{rr.slip_deg:.2f}deg" for rr in res), flush=True)
        rows.append((name, "time over default", f"{secs / t_base:.2f}", "", "", ""))
    opts = "".join(f" --{k} {getattr(args, k)!r}" for k in ("extra", "variants", "name", "timestep") if getattr(args, k))
    lines = [f"`python bench/verify_sensitivity.py --part {args.part.relative_to(ROOT) if args.part.is_relative_to(ROOT) else args.part} "
             f"--grasp {args.grasp} --k {args.k}{opts}` (grip {force:.3g} N, pose error +-{pe[0]:g} mm / +-{pe[1]:g} deg, "
             f"fingertips as {s0.tips_as}, default timestep {s0.timestep_s * 1e3:g} ms, cells within {e0:g} mm, "
             f"the part's {p0:g} mm)", "",
             "| variant | pick | outcome | slip mm | slip deg | grip N |", "|---|---|---|---|---|---|"]
    for row in rows:
        lines.append("| " + " | ".join(f"{x:.3f}" if isinstance(x, float) else str(x) for x in row) + " |")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"verify_sensitivity{'_' + args.name if args.name else ''}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
