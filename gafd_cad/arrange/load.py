"""Data arrangement, geometry side (seed 3.1, 4.1 steps 1-2): import the STEP file in mm,
rebuild its surfaces into one valid solid, and measure it; load the work cell's obstacles.

Hands on a :class:`Part`: the healed solid (an opaque OpenCascade handle), its faces with
their 1-based ids (``S-n`` in the reports), which faces a finger can reach (the outer shell,
not internal voids), and the mass properties; and :class:`Obstacle` solids.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import GeometryError, InputError, OccError
from ..tolerances import TOL, Tolerances

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Part:
    """A workpiece ready for sampling.  Lengths in mm."""

    file: Path
    solid: object = field(repr=False)  # TopoDS_Solid
    faces: tuple = field(repr=False)  # face id i+1 is faces[i]
    reachable_face_ids: frozenset
    volume_mm3: float
    center_of_mass_mm: np.ndarray
    bbox_mm: np.ndarray  # [[xmin, ymin, zmin], [xmax, ymax, zmax]]
    area_mm2: float
    length_units: tuple[str, ...]
    solid_index: int  # 1-based among the solids of the file
    solid_count: int
    healing: tuple[str, ...]

    @property
    def size_mm(self) -> np.ndarray:
        return self.bbox_mm[1] - self.bbox_mm[0]

    @property
    def converted_from(self) -> str | None:
        """The file's length unit when it was not mm (values were converted to mm)."""
        for u in self.length_units:
            if u.upper() not in ("MILLIMETRE", "MILLIMETER", "MM"):
                return u.lower()
        return None


def check_step_file(path: Path, tol: Tolerances = TOL) -> None:
    """Cheap checks before OpenCascade sees the file; raise InputError (GeometryError for too many
    faces) with the fix."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"part file {path} does not exist; check the path")
    if path.is_dir():
        raise InputError(f"part file {path} is a folder; give a .step/.stp file")
    try:
        size = path.stat().st_size
        with path.open("rb") as fh:
            head = fh.read(4096)
            fh.seek(max(0, size - 4096))
            tail = fh.read()
    except OSError as e:
        raise InputError(f"part file {path} cannot be read ({e.strerror}); check its permissions") from None
    if size == 0:
        raise InputError(f"part file {path} is empty; export the part again as STEP")
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if not text.upper().startswith(b"ISO-10303-21"):
        raise InputError(f"part file {path} is not a STEP file (it does not start with ISO-10303-21); "
                         f"export the part as STEP AP203/AP214/AP242")
    if b"END-ISO-10303-21" not in tail.upper():
        raise InputError(f"part file {path} is truncated (no END-ISO-10303-21 at its end); copy or export it again")
    text = path.read_bytes().upper()
    if b"DATA;" not in text:
        raise InputError(f"part file {path} has no DATA section; export the part again as STEP")
    # the face entities, counted in the text: a file far beyond the limit is refused before
    # OpenCascade spends minutes reading it (the shape read is counted again below)
    faces = text.count(b"ADVANCED_FACE(") + text.count(b"FACE_SURFACE(")
    if faces > tol.max_faces:
        raise GeometryError(_too_many_faces(path, faces, tol))


def _too_many_faces(path: Path, n: int, tol: Tolerances) -> str:
    return (f"{path.name} has {n} faces, more than the {tol.max_faces} gafd-cad handles; simplify the part "
            f"(remove threads, text, small fillets) or export the one solid to grip")


def load_part(path: Path, solid: int | None = None, tol: Tolerances = TOL) -> Part:
    """Import, heal and validate one solid of a STEP file.

    ``solid`` is the 1-based solid number when the file holds several.
    """
    path = Path(path).resolve()
    check_step_file(path, tol)  # before OpenCascade loads: a wrong path is refused at once
    from ..occ import step, topo

    try:
        read = step.read_step(path)
    except OccError as e:
        raise InputError(str(e) + "; export the part again as STEP") from None
    shape = read.shape
    nfaces = topo.count(shape, "face")
    if nfaces == 0:
        raise GeometryError(f"{path.name} holds no surfaces (only {topo.kind(shape)} entities without faces); "
                            f"export the part as a solid")
    if nfaces > tol.max_faces:
        raise GeometryError(_too_many_faces(path, nfaces, tol))
    notes: list[str] = []
    solids = topo.subshapes(shape, "solid")
    if not solids:
        solids = _sew_into_solids(path, shape, tol, notes)
    count = len(solids)
    if count > 1 and solid is None:
        vols = ", ".join(f"{i + 1}: {topo.volume_props(s)[0]:.1f} mm3" for i, s in enumerate(solids[:8]))
        more = " ..." if count > 8 else ""
        raise GeometryError(f"{path.name} holds {count} solids ({vols}{more}); pick one with --solid N (1..{count})")
    index = 1 if solid is None else int(solid)
    if not 1 <= index <= count:
        raise GeometryError(f"--solid {index} is out of range: {path.name} holds {count} solid(s); use 1..{count}")
    body = solids[index - 1]
    body = _heal(body, tol, notes)
    volume, com = topo.volume_props(body)
    if volume < tol.min_volume_mm3:
        raise GeometryError(f"{path.name}: the solid has zero volume ({volume:.3g} mm3); export a closed solid")
    box = topo.bbox(body)
    diag = float(np.linalg.norm(box[1] - box[0]))
    unit_note = "" if not read.length_units else f" (file unit: {read.length_units[0].lower()})"
    if diag > tol.max_size_mm:
        raise GeometryError(f"{path.name} is {diag / 1000:.2f} m across{unit_note}, larger than any gripper's reach "
                            f"(limit {tol.max_size_mm / 1000:g} m); check the file's units")
    if diag < tol.min_size_mm:
        raise GeometryError(f"{path.name} is only {diag:.3g} mm across{unit_note}, too small to grip "
                            f"(limit {tol.min_size_mm:g} mm); check the file's units")
    faces = tuple(topo.subshapes(body, "face"))
    outer = topo.outer_shell_faces(body)
    fmap = topo.face_index_map(body)
    reachable = frozenset(fmap.FindIndex(f) for f in outer) - {0}
    if not reachable:
        reachable = frozenset(range(1, len(faces) + 1))
    if len(reachable) < len(faces):
        notes.append(f"{len(faces) - len(reachable)} face(s) bound internal voids and are not grasped")
    units = tuple(read.length_units)
    for u in units[:1]:
        if u.upper() not in ("MILLIMETRE", "MILLIMETER", "MM"):
            notes.append(f"lengths converted from {u.lower()} to mm")
    return Part(
        file=path, solid=body, faces=faces, reachable_face_ids=reachable, volume_mm3=volume,
        center_of_mass_mm=com, bbox_mm=box, area_mm2=topo.area(body), length_units=units,
        solid_index=index, solid_count=count, healing=tuple(notes),
    )


def _sew_into_solids(path: Path, shape, tol: Tolerances, notes: list[str]) -> list:
    from ..occ import heal, topo

    nfaces = topo.count(shape, "face")
    sewn, free = heal.sew(shape, tol.sew_mm)
    if free:
        # one more try with a coarser tolerance before refusing
        coarse = max(tol.sew_mm * 100, 0.05)
        sewn, free = heal.sew(shape, coarse)
        if free:
            raise GeometryError(
                f"{path.name} holds {nfaces} face(s) that do not close into a solid ({free} free edges "
                f"remain after sewing at {coarse:g} mm); close the gaps in CAD and export a solid")
        notes.append(f"sewed {nfaces} faces into a solid at {coarse:g} mm")
    else:
        notes.append(f"sewed {nfaces} faces into a solid")
    shells = topo.subshapes(sewn, "shell")
    solids = []
    for sh in shells:
        try:
            solids.append(heal.solid_from_shell(sh))
        except OccError:
            continue
    solids = [s for s in solids if abs(topo.volume_props(s)[0]) > tol.min_volume_mm3]
    if not solids:
        raise GeometryError(f"{path.name}: its faces sew into a surface that encloses no volume; export a solid")
    return solids


def _heal(body, tol: Tolerances, notes: list[str]):
    from ..occ import heal, topo

    valid_before = topo.is_valid(body)
    fixed = heal.fix(body, tol.sew_mm)
    sol = topo.subshapes(fixed, "solid")
    if len(sol) == 1:
        body = sol[0]
    body = heal.orient(body)
    n0 = topo.count(body, "face")
    unified = heal.unify(body)
    if topo.is_valid(unified) or not topo.is_valid(body):
        n1 = topo.count(unified, "face")
        if n1 < n0:
            notes.append(f"merged {n0 - n1} same-domain face(s)")
        body = heal.orient(unified)
    if not topo.is_valid(body):
        raise GeometryError("the solid is not valid even after healing (BRepCheck); repair or re-export it from CAD")
    if not valid_before:
        notes.append("repaired an invalid solid with ShapeFix")
    return body


@dataclass(frozen=True)
class Obstacle:
    """A fixture or neighbouring part the gripper must not touch, in the part's frame."""

    name: str  # obstacle_1, obstacle_2 ... in the order of the files and their solids
    solid: object = field(repr=False)  # TopoDS_Solid


def load_obstacles(paths) -> tuple[Obstacle, ...]:
    """Every solid of every ``--obstacle`` STEP file, named obstacle_1, obstacle_2 ..."""
    from ..occ import OCC_ERRORS, step, topo

    out = []
    for path in paths:
        check_step_file(Path(path))
        try:
            shape = step.read_step(Path(path)).shape
        except OCC_ERRORS as e:
            raise InputError(f"obstacle file {path}: {e}; export it again as STEP") from None
        solids = topo.subshapes(shape, "solid")
        if not solids:
            raise InputError(f"obstacle file {path} holds no solid; export the obstacle as a solid")
        out += solids
    return tuple(Obstacle(f"obstacle_{i + 1}", s) for i, s in enumerate(out))
