"""OpenCascade booleans that return valid solids and a wrong result, and what catches them.

tests/data/m6_tip_region.brep.gz: the piece of a designed finger at its fingertip (the exact
imprint of an M6 screw's thread, GS-1628 of the countersunk M6 in its resting pose), with the
fingertip's box below.  Cutting that box out of it with OpenCascade's fuzzy value removed
nothing: the result held the box and an inside-out solid (negative volume) besides the rest, so
the simulation's collision cells filled the imprint and the fingers stopped 1.9 mm short.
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
    from OCP.BRep import BRep_Builder
    from OCP.BRepTools import BRepTools
    from OCP.TopoDS import TopoDS_Shape

    path = tmp_path_factory.mktemp("brep") / "tip.brep"
    path.write_bytes(gzip.decompress((DATA / "m6_tip_region.brep.gz").read_bytes()))
    shape = TopoDS_Shape()
    assert BRepTools.Read_s(shape, str(path), BRep_Builder())
    return shape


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
