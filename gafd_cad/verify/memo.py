"""Simulation results kept by content hash, so a second verify of the same design runs nothing
it has already run.

A MuJoCo run is deterministic: the same model (scene.xml and its meshes), the same pick, the same
settings and grip force, the same pose error and the same engine and trial code give the same
result, bit for bit.  The key hashes all of them; a result is reused only under its own key, so a
changed design, setting, seed or version runs again.  ``gafd-cad verify OUT --fresh`` ignores the
store.  The store sits beside the collision geometry's (XDG cache folder, ``gafd-cad/trials``).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from dataclasses import asdict
from pathlib import Path

from .. import __version__
from .fingerprint import cache_root
from .trial import PoseError, TrialResult

log = logging.getLogger(__name__)

FORMAT = 2  # 2: a ramp keeps its overflowed steps too


def folder() -> Path:
    return cache_root() / "trials"


def key(scene, spec, settings, force_n: float) -> str:
    """The hash of everything a trial's result depends on besides its pose error (the visual
    meshes, tessellated anew by each run, are left out: they take part in nothing)."""
    import mujoco

    from . import records, trial

    h = hashlib.sha256()
    h.update(scene.xml.encode())
    for name in sorted(scene.assets):
        if name.endswith("_visual.stl"):  # pictures only: no collision, no mass (the bodies' inertials are given)
            continue
        h.update(name.encode())
        h.update(scene.assets[name])
    h.update(Path(trial.__file__).read_bytes())
    h.update(Path(records.__file__).read_bytes())
    h.update(json.dumps([asdict(spec), settings.to_dict(), round(float(force_n), 9), mujoco.__version__,
                         __version__, FORMAT], sort_keys=True, default=str).encode())
    return h.hexdigest()[:32]


def _job(kind: str, job) -> str:
    return f"{kind}:{json.dumps(job, default=_plain)}"


def _plain(o):
    if isinstance(o, PoseError):
        return asdict(o)
    if hasattr(o, "tolist"):
        return o.tolist()
    return str(o)


def _read(k: str) -> dict:
    try:
        items = json.loads((folder() / f"{k}.json").read_text())
    except (OSError, ValueError):
        return {}
    return items if isinstance(items, dict) else {}


class Store:
    """The results stored under one key: trials (index, pose error) and ramps (direction, torque, cap)."""

    def __init__(self, k: str | None):
        self.k = k
        self.items: dict[str, object] = {}
        self.dirty = False
        if k is None:
            return
        self.items = _read(k)

    def get(self, kind: str, job):
        """The kept result of a ``trial`` (a TrialResult) or a ``ramp`` (its break-away and its
        overflowed steps), or None."""
        v = self.items.get(_job(kind, job))
        if v is None:
            return None
        try:
            if kind == "ramp":
                b, n = v  # json writes inf as Infinity and reads it back
                return float(b), int(n)
            d = dict(v)
            err = PoseError(d.pop("dx_mm"), d.pop("dy_mm"), d.pop("yaw_deg"))
            return TrialResult(error=err, **d)
        except (KeyError, TypeError, AttributeError, ValueError):  # an entry from another version: run again
            return None

    def put(self, kind: str, job, result) -> None:
        self.items[_job(kind, job)] = [float(result[0]), int(result[1])] if kind == "ramp" else result.to_dict()
        self.dirty = True

    def save(self) -> None:
        if self.k is None or not self.dirty:
            return
        d = folder()
        try:
            d.mkdir(parents=True, exist_ok=True)
            tmp = d / f".{self.k}.{os.getpid()}.json"
            tmp.write_text(json.dumps({**_read(self.k), **self.items}))  # what another verify kept meanwhile too
            os.replace(tmp, d / f"{self.k}.json")
        except OSError as e:  # a read-only home: nothing kept, the next verify runs again
            log.info("simulation results not kept (%s)", e)
