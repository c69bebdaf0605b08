# Scenario "train_turn": a training family of the shipped ensemble's third stage. The default
# scenario's 5 kPa boxes, grasp and camera, with goals that are mostly a turn of the gripper:
# rotations of 0.1-0.35 rad beside translations of at most 5 mm per axis (scaled with the
# length, as the default's). Made to give the rotation a share of the clouds that the
# default's centimetres of translation do not leave it; it did not teach the rotation
# (docs/training.md, "A third and a fourth stage"), but its samples near the goal are kept in
# the recipe that made the shipped members. Ranges are [min, max] and a trial seed draws one
# value from each.
name: train_turn                 # short name, written into dataset.yaml [-]
id: 13                           # scenario id stored in every dataset record [-]
description: training family, box, 5 kPa, one end fixed, goal mostly a gripper rotation

tissue:
  shape: box                     # box | tapered | irregular | dome
  length_m: [0.10, 0.20]         # along x [m] (the reference's boxes: up to 0.2 m)
  width_m: [0.075, 0.13]         # along y [m]
  thickness_m: [0.02, 0.03]      # along z [m]
  taper: 1.0                     # tapered only: width at x=+L/2 over width at x=-L/2 [-]
  irregularity: 0.0              # irregular only: outline bump amplitude, fraction of width [-]
  rim_fraction: 0.25             # dome only: rim thickness over centre height [-]
  grid: [12, 8, 3]               # FEM nodes along length, width, thickness [-]
  attachment: edge               # bottom (glued) | edge (the x=+L/2 end fixed) | none

material:
  preset: 5kpa                   # 1kpa | 5kpa | 10kpa | chicken | bovine | custom
  # Overrides of the preset (omit to keep the preset's values, see docs/simulation.md):
  # youngs_modulus_pa: 5000      # Young's modulus E [Pa]
  # poisson_ratio: 0.3           # Poisson's ratio [-]
  # density_kg_m3: 100           # density [kg/m^3]
  # mass_damping_1_s: 8          # mass-proportional damping [1/s]
  # heterogeneity: 0.0           # lognormal sigma of per-element stiffness [-]

solver:
  dt_s: 0.05                     # FEM time step [s]
  cg_iterations: 30              # CG iterations per step (cap; 10 leaves mm/s jitter) [-]
  cg_tolerance: 1.0e-6           # relative CG tolerance [-]
  line_search: true              # Newton with line search (without it Bullet can blow up) [-]
  table_stiffness_1_s2: 20000    # table penalty per unit node mass at 1000 kg/m^3, scaled by 1000/density [1/s^2]
  table_friction_1_s: 40         # viscous friction of nodes on the table [1/s]
  settle_speed_m_s: 0.001        # settled when every free node is slower than this [m/s]
  max_settle_s: 5.0              # give up settling after this much sim time [s]
  path_step_m: 0.004             # gripper moves at most this far per FEM step [m]
  path_step_rad: 0.03            # ... and rotates at most this much per FEM step [rad]
  min_path_steps: 8              # a move takes at least this many FEM steps [-]

grasp:
  mode: top_region               # top_region (the reference's) | suboptimal
  region_x: [-0.8, -0.4]         # along the length, fraction of L/2 (-1 = free end) [-]
  region_y: [-0.8, 0.8]          # across the width, fraction of W/2 [-]
  radius_m: 0.01                 # top nodes within this radius are held [m]
  min_nodes: 4                   # hold at least this many (the nearest) nodes [-]

goal:
  kind: transform                # transform (local) | fold (non-local) | bimanual
  motion:                        # the gripper's goal transform from the initial grasp
    translation_x_m: [-0.005, 0.005]  # [m]; a tenth of the reference's range, both ways
    translation_y_m: [-0.005, 0.005]  # [m]
    translation_z_m: [-0.005, 0.005]  # [m]
    rotation_rad: [0.1, 0.35]         # rotation about a random axis [rad]
    relative_to_length: true          # scale translations by min(L, 0.3)/0.15 [-]

arm:
  workspace_min_m: [-0.15, -0.15, -0.02]  # base-frame box the gripper must stay in [m]
  workspace_max_m: [0.15, 0.15, 0.20]     # [m]
  max_step_translation_m: 0.03            # a servo goal further than this is refused [m]
  max_step_rotation_rad: 0.5236           # [rad]
  max_speed_m_s: 0.08                     # gripper speed (0.08 m/s = 4 mm per FEM step) [m/s]
  max_rate_rad_s: 0.6                     # gripper angular speed [rad/s]

camera:
  position_m: [0.17, -0.20, 0.20]  # camera centre in the base frame (reference's pose) [m]
  target_m: [0.0, 0.0, 0.01]       # look-at point [m]
  width_px: 256                    # image width [px]
  height_px: 192                   # image height [px]
  fov_y_deg: 58.0                  # vertical field of view (RealSense D405: 58 deg) [deg]
  min_range_m: 0.07                # D405 minimum depth [m]
  max_range_m: 0.6                 # farther depth is dropped [m]
  method: raycast                  # raycast | osmesa (see docs/simulation.md for timings)
