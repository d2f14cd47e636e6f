"""Design runs over approach directions (``--approach auto``) and gripper templates (the gripper
argument ``auto``), the best kept.

Directions: from above (the file's +Z, or the resting pose's up with ``--rest stable``), and with
``--side-approach`` from the four sides: the horizontal principal axes of the part's footprint,
both ways (a part held in a fixture; the fixture's plane then lies behind the part, normal to the
approach, as for any ``--approach``).  Each run is a whole design run (grasp, design, clash check,
verification) into a folder of its own; the one kept is copied into the output folder with the
search's record in report.json (``search``) and report.html.

Score, in this order: a verification that passes; the higher Wilson lower bound of the success
rate; the higher robust epsilon of the designed set (the 10th percentile of epsilon under the
verification's pose error, :mod:`.grasp.robust`, 25 seeded samples); the smaller finger volume.  The gripper ``auto``
tries every template of the library (``--list-grippers``) and records which can hold the part;
the first in that order whose best direction passes is kept (with ``--no-verify``: the first that
designs), else the best design of any.
"""

from __future__ import annotations

import json
import logging
import shutil
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .errors import NoFeasibleDesign, NoForceClosure, NotVerified, PayloadError
from .options import DEFAULT_GRIPPER, Options
from .output.outdir import OutputFolder, inside
from .output.report import direction_name
from .tolerances import TOL, Tolerances

log = logging.getLogger(__name__)

SCORE = ("verification pass", "success lower bound", "robust epsilon", "finger volume (smaller)")
#: the outcomes of one run that make it a row of the search, not the end of it
EXPECTED = (NoFeasibleDesign, NoForceClosure, PayloadError, NotVerified)


class NoDesignAnyWay(NoFeasibleDesign):
    """No direction and no gripper gave a design: one line per run tried, then the hints."""

    def __init__(self, lines: list[str]):
        Exception.__init__(self, "\n".join(" ".join(str(line).split()) for line in lines))


def wanted(opts: Options) -> bool:
    return opts.approach == "auto" or opts.gripper == "auto"


@dataclass(frozen=True)
class Tried:
    gripper: str
    approach: str  # as passed to the run: "above" or "nx,ny,nz"
    label: str  # "above (+Z)", "side (-X)" ...
    exit_code: int  # 0: designed
    reason: str  # the run's error line, or its outcome
    verdict: str | None = None
    lower_bound: float | None = None
    success_rate: float | None = None
    epsilon: float | None = None
    finger_volume_mm3: float | None = None
    grasp_id: str | None = None
    p_fc: float | None = None  # under pose error (grasp.robust)
    epsilon_p10: float | None = None

    @property
    def designed(self) -> bool:
        return self.exit_code == 0

    @property
    def passes(self) -> bool:
        return self.designed and self.verdict in (None, "pass")

    def score(self) -> tuple:
        return (self.verdict == "pass", self.lower_bound or 0.0, self.epsilon_p10 or 0.0,
                -(self.finger_volume_mm3 or 0.0))

    def to_dict(self) -> dict:
        return {"gripper": self.gripper, "approach": self.approach, "label": self.label, "exit_code": self.exit_code,
                "outcome": "designed" if self.designed else "no design", "reason": self.reason,
                "verdict": self.verdict, "success_rate": self.success_rate, "lower_bound": self.lower_bound,
                "epsilon": self.epsilon, "p_fc": self.p_fc, "epsilon_p10": self.epsilon_p10,
                "finger_volume_mm3": self.finger_volume_mm3, "grasp_id": self.grasp_id}


def directions(opts: Options, tol: Tolerances = TOL) -> tuple[list[tuple[str, str, np.ndarray]], object]:
    """(approach, label, direction W) of every direction the search tries, and the arrangement."""
    from .arrange import arrange
    from .pipeline import approach_vector

    arr = arrange(replace(opts, approach="above"), tol)
    if opts.approach != "auto":
        return [(opts.approach, opts.approach, approach_vector(opts, arr))], arr
    up = approach_vector(replace(opts, approach="above"), arr)
    out = [("above", f"above ({direction_name(up)})", up)]
    if opts.side_approach:
        nodes = arr.cloud.mesh_nodes
        flat = nodes - np.outer(nodes @ up, up)
        flat = flat - flat.mean(axis=0)
        _, _, vt = np.linalg.svd(flat, full_matrices=False)
        u = vt[0] - (vt[0] @ up) * up
        u /= np.linalg.norm(u)
        w = np.cross(up, u)
        for d in (u, -u, w, -w):
            d = np.where(np.abs(d) < 1e-12, 0.0, d)
            out.append((",".join(f"{x:.12g}" for x in d), f"side ({direction_name(d)})", d))
    return out, arr


def grippers(opts: Options) -> list[str | None]:
    if opts.gripper != "auto":
        return [opts.gripper]
    from .arrange.gripper import available_grippers

    return list(available_grippers())


def _row(gripper: str, approach: str, label: str, res) -> Tried:
    rep = res.report
    v = rep.get("verification") or {}
    vol = sum(f["volume_mm3"] for f in rep["design"]["fingers"])
    r = rep["design"]["robustness"]
    return Tried(gripper, approach, label, 0, f"designed {rep['design']['grasp_id']}", v.get("verdict"),
                 v.get("wilson_lower_95"), v.get("success_rate"), rep["design"]["epsilon"], vol, rep["design"]["grasp_id"],
                 r["p_fc"], r["epsilon_p10"])


def why_lost(t: Tried, best: Tried) -> str:
    """The first figure of the score where ``t`` falls behind the kept run."""
    if not t.designed:
        return t.reason
    for name, a, b in zip(SCORE, t.score(), best.score()):
        if a != b:
            shown = (lambda x: f"{-x:.1f} mm3") if name.startswith("finger") else (lambda x: f"{x:.4g}")
            return f"{name}: {shown(a)} against {shown(b)}" if not name.startswith("verification") else \
                f"verification {t.verdict} against {best.verdict}"
    return "the same score; tried later"


def run(opts: Options, tol: Tolerances = TOL, progress=None):
    """The search; returns the kept run's :class:`pipeline.Result` with the folder in place."""
    from . import pipeline

    pipeline.check_options(replace(opts, approach="above", side_approach=False, gripper=None))
    folder = OutputFolder(opts.out_dir(), force=opts.force)
    folder.check()
    progress = progress or pipeline.no_progress
    parent = folder.target.parent
    scratch = Path(tempfile.mkdtemp(prefix=".gafd-search-", dir=parent if parent.is_dir() else None))
    tried: list[tuple[Tried, object]] = []
    kept = None
    try:
        dirs, arr = directions(replace(opts, gripper=None if opts.gripper == "auto" else opts.gripper), tol)
        for gname in grippers(opts):
            shown = gname or DEFAULT_GRIPPER
            first = len(tried)
            for approach, label, _ in dirs:
                k = len(tried) + 1
                log.warning("search %d: gripper %s, approach %s", k, shown, label)
                o = replace(opts, gripper=gname, approach=approach, side_approach=False, out=scratch / f"run{k}",
                            force=False)
                try:
                    res = pipeline.run(o, tol, progress)
                except EXPECTED as e:
                    tried.append((Tried(shown, approach, label, int(e.exit_code), str(e)), None))
                    continue
                tried.append((_row(shown, approach, label, res), res))
            good = [tr for tr in tried[first:] if tr[0].passes]
            if good and kept is None and opts.gripper == "auto":  # the first gripper of the library that passes
                kept = max(good, key=lambda tr: tr[0].score())
        designed = [tr for tr in tried if tr[0].designed]
        if kept is None and designed:
            kept = max(designed, key=lambda tr: tr[0].score())
        if kept is None:
            raise NoDesignAnyWay(_failure_lines(opts, [t for t, _ in tried], _spanning(opts, dirs, arr),
                                                 _at_rest(arr)))
        return _commit(opts, folder, kept, [t for t, _ in tried])
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def _at_rest(arr) -> bool:
    """The part rests on a table as its file has it (+Z up), or its resting poses are unknown."""
    from .arrange.plausible import warnings

    return not any("does not rest" in w for w in warnings(arr, "auto", np.array([0.0, 0.0, 1.0]), None, on_table=True))


def _spanning(opts: Options, dirs, arr) -> str | None:
    """The library's grippers whose fingers span the part's narrowest width across some direction
    tried (the hint for a part too wide for the gripper asked for)."""
    from .arrange.gripper import available_grippers, load_gripper
    from .arrange.plausible import narrowest_width_mm

    widths = {label: narrowest_width_mm(arr.cloud.mesh_nodes, d) for _, label, d in dirs}
    label, width = min(widths.items(), key=lambda kv: kv[1])
    mine = arr.gripper.max_span_mm
    if opts.gripper == "auto" or width <= mine or opts.grasp == "internal":
        return None
    fits = [(n, g.max_span_mm) for n in available_grippers() for g in [load_gripper(n)] if g.max_span_mm >= width]
    return (f"the part is at least {width:.1f} mm wide across the approach {label}, more than the {mine:g} mm the "
            f"{arr.gripper.name}'s fingers span; " + (
                "grippers of the library that span it: " + ", ".join(f"{n} ({s:g} mm)" for n, s in fits)
                if fits else "no gripper of the library spans it"))


def _failure_lines(opts: Options, tried: list[Tried], spanning: str | None = None,
                   at_rest: bool = True) -> list[str]:
    lines = [f"no design from any of the {len(tried)} run(s) tried:"]
    from .design.layout import TRY_AUTO

    # every template was tried: a refusal's hint to try them all says nothing
    lines += [f"  {t.gripper}, approach {t.label}: "
              + (t.reason.replace(TRY_AUTO, "") if opts.gripper == "auto" else t.reason) for t in tried]
    if spanning:
        lines.append(f"  {spanning}")
    hints = []
    if opts.gripper != "auto":
        hints.append("the gripper auto (try every template of the library)")
    if opts.rest == "model" and not at_rest:
        hints.append("--rest stable:1 (the part as it lies on a table)")
    if not opts.side_approach and opts.approach == "auto":
        hints.append("--side-approach (a fixture open at the side)")
    if opts.grasp != "internal":
        hints.append("--grasp internal")
    if hints:
        lines.append("  try " + ", ".join(hints))
    return lines


def _commit(opts: Options, folder: OutputFolder, kept, tried: list[Tried]):
    """The kept run's files in the output folder, with the search's record."""
    best, res = kept
    record = {"approach": opts.approach, "gripper": opts.gripper or "default", "score": list(SCORE),
              "tried": [dict(t.to_dict(), kept=t is best, why_not=None if t is best else why_lost(t, best))
                        for t in tried]}
    with folder as tmp:
        shutil.copytree(res.out_dir, tmp, dirs_exist_ok=True)
        rep = json.loads((tmp / "report.json").read_text())
        rep["search"] = record
        rep["output"] = str(folder.target)
        inside(tmp, "report.json").write_text(json.dumps(rep, indent=2, default=str))
        page = tmp / "report.html"
        if page.exists():
            page.write_text(_put_html(page.read_text(), record))
    res.report["search"] = record
    res.report["output"] = str(folder.target)
    return replace(res, report=res.report, out_dir=folder.target)


def _put_html(page: str, record: dict) -> str:
    import html

    rows = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in (
            t["gripper"], t["approach"] if t["label"] == t["approach"] else t["label"], t["outcome"],
            t["verdict"] or "", "" if t["lower_bound"] is None else f"{t['lower_bound']:.3f}",
            "" if t["epsilon"] is None else f"{t['epsilon']:.4g}",
            "" if t["epsilon_p10"] is None else f"{t['epsilon_p10']:.4g} ({t['p_fc']:.2f})",
            "" if t["finger_volume_mm3"] is None else f"{t['finger_volume_mm3']:.0f}",
            "kept" if t["kept"] else t["why_not"])) + "</tr>" for t in record["tried"])
    sec = ("<h2>Approach and gripper search</h2><p>Every run tried, scored by " + ", then ".join(record["score"])
           + ".</p><table><thead><tr><th>gripper</th><th>approach</th><th>outcome</th><th>verdict</th>"
           "<th>success lower bound</th><th>epsilon</th><th>robust epsilon (p_fc)</th><th>finger volume mm3</th><th>kept, or why not</th></tr>"
           f"</thead><tbody>{rows}</tbody></table>")
    anchor = "<h2>Timings</h2>"
    return page.replace(anchor, sec + anchor, 1) if anchor in page else page.replace("</body>", sec + "</body>", 1)


__all__ = ["NoDesignAnyWay", "Tried", "directions", "grippers", "run", "wanted"]
