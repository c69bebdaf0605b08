# Scenario "thick_slab": out-of-distribution geometry. A slab twice as thick as the training
# boxes (4-6 cm instead of 2-3 cm), so it bends much less for the same gripper motion.
# Keys absent here take the defaults (see default.yaml).
name: thick_slab                 # short name [-]
id: 3                            # scenario id in dataset records [-]
description: a 4-6 cm thick slab of the 5 kPa family

tissue:
  shape: box                     # box | tapered | irregular | dome
  length_m: [0.12, 0.18]         # [m]
  width_m: [0.08, 0.12]          # [m]
  thickness_m: [0.04, 0.06]      # twice the training thickness [m]
  grid: [12, 8, 4]               # one more layer of nodes through the thickness [-]
  attachment: edge               # the x=+L/2 end fixed

material:
  preset: 5kpa                   # in-distribution material

goal:
  kind: transform
  motion:
    translation_x_m: [-0.04, 0.04]  # [m]
    translation_y_m: [0.0, 0.04]    # [m]
    translation_z_m: [0.0, 0.04]    # [m]
    rotation_rad: [0.0, 0.3]        # [rad]
