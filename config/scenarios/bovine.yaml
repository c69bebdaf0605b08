# Scenario "bovine": out-of-distribution material. A bovine-muscle-like tissue: stiffer than
# every training family (15-25 kPa) and heterogeneous (per-element stiffness lognormal with
# sigma 0.5), with the real density of muscle, on a tapered outline.
# Where the numbers come from: docs/simulation.md. Keys absent here take the defaults.
name: bovine                     # short name [-]
id: 6                            # scenario id in dataset records [-]
description: bovine-muscle-like, stiffer and heterogeneous, tapered outline

tissue:
  shape: tapered                 # width changes linearly along the length
  length_m: [0.12, 0.18]         # [m]
  width_m: [0.08, 0.12]          # width at x=-L/2 [m]
  thickness_m: [0.02, 0.03]      # [m]
  taper: [0.6, 0.8]              # width at x=+L/2 over width at x=-L/2 [-]
  attachment: edge               # the x=+L/2 end fixed

material:
  preset: bovine                 # E 15-25 kPa, nu 0.45, 1060 kg/m^3, heterogeneity 0.5

goal:
  kind: transform
  motion:
    translation_x_m: [-0.04, 0.04]  # [m]
    translation_y_m: [0.0, 0.04]    # [m]
    translation_z_m: [0.0, 0.04]    # [m]
    rotation_rad: [0.0, 0.3]        # [rad]
