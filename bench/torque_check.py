"""Hand physics of a design's grasp about its own axis: the torque the part's weight, and the
verification's 2 g linear shake along each axis, put about the line through the contacts,
against the contacts' torsional friction (2 mu gamma F for two soft contacts), as the grip force
each needs.  The payload check today weighs the part against friction along the closing axis
only; this is the term it lacks (issue 13).

    python bench/torque_check.py OUT [OUT ...]      (output folders of design runs)

The shake's directions are the part frame's axes (the hand's, turned about the approach).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

G = 9.81
SHAKE_G = 2.0


def check(out: Path) -> dict:
    rep = json.loads((out / "report.json").read_text())
    d, c = rep["design"], rep["contact"]
    g = next((x for x in rep["grasps"] if x["id"] == d["grasp_id"]), None)
    if g is None:
        raise SystemExit(f"{out}: the designed set {d['grasp_id']} is not among report.json's grasps (--top)")
    P = np.array([x["position_mm"] for x in g["contacts"]])
    axis = (P[-1] - P[0]) / np.linalg.norm(P[-1] - P[0])
    lever = (np.array(rep["part"]["center_of_mass_mm"]) - P.mean(axis=0)) / 1000.0
    m = rep["part"]["mass_g"] / 1000.0
    grav = -G * np.array(d["approach_from"])
    per_newton = len(P) * c["mu"] * c["torsion_lever_mm"] / 1000.0  # N m of torsional friction per N of grip

    def need(acc):
        return abs(np.cross(lever, m * (grav - acc)) @ axis) / per_newton

    shake = max(need(s * SHAKE_G * G * e) for e in np.eye(3) for s in (1.0, -1.0))
    return {"part": Path(rep["part"]["file"]).name, "grasp": d["grasp_id"], "mass_g": rep["part"]["mass_g"],
            "com_from_axis_mm": float(np.linalg.norm(lever - (lever @ axis) * axis) * 1000),
            "static_n": need(np.zeros(3)), "shake_n": shake, "payload_check_n": rep["payload"]["required_force_n"]}


def main(argv=None) -> int:
    outs = [Path(a) for a in (argv if argv is not None else sys.argv[1:])]
    if not outs:
        print(__doc__)
        return 2
    print(f"{'part':42s} {'grasp':8s} {'mass g':>7s} {'COM-axis mm':>11s} {'static N':>9s} {'2 g shake N':>11s} "
          f"{'payload check N':>15s}")
    for out in outs:
        r = check(out)
        print(f"{r['part']:42s} {r['grasp']:8s} {r['mass_g']:7.1f} {r['com_from_axis_mm']:11.1f} {r['static_n']:9.1f} "
              f"{r['shake_n']:11.1f} {r['payload_check_n']:15.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
