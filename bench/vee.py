"""--tip-style vee against the imprint: the same part, grasp search and verification (pose error
+-2 mm / +-5 deg by default), the verified success and how many tips got a groove.

    python bench/vee.py [--trials 20] [PART.step ...]

Writes bench/results/vee.md.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
DEFAULT = [ROOT / "parts" / "ping_pong_ball.step", ROOT.parent / "shared" / "corpus" / "occt__bug3883_xr2-ct-214_bolt.stp",
           ROOT.parent / "shared" / "corpus" / "occt__bug3883_xr2-ct-214_rod.stp"]


def run(part: Path, style: str, trials: int, scratch: Path, extra: list[str]) -> dict:
    out = scratch / f"{part.stem}-{style}"
    r = subprocess.run([sys.executable, "-m", "gafd_cad", str(part), "--tip-style", style, "--trials", str(trials),
                        "-o", str(out), "--force", "--no-html", "-q", *extra], capture_output=True, text=True)
    if r.returncode != 0:
        return {"part": part.stem, "style": style, "exit": r.returncode, "why": r.stderr.strip()[-200:]}
    rep = json.loads((out / "report.json").read_text())
    params = (out / "params.yaml").read_text()
    v = rep["verification"]
    return {"part": part.stem, "style": style, "exit": 0, "set": rep["design"]["grasp_id"],
            "grooves": params.count("vee_deg: ") - params.count("vee_deg: 0.0"),
            "successes": v["successes"], "trials": v["trials"], "rate": v["success_rate"],
            "lower": v["wilson_lower_95"], "verdict": v["verdict"], "pose_error": v["pose_error"],
            "why": v.get("inconclusive_reason") or "", "sim_tips": v["settings"]["tips_as"],
            "seconds": v["seconds"]["total"], "finer": {k: (v["fidelity"].get(k) or {}).get("success_rate")
                                                     for k in ("refined", "retimed")},
            "notes": [n for a in json.loads((out / "clash_report.json").read_text())["attempts"]
                      if a["grasp_id"] == rep["design"]["grasp_id"] for n in a.get("notes", []) if "tip" in n]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("parts", nargs="*", type=Path, default=DEFAULT)
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--extra", default="", help="more options for every run, e.g. '--pose-error 1,0'")
    a = ap.parse_args()
    scratch = Path(tempfile.mkdtemp(prefix="gafd-bench-vee-"))
    rows = []
    for part in a.parts:
        for style in ("imprint", "vee"):
            r = run(part, style, a.trials, scratch, a.extra.split())
            rows.append(r)
            print(json.dumps(r), flush=True)
    lines = ["# --tip-style vee against the imprint", "",
             f"`python bench/vee.py --trials {a.trials}{' --extra ' + repr(a.extra) if a.extra else ''}` (the "
             f"verification's default pose error unless --extra says otherwise):", "",
             "| part | tips | grasp set | grooved tips | simulated as | picks held | Wilson 95 % lower | finer geometry "
             "/ half timestep | verdict | verify s |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["exit"]:
            lines.append(f"| {r['part']} | {r['style']} | exit {r['exit']} | | | | | | {r['why']} | |")
        else:
            fin = " / ".join("-" if x is None else f"{100 * x:.0f} %" for x in r["finer"].values())
            lines.append(f"| {r['part']} | {r['style']} | {r['set']} | {r['grooves']} | {r['sim_tips']} | "
                         f"{r['successes']}/{r['trials']} | {r['lower']:.2f} | {fin} | {r['verdict']}"
                         f"{': ' + r['why'] if r['why'] else ''} | {r['seconds']:.0f} |")
    notes = sorted({n for r in rows for n in r.get("notes", [])})
    if notes:
        lines += ["", "Tips that kept their imprint:", ""] + [f"- {n}" for n in notes]
    (HERE / "results").mkdir(exist_ok=True)
    (HERE / "results" / "vee.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
