"""Typed, validated configuration: gripper templates and the materials table.

YAML is read with a safe loader that also rejects duplicate keys; the gripper file is
validated against the shipped JSON schema (``templates/gripper.schema.json``), then checked
for physical sense (jaw travel equals the stroke, holes fit the mounting face).  Every
problem raises :class:`ConfigError` naming the file, the key and what was expected.
"""

from __future__ import annotations

import difflib
import json
import math
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

from .errors import ConfigError

DEFAULT_GRIPPER = "robotiq_2f85"
#: least material between two holes of the finger interface (mm)
MIN_WEB_MM = 1.0


def templates_dir() -> Path:
    """The folder holding ``materials.yaml``, ``gripper.schema.json`` and ``grippers/``."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "templates", here.parent / "templates"):
        if (candidate / "materials.yaml").is_file():
            return candidate
    raise ConfigError("gafd-cad's templates folder is missing; reinstall gafd-cad")


def available_grippers() -> list[str]:
    return sorted(p.stem for p in (templates_dir() / "grippers").glob("*.yaml"))


# --------------------------------------------------------------------------- YAML reading
class _StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses duplicate keys (a silent override is a trap)."""


def _mapping_no_duplicates(loader, node, deep=False):
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node, deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping_no_duplicates)


def read_yaml(path: Path, what: str) -> object:
    """Parse a YAML file safely; any problem is one ConfigError line."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{what} file {path} does not exist; check the path")
    if path.is_dir():
        raise ConfigError(f"{what} file {path} is a folder; give a .yaml file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{what} file {path} cannot be read as UTF-8 text ({e.__class__.__name__})") from None
    try:
        data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.constructor.ConstructorError as e:
        line = f" line {e.problem_mark.line + 1}" if e.problem_mark else ""
        if "duplicate key" in str(e.problem):
            raise ConfigError(f"{path}:{line}: {e.problem}; keep one of them") from None
        raise ConfigError(
            f"{path}:{line}: unsafe or unknown YAML tag ({e.problem}); gafd-cad reads plain YAML only, remove the tag"
        ) from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" line {mark.line + 1} column {mark.column + 1}" if mark else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ConfigError(f"{path}:{where}: YAML syntax error ({problem}); fix the file's syntax") from None
    if data is None:
        raise ConfigError(f"{path} is empty; it must be a YAML mapping of {what} fields")
    return data


# --------------------------------------------------------------------------- materials
@dataclass(frozen=True)
class Material:
    name: str
    density_g_cm3: float
    compliant: bool
    patch_radius_mm: float
    description: str = ""


@dataclass(frozen=True)
class FrictionPair:
    finger: str
    part: str
    mu: float
    source: str


@dataclass(frozen=True)
class Materials:
    file: Path
    materials: dict[str, Material]
    friction: tuple[FrictionPair, ...]

    def get(self, name: str, role: str) -> Material:
        key = name.strip().lower()
        if key not in self.materials:
            near = difflib.get_close_matches(key, self.materials, n=1)
            hint = f"did you mean '{near[0]}'? " if near else ""
            raise ConfigError(
                f"unknown {role} material '{name}'; {hint}known materials: {', '.join(sorted(self.materials))}"
            )
        return self.materials[key]

    def friction_for(self, finger: str, part: str) -> FrictionPair:
        f, p = finger.lower(), part.lower()
        for pair in self.friction:
            if (pair.finger, pair.part) in ((f, p), (p, f), (f, "*"), ("*", p), ("*", f), (p, "*")):
                return pair
        raise ConfigError(
            f"{self.file}: no friction coefficient for finger material '{finger}' on part material '{part}'; "
            f"add the pair to the friction table or pass --mu"
        )


_MATERIAL_KEYS = {"density_g_cm3": (int, float), "compliant": bool, "patch_radius_mm": (int, float), "description": str}


def load_materials(path: Path | None = None) -> Materials:
    path = Path(path) if path else templates_dir() / "materials.yaml"
    return _load_materials(path.resolve())


@lru_cache(maxsize=4)
def _load_materials(path: Path) -> Materials:
    data = read_yaml(path, "materials")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping with 'materials' and 'friction', got {type(data).__name__}")
    _reject_unknown(path, "", data, {"schema_version", "materials", "friction"})
    mats: dict[str, Material] = {}
    for name, spec in (data.get("materials") or {}).items():
        if not isinstance(spec, dict):
            raise ConfigError(f"{path}: materials.{name}: expected a mapping of {', '.join(_MATERIAL_KEYS)}")
        _reject_unknown(path, f"materials.{name}.", spec, set(_MATERIAL_KEYS))
        for key, typ in _MATERIAL_KEYS.items():
            if key == "description":
                continue
            if key not in spec:
                raise ConfigError(f"{path}: materials.{name}.{key} is missing")
            if not isinstance(spec[key], typ) or (typ is not bool and isinstance(spec[key], bool)):
                raise ConfigError(f"{path}: materials.{name}.{key} must be {_typename(typ)}, got {spec[key]!r}")
        if spec["density_g_cm3"] <= 0 or spec["patch_radius_mm"] < 0:
            raise ConfigError(f"{path}: materials.{name}: density must be > 0 and patch radius >= 0")
        if spec["compliant"] and spec["patch_radius_mm"] <= 0:
            raise ConfigError(f"{path}: materials.{name}: a compliant material needs patch_radius_mm > 0")
        mats[str(name).lower()] = Material(str(name).lower(), float(spec["density_g_cm3"]), bool(spec["compliant"]),
                                           float(spec["patch_radius_mm"]), str(spec.get("description", "")))
    pairs = []
    for i, row in enumerate(data.get("friction") or []):
        if not isinstance(row, dict) or not {"finger", "part", "mu"} <= set(row):
            raise ConfigError(f"{path}: friction[{i}] needs finger, part and mu")
        _reject_unknown(path, f"friction[{i}].", row, {"finger", "part", "mu", "source"})
        mu = row["mu"]
        if not isinstance(mu, (int, float)) or isinstance(mu, bool) or mu < 0 or mu > 5:
            raise ConfigError(f"{path}: friction[{i}].mu must be a number in [0, 5], got {mu!r}")
        for role in ("finger", "part"):
            if row[role] != "*" and str(row[role]).lower() not in mats:
                raise ConfigError(f"{path}: friction[{i}].{role} '{row[role]}' is not in materials")
        pairs.append(FrictionPair(str(row["finger"]).lower(), str(row["part"]).lower(), float(mu),
                                  str(row.get("source", ""))))
    return Materials(path, mats, tuple(pairs))


# --------------------------------------------------------------------------- grippers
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
    mount: str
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

    def to_dict(self) -> dict:
        d = asdict(self)
        return d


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
        raise ConfigError(f"{path}: a gripper file must be a YAML mapping of fields, got a {_yaml_kind(data)}")
    _validate_schema(path, data)
    return _build_gripper(path, data)


def _validate_schema(path: Path, data: dict) -> None:
    import jsonschema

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
        return _typename(val)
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


def _typename(t) -> str:
    names = {"number": "a number", "integer": "an integer", "string": "a text string", "object": "a mapping",
             "array": "a list", "boolean": "true or false", bool: "true or false", str: "a text string",
             (int, float): "a number"}
    if isinstance(t, list):
        return " or ".join(names.get(x, str(x)) for x in t)
    return names.get(t, str(t))


def _yaml_kind(x) -> str:
    return {list: "list", str: "text string", int: "number", float: "number", bool: "boolean"}.get(type(x), type(x).__name__)


def _reject_unknown(path: Path, prefix: str, data: dict, allowed: set) -> None:
    for key in data:
        if key not in allowed:
            near = difflib.get_close_matches(str(key), sorted(allowed), n=1)
            hint = f"did you mean '{near[0]}'?" if near else f"expected one of: {', '.join(sorted(allowed))}"
            raise ConfigError(f"{path}: unknown key '{prefix}{key}'; {hint}")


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
    jaw = Jaw(jd["mount"], tuple(map(float, jd["face_size_mm"])), tuple(map(float, jd["body_size_mm"])),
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
