# Scenario "bimanual": two grippers hold a free slab at its two ends and both move it. The
# right arm (PSM1) is autonomous; the left arm (PSM2) is always driven by the (simulated)
# surgeon. Datasets from this scenario have 5 channels (one manipulation channel per arm).
# Keys absent here take the defaults (see default.yaml).
name: bimanual                   # short name [-]
id: 7                            # scenario id in dataset records [-]
description: a free slab held at both ends, both grippers move

tissue:
  shape: box                     # box | tapered | irregular | dome
  length_m: [0.12, 0.18]         # [m]
  width_m: [0.075, 0.11]         # [m]
  thickness_m: [0.02, 0.03]      # [m]
  attachment: none               # lies free on the table

material:
  preset: 5kpa                   # in-distribution material

grasp:                           # the right arm
  mode: top_region
  region_x: [-0.8, -0.6]         # the x=-L/2 end, fraction of L/2 [-]
  region_y: [-0.5, 0.5]          # [-]

goal:
  kind: bimanual
  motion:                        # the right arm's transform
    translation_x_m: [-0.03, 0.0]   # [m]
    translation_y_m: [-0.02, 0.02]  # [m]
    translation_z_m: [0.01, 0.04]   # [m]
    rotation_rad: [0.0, 0.2]        # [rad]
  left_grasp:                    # the left arm
    mode: top_region
    region_x: [0.6, 0.8]         # the x=+L/2 end, fraction of L/2 [-]
    region_y: [-0.5, 0.5]        # [-]
  left_motion:                   # the left arm's transform
    translation_x_m: [0.0, 0.03]    # [m]
    translation_y_m: [-0.02, 0.02]  # [m]
    translation_z_m: [0.01, 0.04]   # [m]
    rotation_rad: [0.0, 0.2]        # [rad]
