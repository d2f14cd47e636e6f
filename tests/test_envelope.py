"""The enveloping method's candidates and block sizes (design/envelope.py) on a box whose
widths are known."""

from __future__ import annotations

import numpy as np
import pytest

from gafd_cad.design.envelope import WALL_MM, candidates, options_for
from gafd_cad.design.pose import default_setup
from gafd_cad.kinds import GraspType
from gafd_cad.options import DesignOptions


def box_nodes(sx, sy, sz):
    return np.array([[x, y, z] for x in (0, sx) for y in (0, sy) for z in (0, sz)], dtype=float)


def test_candidates_try_the_narrowest_axis_first():
    nodes = box_nodes(40.0, 20.0, 10.0)
    setup = default_setup(nodes, np.array([0.0, 0, 1]))
    cands = candidates(nodes, setup, count=6)
    assert len(cands) == 6 and [c.rank for c in cands] == list(range(1, 7))
    first = cands[0]
    assert first.width_mm == pytest.approx(20.0)  # across the box's 20 mm side
    assert np.allclose(np.abs(first.normals[1]), [0, 1, 0])
    assert first.type == GraspType.EXTERNAL and np.isnan(first.epsilon) and first.point_ids == (0, 0)
    widths = [c.width_mm for c in cands]
    assert widths == sorted(widths)
    # the pseudo-contacts are the box's two faces on that axis
    assert sorted(first.points[:, 1]) == pytest.approx([0.0, 20.0])


def test_block_sizes_cover_the_part_side():
    nodes = box_nodes(40.0, 20.0, 10.0)
    setup = default_setup(nodes, np.array([0.0, 0, 1]))
    first = candidates(nodes, setup, count=1)[0]
    o = options_for(first, nodes, setup, DesignOptions(gap_mm=1.0))
    assert o.tip_width_mm == pytest.approx(40.0 + 2 * WALL_MM)  # the part's width across the closing axis
    assert o.tip_height_mm == pytest.approx(2 * 10.0)
    assert o.tip_depth_mm == pytest.approx(10.0 - 0.5)  # to the middle plane, half a gap short
    assert o.tip_to_part_top and o.position_error_mm == 0.0
