# Scenario "hemisphere": out-of-distribution geometry. A dome (an elliptical spherical cap
# with a thin rim) instead of a box: a curved top face, no straight edges. The gripper holds
# it near the rim; the rim's far side is fixed. Keys absent here take the defaults.
name: hemisphere                 # short name [-]
id: 4                            # scenario id in dataset records [-]
description: a dome-shaped sample of the 5 kPa family

tissue:
  shape: dome                    # square grid mapped onto a disc, cap profile
  length_m: [0.10, 0.14]         # diameter along x [m]
  width_m: [0.10, 0.14]          # diameter along y [m]
  thickness_m: [0.03, 0.045]     # height at the centre [m]
  rim_fraction: 0.25             # rim thickness over the centre height [-]
  grid: [12, 12, 3]              # [-]
  attachment: edge               # the grid's x=+L/2 side of the rim fixed

material:
  preset: 5kpa                   # in-distribution material

grasp:
  mode: top_region
  region_x: [-0.7, -0.4]         # towards the free side of the rim, fraction of L/2 [-]
  region_y: [-0.4, 0.4]          # [-]

goal:
  kind: transform
  motion:
    translation_x_m: [-0.04, 0.04]  # [m]
    translation_y_m: [0.0, 0.04]    # [m]
    translation_z_m: [0.0, 0.04]    # [m]
    rotation_rad: [0.0, 0.3]        # [rad]

camera:
  width_px: 320                  # a finer image: the dome is smaller than the boxes [px]
  height_px: 240                 # [px]
