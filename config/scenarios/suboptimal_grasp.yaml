# Scenario "suboptimal_grasp": the default tissue and goal family, but the gripper takes hold
# at a poor point: next to the fixed end (little leverage over the free part) or on the very
# side edge (the tissue twists away). Out of distribution: DeformerNet was trained on the
# reference's grasp region. Keys absent here take the defaults (see default.yaml).
name: suboptimal_grasp           # short name [-]
id: 1                            # scenario id in dataset records [-]
description: default box and goals, grasped near the fixed end or at the side edge

tissue:
  shape: box                     # box | tapered | irregular | dome
  length_m: [0.10, 0.20]         # [m]
  width_m: [0.075, 0.13]         # [m]
  thickness_m: [0.02, 0.03]      # [m]
  attachment: edge               # the x=+L/2 end fixed

material:
  preset: 5kpa                   # the in-distribution family

grasp:
  mode: suboptimal               # near the fixed end (x in 0.55..0.85 of L/2) or side edge (|y| 0.9..1 of W/2)
  region_x: [-0.8, -0.4]         # used for the side-edge case: along the length, fraction of L/2 [-]
  region_y: [-0.8, 0.8]          # used for the near-fixed-end case: across the width [-]
  radius_m: 0.01                 # [m]
  min_nodes: 4                   # [-]

goal:
  kind: transform                # a local rigid transform of the gripper
  motion:
    translation_x_m: [-0.056, 0.056]  # [m]
    translation_y_m: [0.0, 0.056]     # [m]
    translation_z_m: [0.0, 0.056]     # [m]
    rotation_rad: [0.0, 0.35]         # [rad]
