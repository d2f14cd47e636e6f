"""YAML reading for every file a user edits (gripper templates, materials, params.yaml):
a safe loader that also refuses duplicate keys, and one-line errors naming the file, the key
and what was expected."""

from __future__ import annotations

import difflib
from pathlib import Path

import yaml

from ..errors import ConfigError


def templates_dir() -> Path:
    """The folder holding ``materials.yaml``, ``gripper.schema.json`` and ``grippers/``."""
    here = Path(__file__).resolve().parent.parent
    for candidate in (here / "templates", here.parent / "templates"):
        if (candidate / "materials.yaml").is_file():
            return candidate
    raise ConfigError("gafd-cad's templates folder is missing; reinstall gafd-cad")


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


def typename(t) -> str:
    names = {"number": "a number", "integer": "an integer", "string": "a text string", "object": "a mapping",
             "array": "a list", "boolean": "true or false", bool: "true or false", str: "a text string",
             (int, float): "a number"}
    if isinstance(t, list):
        return " or ".join(names.get(x, str(x)) for x in t)
    return names.get(t, str(t))


def yaml_kind(x) -> str:
    return {list: "list", str: "text string", int: "number", float: "number", bool: "boolean"}.get(type(x), type(x).__name__)


def reject_unknown(path: Path, prefix: str, data: dict, allowed: set) -> None:
    for key in data:
        if key not in allowed:
            near = difflib.get_close_matches(str(key), sorted(allowed), n=1)
            hint = f"did you mean '{near[0]}'?" if near else f"expected one of: {', '.join(sorted(allowed))}"
            raise ConfigError(f"{path}: unknown key '{prefix}{key}'; {hint}")


