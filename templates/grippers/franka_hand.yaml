# Franka Hand (Franka Emika / Franka Robotics). Verified (product data, as quoted in
# ../shared/reference/grippers.md): 0-80 mm opening, 70 N continuous grip force.
# UNVERIFIED: 140 N peak force, mass (about 0.7 kg), the finger interface (exchangeable
# fingers, 2 screws each), the boxes and the maximum finger length. The robot's payload is
# 3 kg (arm, not the hand).
schema_version: 1
name: Franka Hand
vendor: Franka Robotics
model: Franka Hand
source: Franka Hand product data (opening, continuous force)
unverified:
  - grip_force_n.opening_max
  - mass_kg
  - finger_interface
  - jaw.face_size_mm
  - jaw.body_size_mm
  - jaw.face_z_mm
  - housing
  - max_finger_length_mm
stroke_per_jaw_mm: 40.0
grip_force_n: {min: 1, max: 70}
max_payload_kg: 3.0             # the arm's payload, hand and fingers included
mass_kg: 0.7                    # unverified
max_finger_length_mm: 70        # unverified
closing_axis: [1, 0, 0]
approach_axis: [0, 0, 1]
jaw:
  mount: approach               # fingers screw onto the carriages' front faces (unverified)
  face_size_mm: [18, 20]        # unverified
  body_size_mm: [18, 20, 12]    # unverified
  face_z_mm: 66                 # unverified
  position_closed_mm: 9.0       # unverified: carriage centre when closed
  position_open_mm: 49.0
finger_interface:               # unverified
  screws: {count: 2, size: M3, diameter_mm: 3.4, counterbore_diameter_mm: 6.5, counterbore_depth_mm: 3.5, spacing_mm: 10, along: across}
  dowels: {count: 0, diameter_mm: 3.0, spacing_mm: 0}
  plate_thickness_mm: 5
housing:                        # unverified
  size_mm: [200, 60, 54]
  center_mm: [0, 0, 27]
default_finger_material: rubber
