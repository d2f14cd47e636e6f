"""Data arrangement, gripper (seed 3.1: gripper model, maximum finger length, maximum
workpiece weight, jaw stroke): a gripper template, validated against the shipped JSON schema
(``templates/gripper.schema.json``), then checked for physical sense (jaw travel equals the
stroke, holes fit the mounting face).  Every problem raises :class:`ConfigError` naming the
file, the key and what was expected.
"""

from __future__ import annotations

import difflib
import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import jsonschema
import numpy as np

from ..errors import ConfigError
from ..kinds import Mount
from ..options import DEFAULT_GRIPPER
from .yamlio import read_yaml, templates_dir, typename, yaml_kind

#: least material between two holes of the finger interface (mm)
MIN_WEB_MM = 1.0


def available_grippers() -> list[str]:
    return sorted(p.stem for p in (templates_dir() / "grippers").glob("*.yaml"))


@dataclass(frozen=True)
class HolePattern:
    count: int
    diameter_mm: float
    spacing_mm: float
    along: str = "across"
    size: str = ""
    counterbore_diameter_mm: float = 0.0
    counterbore_depth_mm: float = 0.0

    def offsets(self) -> np.ndarray:
        """(count,) offsets (mm) of the holes along ``along``, centred on the face centre."""
        return (np.arange(self.count) - (self.count - 1) / 2.0) * self.spacing_mm


@dataclass(frozen=True)
class Jaw:
    mount: Mount
    face_size_mm: tuple[float, float]
    body_size_mm: tuple[float, float, float]
    face_z_mm: float
    position_closed_mm: float
    position_open_mm: float


@dataclass(frozen=True)
class Gripper:
    """A parallel-jaw gripper, in the canonical frame: x closing (jaw 2 at +x), z approach
    (from the tool flange towards the part), origin at the flange centre."""

    name: str
    file: str
    stroke_per_jaw_mm: float
    grip_force_min_n: float
    grip_force_max_n: float
    grip_force_opening_max_n: float
    max_payload_kg: float
    max_finger_length_mm: float
    jaw: Jaw
    screws: HolePattern
    dowels: HolePattern
    plate_thickness_mm: float
    housing_size_mm: tuple[float, float, float]
    housing_center_mm: tuple[float, float, float]
    default_finger_material: str
    vendor: str = ""
    model: str = ""
    source: str = ""
    mass_kg: float | None = None
    unverified: tuple[str, ...] = field(default_factory=tuple)

    @property
    def max_span_mm(self) -> float:
        """The widest an external grasp's contacts may lie apart along the closing axis: the jaws
        fully open, and each finger reaching its plate's thickness past its jaw."""
        return 2.0 * (self.jaw.position_open_mm + self.plate_thickness_mm)



def resolve_gripper_path(spec: str | Path | None) -> Path:
    """A template name (``robotiq_2f85``) or a path to a gripper YAML."""
    if spec is None:
        spec = DEFAULT_GRIPPER
    s = str(spec)
    p = Path(s)
    if p.suffix.lower() in (".yaml", ".yml") or p.exists() or "/" in s or "\\" in s:
        return p
    candidate = templates_dir() / "grippers" / f"{s}.yaml"
    if candidate.is_file():
        return candidate
    near = difflib.get_close_matches(s, available_grippers(), n=1)
    hint = f"did you mean '{near[0]}'? " if near else ""
    raise ConfigError(f"unknown gripper template '{s}'; {hint}templates: {', '.join(available_grippers())}")


@lru_cache(maxsize=1)
def gripper_schema() -> dict:
    return json.loads((templates_dir() / "gripper.schema.json").read_text())


def load_gripper(spec: str | Path | None = None) -> Gripper:
    path = resolve_gripper_path(spec)
    data = read_yaml(path, "gripper")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: a gripper file must be a YAML mapping of fields, got a {yaml_kind(data)}")
    _validate_schema(path, data)
    return _build_gripper(path, data)


def _validate_schema(path: Path, data: dict) -> None:
    schema = gripper_schema()
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(data), key=lambda e: (len(e.absolute_path), list(map(str, e.absolute_path))))
    if not errors:
        return
    e = errors[0]
    where = ".".join(str(p) for p in e.absolute_path)
    sub = _subschema(schema, e.absolute_path)
    if e.validator == "additionalProperties":
        allowed = sorted((sub or {}).get("properties", {}))
        extra = sorted(set(e.instance) - set(allowed))
        key = extra[0]
        near = difflib.get_close_matches(str(key), allowed, n=1)
        hint = f"did you mean '{near[0]}'?" if near else f"expected one of: {', '.join(allowed)}"
        prefix = f"{where}." if where else ""
        raise ConfigError(f"{path}: unknown key '{prefix}{key}'; {hint}")
    if e.validator == "required":
        missing = [k for k in e.validator_value if k not in e.instance][0]
        prefix = f"{where}." if where else ""
        desc = ((sub or {}).get("properties", {}).get(missing, {}) or {}).get("description", "")
        more = f" ({desc})" if desc else ""
        raise ConfigError(f"{path}: missing key '{prefix}{missing}'{more}; add it, see templates/gripper.schema.json")
    expected = _expected_text(e)
    raise ConfigError(f"{path}: '{where or '(top level)'}' is {e.instance!r}; expected {expected}")


def _expected_text(e) -> str:
    v, val = e.validator, e.validator_value
    if v == "type":
        return typename(val)
    if v == "exclusiveMinimum":
        return f"a number > {val}"
    if v == "minimum":
        return f"a number >= {val}"
    if v == "maximum":
        return f"a number <= {val}"
    if v == "enum":
        return "one of " + ", ".join(json.dumps(x) for x in val)
    if v == "const":
        return json.dumps(val)
    if v in ("minItems", "maxItems"):
        return f"a list of {e.schema.get('minItems')} values"
    return e.message


def _subschema(schema: dict, path) -> dict | None:
    node = schema
    for p in path:
        node = _deref(schema, node)
        if isinstance(p, int):
            node = node.get("items", {})
        else:
            node = node.get("properties", {}).get(p, {})
    return _deref(schema, node)


def _deref(schema: dict, node: dict) -> dict:
    while isinstance(node, dict) and "$ref" in node:
        name = node["$ref"].rsplit("/", 1)[-1]
        node = schema["$defs"][name]
    return node


def _frame_rows(closing, approach) -> np.ndarray:
    x = np.asarray(closing, dtype=float)
    z = np.asarray(approach, dtype=float)
    if abs(float(x @ z)) > 1e-9:
        raise ValueError
    y = np.cross(z, x)
    return np.vstack([x, y, z])


def _build_gripper(path: Path, d: dict) -> Gripper:
    try:
        R = _frame_rows(d["closing_axis"], d["approach_axis"])
    except ValueError:
        raise ConfigError(f"{path}: closing_axis {d['closing_axis']} and approach_axis {d['approach_axis']} "
                          f"must be perpendicular") from None
    jd = d["jaw"]
    if jd["position_open_mm"] <= jd["position_closed_mm"]:
        raise ConfigError(f"{path}: jaw.position_open_mm ({jd['position_open_mm']}) must exceed "
                          f"jaw.position_closed_mm ({jd['position_closed_mm']})")
    travel = jd["position_open_mm"] - jd["position_closed_mm"]
    if not math.isclose(travel, d["stroke_per_jaw_mm"], rel_tol=1e-6, abs_tol=1e-6):
        raise ConfigError(f"{path}: the jaw travels {travel:g} mm from closed to open but stroke_per_jaw_mm is "
                          f"{d['stroke_per_jaw_mm']:g}; make them agree")
    gf = d["grip_force_n"]
    if gf["max"] < gf["min"]:
        raise ConfigError(f"{path}: grip_force_n.max ({gf['max']}) is below grip_force_n.min ({gf['min']})")

    def holes(key: str) -> HolePattern:
        h = d["finger_interface"].get(key) or {"count": 0, "diameter_mm": 1.0, "spacing_mm": 0.0}
        return HolePattern(int(h["count"]), float(h["diameter_mm"]), float(h["spacing_mm"]), h.get("along", "across"),
                           str(h.get("size", "")), float(h.get("counterbore_diameter_mm", 0.0)),
                           float(h.get("counterbore_depth_mm", 0.0)))

    screws, dowels = holes("screws"), holes("dowels")
    jaw = Jaw(Mount(jd["mount"]), tuple(map(float, jd["face_size_mm"])), tuple(map(float, jd["body_size_mm"])),
              float(jd["face_z_mm"]), float(jd["position_closed_mm"]), float(jd["position_open_mm"]))
    _check_holes_fit(path, jaw, screws, dowels)
    hs = np.abs(R) @ np.asarray(d["housing"]["size_mm"], dtype=float)
    hc = R @ np.asarray(d["housing"]["center_mm"], dtype=float)
    return Gripper(
        name=str(d["name"]), file=str(Path(path).resolve()), stroke_per_jaw_mm=float(d["stroke_per_jaw_mm"]),
        grip_force_min_n=float(gf["min"]), grip_force_max_n=float(gf["max"]),
        grip_force_opening_max_n=float(gf.get("opening_max", gf["max"])), max_payload_kg=float(d["max_payload_kg"]),
        max_finger_length_mm=float(d["max_finger_length_mm"]), jaw=jaw, screws=screws, dowels=dowels,
        plate_thickness_mm=float(d["finger_interface"]["plate_thickness_mm"]),
        housing_size_mm=tuple(map(float, hs)), housing_center_mm=tuple(map(float, hc)),
        default_finger_material=str(d["default_finger_material"]).lower(), vendor=str(d.get("vendor", "")),
        model=str(d.get("model", "")), source=str(d.get("source", "")),
        mass_kg=float(d["mass_kg"]) if "mass_kg" in d else None, unverified=tuple(d.get("unverified", [])),
    )


def _check_holes_fit(path: Path, jaw: Jaw, screws: HolePattern, dowels: HolePattern) -> None:
    """Every hole lies inside the mounting face and no two holes overlap."""
    # the face's two in-plane directions: approach mount (closing, across); closing mount (approach, across)
    first_dir = "closing" if jaw.mount == "approach" else "approach"
    half = np.array(jaw.face_size_mm) / 2.0
    centres, radii, names = [], [], []
    for label, pat in (("screws", screws), ("dowels", dowels)):
        if pat.count == 0:
            continue
        if pat.along not in (first_dir, "across"):
            raise ConfigError(f"{path}: finger_interface.{label}.along must be '{first_dir}' or 'across' for a "
                              f"{jaw.mount} mount, got '{pat.along}'")
        r = max(pat.diameter_mm, pat.counterbore_diameter_mm) / 2.0
        for off in pat.offsets():
            c = np.array([off, 0.0]) if pat.along == first_dir else np.array([0.0, off])
            if np.any(np.abs(c) + r > half + 1e-9):
                raise ConfigError(f"{path}: finger_interface.{label}: a hole at {c.tolist()} mm does not fit the "
                                  f"{jaw.face_size_mm[0]:g} x {jaw.face_size_mm[1]:g} mm mounting face; "
                                  f"check spacing_mm and face_size_mm")
            centres.append(c)
            radii.append(r)
            names.append(label)
    for i in range(len(centres)):
        for j in range(i + 1, len(centres)):
            if np.linalg.norm(centres[i] - centres[j]) < radii[i] + radii[j] + MIN_WEB_MM:
                raise ConfigError(f"{path}: finger_interface: {names[i]} and {names[j]} holes overlap or leave less "
                                  f"than {MIN_WEB_MM:g} mm of material between them; check their spacing_mm")
