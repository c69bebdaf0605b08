# tissueguard DeformerNet ensemble (docs/policy.md)
format: tissueguard-deformernet-ensemble
architecture:
  name: lite
  points: 256
  current_channels: 4
  arms: 1
  levels:
    - {centres: 64, neighbours: 16, mlp: [32], bandwidth_m: 0.10000000000000001, group_all: false}
    - {centres: 16, neighbours: 16, mlp: [64], bandwidth_m: 0.20000000000000001, group_all: false}
    - {centres: 1, neighbours: 0, mlp: [128], bandwidth_m: 0.40000000000000002, group_all: true}
  weightnet_hidden: [8, 8]
  weight_channels: 8
  densitynet_hidden: [16, 8]
  head_hidden: [128, 64, 32]
  cross_offsets: true
translation_unit: mm
input_unit: m
data_identity: 40000 samples of 256 points, content crc32 ddf39ebf
created: 2026-12-22T01:57:39Z
dropout_rate: 0
members:
  - file: member-0.tgm
    seed: 2022
    crc32: 2712050232
    val_position_mm: 1.5876732654571533
    val_rotation_deg: 4.5737691940338507
  - file: member-1.tgm
    seed: 2023
    crc32: 1903653839
    val_position_mm: 1.558537712097168
    val_rotation_deg: 4.704593008396154
  - file: member-2.tgm
    seed: 2024
    crc32: 3134375491
    val_position_mm: 1.5379300737380981
    val_rotation_deg: 4.8240654308484947
  - file: member-3.tgm
    seed: 2025
    crc32: 1240450008
    val_position_mm: 1.6362252578735352
    val_rotation_deg: 4.7976945998027354
  - file: member-4.tgm
    seed: 2026
    crc32: 2874015350
    val_position_mm: 1.53592436504364
    val_rotation_deg: 4.7805350284660015
validation:
  samples: 2000
  ensemble_position_mm: 1.357977686882019
  ensemble_rotation_deg: 4.6978063602447513
  trivial_position_mm: 10.927024475097657
  trivial_rotation_deg: 4.8599940872192384
  by_true_translation_mm:
    - {lo: 0, hi: 1, samples: 844, ensemble_position_mm: 0.40230396106812699, ensemble_rotation_deg: 2.4307015013850131, trivial_position_mm: 0.18538700400573593, trivial_rotation_deg: 2.5978694629383172}
    - {lo: 1, hi: 3, samples: 223, ensemble_position_mm: 1.1879886116314629, ensemble_rotation_deg: 6.9409154292713904, trivial_position_mm: 1.7924642252815144, trivial_rotation_deg: 7.3659074504279234}
    - {lo: 3, hi: 10, samples: 378, ensemble_position_mm: 1.8006562874627807, ensemble_rotation_deg: 6.1468573736529502, trivial_position_mm: 5.6577699852998924, trivial_rotation_deg: 6.3523938173142378}
    - {lo: 10, hi: 30, samples: 253, ensemble_position_mm: 1.8857619016773617, ensemble_rotation_deg: 4.0869458177579725, trivial_position_mm: 16.374775479433566, trivial_rotation_deg: 4.0674261186316079}
    - {lo: 30, hi: .inf, samples: 302, ensemble_position_mm: 3.1580911678391574, ensemble_rotation_deg: 8.0753877269511189, trivial_position_mm: 49.723204461154559, trivial_rotation_deg: 8.1275673285126686}
