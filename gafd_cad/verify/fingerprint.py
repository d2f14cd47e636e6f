"""What the caches of the verification stand on: their folder, and what identifies a solid and
the geometry kernel for the collision geometry's (figures of the exact solid that stay the same
when it is written to STEP and read back, or tessellated again)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def cache_root() -> Path:
    """``$XDG_CACHE_HOME/gafd-cad``, or ``~/.cache/gafd-cad``."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "gafd-cad"


def ocp_version() -> str:
    try:
        from importlib.metadata import version

        return version("cadquery-ocp")
    except Exception:  # noqa: BLE001 - an unknown version still keys on the rest
        return "?"


def signature(solid) -> str:
    """The solid's geometry in figures that do not depend on its tessellation or on the file it
    came from (a finger read back from its STEP file gives the design run's): volume, centre of
    mass, inertia, area, bounding box and every face's area, to 7 significant digits."""
    from ..occ import topo

    vol, com = topo.volume_props(solid)
    inertia = np.asarray(topo.inertia(solid), float)
    sizes = [vol, topo.area(solid), *sorted(topo.area(f) for f in topo.subshapes(solid, "face"))]
    lengths = np.round(np.concatenate([com, np.ravel(topo.bbox(solid))]), 4) + 0.0  # mm; + 0.0: no -0
    shape = np.round(np.ravel(inertia) / max(np.trace(inertia), 1e-30), 7) + 0.0
    return " ".join([f"{x:.7g}" for x in sizes] + [f"{x:g}" for x in [*lengths, *shape]])
