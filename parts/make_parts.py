"""Regenerate the workpieces in parts/ with CadQuery:  python parts/make_parts.py

- ping_pong_ball.step: the seed's table-tennis ball (Fig. 3b): ITTF 40 mm ball, a hollow
  shell with a 0.4 mm wall (2.7 g in celluloid; about 2.1 g in ABS). The inner void is a
  second shell that no finger can touch.
- emergency_lamp_cap.step: an ABS emergency-lamp cap like the seed's Fig. 3a: a thin-walled
  (2.5 mm) rounded cover, 140 x 70 x 32 mm, open underneath, with a stiffening rib cross and
  four screw bosses inside.  It is exported lying upside down on its top, opening up
  (+Z), the way such caps sit in a tray after moulding, so that gafd-cad's default
  top-down approach reaches into the cavity for the internal grasp of the seed's Fig. 7a/8.
- flange_hub.step: a pipe flange lying on its face, a d80 x 8 mm disc with four d9 bolt holes on a
  d62 circle, and a d40 hub 56 mm tall above it, a d20 bore through both (about 85 g in ABS).  Its
  centre of mass sits high in the hub, some 20 mm above the disc's mid-plane: a grasp across the
  disc's rim puts the weight's torque about the contact line on the contacts' torsional friction
  alone (issue 13's flange).
- octagon_bar.step: an octagonal bar 20 mm across flats and 16 mm long, lying on a flat: its lower
  slanted facets face the table, so fingertips that wrap them reach first-order form closure
  (--closure form).
- cube_20.step, cylinder_d30_h60.step: small parts for the tests.

All dimensions in mm.  The STEP header carries a fixed time stamp, so regenerating gives
byte-identical files.
"""

from __future__ import annotations

import sys
from pathlib import Path

import cadquery as cq

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from gafd_cad.occ.step import Component, write_step  # noqa: E402


def ping_pong_ball() -> cq.Shape:
    outer = cq.Solid.makeSphere(20.0, angleDegrees1=-90, angleDegrees2=90)
    inner = cq.Solid.makeSphere(19.6, angleDegrees1=-90, angleDegrees2=90)
    return outer.cut(inner)


def emergency_lamp_cap() -> cq.Shape:
    length, width, height, wall = 140.0, 70.0, 32.0, 2.5
    # modelled in its use orientation (open side down, z = 0 at the rim), then flipped
    body = (cq.Workplane("XY").box(length, width, height, centered=(True, True, False))
            .edges("|Z").fillet(12.0)
            .faces(">Z").edges().fillet(8.0))
    cap = body.faces("<Z").shell(-wall)
    top_inner = height - wall
    rib_h, rib_t = 6.0, 2.0
    ribs = (cq.Workplane("XY").workplane(offset=top_inner - rib_h)
            .rect(length - 2 * wall - 1.0, rib_t).extrude(rib_h)
            .union(cq.Workplane("XY").workplane(offset=top_inner - rib_h)
                   .rect(rib_t, width - 2 * wall - 1.0).extrude(rib_h)))
    boss_h, boss_d, hole_d = 14.0, 8.0, 3.0
    bx, by = length / 2 - 16.0, width / 2 - 14.0
    pts = [(bx, by), (-bx, by), (bx, -by), (-bx, -by)]
    bosses = (cq.Workplane("XY").workplane(offset=top_inner - boss_h).pushPoints(pts)
              .circle(boss_d / 2).extrude(boss_h + 0.5))
    holes = (cq.Workplane("XY").workplane(offset=top_inner - boss_h).pushPoints(pts)
             .circle(hole_d / 2).extrude(boss_h - 1.0))
    solid = cap.union(ribs).union(bosses).cut(holes)
    flipped = solid.rotate((0, 0, 0), (1, 0, 0), 180).translate((0, 0, height))
    return flipped.val()


def flange_hub() -> cq.Shape:
    disc = cq.Workplane("XY").circle(40.0).extrude(8.0)
    hub = cq.Workplane("XY").workplane(offset=8.0).circle(20.0).extrude(56.0)
    holes = cq.Workplane("XY").polarArray(31.0, 45.0, 360.0, 4).circle(4.5).extrude(8.0)
    bore = cq.Workplane("XY").circle(10.0).extrude(64.0)
    body = disc.union(hub).cut(holes).cut(bore).faces(">Z").edges().chamfer(1.0)
    return body.val()


def octagon_bar() -> cq.Shape:
    import math

    bar = (cq.Workplane("XZ").polygon(8, 20.0 / math.cos(math.pi / 8)).extrude(-8.0, both=True)
           .rotate((0, 0, 0), (0, 1, 0), 22.5).translate((0, 0, 10.0)))
    return bar.val()


def cube_20() -> cq.Shape:
    return cq.Solid.makeBox(20, 20, 20, pnt=cq.Vector(-10, -10, 0))


def cylinder_d30_h60() -> cq.Shape:
    return cq.Solid.makeCylinder(15.0, 60.0)


PARTS = {
    "ping_pong_ball": ping_pong_ball,
    "emergency_lamp_cap": emergency_lamp_cap,
    "flange_hub": flange_hub,
    "octagon_bar": octagon_bar,
    "cube_20": cube_20,
    "cylinder_d30_h60": cylinder_d30_h60,
}


def main() -> None:
    for name, make in PARTS.items():
        shape = make()
        if not shape.isValid():
            raise SystemExit(f"{name}: CadQuery produced an invalid solid")
        path = HERE / f"{name}.step"
        write_step([Component(name, shape.wrapped, (0.85, 0.85, 0.8))], path, description=f"gafd-cad test part {name}")
        print(f"{path.name}: volume {shape.Volume():.2f} mm3")


if __name__ == "__main__":
    main()
