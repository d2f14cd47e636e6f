# OnRobot RG2. Verified (RG2 datasheet v1.8, as quoted in ../shared/reference/grippers.md):
# stroke 0-110 mm total, grip force 3-40 N, payload 2 kg with a force fit (5 kg form fit).
# UNVERIFIED: mass (about 0.78 kg), the fingertip interface (2 x M3 per fingertip), the
# boxes and the maximum finger length.
# Modelling note: the RG2's arms pivot, so its fingertips also move along the approach axis
# as they open (the controller's depth compensation); gafd-cad treats the jaws as translating
# along the closing axis only.
schema_version: 1
name: OnRobot RG2
vendor: OnRobot
model: RG2
source: OnRobot RG2 datasheet v1.8 (stroke, force, payload)
unverified:
  - mass_kg
  - finger_interface
  - jaw.face_size_mm
  - jaw.body_size_mm
  - jaw.face_z_mm
  - housing
  - max_finger_length_mm
stroke_per_jaw_mm: 55.0
grip_force_n: {min: 3, max: 40}
max_payload_kg: 2.0             # force fit; 5 kg applies to form fit only
mass_kg: 0.78                   # unverified
max_finger_length_mm: 60        # unverified
closing_axis: [1, 0, 0]
approach_axis: [0, 0, 1]
jaw:
  mount: closing                # fingertips bolt to the inner side of the finger ends
  face_size_mm: [30, 20]        # unverified
  body_size_mm: [10, 20, 36]    # unverified
  face_z_mm: 190                # unverified
  position_closed_mm: 0.0
  position_open_mm: 55.0
finger_interface:               # unverified: 2 x M3 per fingertip
  screws: {count: 2, size: M3, diameter_mm: 3.4, counterbore_diameter_mm: 6.5, counterbore_depth_mm: 3.5, spacing_mm: 16, along: approach}
  dowels: {count: 0, diameter_mm: 3.0, spacing_mm: 0}
  plate_thickness_mm: 5
housing:                        # unverified
  size_mm: [90, 52, 150]
  center_mm: [0, 0, 75]
default_finger_material: rubber
