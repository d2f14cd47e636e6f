# Robotiq 2F-85 (adaptive gripper, used in its parallel-grip mode: the fingertip pads stay
# parallel while the fingers close).
#
# Verified against the Robotiq 2F-85/2F-140 e-Series manual (as quoted in
# ../shared/reference/grippers.md): stroke 85 mm total, grip force 20-235 N, payload 5 kg,
# mass 925 g.
# UNVERIFIED (check the manual's drawings before you machine a finger): the fingertip pad
# interface (2 screws), the pad face size, the housing and jaw boxes, the jaw height and the
# maximum finger length. They are listed under `unverified:` and reported by gafd-cad.
schema_version: 1
name: Robotiq 2F-85
vendor: Robotiq
model: 2F-85
source: Robotiq 2F-85/2F-140 e-Series instruction manual (stroke, force, payload, mass)
unverified:
  - finger_interface
  - jaw.face_size_mm
  - jaw.body_size_mm
  - jaw.face_z_mm
  - housing
  - max_finger_length_mm
stroke_per_jaw_mm: 42.5
grip_force_n: {min: 20, max: 235}
max_payload_kg: 5.0
mass_kg: 0.925
max_finger_length_mm: 80        # unverified: longest custom fingertip we would hang on the pads
closing_axis: [1, 0, 0]
approach_axis: [0, 0, 1]
jaw:
  mount: closing                # custom fingertips replace the pads on the inner face of the distal phalanx
  face_size_mm: [36, 22]        # unverified: pad face [along approach, across]
  body_size_mm: [12, 22, 46]    # unverified: distal phalanx behind the pad
  face_z_mm: 150                # unverified: pad centre above the tool flange
  position_closed_mm: 0.0       # pads touch when closed
  position_open_mm: 42.5
finger_interface:               # unverified
  screws: {count: 2, size: M4, diameter_mm: 4.5, counterbore_diameter_mm: 8.0, counterbore_depth_mm: 4.5, spacing_mm: 20, along: approach}
  dowels: {count: 0, diameter_mm: 3.0, spacing_mm: 0}
  plate_thickness_mm: 6
housing:                        # unverified: body envelope below the fingers
  size_mm: [90, 62, 100]
  center_mm: [0, 0, 50]
default_finger_material: rubber # Robotiq's pads are rubber-like; the seed's ABS-rubber pair (mu 0.6)
