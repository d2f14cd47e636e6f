"""The MuJoCo scene of a design, from the design's own data.

The jaws are coupled as the gripper's mechanism couples them (an equality: both open by the
same amount), each driven by a servo capped at the grip force, so each finger presses with it.

World frame: the grasp frame C turned so that z points up (x the closing axis, z = -C's z,
the approach coming down), metres.  The part is a free body with OpenCascade's mass, centre
of mass and inertia, resting on the table; the two fingers sit on slide joints of their jaws
along the closing axis, each driven by a force-limited position servo (the force is steady
once the jaw is blocked, as on the real gripper); the hand (housing and jaws) moves on six
joints whose states the trial prescribes every step.  Every setting is in :class:`SimSettings`.
"""

from __future__ import annotations

import io
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .inputs import SimInputs
from .pieces import TIPS_AS, Body, HField

#: C (mm) -> world (m): x stays, y and z turn over (a half turn about x)
FLIP = np.diag([1.0, -1.0, -1.0])
MM = 1e-3


@dataclass(frozen=True)
class SimSettings:
    """The physics and the motion of a trial (SI units)."""

    timestep_s: float = 0.0005
    integrator: str = "implicitfast"
    cone: str = "elliptic"
    impratio: float = 10.0
    noslip_iterations: int = 3  # MuJoCo's docs: 1-3 usually suffice; 20 gave the same slips
    solver_iterations: int = 100
    solref: tuple[float, float] = (0.001, 1.0)  # contact time constant >= 2 timesteps, critical damping
    solimp: tuple[float, float, float] = (0.99, 0.999, 0.0005)  # width 0.5 mm
    #: MuJoCo's native CCD (GJK/EPA, several contacts a pair); None: on unless the tips are height
    #: fields (MuJoCo 4.0.1's native CCD returns no contacts between mesh and hfield geoms: libccd)
    native_ccd: bool | None = None
    table_mu: float = 0.5
    #: the table's rolling friction (m): a part resting on one point does not drift before closing
    table_rolling_m: float = 0.001
    jaw_speed_m_s: float = 0.15  # the servo's target moves at this speed (the real jaws: 20-150 mm/s)
    servo_full_force_error_m: float = 0.002  # the servo saturates at the grip force past this error
    jaw_damping_ratio: float = 0.7
    jaw_mass_kg: float = 0.05  # the jaw carriage behind each finger
    hand_armature: float = 100.0  # the prescribed hand does not yield to contact forces within a step
    approach_speed_m_s: float = 0.1
    approach_clearance_m: float = 0.005  # above the clash check's start of the approach
    settle_s: float = 0.1
    close_settle_s: float = 0.25
    lift_m: float = 0.1
    lift_speed_m_s: float = 0.3
    hold_s: float = 0.5
    shake_g: float = 2.0  # linear shake: peak acceleration along each hand axis
    shake_hz: float = 4.0
    rotary_deg: float = 10.0  # rotary shake: amplitude about each hand axis, through the flange
    rotary_hz: float = 3.0
    shake_periods: int = 1  # per axis, under a Hann window (smooth start and end), scaled to the peak
    #: a fingertip as exact convex cells ("cells"), as its height field: MuJoCo's hfield
    #: ("hfield"), one convex column per grid cell ("columns"), or "auto": cells for a design with
    #: V-grooved tips (the flanks rise round the part, so MuJoCo tests every prism of a field under
    #: a part cell: 94 s a pick of the ball), height fields otherwise (see :meth:`resolved`)
    tips_as: str = "auto"
    #: MuJoCo's per-model arena: a part resting on many cells makes many contacts, and a wrapped
    #: (--closure form) fingertip many more; MuJoCo 4.0.1 crashes once they overflow it
    arena_mb: float = 256
    #: with ``tips_as="auto"``: a height-field pick whose contacts pass this many stops there and counts
    #: as overflowed, so the stage simulates the tips as cells (see :meth:`resolved`). Each step's cost
    #: grows with the contacts' square: on the corpus ring a displaced pick's tips made 1,337 contacts
    #: in the shake, 0.16 s a step, and ran 10 minutes before they filled the 256 MB arena; the lamp
    #: cap's nominal pick peaks at 260. None: no budget (the arena's own limit only)
    contact_budget: int | None = 1000
    #: the timestep for a design with V-grooved tips (None: ``timestep_s`` there too). A round part
    #: held on the groove's lines of contact turns about its axis in the hand by an integration
    #: drift that shrinks with the step (the corpus bolt in grooves, 12 picks: all slipped, 3.2 to 13 deg,
    #: at 0.5 ms; 11 slipped, 3.8 to 7.7 deg, at 0.25 ms; one slipped, 3.5 deg, the rest 1.0 to 2.8, at
    #: 0.125 ms), where imprint tips agree at 0.5 and 0.125 ms (the corpus rod: 14/20 both)
    groove_timestep_s: float | None = 0.000125

    @classmethod
    def of(cls, tips_as: str = "auto", timestep_ms: float | None = None) -> "SimSettings":
        """The default settings with the command line's tips and timestep (None: 0.5 ms, and
        ``groove_timestep_s`` for grooved tips; the contacts' time constant at 2 timesteps, the
        least MuJoCo's docs allow)."""
        if timestep_ms is None:
            return cls(tips_as=tips_as)
        return cls(tips_as=tips_as, timestep_s=timestep_ms * 1e-3, solref=(2 * timestep_ms * 1e-3, 1.0),
                   groove_timestep_s=None)

    def resolved(self, grooved: bool) -> "SimSettings":
        """These settings for a design (``grooved``: with V-grooved tips): ``tips_as="auto"`` made
        "cells" for grooved tips, else "hfield" with the contact budget (which only the stage's
        switch to cells uses: a user's own choice of tips runs without it); the grooves' timestep taken."""
        s = replace(self, contact_budget=None) if self.tips_as != "auto" or grooved else self
        s = s if s.tips_as != "auto" else replace(s, tips_as="cells" if grooved else "hfield")
        g = s.groove_timestep_s
        if grooved and g:
            s = replace(s, timestep_s=g, solref=(2 * g, s.solref[1]))
        return replace(s, groove_timestep_s=None)

    def halved(self) -> "SimSettings":
        """The same model integrated twice finer: half the timestep and half the contacts' time
        constant (which MuJoCo wants at 2 timesteps at least)."""
        return replace(self, timestep_s=self.timestep_s / 2, solref=(self.solref[0] / 2, self.solref[1]))

    @property
    def ccd_native(self) -> bool:
        return self.native_ccd if self.native_ccd is not None else self.tips_as != "hfield"

    def to_dict(self) -> dict:
        return asdict(self)


def _c2w(p_mm: np.ndarray) -> np.ndarray:
    return (np.asarray(p_mm, float) @ FLIP.T) * MM


def _fmt(v) -> str:
    return " ".join(f"{x:.9g}" for x in np.ravel(v))


#: MuJoCo refuses a mesh of less volume ("mesh volume is too small"); such a sliver holds nothing
MIN_PIECE_MM3 = 1e-3


def _solid_piece(P_mm: np.ndarray) -> bool:
    """A convex piece MuJoCo can take: a hull of some volume (not flat, not a sliver)."""
    try:
        return len(P_mm) >= 4 and ConvexHull(P_mm).volume >= MIN_PIECE_MM3
    except QhullError:
        return False


def _stl(vertices_m: np.ndarray) -> bytes:
    """A binary STL of a convex piece's hull, facets oriented outwards."""
    h = ConvexHull(vertices_m)
    tri = vertices_m[h.simplices]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    flip = np.einsum("ij,ij->i", n, h.equations[:, :3]) < 0
    tri[flip] = tri[flip][:, [0, 2, 1]]
    return _stl_triangles(tri)


def _visual(solid, name: str, assets: dict, mesh_xml: list, cls: str) -> str:
    """A solid's tessellation as a geom that is seen and never collides (the collision pieces are
    in group 3, hidden by the viewer's default)."""
    from ..occ import mesh

    V, F = mesh.shape_mesh(solid, 0.1)
    flipped = np.asarray(V, float) @ FLIP.T * MM  # a half turn keeps the facets' orientation
    assets[f"meshes/{name}.stl"] = _stl_triangles(flipped[np.asarray(F)])
    mesh_xml.append(f'<mesh name="{name}" file="meshes/{name}.stl"/>')
    return f'<geom name="{name}" class="{cls}_visual" type="mesh" mesh="{name}"/>'


def _stl_triangles(tri: np.ndarray) -> bytes:
    tri = np.asarray(tri, float)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    rec = np.zeros(len(tri), dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    rec["n"], rec["v"] = n, tri
    buf = io.BytesIO()
    buf.write(b"gafd-cad convex piece".ljust(80, b" "))
    buf.write(np.uint32(len(tri)).tobytes())
    buf.write(rec.tobytes())
    return buf.getvalue()


@dataclass(frozen=True)
class Scene:
    """The MJCF text and the mesh files it names (``meshes/...``)."""

    xml: str
    assets: dict  # file name -> bytes
    geoms: dict  # body name -> geom names (part, finger_1, finger_2 ...)

    def model(self):
        import mujoco

        return mujoco.MjModel.from_xml_string(self.xml, self.assets)

    def write(self, folder) -> None:
        from pathlib import Path

        folder = Path(folder)
        (folder / "meshes").mkdir(parents=True, exist_ok=True)
        for name, data in self.assets.items():
            (folder / name).write_bytes(data)
        (folder / "scene.xml").write_text(self.xml)


def build(inp: SimInputs, part: Body, fingers: list[Body], s: SimSettings, grip_force_n: float) -> Scene:
    """The scene of one design, the fingers at the grasp pose (their joints at 0)."""
    if s.tips_as not in TIPS_AS:
        raise ValueError(f"tips_as {s.tips_as!r}: resolve 'auto' first (SimSettings.resolved)")
    assets, geoms = {}, {}
    mesh_xml, hfield_xml = [], []

    def convex(body: Body, cls: str) -> list[str]:
        out = []
        kept = [P for P in body.pieces if _solid_piece(P)]
        for i, P in enumerate(kept):
            name = f"{body.name}_{i:03d}"
            assets[f"meshes/{name}.stl"] = _stl(_c2w(P))
            mesh_xml.append(f'<mesh name="{name}" file="meshes/{name}.stl"/>')
            out.append(f'<geom name="{name}" class="{cls}" type="mesh" mesh="{name}"/>')
        geoms.setdefault(body.name, []).extend(f"{body.name}_{i:03d}" for i in range(len(kept)))
        for j, h in enumerate(body.hfields):
            if s.tips_as == "hfield":
                out.append(_hfield(body.name, j, h, hfield_xml, cls))
                geoms[body.name].append(f"{body.name}_hf{j}")
                continue
            for c, P in enumerate(_columns(h)):
                name = f"{body.name}_t{j}_{c:03d}"
                assets[f"meshes/{name}.stl"] = _stl(_c2w(P))
                mesh_xml.append(f'<mesh name="{name}" file="meshes/{name}.stl"/>')
                out.append(f'<geom name="{name}" class="{cls}" type="mesh" mesh="{name}"/>')
                geoms[body.name].append(name)
        return out

    part_geoms = convex(part, "part") + [_visual(inp.part_solid, "part_visual", assets, mesh_xml, "part")]
    if part.support is not None:  # the part on the table: its hull, colliding with the table only
        assets["meshes/part_support.stl"] = _stl(_c2w(part.support))
        mesh_xml.append('<mesh name="part_support" file="meshes/part_support.stl"/>')
        part_geoms.append('<geom name="part_support" class="support" type="mesh" mesh="part_support"/>')
    com = _c2w(inp.com_C)
    I = FLIP @ inp.inertia_C_kg_m2 @ FLIP.T
    inertial = (f'<inertial pos="{_fmt(com)}" mass="{inp.mass_kg:.9g}" '
                f'fullinertia="{_fmt([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}"/>')
    table_top = -inp.table_z_C * MM
    finger_xml, actuators, equalities = [], [], []
    kp = grip_force_n / s.servo_full_force_error_m
    for body, fin in zip(fingers, inp.fingers):
        jm = s.jaw_mass_kg + fin.mass_kg
        kv = 2 * s.jaw_damping_ratio * np.sqrt(kp * jm)  # about critically damped on the jaw's mass
        actuators.append(f'<position name="jaw{fin.jaw}" joint="jaw{fin.jaw}" kp="{kp:.9g}" kv="{kv:.9g}" '
                         f'forcelimited="true" forcerange="{-grip_force_n:.9g} {grip_force_n:.9g}"/>')
        axis = "-1 0 0" if fin.jaw == 1 else "1 0 0"
        lo, hi = inp.jaw_range(fin.jaw)
        box = next(b for b in inp.boxes if b.name == f"jaw_{fin.jaw}")
        jaw_geom = _gripper_geom(box, assets, mesh_xml)
        arc = ""
        if inp.jaw_arc is not None:  # the linkage: the face rises or falls along the approach as the jaw moves
            arc = f'<joint name="jaw{fin.jaw}_z" type="slide" axis="0 0 1"/>'
            equalities.append(f'<joint name="arc{fin.jaw}" joint1="jaw{fin.jaw}_z" joint2="jaw{fin.jaw}" '
                              f'polycoef="{_fmt(arc_poly(inp, lo, hi))}" solref="{s.solref[0]:g} 1"/>')
        finger_xml.append(
            f'<body name="jaw{fin.jaw}" gravcomp="1">'
            f'<joint name="jaw{fin.jaw}" type="slide" axis="{axis}" range="{lo * MM:.9g} {hi * MM:.9g}"/>{arc}'
            f'<inertial pos="0 0 0" mass="{jm:.6g}" diaginertia="1e-5 1e-5 1e-5"/>'
            f'{jaw_geom}{"".join(convex(body, "finger"))}'
            f'{_visual(fin.solid, f"{fin.name}_visual", assets, mesh_xml, "finger")}</body>')
    housing = next(b for b in inp.boxes if b.name == "housing")
    housing_geom = _gripper_geom(housing, assets, mesh_xml)
    flange = np.array([0.0, 0.0, inp.standoff_mm * MM])
    hand_joints = "".join(
        f'<body name="hand_{n}" gravcomp="1"><inertial pos="0 0 0" mass="0.1" diaginertia="1e-4 1e-4 1e-4"/>'
        f'<joint name="hand_{n}" type="{t}" axis="{a}" pos="{_fmt(flange)}" armature="{s.hand_armature:g}"/>'
        for n, t, a in (("x", "slide", "1 0 0"), ("y", "slide", "0 1 0"), ("z", "slide", "0 0 1"),
                        ("rx", "hinge", "1 0 0"), ("ry", "hinge", "0 1 0"), ("rz", "hinge", "0 0 1")))
    r = s.solref
    if inp.fixture:  # a weld to the world, switched on where each trial puts the part, off once the fingers close
        equalities.append(f'<weld name="fixture" body1="world" body2="part" active="false" solref="{r[0]:g} 1"/>')
    xml = f"""<mujoco model="gafd-cad verification">
  <compiler angle="radian" autolimits="true"/>
  <size memory="{round(s.arena_mb * 1024)}K"/>
  <option timestep="{s.timestep_s:g}" integrator="{s.integrator}" cone="{s.cone}" impratio="{s.impratio:g}"
          noslip_iterations="{s.noslip_iterations}" iterations="{s.solver_iterations}">
    <flag nativeccd="{'enable' if s.ccd_native else 'disable'}"/>
  </option>
  <default>
    <geom solref="{r[0]:g} {r[1]:g}" solimp="{_fmt(s.solimp)}" density="0"/>
    <default class="support"><geom rgba="0.95 0.62 0.2 0.3" contype="2" conaffinity="2" group="3"/></default>
    <default class="part_visual"><geom rgba="0.95 0.62 0.2 1" contype="0" conaffinity="0" group="1"/></default>
    <default class="finger_visual"><geom rgba="0.2 0.45 0.8 1" contype="0" conaffinity="0" group="1"/></default>
    <default class="part"><geom rgba="0.95 0.62 0.2 0.5" group="3" contype="1" conaffinity="1" friction="{inp.mu:g} {inp.mu * inp.torsion_lever_mm * MM:.6g} 0"/></default>
    <default class="finger"><geom rgba="0.2 0.45 0.8 0.5" group="3" priority="1" condim="{4 if inp.torsion_lever_mm > 0 else 3}"
      friction="{inp.mu:g} {inp.mu * inp.torsion_lever_mm * MM:.6g} 0"/></default>
    <default class="hand"><geom rgba="0.5 0.5 0.55 0.4" friction="{inp.mu:g} 0 0"/></default>
  </default>
  <asset>
    {"".join(mesh_xml)}
    {"".join(hfield_xml)}
  </asset>
  <worldbody>
    <light pos="0 0 1" dir="0 0 -1"/>
    <geom name="table" type="box" size="1 1 0.01" pos="0 0 {table_top - 0.01:.9g}" rgba="0.8 0.8 0.8 1" priority="2"
          contype="2" conaffinity="2"
          condim="6" friction="{s.table_mu:g} {s.table_rolling_m:g} {s.table_rolling_m:g}"/>
    <body name="part"><freejoint name="part"/>{inertial}{"".join(part_geoms)}</body>
    {hand_joints}
      <body name="hand">{housing_geom}{"".join(finger_xml)}</body>
    {"</body>" * 6}
  </worldbody>
  <contact><exclude body1="hand" body2="jaw1"/><exclude body1="hand" body2="jaw2"/></contact>
  <equality><joint name="coupling" joint1="jaw1" joint2="jaw2" polycoef="0 1 0 0 0" solref="{r[0]:g} 1"/>{"".join(equalities)}</equality>
  <actuator>{"".join(actuators)}</actuator>
</mujoco>
"""
    return Scene(xml, assets, geoms)


def arc_poly(inp, lo_mm: float, hi_mm: float) -> np.ndarray:
    """Quartic coefficients (a0..a4, m) of the face's world-z displacement against the jaw joint
    (m, 0 at the grasp pose, positive opening) for a linkage's arc: the equality that drives the
    jaw's z joint."""
    xc, zc, R = inp.jaw_arc

    def face_z(s_mm):
        return zc + np.sqrt(np.maximum(R * R - (s_mm - xc) ** 2, 0.0))
    q = np.linspace(lo_mm, hi_mm, 81)
    dz = -(face_z(inp.jaw_grasp_mm + q) - face_z(inp.jaw_grasp_mm)) * MM  # C's z is down in the world
    c = np.polyfit(q * MM, dz, 4)[::-1]
    c[0] = 0.0  # the grasp pose is the reference
    return c


def _gripper_geom(box, assets: dict, mesh_xml: list) -> str:
    """The housing or a jaw: its box, or the convex hull of its vendor mesh (MuJoCo collides a mesh
    geom as its hull)."""
    mesh = box.mesh_C()
    if mesh is None:
        return _box(box.name, box.lo, box.hi, "hand")
    assets[f"meshes/{box.name}.stl"] = _stl(_c2w(mesh[0]))
    mesh_xml.append(f'<mesh name="{box.name}" file="meshes/{box.name}.stl"/>')
    return f'<geom name="{box.name}" class="hand" type="mesh" mesh="{box.name}"/>'


def _box(name: str, lo_C, hi_C, cls: str) -> str:
    a, b = _c2w(lo_C), _c2w(hi_C)
    c, half = (a + b) / 2, np.abs(b - a) / 2
    return f'<geom name="{name}" class="{cls}" type="box" pos="{_fmt(c)}" size="{_fmt(half)}"/>'


def _hfield(body: str, j: int, h: HField, out: list, cls: str) -> str:
    """An hfield asset and its geom: MuJoCo scales the elevations to [0, 1] of the field's
    height, so the geom sits at the lowest height and spans the range."""
    H = np.asarray(h.heights, float)
    lo, hi = float(H.min()), float(H.max())
    span = max(hi - lo, 1e-3)
    data = ((H - lo) / span)[::-1]  # MuJoCo's first row lies at +y (an image's top row), ours at -y
    name = f"{body}_hf{j}"
    base = max(h.base + lo, 0.5)
    out.append(f'<hfield name="{name}" nrow="{H.shape[0]}" ncol="{H.shape[1]}" '
               f'size="{h.half[0] * MM:.9g} {h.half[1] * MM:.9g} {span * MM:.9g} {base * MM:.9g}" '
               f'elevation="{_fmt(data)}"/>')
    R = FLIP @ h.axes  # the field's axes in the world
    pos = _c2w(h.origin + h.axes[:, 2] * lo)
    quat = _quat(R)
    return f'<geom name="{name}" class="{cls}" type="hfield" hfield="{name}" pos="{_fmt(pos)}" quat="{_fmt(quat)}"/>'


def _columns(h: HField) -> list[np.ndarray]:
    """A convex column (C, mm) per grid cell of a height field: its four corners on the surface
    and on the base plane (the hull's top is the cell's two triangles, as MuJoCo's hfield)."""
    H = np.asarray(h.heights, float)
    n_z, n_y = H.shape
    ys = np.linspace(-h.half[0], h.half[0], n_y)
    zs = np.linspace(-h.half[1], h.half[1], n_z)
    ex, ey, ez = h.axes[:, 0], h.axes[:, 1], h.axes[:, 2]
    out = []
    for i in range(n_z - 1):
        for j in range(n_y - 1):
            top = [(ys[jj], zs[ii], H[ii, jj]) for ii in (i, i + 1) for jj in (j, j + 1)]
            if max(t[2] for t in top) <= 1e-9:
                continue
            pts = [h.origin + a * ex + b * ey + c * ez for a, b, c in top]
            pts += [h.origin + a * ex + b * ey - 0.5 * ez for a, b, _ in top]
            out.append(np.array(pts))
    return out


def _quat(R: np.ndarray) -> np.ndarray:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q
