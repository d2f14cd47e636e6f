# Robotiq 2F-140, parallel-grip mode. Verified (Robotiq 2F-85/2F-140 e-Series manual, as
# quoted in ../shared/reference/grippers.md): stroke 140 mm total, grip force 10-125 N,
# payload 2.5 kg, mass 1025 g.
# UNVERIFIED: interface, pad size, boxes and maximum finger length (as the 2F-85).
schema_version: 1
name: Robotiq 2F-140
vendor: Robotiq
model: 2F-140
source: Robotiq 2F-85/2F-140 e-Series instruction manual (stroke, force, payload, mass)
unverified:
  - finger_interface
  - jaw.face_size_mm
  - jaw.body_size_mm
  - jaw.face_z_mm
  - housing
  - max_finger_length_mm
stroke_per_jaw_mm: 70.0
grip_force_n: {min: 10, max: 125}
max_payload_kg: 2.5
mass_kg: 1.025
max_finger_length_mm: 90        # unverified
closing_axis: [1, 0, 0]
approach_axis: [0, 0, 1]
jaw:
  mount: closing
  face_size_mm: [36, 27]        # unverified
  body_size_mm: [12, 27, 46]    # unverified
  face_z_mm: 200                # unverified
  position_closed_mm: 0.0
  position_open_mm: 70.0
finger_interface:               # unverified
  screws: {count: 2, size: M4, diameter_mm: 4.5, counterbore_diameter_mm: 8.0, counterbore_depth_mm: 4.5, spacing_mm: 20, along: approach}
  dowels: {count: 0, diameter_mm: 3.0, spacing_mm: 0}
  plate_thickness_mm: 6
housing:                        # unverified
  size_mm: [100, 62, 130]
  center_mm: [0, 0, 65]
default_finger_material: rubber
