"""The closed sets of values that travel between the stages, as ``StrEnum`` (each member is
its own text, so JSON, CSV and f-strings write the plain value)."""

from __future__ import annotations

from enum import StrEnum
from pathlib import PurePath

import numpy as np


class GraspType(StrEnum):
    """How the contact forces point: at each other (``external``), apart, as when the fingers
    open inside a cavity (``internal``), or neither (``mixed``)."""

    EXTERNAL = "external"
    INTERNAL = "internal"
    MIXED = "mixed"


class GraspChoice(StrEnum):
    """``--grasp``: which grasp types the run designs for."""

    AUTO = "auto"
    EXTERNAL = "external"
    INTERNAL = "internal"


class ContactKind(StrEnum):
    """The contact model of the finger/part pair (grasp_model.md, first table)."""

    SOFT = "soft_finger"
    HARD = "hard_finger"
    FRICTIONLESS = "frictionless"


class TorsionModel(StrEnum):
    """Pressure model of a soft contact's patch, which sets the torsion lever gamma."""

    WINKLER = "winkler"
    UNIFORM = "uniform"
    HERTZ = "hertz"


class Kernel(StrEnum):
    FAST = "fast"
    BRUTE = "brute"


class Mount(StrEnum):
    """Which face of the jaw carries the finger: the face normal to the approach (the finger
    hangs below the jaw) or the face normal to the closing axis (the pads of a Robotiq)."""

    APPROACH = "approach"
    CLOSING = "closing"


class Method(StrEnum):
    """``--method``: GAFD fingertips at the best grasp set, enveloping blocks, or flat pads at the same contacts."""

    GAFD = "gafd"
    ENVELOPE = "envelope"
    PADS = "pads"  # flat rectangular pads at the GAFD contacts: the factory-tip baseline


class Verdict(StrEnum):
    CLEAR = "clear"
    CLASH = "clash"


class Outcome(StrEnum):
    """What became of one grasp set the design loop tried."""

    DESIGNED = "designed"
    INFEASIBLE = "infeasible"
    CLASH = "clash"
    UNVERIFIED = "unverified"  # clash-free, but the verification did not pass (--require-verified)


def plain(x, json_floats: bool = False):
    """``x`` with every enum, tuple, path, numpy array and numpy scalar turned into plain
    Python (what ``yaml.safe_dump`` and ``json`` accept).  ``json_floats``: non-finite floats
    become None (JSON has no NaN); otherwise they stay (YAML writes ``.nan``)."""
    if isinstance(x, dict):
        return {str(k): plain(v, json_floats) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v, json_floats) for v in x]
    if isinstance(x, np.ndarray):
        return plain(x.tolist(), json_floats)
    if isinstance(x, StrEnum):
        return str(x.value)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, PurePath):
        return str(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return None if json_floats and not np.isfinite(x) else x
    return x
