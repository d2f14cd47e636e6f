"""Rigid transforms between numpy 4x4 poses and OpenCascade."""

from __future__ import annotations

import numpy as np
from OCP.BRepBuilderAPI import BRepBuilderAPI_Transform
from OCP.gp import gp_Trsf
from OCP.TopoDS import TopoDS_Shape

from ..errors import OccError


def trsf_from_matrix(pose: np.ndarray) -> gp_Trsf:
    """A ``gp_Trsf`` from a rigid 4x4 pose (rotation must be orthonormal)."""
    m = np.asarray(pose, dtype=float)
    t = gp_Trsf()
    t.SetValues(*m[0, :4], *m[1, :4], *m[2, :4])
    return t


def translated(shape: TopoDS_Shape, t) -> TopoDS_Shape:
    """A copy of ``shape`` moved by the vector ``t`` (3,)."""
    T = np.eye(4)
    T[:3, 3] = np.asarray(t, dtype=float)
    return transformed(shape, T)


def transformed(shape: TopoDS_Shape, pose: np.ndarray) -> TopoDS_Shape:
    """A copy of ``shape`` moved by the rigid pose (geometry copied, not a location)."""
    if np.allclose(pose, np.eye(4)):
        return shape
    b = BRepBuilderAPI_Transform(shape, trsf_from_matrix(pose), True)
    if not b.IsDone():
        raise OccError("rigid transform of a shape failed")
    return b.Shape()


def into_frame(shape: TopoDS_Shape, frame: np.ndarray) -> TopoDS_Shape:
    """A copy of ``shape`` in the coordinates of ``frame`` (a rigid 4x4 pose of that frame): the
    inverse of :func:`transformed` (a finger in its mounting frame, as its STEP file holds it)."""
    return transformed(shape, np.linalg.inv(np.asarray(frame, dtype=float)))
