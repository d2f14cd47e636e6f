"""``OUT/index.html``: one row per part with its thumbnail (the part's ``preview.png``, the fingers
at the grasp pose) and a link to its report.html, sortable by any column, no network."""

from __future__ import annotations

import html
import os
from pathlib import Path
from urllib.parse import quote

from .records import STATE, PartRecord

COLUMNS = ["picture", "part", "status", "reason", "grasp set", "epsilon", "verification", "verdict",
           "finger volume mm3", "finger mass g", "seconds", "worker"]

_STYLE = """body{font:14px sans-serif;margin:1.5em}table{border-collapse:collapse}
th,td{border:1px solid #ccc;padding:4px 6px;vertical-align:middle}th{background:#eee;cursor:pointer;user-select:none}
td.num{text-align:right}img{width:160px;height:118px;object-fit:contain;display:block}
.designed{color:#176b2c}.bad{color:#a31515}.reason{max-width:34em;font-size:12px}"""

_SCRIPT = """document.querySelectorAll('th').forEach((th, col) => th.addEventListener('click', () => {
  const body = th.closest('table').tBodies[0], rows = Array.from(body.rows);
  const dir = th.dataset.dir = th.dataset.dir === 'asc' ? 'desc' : 'asc';
  const key = r => r.cells[col].dataset.key ?? r.cells[col].textContent.trim();
  rows.sort((a, b) => { const x = key(a), y = key(b), nx = parseFloat(x), ny = parseFloat(y);
    const c = (!isNaN(nx) && !isNaN(ny)) ? nx - ny : x.localeCompare(y);
    return dir === 'asc' ? c : -c; });
  rows.forEach(r => body.appendChild(r));
}));
window.addEventListener('load', () => { const im = Array.from(document.images);
  document.body.dataset.images = im.filter(i => i.complete && i.naturalWidth > 0).length + '/' + im.length; });"""


def _num(v, fmt: str) -> str:
    if v is None:
        return '<td class="num" data-key="-1e300"></td>'
    return f'<td class="num" data-key="{float(v):.9g}">{fmt.format(v)}</td>'


def _row(r: PartRecord, out: Path) -> str:
    name = quote(r.part)
    has_report = (out / r.part / "report.html").is_file()
    if r.designed and (out / r.part / "preview.png").is_file():
        pic = f'<a href="{name}/report.html"><img src="{name}/preview.png" alt="fingers for {html.escape(r.part)}"></a>'
    elif (out / "logs" / f"{r.part}.png").is_file():
        pic = f'<a href="logs/{name}.log"><img src="logs/{name}.png" alt="{html.escape(r.part)} (no design)"></a>'
    else:
        pic = "no picture" if r.status != "pending" else "not run yet"
    link = (f'<a href="{name}/report.html">{html.escape(r.part)}</a>' if has_report
            else f'<a href="logs/{name}.log">{html.escape(r.part)}</a>' if (out / "logs" / f"{r.part}.log").is_file()
            else html.escape(r.part))
    cls = "designed" if r.designed else "bad"
    rate = None if r.verification_success is None else 100.0 * r.verification_success
    return ("<tr>"
            f"<td>{pic}</td><td title=\"{html.escape(r.file)}\">{link}</td>"
            f'<td class="{cls}">{html.escape(r.status)}</td><td class="reason">{html.escape(r.reason)}</td>'
            f"<td>{html.escape(r.grasp_set)}</td>{_num(r.epsilon, '{:.4g}')}{_num(rate, '{:.0f} %')}"
            f"<td>{html.escape(r.verification_verdict)}</td>{_num(r.finger_volume_mm3, '{:,.0f}')}"
            f"{_num(r.finger_mass_g, '{:.1f}')}{_num(r.seconds, '{:.1f}')}<td>{html.escape(r.worker)}</td></tr>")


def page(rows: list[PartRecord], out: Path) -> str:
    n_design = sum(r.designed for r in rows)
    head = "".join(f"<th>{c}</th>" for c in COLUMNS)
    body = "\n".join(_row(r, out) for r in rows)
    return (f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>gafd-cad batch: {len(rows)} parts"
            f"</title><style>{_STYLE}</style></head><body><h1>gafd-cad batch</h1>"
            f"<p>{len(rows)} parts, {n_design} designed. Click a column to sort; a picture or a name opens the part's "
            f"report (a part without a design opens its log). <a href=\"summary.csv\">summary.csv</a></p>"
            f"<table><thead><tr>{head}</tr></thead><tbody>\n{body}\n</tbody></table>"
            f"<script>{_SCRIPT}</script></body></html>\n")


def write(out: Path, rows: list[PartRecord]) -> Path:
    p = out / "index.html"
    tmp = out / STATE / "index.html.tmp"
    tmp.parent.mkdir(parents=True, exist_ok=True)
    tmp.write_text(page(rows, out))
    os.replace(tmp, p)
    return p
