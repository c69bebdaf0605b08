# Scenario "misplaced_grasp": the paper's sub-optimal grasping point. The goal shape is made
# by a grasp in the training region (as every training goal is); the arm then takes hold at
# a poor point instead (next to the fixed end or on the side edge, as in suboptimal_grasp)
# and must reach that goal from there. Holding the tissue elsewhere, the goal need not be
# reachable at all: the simulated surgeon and the oracle drive the held point to where the
# goal shape has it, the best this grasp can do. In suboptimal_grasp the goal is made by
# the poor grasp itself, so it is always reachable. Keys absent here take the defaults.
name: misplaced_grasp            # short name [-]
id: 15                           # scenario id in dataset records [-]
description: default box; the goal made by a grasp in the training region, the trial grasped near the fixed end or at the side edge

tissue:
  shape: box                     # box | tapered | irregular | dome
  length_m: [0.10, 0.20]         # [m]
  width_m: [0.075, 0.13]         # [m]
  thickness_m: [0.02, 0.03]      # [m]
  attachment: edge               # the x=+L/2 end fixed

material:
  preset: 5kpa                   # the in-distribution family

grasp:                           # where the arm takes hold
  mode: suboptimal               # near the fixed end (x in 0.55..0.85 of L/2) or side edge (|y| 0.9..1 of W/2)
  region_x: [-0.8, -0.4]         # used for the side-edge case: along the length, fraction of L/2 [-]
  region_y: [-0.8, 0.8]          # used for the near-fixed-end case: across the width [-]
  radius_m: 0.01                 # [m]
  min_nodes: 4                   # [-]

goal:
  kind: transform                # a local rigid transform of the gripper that made the goal
  made_with_grasp:               # where the grasp that made the goal took hold: the training region
    mode: top_region             # top_region | suboptimal
    region_x: [-0.8, -0.4]       # along the length, fraction of L/2 [-]
    region_y: [-0.8, 0.8]        # across the width, fraction of W/2 [-]
    radius_m: 0.01               # [m]
    min_nodes: 4                 # [-]
  motion:
    translation_x_m: [-0.056, 0.056]  # [m]
    translation_y_m: [0.0, 0.056]     # [m]
    translation_z_m: [0.0, 0.056]     # [m]
    rotation_rad: [0.0, 0.35]         # [rad]
