"""Collision geometry for the physics engine, with its error measured in mm.

MuJoCo collides every mesh geom as its convex hull: a fingertip that is "block minus workpiece"
is a cavity, and so is a hollow part, and their hulls would fill it.  So:

- a fingertip becomes a height field (MuJoCo ``hfield``) over its face, the heights cast by rays
  along the closing axis onto the exact B-rep finger: the imprint as it is, to the grid's
  resolution (the opening stroke's shadow cut leaves no undercut along that axis; a linkage's,
  cut along its arc, may: the material a ray meets before the part is left out), or exact cells;
- the rest of a finger, and the part where the hand comes (its contact regions), become exact
  convex cells: an octree of boxes intersected with the solid by OpenCascade, a piece kept whole
  where its hull stays within the error of it (its facets then sunk onto the concavities they
  span, so an imprint's cells and its part's nest), split otherwise (CoACD's only to compare).

Every error is measured, not assumed.  Results are cached by content hash (XDG cache folder).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
import os
import pickle
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..meshquery import MeshQuery
from .fingerprint import cache_root, ocp_version, signature
from . import hulls
from .hulls import SINK_TOL_MM, bulge_mm, clip_outside, dense_bulge_mm, facet_depths, hull, sink

log = logging.getLogger(__name__)

FORMAT = 4  # bump when the pieces for the same inputs change
#: how a scene may give a fingertip (SimSettings.tips_as once resolved: its "auto" is not one)
TIPS_AS = ("hfield", "cells", "columns")


@dataclass(frozen=True, eq=False)
class HField:
    """A height field in C: heights (nrow, ncol) mm above the base plane through ``origin``,
    along ``axes[:, 2]`` (towards the part); rows run along ``axes[:, 1]``, columns along
    ``axes[:, 0]``, over [-half[0], half[0]] x [-half[1], half[1]]; solid ``base`` mm below."""

    origin: np.ndarray
    axes: np.ndarray
    half: tuple[float, float]
    heights: np.ndarray
    base: float
    spacing_mm: float
    error_mm: float  # the largest gap between the grid's triangles and the exact surface, where it is smooth


@dataclass(frozen=True, eq=False)
class Body:
    """One body's collision geometry: convex pieces (each (n, 3) hull vertices, mm) and height fields."""

    name: str
    pieces: tuple[np.ndarray, ...]
    hfields: tuple[HField, ...] = ()
    error_mm: float = 0.0  # the largest measured error of its geometry where it meets other bodies
    seconds: float = 0.0
    cached: bool = False
    stats: dict = field(default_factory=dict)
    support: np.ndarray | None = None  # (n, 3) hull vertices colliding with the table only

    def to_dict(self) -> dict:
        return {"name": self.name, "pieces": len(self.pieces), "hfields": len(self.hfields),
                "error_mm": self.error_mm, "seconds": round(self.seconds, 3), "cached": self.cached, **self.stats}


# --------------------------------------------------------------------------- fingers
def finger_body(name: str, solid, tips, plate, error_mm: float, coarse_error_mm: float,
                tips_as: str = "hfield") -> Body:
    """A finger: a height field per fingertip (``tips``: TipParams), cells for the rest, its
    plate (``plate``: lo, hi) filled: nothing enters the screw holes, and they would cost cells.
    With ``tips_as="cells"`` the fingertips are exact convex cells too, within ``error_mm``
    (MuJoCo collides them pair by pair with the part's cells, no height field's prisms)."""
    from ..occ import build

    cells = tips_as == "cells"
    key = _key("finger", solid, [(t.box(), t.beta) for t in tips] + [(plate, 0)], error_mm, coarse_error_mm,
               STEP_MM, STEP_RAMP_MM, CONVERGED, *(("cells",) if cells else ()))
    hit = _load(key)
    if hit is not None:
        return hit
    t0 = time.perf_counter()
    hfields = () if cells else tuple(tip_hfield(solid, t, error_mm) for t in tips)
    rest = build.fuse(solid, build.box(*plate))
    regions = []
    for t in tips:
        lo, hi = t.box()
        if cells:
            regions.append((np.minimum(lo, hi) - 1.0, np.maximum(lo, hi) + 1.0))
            continue
        rest = build.cut_checked(rest, build.box(lo - np.array([0, 1e-3, 1e-3]), hi + np.array([0, 1e-3, 1e-3])),
                                 f"{name}'s tip region out of its collision cells")
    pieces, rest_err = octree_pieces(rest, regions, error_mm, coarse_error_mm)
    if cells:  # the error where the part meets the finger: the tips' cells
        tip_cells = [P for P in pieces if any(_overlaps(P, r) for r in regions)]
        err = rest_err if not tip_cells else dense_bulge_mm(solid, tip_cells)
    else:
        err = max([h.error_mm for h in hfields] + [0.0])
    body = Body(name, tuple(pieces), hfields, err, time.perf_counter() - t0,
                stats={"cells": len(pieces), "cells_error_mm": rest_err,
                       "hfield_spacing_mm": hfields[0].spacing_mm if hfields else None, "tips_as": tips_as})
    _save(key, body)
    return body


def _overlaps(P: np.ndarray, box) -> bool:
    return bool(np.all(P.max(axis=0) >= box[0]) and np.all(P.min(axis=0) <= box[1]))


def tip_hfield(solid, tip, error_mm: float) -> HField:
    """The fingertip's face as a height field: rays from the part's side along the closing axis
    onto the finger, on a grid fine enough that the surface between the grid's triangles stays
    within ``error_mm`` of them where it is smooth (the grid halves until it does)."""
    from ..occ import topo

    lo, hi = tip.box()
    ez = np.array([-tip.beta, 0.0, 0.0])  # towards the part
    ex, ey = np.array([0.0, 1.0, 0.0]), np.cross(ez, [0.0, 1.0, 0.0])
    half = ((hi[1] - lo[1]) / 2, (hi[2] - lo[2]) / 2)
    centre = (lo + hi) / 2
    x_part = max(lo[0], hi[0]) if tip.beta < 0 else min(lo[0], hi[0])  # the block's side facing the part
    x_back = min(lo[0], hi[0]) if tip.beta < 0 else max(lo[0], hi[0])
    start = np.array([x_part, 0, 0]) + ez * 1.0  # rays start 1 mm on the part's side of the block
    reach = abs(hi[0] - lo[0]) + 2.0
    spacing = min(half) / 2

    def heights(n_y, n_z):
        ys = np.linspace(-half[0], half[0], n_y)
        zs = np.linspace(-half[1], half[1], n_z)
        Y, Z = np.meshgrid(ys, zs)  # rows along z (ey), columns along y (ex)
        origins = np.column_stack([np.full(Y.size, start[0]), centre[1] + Y.ravel(), centre[2] + ey[2] * Z.ravel()])
        # the first face a ray meets, and the material it meets last (the block's back): a linkage's tip,
        # whose shadow is cut along its arc, may hold material past the part's far side, which a ray along
        # the closing axis meets first, and a field on it would fill the part behind it; the field keeps
        # the last (that piece is left out: the cells leave the tip's box out too), the grid is chosen
        # on the first (a step where the piece is left out costs no finer grid)
        d = topo.ray_entries(solid, origins, -ez, reach)
        # the surface along ez from the back plane; a ray that meets nothing leaves the base bare
        return [np.clip(np.where(np.isnan(x), 0.0, abs(start[0] - x_back) - np.nan_to_num(x)), 0.0, None
                        ).reshape(Z.shape) for x in d]

    last, same = None, 0
    for k in range(5):
        n_y = int(np.ceil(2 * half[0] / spacing)) + 1
        n_z = int(np.ceil(2 * half[1] / spacing)) + 1
        (H, H_last), (fine, _) = heights(n_y, n_z), heights(2 * n_y - 1, 2 * n_z - 1)
        step = min(2 * half[0] / (n_y - 1), 2 * half[1] / (n_z - 1))
        err = _grid_error(H, fine, step)
        # a step (the block's uncut part past the part's rim) is resolved to STEP_RAMP_MM at most; so is an
        # error that two halvings of the grid leave as it is: a ledge lower than STEP_MM, not a matter of resolution
        same = same + 1 if last and abs(err - last) <= (1 - CONVERGED) * last else 0
        ledge = err > error_mm and same >= 2
        steps = _has_steps(H, step) or ledge
        if ((err <= error_mm or ledge) and (not steps or step <= STEP_RAMP_MM)) or k == 4:
            break
        spacing /= 2
        last = err
    H = H_last  # its error is the resolution's, on the first faces; the overlap at the contacts is measured
    origin = np.array([x_back, centre[1], centre[2]])
    step = min(2 * half[0] / (H.shape[1] - 1), 2 * half[1] / (H.shape[0] - 1))
    return HField(origin, np.column_stack([ex, ey, ez]), half, _erode_steps(H, step), 0.0, float(step), float(err))


#: a jump in heights larger than this between neighbouring nodes is a step, not a slope (mm)
STEP_MM = 0.5
#: fields with steps are fine enough that the ramp MuJoCo makes of a step is this wide at most
STEP_RAMP_MM = 1.0
#: an error two halvings of the grid each keep within this share is a ledge's: the lamp cap's finger_2 kept
#: 0.152 mm from 4 mm to 0.5 mm (a 0.3 mm ledge at its box's rim). A smooth surface's falls to a quarter, a
#: kink's to a half, or slower for a halving on the way: the machined block's 0.56, 0.49, 0.22, 0.11 mm
CONVERGED = 0.95


def _has_steps(H: np.ndarray, spacing: float) -> bool:
    return bool(max(np.abs(np.diff(H, axis=0)).max(initial=0), np.abs(np.diff(H, axis=1)).max(initial=0))
                > max(STEP_MM, spacing))


def _erode_steps(H: np.ndarray, spacing: float) -> np.ndarray:
    """A step in the heights (an edge of the block, a ledge past the part's rim) would become a
    ramp one grid cell wide in the field, reaching where the finger has no material: the nodes
    next to a step take the lowest height around them, so the ramp lies on the high side."""
    P = np.pad(H, 1, mode="edge")
    n_z, n_y = H.shape
    around = np.stack([P[1 + di:1 + di + n_z, 1 + dj:1 + dj + n_y] for di in (-1, 0, 1) for dj in (-1, 0, 1)])
    low = around.min(axis=0)
    return np.where(H - low > max(STEP_MM, spacing), low, H)


def _grid_error(H: np.ndarray, fine: np.ndarray, spacing: float) -> float:
    """How far the twice-finer heights stray from the coarse grid's interpolation, at each cell's
    centre and edge midpoints, over the cells where the surface is smooth (their corners within
    one spacing of each other: steeper is an edge of the block, not a matter of resolution)."""
    c00, c01, c10, c11 = H[:-1, :-1], H[:-1, 1:], H[1:, :-1], H[1:, 1:]
    corners = np.stack([c00, c01, c10, c11])
    smooth = corners.max(axis=0) - corners.min(axis=0) <= spacing
    errs = np.stack([np.abs(fine[1::2, 1::2] - (c00 + c11) / 2),  # the centre, on the split's diagonal
                     np.abs(fine[0:-1:2, 1::2] - (c00 + c01) / 2),  # the midpoint of the edge along y
                     np.abs(fine[1::2, 0:-1:2] - (c00 + c10) / 2)])  # and along z
    return float(errs[:, smooth].max()) if smooth.any() else 0.0


# --------------------------------------------------------------------------- the part
def part_body(name: str, solid, regions, error_mm: float, coacd_threshold: float | None = None) -> Body:
    """The part, for the hand: exact cells within ``error_mm`` inside the ``regions`` (lo-hi
    boxes the hand sweeps, the part cut along their planes), nothing elsewhere (no hand comes
    there; the part's mass and inertia are given apart); for the table: its convex hull, exact
    where a rigid part rests on a plane (``support``).  With ``coacd_threshold``, CoACD's pieces
    of the rest of the part too (clipped out of the regions), for comparison."""
    from ..occ import mesh

    key = _key("part", solid, [(r, 0) for r in regions], error_mm, coacd_threshold)
    hit = _load(key)
    if hit is not None:
        return hit
    t0 = time.perf_counter()
    inner, err = [], 0.0
    for piece in _in_regions(solid, regions):
        cells, e = octree_pieces(piece, regions, error_mm, error_mm)
        inner += cells
        err = max(err, e)
    stats = {"cells": len(inner)}
    rest = []
    if coacd_threshold is not None:
        Vc, Fc = mesh.shape_mesh(solid, 0.05)
        rest = [q for p in _coacd(Vc, Fc, coacd_threshold) for q in clip_outside(p, regions)]
        stats.update(coacd_pieces=len(rest), coacd_threshold=coacd_threshold,
                     coacd_error_mm=bulge_mm(rest, MeshQuery(Vc, Fc)))
    Vh, _ = mesh.shape_mesh(solid, max(0.01, error_mm / 2))
    support = hull(Vh)
    out = Body(name, tuple(p for p in inner + rest if len(p) >= 4), (), err, time.perf_counter() - t0,
               stats=stats, support=support)
    _save(key, out)
    return out


def _in_regions(solid, regions) -> list:
    """The solid's pieces inside the regions, none shared by two.  Cut along the regions' planes
    (not out of the part: a box's pocket has concave edges that would cost cells all along them),
    every piece inside a region or outside all.  Where OpenCascade cannot split on a plane, the
    common with each region's box, less the boxes before it, checked: with what the cut leaves,
    the part's whole volume."""
    from ..errors import OccError
    from ..occ import build, mesh, topo

    planes = [(c, n) for lo, hi in regions for a in range(3) for c, n in ((lo, np.eye(3)[a]), (hi, np.eye(3)[a]))]
    try:
        return [q for q in build.split_by_planes(solid, planes)
                if any(np.all(c >= lo) and np.all(c <= hi) for lo, hi in regions for c in [topo.volume_props(q)[1]])]
    except OccError as e:
        log.info("%s; the part's pieces are its commons with the regions' boxes instead", e)
    out = []
    V, _ = mesh.shape_mesh(solid, 0.1)
    for i, (lo, hi) in enumerate(regions):
        box = build.box(lo, hi)
        got = topo.subshapes(build.common(solid, box), "solid")
        rest = topo.subshapes(build.cut(solid, box), "solid")
        inside = bool(np.any(np.all((V > lo + 0.5) & (V < hi - 0.5), axis=1)))  # the part's surface is in the box
        if (inside and not got) or not build.makes_up(solid, [topo.volume_props(q)[0] for q in got + rest]):
            raise OccError(f"OpenCascade cannot cut the part's piece in the hand's region {i + 1} out of it for the "
                          f"simulation: run with --no-verify, and report the part")
        for lo2, hi2 in regions[:i]:
            got = [r for q in got for r in topo.subshapes(build.cut(q, build.box(lo2, hi2)), "solid")]
        out += got
    return out


def _coacd(V: np.ndarray, F: np.ndarray, threshold: float) -> list[np.ndarray]:
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(np.asarray(V, float), np.asarray(F, np.int64)), threshold=threshold,
                            seed=0, mcts_iterations=100, max_ch_vertex=128)
    return [hull(pv) for pv, _ in parts]


# --------------------------------------------------------------------------- exact cells
#: the octree's smallest cell (mm) where a cell meets a region, and elsewhere.  Near the contacts it
#: bounds the error on a concave edge (a groove, a thread's root), which falls only with the cell (bench/part_cells.py)
MIN_CELL_NEAR_MM, MIN_CELL_MM = 0.25, 0.5


def octree_pieces(solid, regions, error_mm: float, coarse_error_mm: float) -> tuple[list, float]:
    """Hull vertices of the solid's pieces in an octree of boxes: a full box is kept as it is, a
    piece whose hull stays within the error of it (``error_mm`` where its box meets a region,
    ``coarse_error_mm`` elsewhere) is kept as its hull with each facet sunk onto the concavity
    it spans (:func:`hulls.sink`: within the piece, so conforming bodies nest), others split, down to
    ``MIN_CELL_NEAR_MM`` where the box meets a region and ``MIN_CELL_MM`` elsewhere.
    A piece is split by its cell's mid-planes in one OpenCascade operation (the splitter), each
    resulting solid going on in the child cell that holds it.
    Returns the pieces and the largest error of a kept hull (mm): the probed bulge of its hull over
    its piece, or the depth of the piece under it (a groove a facet spans; what sinking gives up)."""
    from ..occ import mesh, topo

    out, worst = [], 0.0
    solids = topo.subshapes(solid, "solid")
    if not solids:
        return out, worst
    lo0, hi0 = topo.bbox(solid)
    stack = [(s, lo0 - 1e-3, hi0 + 1e-3) for s in solids]
    while stack:
        piece, lo, hi = stack.pop()
        size = hi - lo
        vol = topo.volume_props(piece)[0]
        if vol <= 1e-9 * float(np.prod(size)):
            continue
        if vol >= float(np.prod(size)) * (1 - 1e-7):  # a full box: its corners
            out.append(np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]))
            continue
        near = any(np.all(lo <= rhi) and np.all(hi >= rlo) for rlo, rhi in regions)
        err, floor = (error_mm, MIN_CELL_NEAR_MM) if near else (coarse_error_mm, MIN_CELL_MM)
        # the hull of a tessellation half the error fine: it lies at most that much inside the surface
        V, F = mesh.shape_mesh(piece, max(1e-3, err / 2))
        H = hull(V)
        split = size > 2 * floor
        eq, deep = facet_depths(H, V, F, err)
        depth = float(deep.max(initial=0.0))
        bulge = max(bulge_mm([H], MeshQuery(V, F)), depth)
        if not split.any() or bulge <= err:  # kept: its facets sunk onto the concavities they span
            H = sink(H, eq, deep, SINK_TOL_MM) if depth > SINK_TOL_MM else H
            out += [] if H is None else [H]
            worst = max(worst, bulge)
            continue
        split &= size >= size.max() / 1.5  # halve the longest side (and any side within a factor 1.5 of it)
        stack += _split_cell(piece, lo, hi, split)
    return out, worst


def _split_cell(piece, lo: np.ndarray, hi: np.ndarray, split: np.ndarray) -> list:
    """``piece`` (inside the box lo-hi) cut at the box's mid-planes along the ``split`` axes:
    (solid, child lo, child hi) for each solid of the cut, in the child box holding its centre."""
    from ..occ import OCC_ERRORS, build, topo

    mid = (lo + hi) / 2
    planes = [(mid, np.eye(3)[a]) for a in range(3) if split[a]]
    try:
        parts = build.split_by_planes(piece, planes)
    except OCC_ERRORS:
        parts = None
    # the splitter's solids must make up the piece (see occ.build.cut_checked for the wrong booleans this catches)
    if parts is not None and not build.makes_up(piece, [topo.volume_props(q)[0] for q in parts]):
        log.info("the splitter's pieces do not make up the cell's solid; cut with each child box instead")
        parts = None
    if parts is not None:
        above = [np.asarray(topo.volume_props(q)[1]) > mid for q in parts]
        return [(q, np.where(split & up, mid, lo), np.where(split & ~up, mid, hi)) for q, up in zip(parts, above)]
    out = []  # the splitter failed: a common with each child box
    for up in itertools.product(*[(False, True) if split[a] else (False,) for a in range(3)]):
        up = np.array(up)
        clo, chi = np.where(split & up, mid, lo), np.where(split & ~up, mid, hi)
        out += [(q, clo, chi) for q in topo.subshapes(build.common(piece, build.box(clo, chi)), "solid")]
    return out


# --------------------------------------------------------------------------- cache
def cache_dir() -> Path:
    return cache_root() / "pieces"


def _key(kind: str, solid, extra, *params) -> str:
    h = hashlib.sha256()
    h.update(kind.encode())
    h.update(signature(solid).encode())  # the geometry, not its tessellation
    h.update(repr([(np.round(np.asarray(b, float), 6).tolist(), s) for b, s in extra]).encode())
    h.update(json.dumps([list(params), MIN_CELL_NEAR_MM, MIN_CELL_MM, SINK_TOL_MM, FORMAT, __version__, ocp_version()]).encode())
    for src in (__file__, hulls.__file__):  # this code: a change to it builds the pieces again
        h.update(Path(src).read_bytes())
    return h.hexdigest()[:32]


def _load(key: str) -> Body | None:
    try:
        with open(cache_dir() / f"{key}.pkl", "rb") as fh:
            body = pickle.load(fh)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError):
        return None
    return Body(body.name, body.pieces, body.hfields, body.error_mm, 0.0, True, body.stats, body.support)


def _save(key: str, body: Body) -> None:
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / f".{key}.{os.getpid()}.pkl"
        with open(tmp, "wb") as fh:
            pickle.dump(body, fh)
        os.replace(tmp, folder / f"{key}.pkl")
    except OSError as e:  # a read-only home: no cache, the next run computes again
        log.info("collision geometry cache not written (%s)", e)
