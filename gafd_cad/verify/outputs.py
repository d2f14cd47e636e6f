"""What the verification stage hands a user: ``verification.json``, ``sim/`` (the MuJoCo model
with its meshes, the pick's numbers, the rendered frame, the trials plotted), the report.html section (the trials
plotted by pose error and outcome, the margins chart, the frame) and the terminal lines."""

from __future__ import annotations

import base64
import html
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

#: report.html carries the section between these, so ``gafd-cad verify OUT`` can replace it
BEGIN, END = "<!-- verification -->", "<!-- /verification -->"
COLOURS = {"success": "#2a9d4b", "slipped": "#e0a020", "dropped": "#d03030", "not_lifted": "#8040c0",
           "clash": "#303030", "unstable": "#3080c0"}


def document(v) -> dict:
    """verification.json: the summary and every trial."""
    return {**v.summary, "trial_results": [t.to_dict() for t in v.trials]}


def write(folder: Path, v, spec, force_n: float) -> None:
    """verification.json and sim/ into ``folder`` (a temporary folder the caller moves in place)."""
    folder = Path(folder)
    (folder / "verification.json").write_text(json.dumps(document(v), indent=2, default=_json) + "\n")
    sim = folder / "sim"
    v.scene.write(sim)
    (sim / "pick.json").write_text(json.dumps({"spec": asdict(spec), "grip_force_n": force_n,
                                               "settings": v.summary["settings"]}, indent=2) + "\n")
    if v.frame_png:
        (sim / "frame.png").write_bytes(v.frame_png)
    pe = v.summary["pose_error"]
    (sim / "trials.svg").write_text(_svg_trials(v.trials, pe["mm"], pe["deg"]) + "\n")


def write_report_section(path: Path, report: dict, v, warnings=()) -> None:
    """report.json (``report``, as read) with its verification section and any new ``warnings``,
    written to ``path``."""
    old = list(report.get("warnings") or [])
    doc = {**report, "warnings": old + [w for w in warnings if w not in old], "verification": v.summary}
    Path(path).write_text(json.dumps(doc, indent=2, default=_json) + "\n")


def _json(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def lines(s: dict) -> list[str]:
    """The verdict for a terminal: a line or two."""
    pe = s["pose_error"]
    out = [f"verify    {s['verdict'].upper()}: {s['successes']}/{s['trials']} picks held "
           f"({100 * s['success_rate']:.0f} %, 95 % lower bound {100 * s['wilson_lower_95']:.0f} %, needs "
           f"{100 * s['min_success']:.0f} %) at +-{pe['mm']:g} mm / +-{pe['deg']:g} deg, grip {s['grip_force_n']:.3g} N"
           + (f" (its shake needs {s['grip_force_shake_n']:.3g} N by hand physics)"
              if s.get("grip_force_shake_n") is not None else "")]
    fails = ", ".join(f"{n} {k.replace('_', ' ')}" for k, n in s["failures"].items() if n)
    f = s["fidelity"]
    extra = [f"fingers stop {f['shortfall_mm']:.2f} mm from the contacts, sink {f['penetration_mm']:.3f} mm"
             if s.get("nominal") != "unstable" else ""]  # the fingers never reached the part
    if fails:
        extra.insert(0, f"failures: {fails}")
    m = s.get("margins")
    if m:
        finite = [x for x in m["force_weights"].values() if x is not None]
        if finite:
            extra.append(f"weakest pull {min(finite):.1f} x the weight")
        extra.append(_ramps_full(m))
    fr = s.get("friction") or {}
    if fr.get("source", "design") != "design":
        extra.append(f"friction {fr['mu']:g} (--mu; the design's is {fr['design_mu']:g})")
    if s.get("fixture"):
        extra.append("the part held in a fixture until the fingers closed (--fixture)")
    if f.get("tips_switched"):
        extra.append("tips as " + s["settings"]["tips_as"] + _switched(f["tips_switched"]))
    if s["verdict"] == "inconclusive":
        extra.append(s.get("inconclusive_reason", ""))
    if s.get("reused"):
        extra.append(f"{s['reused']} of the runs taken from an earlier verify of the same model (--fresh runs all)")
    out.append("          " + "; ".join(e for e in extra if e))
    return out


# --------------------------------------------------------------------------- report.html
def _svg_trials(trials, mm: float, deg: float) -> str:
    """Each trial at its pose error (x, y in mm), a tick for its turn, coloured by outcome."""
    W, H, pad = 360, 360, 30
    r = max(mm, 1e-6) * 1.15

    def sx(x):
        return pad + (x + r) / (2 * r) * (W - 2 * pad)

    def sy(y):
        return H - pad - (y + r) / (2 * r) * (H - 2 * pad)

    el = [f'<rect x="{sx(-mm):.1f}" y="{sy(mm):.1f}" width="{sx(mm) - sx(-mm):.1f}" height="{sy(-mm) - sy(mm):.1f}" '
          f'fill="none" stroke="#bbb" stroke-dasharray="4 3"/>',
          f'<line x1="{sx(-r):.1f}" y1="{sy(0):.1f}" x2="{sx(r):.1f}" y2="{sy(0):.1f}" stroke="#ddd"/>',
          f'<line x1="{sx(0):.1f}" y1="{sy(-r):.1f}" x2="{sx(0):.1f}" y2="{sy(r):.1f}" stroke="#ddd"/>',
          f'<text x="{W - pad}" y="{sy(0) - 4:.1f}" font-size="11" text-anchor="end">dx (closing axis) mm</text>',
          f'<text x="{sx(0) + 4:.1f}" y="{pad - 8}" font-size="11">dy mm</text>',
          f'<text x="{sx(-mm):.1f}" y="{H - 8}" font-size="11">+-{mm:g} mm, +-{deg:g} deg (ticks: the turn)</text>']
    for t in trials:
        e = t.error
        x, y = sx(e.dx_mm), sy(e.dy_mm)
        a = np.radians(e.yaw_deg / max(deg, 1e-9) * 60.0)
        c = COLOURS.get(t.outcome, "#000")
        el.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="{6 if t.index == 0 else 4}" fill="{c}">'
                  f'<title>trial {t.index}: {t.outcome}, dx {e.dx_mm:.2f} mm, dy {e.dy_mm:.2f} mm, yaw '
                  f'{e.yaw_deg:.1f} deg, slip {t.slip_mm:.2f} mm / {t.slip_deg:.2f} deg</title></circle>')
        el.append(f'<line x1="{x:.1f}" y1="{y:.1f}" x2="{x + 9 * np.cos(a):.1f}" y2="{y - 9 * np.sin(a):.1f}" '
                  f'stroke="{c}"/>')
    return f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}">{"".join(el)}</svg>'


def _svg_margins(m: dict) -> str:
    """Break-away force and torque per hand axis, as multiples of the weight (bars; capped ones hatched)."""
    rows = [(f"F {k}", f"force {k}", v, m["force_weights"][k]) for k, v in m["force_n"].items()]
    rows += [(f"T {k}", f"torque {k}", v, m["torque_weights"][k]) for k, v in m["torque_n_m"].items()]
    full = m.get("arena_full") or []
    finite = [w for *_, w in rows if w is not None]
    cap_w = max(finite + [1.0]) * 1.1
    W, bar, pad = 520, 18, 70
    H = len(rows) * (bar + 6) + 30
    el = []
    for i, (name, ramp, v, w) in enumerate(rows):
        y = 10 + i * (bar + 6)
        held = w is None
        ww = (W - pad - 120) * (1.0 if held else min(w / cap_w, 1.0))
        el.append(f'<text x="{pad - 6}" y="{y + 13}" font-size="12" text-anchor="end">{name}</text>')
        el.append(f'<rect x="{pad}" y="{y}" width="{ww:.1f}" height="{bar}" fill="{"#9bc" if held else "#2a6fb0"}"/>')
        unit = "N" if name.startswith("F") else "N m"
        label = "held at the cap" if held else f"{v:.3g} {unit} = {w:.1f} x weight"
        if ramp in full:
            label += " (arena full)"
        el.append(f'<text x="{pad + ww + 6:.1f}" y="{y + 13}" font-size="12">{label}</text>')
    return f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}">{"".join(el)}</svg>'


def _ramps_full(m: dict) -> str:
    """The words for the break-away ramps whose contacts overflowed MuJoCo's arena ("" for none)."""
    full = m.get("arena_full") or []
    return (f"MuJoCo's arena was full in the break-away ramp(s) {', '.join(full)}: their figures rest on dropped "
            "contacts, unconfirmed" if full else "")


def _switched(sw) -> str:
    """The engine row's words for the stage's own switch of the tips to exact cells."""
    if not sw:
        return ""
    past = f", or made more than {sw['contact_budget']} contacts," if sw.get("contact_budget") is not None else ""
    if sw.get("kept") == "cells":
        return (f" (their height fields filled MuJoCo's arena{past} in {sw['arena_full']} pick(s), so the picks were "
                "simulated with them as exact cells)")
    cells = "they could not be simulated" if sw.get("error") else f"they filled it in {sw.get('cells_arena_full')} pick(s)"
    rerun = (f"; so the height fields' picks stand, those that passed the budget run again without it: the arena was "
             f"full in {sw['arena_full']} pick(s)" if "rerun_without_budget" in sw else
             f"; so the height fields' picks stand: the arena was full in {sw['arena_full']} pick(s)")
    return f" (their height fields filled MuJoCo's arena{past} first in pick {sw['first_overflow']}, and as exact cells {cells}{rerun})"


def section(v) -> str:
    """The report.html section, between :data:`BEGIN` and :data:`END`."""
    s = v.summary
    pe, f = s["pose_error"], s["fidelity"]
    rate = f"{s['successes']}/{s['trials']} ({100 * s['success_rate']:.0f} %, Wilson 95 % lower bound " \
           f"{100 * s['wilson_lower_95']:.0f} %)"
    rows = [("verdict", f"<b>{s['verdict']}</b> (needs {100 * s['min_success']:.0f} %)"), ("picks held", rate),
            ("part", "held in a fixture until the fingers closed, then let go (--fixture)" if s.get("fixture")
             else "free on the table"),
            ("pose error", f"+-{pe['mm']:g} mm in the table plane, +-{pe['deg']:g} deg about the approach, seed {pe['seed']}"),
            ("grip force", f"{s['grip_force_n']:.3g} N set (template minimum {s['grip_force_template_min_n']:.3g} N, payload "
                           f"check {s['grip_force_payload_n']:.3g} N" + (f", the shake by hand physics {s['grip_force_shake_n']:.3g} N"
                           if s.get("grip_force_shake_n") is not None else "") + f"), {s['grip_force_held_n']:.3g} N held, spread "
                           f"{100 * s['grip_force_spread']:.1f} %"),
            ("failures", ", ".join(f"{k.replace('_', ' ')} {n}" for k, n in s["failures"].items())),
            ("fidelity", f"fingers stop {f['shortfall_mm']:.3f} mm from the designed contacts (bound "
                         f"{f['max_shortfall_mm']} mm), sink {f['penetration_mm']:.3f} mm (bound {f['max_penetration_mm']} "
                         f"mm)"
                         + (f", geometry error {f['geometry_error_mm']:.3g} mm" if f["geometry_error_mm"] is not None
                            else ", the folder's own scene")
                         + (f"; twice finer geometry: {100 * f['refined']['success_rate']:.0f} % against "
                            f"{100 * f['refined']['base_success_rate']:.0f} % on {f['refined']['trials']} trials"
                            if f.get("refined") else "")
                         + (f"; half the timestep: {100 * f['retimed']['success_rate']:.0f} %" if f.get("retimed") else "")),
            ("engine", f"{s['engine']} {s['version']}, timestep {s['settings']['timestep_s'] * 1000:g} ms, "
                       f"{s['settings']['cone']} cone, impratio {s['settings']['impratio']:g}, noslip "
                       f"{s['settings']['noslip_iterations']}, tips as {s['settings']['tips_as']}" + _switched(f.get("tips_switched"))
                       + f"; {s['seconds']['total']:.0f} s on {s['workers']} worker(s)"
                       + "".join(f", {label} {f[k]['seconds']:.0f} s of it" for k, label in
                                 (("refined", "the finer geometry"), ("retimed", "half the timestep"))
                                 if (f.get(k) or {}).get("seconds") is not None))]
    if s.get("nominal") == "unstable":  # the fingers never reached the part: nothing to measure them by
        rows = [(a, "not measured: the part did not stay where the design put it" if a == "fidelity" else b)
                for a, b in rows]
    if s["verdict"] == "inconclusive" and s.get("inconclusive_reason"):
        rows.insert(1, ("why inconclusive", s["inconclusive_reason"]))
    table = "<table>" + "".join(f"<tr><th>{html.escape(a)}</th><td>{b}</td></tr>" for a, b in rows) + "</table>"
    legend = " ".join(f'<span style="color:{c}">&#9679; {k.replace("_", " ")}</span>' for k, c in COLOURS.items())
    body = [f"<h2>Verification in simulation: pick, lift, hold, shake under pose error</h2>{table}",
            f"<p>{legend}</p><div style='display:flex;gap:24px;flex-wrap:wrap'>"
            f"<div>{_svg_trials(v.trials, pe['mm'], pe['deg'])}</div>"]
    if s.get("margins"):
        full = _ramps_full(s["margins"])
        body.append(f"<div><p>Break-away at the nominal pose ({html.escape(s['margins']['rule'])})"
                    + (f"<br/><b>{html.escape(full)}</b>" if full else "") + f"</p>{_svg_margins(s['margins'])}</div>")
    body.append("</div>")
    if v.frame_png:
        body.append('<p><img alt="the nominal pick at the end of the hold" src="data:image/png;base64,'
                    + base64.b64encode(v.frame_png).decode() + '"/></p>')
    body.append("<p>The model: <code>python -m mujoco.viewer --mjcf sim/scene.xml</code></p>")
    return BEGIN + "".join(body) + END


def put_section(page: str, sec: str) -> str:
    """report.html with the verification section replaced, or added before the timings."""
    if BEGIN in page and END in page:
        a, b = page.index(BEGIN), page.index(END) + len(END)
        return page[:a] + sec + page[b:]
    anchor = "<h2>Timings</h2>"
    if anchor in page:
        return page.replace(anchor, sec + anchor, 1)
    return page.replace("</body>", sec + "</body>", 1)
