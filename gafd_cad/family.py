"""``gafd-cad A.step B.step ... [GRIPPER]``: one finger pair for a family of parts.

Each part runs the single-part stages up to its own clash-free designs (:func:`.pipeline.prepare`,
then the design loop for its best ``family_sets`` sets).  The combinations of one design per part
are tried best worst-rank first; each is shared (:mod:`.design.family`) overlaid, then side by
side; every combination tried is recorded with its outcome.  Of the pairs that pass every part's
checks the one with the best worst-part score (robust score, or epsilon) and then the least finger
volume is kept, verified on each part when asked, and written: one finger_1/finger_2 (STEP, STL,
params.yaml), and per part ``assembly_<part>.step`` and ``clash_report_<part>.json``; report.json
has ``parts[]`` and ``family``, report.html a section per part.
"""

from __future__ import annotations

import itertools
import logging
import re
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__, pipeline
from .design import family, loop
from .design.pose import Infeasible
from .errors import GafdError, NoFeasibleDesign, NotVerified
from .options import Options
from .output import report
from .output.outdir import OutputFolder, inside
from .tolerances import TOL, Tolerances

log = logging.getLogger(__name__)

#: combinations of grasp sets tried at most (one set a part, best worst rank first)
MAX_COMBOS = 6


@dataclass(frozen=True)
class FamilyResult:
    report: dict
    out_dir: Path
    shared: family.Shared


def names(parts) -> list[str]:
    """Each part's name in the outputs: its file's stem, numbered when two share one."""
    out = []
    for p in parts:
        stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", Path(p).stem)
        n, name = 2, stem
        while name in out:
            name, n = f"{stem}_{n}", n + 1
        out.append(name)
    return out


def out_dir(opts: list[Options]) -> Path:
    if opts[0].out:
        return Path(opts[0].out)
    return Path("gafd_out") / "+".join(Path(o.part).stem for o in opts)


def _designs(o: Options, prep: pipeline.Prepared, tol: Tolerances, count: int, progress):
    """Up to ``count`` clash-free designs of the part, best set first, and every attempt."""
    designs, attempts = [], []
    remaining, budget = list(prep.offered), o.max_attempts
    while remaining and len(designs) < count and budget > 0:
        res = loop.run(prep.arr, remaining, prep.setup, pipeline._design_options(o), budget, tol,
                       progress=progress, opts_for=pipeline._opts_for(o, prep.arr, prep.setup), payloads=prep.payloads,
                       closure=o.closure, grip_force_n=o.grip_force_n)
        attempts += res.attempts
        budget -= sum(1 for a in res.attempts if loop.PLANNED_ONLY not in a.notes)
        if res.design is None:
            break
        designs.append(res.design)
        ids = [g.id for g in remaining]
        remaining = remaining[ids.index(res.design.grasp.id) + 1:]
    return designs, attempts


def _score(prep: pipeline.Prepared, g) -> float:
    fig = prep.ranking.figures.get(g.id) if prep.ranking is not None else None
    return float(fig.score) if fig is not None else float(g.epsilon)


def _prepared(o: Options, name: str, tol: Tolerances, progress):
    try:
        return pipeline.prepare(o, tol, progress)
    except GafdError as e:
        raise type(e)(f"{name}: {e}") from None


def run(opts: list[Options], tol: Tolerances = TOL, progress=pipeline.no_progress, sets: int = 2,
        modes: tuple[str, ...] = family.MODES) -> FamilyResult:
    for o in opts:
        pipeline.check_options(o)
    t_start = time.perf_counter()
    folder = OutputFolder(out_dir(opts), force=opts[0].force)
    folder.check()
    labels = names([o.part for o in opts])
    preps, pools = [], []
    for o, name in zip(opts, labels):
        log.info("family: %s", name)
        prep = _prepared(o, name, tol, progress)
        designs, attempts = _designs(o, prep, tol, sets, progress(f"design attempts {name}"))
        if not designs:
            raise NoFeasibleDesign(f"{name}: {loop.no_design_message(attempts)}")
        preps.append(prep)
        pools.append([family.Member(name, prep.arr, d, _score(prep, d.grasp)) for d in designs])
    combos = sorted(itertools.product(*[range(len(p)) for p in pools]), key=lambda c: (max(c), sum(c)))[:MAX_COMBOS]
    tried, found = [], []
    clearance = opts[0].design.clearance_mm
    bar = progress("shared finger pairs")
    for n, c in enumerate(combos):
        if bar:
            bar(n, len(combos))
        members = [pool[i] for pool, i in zip(pools, c)]
        for mode in modes:
            t = time.perf_counter()
            rec = {"sets": {m.name: m.design.grasp.id for m in members}, "mode": mode}
            try:
                sh = family.share(members, mode, clearance, tol)
            except Infeasible as e:
                tried.append({**rec, "outcome": "infeasible", "reason": str(e), "seconds": round(time.perf_counter() - t, 2)})
                log.info("family %s %s: %s", rec["sets"], mode, e)
                continue
            tried.append({**rec, "outcome": "shared", "reason": "every part passes", "volume_mm3": round(sh.volume_mm3, 2),
                          "seconds": round(time.perf_counter() - t, 2)})
            found.append((min(m.score for m in members), -sh.volume_mm3, len(tried), sh, members))
            break  # side by side only when the overlaid tips do not serve every part
    if bar:
        bar(len(combos), len(combos))
    if not found:
        raise NoFeasibleDesign(_no_pair(tried))
    _, _, _, sh, members = max(found, key=lambda f: (f[0], f[1], -f[2]))
    verifications = [None] * len(opts)
    for i, (o, m, d) in enumerate(zip(opts, members, sh.designs)):
        if o.verify:
            verifications[i] = pipeline._verify(o, m.arr, d, progress)
    bad = [(m.name, v.summary) for m, v in zip(members, verifications) if v is not None and v.summary["verdict"] != "pass"]
    if bad and any(o.require_verified for o in opts):
        name, s = bad[0]
        raise NotVerified(f"{name}: the shared fingers' verification is {s['verdict']} ({s['successes']}/{s['trials']} "
                          f"picks held); try a larger --grip-force, a lower --min-success or drop --require-verified")
    rep = _write(folder, opts, preps, members, sh, tried, verifications, t_start, sets)
    return FamilyResult(rep, folder.target, sh)


def _no_pair(tried: list[dict]) -> str:
    """One line: why no combination gave a pair every part can use."""
    by_part: dict[str, list] = {}
    for t in tried:
        by_part.setdefault(t["reason"].split(":", 1)[0], []).append(t)
    part, group = max(by_part.items(), key=lambda kv: len(kv[1]))
    return (f"the parts cannot share one finger pair: {group[0]['reason']} ({len(group)} of the {len(tried)} "
            f"combinations of grasp sets and placements tried failed on {part}); design {part} on its own fingers, "
            f"or try another gripper")


def _write(folder: OutputFolder, opts, preps, members, sh: family.Shared, tried, verifications, t_start,
           sets: int) -> dict:
    from .design import metrics, robust_rank
    from .output import export

    ref, arr0 = sh.designs[0], members[0].arr
    with folder as tmp:
        fingers = export.write_fingers(tmp, ref, arr0.gripper, arr0.finger_material.density_g_cm3)
        doc = export.params_document(ref, arr0, opts[0].obstacles)
        doc["family"] = [{"name": m.name, "part": {"file": str(m.arr.part.file), "solid": m.arr.part.solid_index},
                          "grasp_id": d.grasp.id, "grasp_type": d.grasp.type, **pl.to_dict(),
                          "pose": {"rotation_C_to_W": d.pose.R.tolist(), "origin_W_mm": d.pose.origin_W.tolist(),
                                   "approach_from": d.setup.approach_from.tolist(),
                                   "table_height_mm": d.setup.table_height_mm},
                          "layout": {"jaw_grasp_mm": d.layout.jaw_grasp_mm, "jaw_approach_mm": d.layout.jaw_approach_mm,
                                     "standoff_mm": d.layout.standoff_mm, "gap_mm": d.layout.gap_mm}}
                         for m, d, pl in zip(members, sh.designs, sh.placements)]
        export.write_params(tmp, doc)
        parts, docs = [], []
        for o, prep, m, d, v in zip(opts, preps, members, sh.designs, verifications):
            export.write_assembly(tmp, d, m.arr, f"assembly_{m.name}.step")
            clash_doc = export.clash_document(d)
            docs.append(clash_doc)
            export.write_clash(tmp, clash_doc, f"clash_report_{m.name}")
            rep = prep.rep
            rb = robust_rank.for_design(prep.ranking, m.arr, d, pipeline.pose_error(o), o.seed, o.friction_sigma)
            report.add_design(rep, o, m.arr, d, fingers, clash_doc, metrics.evaluate(m.arr, d), len(prep.offered),
                              prep.syn, rb.to_dict())
            rep["design"]["assembly"] = f"assembly_{m.name}.step"
            rep["design"]["clash_report"] = f"clash_report_{m.name}.json"
            rep["design"]["contact_gaps_mm"] = [round(g, 4) for g in family.contact_gaps(d)]
            rep["design"]["contacts"] = [{"position_mm": [float(x) for x in c], "jaw": int(j)}
                                         for c, j in zip(d.grasp.points, d.pose.jaw_of_contact)]
            rep["design"]["placement"] = {"mode": sh.mode, **sh.placements[len(parts)].to_dict()}
            if v is not None:
                from .verify import outputs as vout

                sub = inside(tmp, f"verify_{m.name}")
                sub.mkdir()
                vout.write(sub, v, v.spec, v.summary["grip_force_n"])
                rep["verification"] = v.summary
            parts.append({"name": m.name, **rep})
        out = {"schema_version": 1, "gafd_cad": __version__, "units": "mm",
               "family": {"parts": [m.name for m in members], "mode": sh.mode, "sets_per_part": sets,                           "shared_volume_mm3": round(sh.volume_mm3, 2),
                          "separate_volume_mm3": round(sh.separate_volume_mm3, 2),
                          "volume_ratio": round(sh.volume_mm3 / sh.separate_volume_mm3, 4) if sh.separate_volume_mm3 else None,
                          "worst_part_score": min(m.score for m in members), "combinations": tried},
               "gripper": parts[0]["gripper"], "fingers": fingers, "parts": parts,
               "timings_s": {"total": round(time.perf_counter() - t_start, 3)}}
        if opts[0].html:
            _html(inside(tmp, "report.html"), preps, members, sh, parts, docs, out)
        report.write_json(inside(tmp, "report.json"), out)
    return out


def _html(path: Path, preps, members, sh, parts, docs, out) -> None:
    """report.html: the family's summary, then each part's page as a section."""
    import html

    from .output import htmlreport

    fam = out["family"]
    body = [f"<h1>gafd-cad: one finger pair for {len(members)} parts</h1>",
            f"<p>{html.escape(', '.join(fam['parts']))}; tips {html.escape(sh.mode)}; both fingers "
            f"{fam['shared_volume_mm3']:.0f} mm3 against {fam['separate_volume_mm3']:.0f} mm3 for the parts' own "
            f"designs together.</p>", "<table><tr><th>sets</th><th>placement</th><th>outcome</th><th>reason</th></tr>"]
    for t in fam["combinations"]:
        body.append("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in
                                     (", ".join(f"{k} {v}" for k, v in t["sets"].items()), t["mode"], t["outcome"],
                                      t["reason"])) + "</tr>")
    body.append("</table>")
    body.append("<table><tr><th>part</th><th>grasp set</th><th>jaws at (mm)</th><th>frame moved (mm)</th>"
                "<th>contacts off the finger (mm)</th><th>clash</th><th>verification</th></tr>")
    for p in parts:
        d, v = p["design"], p.get("verification")
        cells = (f'<a href="#{html.escape(p["name"])}">{html.escape(p["name"])}</a>', html.escape(d["grasp_id"]),
                 f"{d['jaw_grasp_mm']:.2f}", html.escape(", ".join(f"{x:.1f}" for x in d["placement"]["frame_shift_mm"])),
                 f"{max(d['contact_gaps_mm']):.3f}", html.escape(p["clash"]["verdict"]),
                 html.escape(f"{v['verdict']} ({v['successes']}/{v['trials']})" if v else "not run"))
        body.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    body.append("</table>")
    import base64

    png = figure(sh, members, path.parent / "family.png")
    body.insert(2, f'<img alt="the shared finger with every part" src="data:image/png;base64,'
                   f'{base64.b64encode(png.read_bytes()).decode("ascii")}">')
    head = ""
    for prep, m, d, rep, doc in zip(preps, members, sh.designs, parts, docs):
        page = path.parent / f".{m.name}.html"
        htmlreport.write(page, m.arr, prep.sample_idx, rep, d, doc)
        text = page.read_text()
        page.unlink()
        png = path.parent / "preview.png"
        if png.exists():
            png.rename(path.parent / f"preview_{m.name}.png")
        head = head or (text.split("<body>", 1)[0] if "<body>" in text else "<html><body>")
        inner = text.split("<body>", 1)[-1].rsplit("</body>", 1)[0]
        body.append(f'<section id="{html.escape(m.name)}">{inner}</section>')
    path.write_text(head + "<body>" + "\n".join(body) + "</body></html>\n")
    first = path.parent / f"preview_{members[0].name}.png"
    if first.exists():  # the picture file browsers and the batch's index show
        (path.parent / "preview.png").write_bytes(first.read_bytes())


#: one colour a part in the family's figure
PART_COLOURS = ((0.93, 0.62, 0.25), (0.35, 0.62, 0.9), (0.55, 0.8, 0.4), (0.85, 0.45, 0.7), (0.6, 0.6, 0.6))


def figure(sh: family.Shared, members, path: Path) -> Path:
    """finger_1 with every part where it sits against it (the reference's frame, C's z down)."""
    from .occ import mesh
    from .output import render
    from .output.export import FINGER_RGB

    b = sh.designs[0].fingers[0]
    V, F = mesh.shape_mesh(b.solid, 0.1)
    items = [render.MeshItem(V, F, FINGER_RGB[b.params.jaw], 1.0, True)]
    sigma = -1.0 if b.params.jaw == 1 else 1.0
    for i, (m, d, pl) in enumerate(zip(members, sh.designs, sh.placements)):
        nodes = d.pose.to_C(m.arr.cloud.mesh_nodes) - np.array([sigma * pl.d_mm, 0.0, 0.0])
        items.append(render.MeshItem(nodes, m.arr.cloud.mesh_triangles, PART_COLOURS[i % len(PART_COLOURS)], 0.45))
    c = V.mean(axis=0)
    for it in items:
        it.vertices = it.vertices - c
    title = "finger_1 and " + ", ".join(m.name for m in members) + f" ({sh.mode})"
    return render.render(render.Scene(items), render.View(direction=(1.0, -1.4, -0.9), up=(0.0, 0.0, -1.0),
                                                          title=title[:90]), path, size=(760, 560))


def summary(rep: dict) -> str:
    fam = rep["family"]
    lines = [f"family    {len(fam['parts'])} parts on one finger pair ({fam['mode']}): "
             f"{fam['shared_volume_mm3']:.0f} mm3 against {fam['separate_volume_mm3']:.0f} mm3 for their own fingers"]
    for p in rep["parts"]:
        d = p["design"]
        v = p.get("verification")
        lines.append(f"  {p['name']}: {d['grasp_id']}, jaws at {d['jaw_grasp_mm']:.1f} mm, clash "
                     f"{p['clash']['verdict']}, contacts within "
                     f"{max(d['contact_gaps_mm']):.3f} mm of the finger"
                     + (f", verify {v['verdict']} ({v['successes']}/{v['trials']})" if v else ""))
    return "\n".join(lines)


__all__ = ["FamilyResult", "MAX_COMBOS", "names", "out_dir", "run", "summary"]
