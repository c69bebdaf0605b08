# Scenario "chicken": out-of-distribution material. A chicken-breast-like tissue: softer than
# every training family (0.6-0.9 kPa), nearly incompressible, with the real density of muscle
# (1060 kg/m^3), so it sags under its own weight, and a mildly irregular outline.
# Where the numbers come from: docs/simulation.md. Keys absent here take the defaults.
name: chicken                    # short name [-]
id: 5                            # scenario id in dataset records [-]
description: chicken-breast-like, softer and heavier than the training tissue, irregular outline

tissue:
  shape: irregular               # box with a smooth random outline
  length_m: [0.12, 0.18]         # [m]
  width_m: [0.07, 0.10]          # [m]
  thickness_m: [0.02, 0.03]      # [m]
  irregularity: [0.05, 0.15]     # outline bumps, fraction of the width [-]
  attachment: edge               # the x=+L/2 end fixed

material:
  preset: chicken                # E 0.6-0.9 kPa, nu 0.45, 1060 kg/m^3, heterogeneity 0.15

solver:
  max_settle_s: 8.0              # a soft heavy flap settles slowly [s]

goal:
  kind: transform
  motion:
    translation_x_m: [-0.04, 0.04]  # [m]
    translation_y_m: [0.0, 0.04]    # [m]
    translation_z_m: [0.0, 0.045]   # [m]
    rotation_rad: [0.0, 0.3]        # [rad]
