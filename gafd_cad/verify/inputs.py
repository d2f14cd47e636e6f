"""What the verification stage needs of a design, in one record: the part's solid and its mass
properties (OpenCascade's, not the mesh's), the fingers' solids and tips, the gripper's boxes,
jaw positions and standoff, the table, the contact model and the grip forces; all in the grasp
frame C at the grasp pose, mm.  Built from a design in the run, or from a finished output
folder (``gafd-cad verify OUT``)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..design.finger import FingerParams, TipParams
from ..design.jaws import Box, gripper_boxes
from ..errors import ConfigError, InputError, OccError
from ..kinds import GraspType


@dataclass(frozen=True, eq=False)
class SimFinger:
    name: str
    jaw: int  # 1 at -x, 2 at +x
    solid: object = field(repr=False)  # TopoDS_Solid in C
    tips: tuple[TipParams, ...] = ()
    mass_kg: float = 0.0
    plate: tuple = ()  # (lo, hi) of its mounting plate, C


@dataclass(frozen=True, eq=False)
class SimInputs:
    part_solid: object = field(repr=False)  # TopoDS_Solid in C (the outer shell: voids are never touched)
    mass_kg: float = 0.0
    com_C: np.ndarray = None
    inertia_C_kg_m2: np.ndarray = None  # (3, 3) about the centre of mass, C axes
    fingers: tuple[SimFinger, ...] = ()
    boxes: tuple[Box, ...] = ()  # housing, jaw_1, jaw_2 at the grasp pose
    grasp_type: GraspType = GraspType.EXTERNAL
    jaw_grasp_mm: float = 0.0
    jaw_approach_mm: float = 0.0
    jaw_closed_mm: float = 0.0
    jaw_open_mm: float = 0.0
    standoff_mm: float = 0.0  # the flange's height above C's origin
    table_z_C: float = 0.0
    approach_lift_mm: float = 0.0  # where the clash check's approach starts
    contacts_C: np.ndarray = None  # (k, 3) the designed contacts
    mu: float = 0.5
    torsion_lever_mm: float = 0.0
    grip_force_min_n: float = 0.0  # the template's smallest setting
    grip_force_max_n: float = 0.0
    payload_force_n: float = 0.0  # what the payload check asks for
    normals_C: np.ndarray | None = None  # (k, 3) outward normals at contacts_C
    contact_jaws: tuple[int, ...] | None = None  # the jaw pressing each of contacts_C
    contact_model: str = "soft_finger"
    cone_edges: int = 8
    position_error_mm: float = 1.0  # --position-error of the design (the lead-in chamfers)
    torque_length_mm: float = 1.0  # L of the grasp model: torques as multiples use it
    gripper_name: str = ""
    max_payload_kg: float = float("inf")  # the gripper's rated payload
    jaw_arc: tuple[float, float, float] | None = None  # a linkage's face path: (centre position, height, radius) mm
    fixture: bool = False  # --fixture: a fixture keeps the part still until the fingers close

    def jaw_range(self, jaw: int) -> tuple[float, float]:
        """The slide joint's range (mm): 0 at the grasp pose, positive towards the open end."""
        return self.jaw_closed_mm - self.jaw_grasp_mm, self.jaw_open_mm - self.jaw_grasp_mm

    @property
    def weight_n(self) -> float:
        return self.mass_kg * 9.81

    @property
    def grooved(self) -> bool:
        """Whether a fingertip has a V-groove (--tip-style vee): see SimSettings.tips_as."""
        return any(t.vee_deg > 0 for f in self.fingers for t in f.tips)


def mass_properties(solid, density_g_cm3: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass (kg), centre of mass (mm) and inertia about it (kg m^2) of a solid, by OpenCascade."""
    from ..occ import topo

    vol, com = topo.volume_props(solid)
    rho = density_g_cm3 * 1e-6  # kg / mm^3
    return vol * rho, com, topo.inertia(solid) * rho * 1e-6


def _outer(solid):
    """The solid bounded by its outer shell (internal voids filled: nothing touches them)."""
    from ..occ import heal

    return heal.outer_solid(solid)


def as_shipped(solid_C, frame_C):
    """A finger as its STEP file gives it back (``gafd-cad verify OUT`` reads that file): written in
    its mounting frame and read again.  STEP keeps B-spline poles to about 1e-7 mm, which moved a
    face's area by 1e-5 of it on the corpus ring's pad finger: enough that the design run's
    verification and a later ``gafd-cad verify`` of its folder built different collision geometry
    and shared no cached pick (the second took 81 % of the first's time)."""
    import tempfile

    from ..occ import step, topo, transform

    local = transform.into_frame(solid_C, frame_C)
    with tempfile.TemporaryDirectory(prefix="gafd-finger-") as d:
        path = Path(d) / "finger.step"
        step.write_step([step.Component("finger", local, (0.5, 0.5, 0.5))], path)
        solids = topo.subshapes(step.read_step(path).shape, "solid")
    if len(solids) != 1:  # gafd-cad verify of the folder would refuse that file (from_folder)
        raise OccError(f"a finger written to STEP came back as {len(solids)} solids, not one")
    return transform.transformed(solids[0], np.asarray(frame_C, float))


def from_design(arr, design, finger_density_g_cm3: float) -> SimInputs:
    """The record of a design made in this run, its fingers as their STEP files will hold them."""
    m, com, inertia = mass_properties(design.part_C, arr.part_material.density_g_cm3)
    fingers = []
    for b in design.fingers:
        solid = as_shipped(b.solid, b.params.mount_frame_C)
        fm, _, _ = mass_properties(solid, finger_density_g_cm3)
        fingers.append(SimFinger(b.params.name, b.params.jaw, solid, tuple(b.params.tips), fm,
                                 (np.asarray(b.params.plate.lo), np.asarray(b.params.plate.hi))))
    lay, g = design.layout, arr.gripper
    pl = design.payload
    return SimInputs(
        part_solid=_outer(design.part_C), mass_kg=m, com_C=com, inertia_C_kg_m2=inertia, fingers=tuple(fingers),
        boxes=tuple(lay.boxes(g)), grasp_type=design.grasp.type, jaw_grasp_mm=lay.jaw_grasp_mm,
        jaw_approach_mm=lay.jaw_approach_mm, jaw_closed_mm=g.jaw.position_closed_mm,
        jaw_open_mm=g.jaw.position_open_mm, standoff_mm=lay.standoff_mm, table_z_C=design.pose.table_z_C,
        approach_lift_mm=design.lift_mm, contacts_C=design.pose.contacts_C, mu=arr.contact.mu,
        torsion_lever_mm=arr.contact.torsion_lever_mm, grip_force_min_n=g.grip_force_min_n,
        grip_force_max_n=g.grip_force_opening_max_n if design.grasp.type == GraspType.INTERNAL else g.grip_force_max_n,
        payload_force_n=pl.required_force_n if pl else 0.0, normals_C=-design.pose.inward_C,
        contact_jaws=tuple(design.pose.jaw_of_contact), contact_model=str(arr.contact.model),
        cone_edges=arr.contact.cone_edges, position_error_mm=design.options.position_error_mm,
        torque_length_mm=arr.contact.torque_length_mm, gripper_name=g.name, max_payload_kg=g.max_payload_kg,
        fixture=bool(getattr(design.setup, "fixture", False)), jaw_arc=_arc(g))


def from_folder(out: Path) -> SimInputs:
    """The record of a finished output folder: its params.yaml, report.json, finger STEP files
    and the part file params.yaml names.  Raises InputError/ConfigError naming what is missing."""
    from ..arrange.yamlio import read_yaml

    out = Path(out)
    if not out.is_dir():
        raise InputError(f"{out} is not a folder; give the output folder of a gafd-cad design run")
    if not (out / "clash_report.json").is_file() and any(out.glob("clash_report_*.json")):  # a family's folder
        raise InputError(f"{out} holds one finger pair for several parts, which gafd-cad verify does not take yet; "
                         f"the design run verifies every part (leave out --no-verify)")
    need = ["params.yaml", "report.json", "finger_1.step", "finger_2.step", "clash_report.json"]
    missing = [n for n in need if not (out / n).is_file()]
    if missing:
        raise InputError(f"{out} holds no finished design ({', '.join(missing)} missing); run gafd-cad on the part "
                         f"first, or give the folder it wrote")
    doc = read_yaml(out / "params.yaml", "finger parameters")
    try:
        return _from_files(out, doc)
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as e:
        raise ConfigError(f"{out}: the design's files do not fit together ({e.__class__.__name__}: {e}); "
                          f"design the part again") from None
    except OSError as e:
        raise InputError(f"{out}: {e.filename or 'a design file'} cannot be read ({e.strerror}); check its "
                         f"permissions") from None


def _from_files(out: Path, doc: dict) -> SimInputs:
    from ..arrange.gripper import load_gripper
    from ..arrange.load import load_part
    from ..arrange.materials import load_materials
    from ..errors import GafdError
    from ..occ import step, topo, transform

    rep = json.loads((out / "report.json").read_text())
    clash = json.loads((out / "clash_report.json").read_text())
    fingers_p = [FingerParams.from_dict(f) for f in doc["fingers"]]
    R, origin = np.array(doc["pose"]["rotation_C_to_W"], float), np.array(doc["pose"]["origin_W_mm"], float)
    lay = doc["layout"]
    part_file, solid_index = Path(doc["part"]["file"]), int(doc["part"].get("solid", 1))
    finger_material = str(doc["finger_material"])
    c, pl = rep["contact"], rep.get("payload") or {}
    g = load_gripper(doc["gripper"]["file"])
    mats = load_materials()
    part = load_part(part_file, solid=solid_index)
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = R, origin
    part_C = transform.transformed(part.solid, np.linalg.inv(M))
    pm, com, inertia = mass_properties(part_C, mats.get(rep["part"]["material"], "part").density_g_cm3)
    density = mats.get(finger_material, "finger").density_g_cm3
    fingers = []
    for f in fingers_p:
        try:
            solids = topo.subshapes(step.read_step(out / f"{f.name}.step").shape, "solid")
        except GafdError as e:
            raise ConfigError(f"{out / f.name}.step cannot be read as a finger ({e}); rebuild it with gafd-cad "
                              f"rebuild params.yaml") from None
        if len(solids) != 1:
            raise InputError(f"{out / f.name}.step holds {len(solids)} solids, not one finger; rebuild it "
                             f"with gafd-cad rebuild params.yaml")
        solid = transform.transformed(solids[0], np.asarray(f.mount_frame_C, float))
        fingers.append(SimFinger(f.name, f.jaw, solid, tuple(f.tips), mass_properties(solid, density)[0],
                                 (np.asarray(f.plate.lo, float), np.asarray(f.plate.hi, float))))
    gtype = GraspType(doc["grasp"]["type"])
    pose_C = np.array([t.contact for f in fingers_p for t in f.tips], float)
    jaws = tuple(f.jaw for f in fingers_p for t in f.tips)
    normals = None
    grasp_c = doc["grasp"]["contacts"]
    if all("normal" in x for x in grasp_c):  # the nearest designed contact's normal, in C
        P = (np.array([x["position_mm"] for x in grasp_c], float) - origin) @ R
        N = np.array([x["normal"] for x in grasp_c], float) @ R
        normals = N[np.argmin(np.linalg.norm(pose_C[:, None] - P[None], axis=2), axis=1)]
    table_z = float(origin @ np.array(doc["pose"]["approach_from"], float) - doc["pose"]["table_height_mm"])
    return SimInputs(
        part_solid=_outer(part_C), mass_kg=pm, com_C=com, inertia_C_kg_m2=inertia, fingers=tuple(fingers),
        boxes=tuple(gripper_boxes(g, lay["jaw_grasp_mm"], lay["standoff_mm"])), grasp_type=gtype,
        jaw_grasp_mm=lay["jaw_grasp_mm"], jaw_approach_mm=lay["jaw_approach_mm"],
        jaw_closed_mm=g.jaw.position_closed_mm, jaw_open_mm=g.jaw.position_open_mm, standoff_mm=lay["standoff_mm"],
        table_z_C=table_z, approach_lift_mm=float(clash["motion"]["approach_lift_mm"]), contacts_C=pose_C,
        mu=float(c["mu"]), torsion_lever_mm=float(c["torsion_lever_mm"]), grip_force_min_n=g.grip_force_min_n,
        grip_force_max_n=g.grip_force_opening_max_n if gtype == GraspType.INTERNAL else g.grip_force_max_n,
        payload_force_n=float(pl.get("required_force_n", 0.0)), normals_C=normals, contact_jaws=jaws,
        contact_model=str(c["model"]), cone_edges=int(c.get("cone_edges", 8)),
        position_error_mm=float(doc["options"]["position_error_mm"]), torque_length_mm=float(c["torque_length_mm"]),
        gripper_name=g.name, max_payload_kg=g.max_payload_kg, fixture=bool(doc["pose"].get("fixture", False)),
        jaw_arc=_arc(g))


def _arc(g) -> tuple[float, float, float] | None:
    j = g.jaw
    return (*map(float, j.arc_centre_mm), float(j.arc_radius_mm)) if j.path == "arc" else None
