"""OpenCascade booleans that return valid solids and a wrong result, and what catches them.

tests/data/m6_tip_region.brep.gz: the piece of a designed finger at its fingertip (the exact
imprint of an M6 screw's thread, GS-1628 of the countersunk M6 in its resting pose), with the
fingertip's box below.  Cutting that box out of it with OpenCascade's fuzzy value removed
nothing: the result held the box and an inside-out solid (negative volume) besides the rest, so
the simulation's collision cells filled the imprint and the fingers stopped 1.9 mm short.

tests/data/mug_rest.brep.gz: the corpus's mug (risingcad__mug.step) in its most likely resting
pose, in the frame of GS-1965 on the Robotiq 2F-140, and REGIONS the boxes its hand sweeps.
OpenCascade's splitter by those boxes' 24 planes ignored most of them, and a plane at x = 27.56
not at all; the simulation then had no part geometry there and the fingers closed 40.7 mm past
the contacts.
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

from gafd_cad.design.finger import TipParams
from gafd_cad.occ import build, topo

DATA = Path(__file__).parent / "data"
TIP = TipParams(contact=[-6.223743402640519, 0.0, -1.1011559362047814], beta=-1.0, depth_in=2.0, back=7.35,
                width=6.0, height=6.0, z_limit=2.5698769037041203, chamfer=1.0)


@pytest.fixture(scope="module")
def tip_region(tmp_path_factory):
    return _read("m6_tip_region.brep.gz", tmp_path_factory.mktemp("brep"))


REGIONS = [([-70.85821652059511, -17.22223283519307, -91.87511412091797],
            [-27.816988026726968, 17.222232835193083, 6.053522696415925]),
           ([27.560976857907995, -17.478244004012033, -69.79370501218264],
            [72.99556609008107, 17.478244004012048, 28.646954142789188]),
           ([-99.01243762024953, -24.93578473451401, -156.58341873645742],
            [-40.04410532773954, 24.93578473451401, -40.22767812048165]),
           ([39.92361600385779, -25.056274058395754, -156.70390806033916],
            [99.13292694413128, 25.056274058395754, -40.1071887965999])]


def _read(name: str, tmp_path):
    from OCP.BRep import BRep_Builder
    from OCP.BRepTools import BRepTools
    from OCP.TopoDS import TopoDS_Shape

    path = tmp_path / name.removesuffix(".gz")
    path.write_bytes(gzip.decompress((DATA / name).read_bytes()))
    shape = TopoDS_Shape()
    assert BRepTools.Read_s(shape, str(path), BRep_Builder())
    return shape


@pytest.fixture(scope="module")
def mug(tmp_path_factory):
    return _read("mug_rest.brep.gz", tmp_path_factory.mktemp("brep"))


def test_a_split_by_planes_leaves_no_solid_across_a_plane(mug):
    """The splitter's result is checked: on the plane it ignored, a clear error, never a solid
    that reaches across the plane (the unchecked splitter returned the whole mug as one)."""
    from gafd_cad.errors import OccError
    from gafd_cad.occ import mesh

    plane = (np.array([27.560976857907995, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]))
    try:
        pieces = build.split_by_planes(mug, [plane])
    except OccError as e:
        assert "reaches across its plane" in str(e)
    else:
        lo_hi = [(V[:, 0].min(), V[:, 0].max()) for q in pieces for V in [mesh.shape_mesh(q, 0.1)[0]]]
        assert all(hi <= plane[0][0] + 0.1 or lo >= plane[0][0] - 0.1 for lo, hi in lo_hi), lo_hi
    # with the regions' 24 planes each solid lies on one side of every plane
    planes = [(np.array(c, float), np.eye(3)[a]) for lo, hi in REGIONS for a in range(3) for c in (lo, hi)]
    try:
        out = build.split_by_planes(mug, planes)
    except OccError:
        return
    for q in out:
        V = mesh.shape_mesh(q, 0.1)[0]  # on its faces (a B-spline face's bounding box can be 0.9 mm too large)
        b = (V.min(axis=0), V.max(axis=0))
        assert not any(b[0][a] < p[a] - 0.1 and b[1][a] > p[a] + 0.1 for p, n in planes for a in [int(np.argmax(n))])


def test_the_part_in_the_hands_regions_is_all_there(mug):
    """The part's pieces inside the regions hold the mug's material there: their volume in each
    region against the share of random points inside the mug's triangulation (winding numbers,
    an estimate independent of OpenCascade's booleans), and no piece outside its region."""
    from gafd_cad.meshquery import MeshQuery
    from gafd_cad.occ import mesh
    from gafd_cad.verify.pieces import _in_regions

    regions = [(np.array(lo), np.array(hi)) for lo, hi in REGIONS]
    got = _in_regions(mug, regions)
    inside = MeshQuery(*mesh.shape_mesh(mug, 0.1)).contains
    part = topo.bbox(mug)
    rng = np.random.default_rng(0)
    for lo, hi in regions:
        mine = [q for q in got if np.all(topo.bbox(q)[0] >= lo - 1e-3) and np.all(topo.bbox(q)[1] <= hi + 1e-3)]
        vol = sum(topo.volume_props(q)[0] for q in mine)
        a, b = np.maximum(lo, part[0]), np.minimum(hi, part[1])  # the region where the mug can be
        if np.any(a >= b):
            assert vol == 0.0
            continue
        P = a + (b - a) * rng.random((3000, 3))
        share = float(np.mean(inside(P)))
        box = float(np.prod(b - a))
        sigma = np.sqrt(max(share, 1e-3) * (1 - share) / len(P)) * box
        assert abs(vol - share * box) <= 4 * sigma, (vol, share * box, sigma)
    assert sum(topo.volume_props(q)[0] for q in got) > 10000.0  # the walls both fingertips hold


def _box():
    lo, hi = TIP.box()
    return lo, hi, build.box(lo - np.array([0, 1e-3, 1e-3]), hi + np.array([0, 1e-3, 1e-3]))


def test_the_checked_cut_removes_the_box_where_the_fuzzy_cut_did_not(tip_region):
    lo, hi, box = _box()
    whole = topo.volume_props(tip_region)[0]
    inside = topo.volume_props(build.common(tip_region, box, 0.0))[0]
    assert 200.0 < inside < whole  # the tip's material: the box less the thread's imprint
    out = build.cut_checked(tip_region, box, "the tip region")
    vols = [topo.volume_props(s)[0] for s in topo.subshapes(out, "solid")]
    assert min(vols) > 0.0
    assert sum(vols) == pytest.approx(whole - inside, abs=1e-2)
    # nothing of it is left inside the box
    centre = (lo + hi) / 2
    probes = centre + np.array([[dx, dy, dz] for dx in (-3, 0, 3) for dy in (-2, 0, 2) for dz in (-2, 0, 2)])
    assert (topo.classify(out, probes) != 1).all()


def test_no_collision_cell_of_the_finger_fills_its_fingertip(tip_region):
    """The finger's cells are the finger less its fingertip boxes (the height field's): none lies
    inside the tip's box (the full box the wrong cut left was one)."""
    from gafd_cad.verify.pieces import finger_body

    lo, hi, _ = _box()
    plate = (np.array([-13.7, -3.3, -6.0]), np.array([-7.25, 3.3, -4.2]))
    body = finger_body("finger_1", tip_region, [TIP], plate, 0.2, 0.5)
    assert len(body.hfields) == 1 and body.pieces
    for P in body.pieces:
        c = P.mean(axis=0)
        depth = min((c - lo).min(), (hi - c).min())  # > 0: the cell's centre inside the box
        assert depth < 0.5, (P.min(axis=0), P.max(axis=0))
