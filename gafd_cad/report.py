"""Writers of the tabular and JSON outputs (``samples.csv``, ``grasps.csv``, ``report.json``)
and the short human summary printed on stdout."""

from __future__ import annotations

import csv
import json
import platform
from pathlib import Path

import numpy as np

SCHEMA_VERSION = 1


def versions() -> dict:
    from importlib import metadata

    from . import __version__

    out = {"gafd_cad": __version__, "python": platform.python_version()}
    for dist in ("numpy", "scipy", "cadquery", "cadquery-ocp", "python-fcl", "pyyaml", "jsonschema"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def fmt(x: float) -> str:
    """Shortest text that reads back to the same float (CSV cells)."""
    return repr(float(x))


def write_samples(path: Path, point_ids: np.ndarray, face_ids: np.ndarray, points: np.ndarray,
                  normals: np.ndarray) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["point_id", "face_id", "x", "y", "z", "nx", "ny", "nz"])
        for pid, fid, p, n in zip(point_ids, face_ids, points, normals):
            w.writerow([int(pid), int(fid), *map(fmt, p), *map(fmt, n)])


def write_grasps(path: Path, rows: list[dict], k: int) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["rank", "set_id", *[f"point_{i + 1}" for i in range(k)], *[f"surface_{i + 1}" for i in range(k)],
                    "type", "epsilon"])
        for g in rows:
            w.writerow([g["rank"], g["id"], *[f"P-{c['point_id']}" for c in g["contacts"]],
                        *[f"S-{c['face_id']}" for c in g["contacts"]], g["type"], fmt(g["epsilon"])])


def write_json(path: Path, data: dict) -> None:
    path.write_text(json.dumps(_clean(data), indent=2, sort_keys=False) + "\n")


def _clean(x):
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, Path):
        return str(x)
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


def summary(report: dict) -> str:
    """A few lines for a person at a terminal."""
    p, c, s = report["part"], report["contact"], report["synthesis"]
    lines = [
        f"part      {Path(p['file']).name}: {p['volume_mm3']:.1f} mm3, {p['mass_g']:.1f} g "
        f"({p['material']}), bbox {' x '.join(f'{v:.1f}' for v in p['bbox_mm']['size'])} mm",
        f"gripper   {report['gripper']['name']}",
        f"contact   {c['model']} ({c['finger_material']} on {c['part_material']}, mu {c['mu']:g}), "
        f"{c['min_contacts']} contacts",
        f"grasp     {s['points']} points, {s['sets']} sets{' (sampled)' if s['sampled'] else ''}, "
        f"{s['force_closure_sets']} force closure",
    ]
    if report["grasps"]:
        best = report["grasps"][0]
        lines.append(f"best      {best['id']} ({best['type']}) epsilon {best['epsilon']:.6g} on "
                     + ", ".join(f"P-{x['point_id']}/S-{x['face_id']}" for x in best["contacts"]))
    d = report.get("design")
    if d:
        lines.append(f"design    {d['grasp_id']} after {d['attempts']} attempt(s): clash {report['clash']['verdict']}; "
                     + ", ".join(f"{f['file']} {f['mass_g']:.1f} g, {f['length_mm']:.1f} mm" for f in d["fingers"]))
    if report.get("payload"):
        pl = report["payload"]
        lines.append(f"payload   needs {pl['required_force_n']:.3g} N of {pl['gripper_force_n']:.0f} N "
                     f"({'ok' if pl['ok'] else 'NOT ENOUGH'})")
    for w in report.get("warnings", []):
        lines.append(f"warning   {w}")
    lines.append(f"output    {report['output']}")
    return "\n".join(lines)
