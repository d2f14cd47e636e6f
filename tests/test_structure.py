"""The layout of the package follows the data: one folder a stage, no stage importing a later
one, no import circle, only ``occ`` importing OpenCascade, small modules, and OpenCascade left
unloaded until the input has been checked."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

PKG = ROOT / "gafd_cad"
#: the stages in the order the data flows; a stage may import the ones before it and the base
STAGES = ["arrange", "grasp", "design", "verify", "output"]
#: top-level modules every stage may use
BASE = {"errors", "tolerances", "kinds", "options", "vec", "meshquery", "occ", "png", "__init__"}
#: the orchestration on top, which may import everything
# search: design runs over directions, grippers; batch: a catalogue of parts, one process each;
# serve: the web page, its jobs run as batch parts
TOP = {"cli", "cliargs", "pipeline", "optcheck", "family", "search", "supervise", "__main__", "batch", "serve"}
MAX_LINES = 400


def modules() -> dict[str, Path]:
    return {".".join(p.relative_to(ROOT).with_suffix("").parts): p for p in sorted(PKG.rglob("*.py"))}


def imports_of(name: str, path: Path) -> set[str]:
    """Every gafd_cad module ``name`` imports, at the top or inside a function."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("gafd_cad"):
                out.add(target)
                out.update(f"{target}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("gafd_cad"))
    known = set(modules())
    resolved = set()
    for t in out:
        while t and t not in known and f"{t}.__init__" not in known:
            t = t.rsplit(".", 1)[0] if "." in t else ""
        if t and t != name:
            resolved.add(t)
    return resolved


def stage_of(name: str) -> str:
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_every_module_has_a_place():
    for name in modules():
        s = stage_of(name)
        assert s in STAGES or s in BASE or s in TOP, f"{name} is in no stage folder"


def test_no_stage_imports_a_later_one():
    bad = []
    for name, path in modules().items():
        s = stage_of(name)
        if s not in STAGES:
            continue
        for t in imports_of(name, path):
            ts = stage_of(t)
            if ts in TOP:
                bad.append(f"{name} -> {t} (the orchestration)")
            elif ts in STAGES and STAGES.index(ts) > STAGES.index(s):
                bad.append(f"{name} -> {t}")
    for name, path in modules().items():  # the base never reaches into a stage
        if stage_of(name) in BASE and stage_of(name) != "occ" and name != "gafd_cad.__init__":
            bad += [f"{name} -> {t}" for t in imports_of(name, path) if stage_of(t) in STAGES or stage_of(t) in TOP]
    assert not bad, bad


def test_no_import_circle():
    graph = {name: imports_of(name, path) for name, path in modules().items()}
    # a package's __init__ importing its own modules is how Python builds a package, not a circle
    for name in graph:
        pkg = name.rsplit(".", 1)[0]
        graph[name] = {t for t in graph[name] if not (t == f"{pkg}.__init__" or t == pkg)}
    state: dict[str, int] = {}
    cycle: list[str] = []

    def visit(n, stack):
        state[n] = 1
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                cycle.extend(stack[stack.index(m):] + [m])
                return True
            if state.get(m) is None and visit(m, stack + [m]):
                return True
        state[n] = 2
        return False

    for n in sorted(graph):
        if state.get(n) is None and visit(n, [n]):
            break
    assert not cycle, " -> ".join(cycle)


def test_only_occ_imports_opencascade():
    for name, path in modules().items():
        if name.startswith("gafd_cad.occ"):
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            mods = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            assert not any(m.split(".")[0] in ("OCP", "cadquery") for m in mods), f"{name} imports {mods}"


def test_no_module_over_400_lines():
    long = {name: n for name, path in modules().items() if (n := len(path.read_text().splitlines())) > MAX_LINES}
    assert not long, long


@pytest.mark.parametrize("args", [["nope.step"], ["--points", "many", "x.step"], ["x.step", "no_such_gripper"]])
def test_bad_input_is_refused_before_opencascade_loads(tmp_path, args):
    code = ("import sys\nfrom gafd_cad import cli\nrc = cli.main(sys.argv[1:])\n"
            "print('OCP' in sys.modules, 'vtk' in sys.modules, rc)\n")
    r = subprocess.run([sys.executable, "-c", code, *args, "-o", str(tmp_path / "o")], capture_output=True, text=True,
                       cwd=tmp_path, timeout=120)
    ocp, vtk, rc = r.stdout.split()
    assert rc in ("2", "3", "5") and ocp == "False" and vtk == "False", (r.stdout, r.stderr)
