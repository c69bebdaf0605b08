# Scenario "fold": a goal that needs non-local control. The gripper lifts the free end, carries
# it over the tissue while turning it over, and lays it down: the goal shape is reached only
# through that path, not by a straight move from the start. The simulated surgeon replays the
# three waypoints. Keys absent here take the defaults (see default.yaml).
name: fold                       # short name [-]
id: 2                            # scenario id in dataset records [-]
description: lift the free end, carry it towards the fixed end and lay it down (non-local)

tissue:
  shape: box                     # box | tapered | irregular | dome
  length_m: [0.14, 0.20]         # [m]
  width_m: [0.075, 0.13]         # [m]
  thickness_m: [0.02, 0.025]     # [m]
  grid: [14, 8, 4]               # finer than the default: the hinge bends sharply [-]
  attachment: edge               # the x=+L/2 end fixed

material:
  preset: 5kpa                   # in-distribution material; the goal is what is hard

grasp:
  mode: top_region               # the reference's region
  region_x: [-0.85, -0.7]        # near the free end, fraction of L/2 [-]
  region_y: [-0.3, 0.3]          # near the midline, fraction of W/2 [-]

goal:
  kind: fold                     # lift -> carry (turning the gripper about -y) -> lay down
  fold_lift_m: [0.04, 0.06]      # lift above the grasp's start height [m]
  fold_carry_x_m: [0.03, 0.06]   # carried this far towards the fixed end (+x) [m]
  fold_place_z_m: [0.035, 0.05]  # laid down at this height above the start [m]
  fold_turn_rad: [0.5, 1.0]      # the gripper turns this much while carrying [rad]

solver:
  max_settle_s: 8.0              # a folded flap takes longer to come to rest [s]
