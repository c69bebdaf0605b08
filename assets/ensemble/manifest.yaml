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
translation_unit: mm
input_unit: m
data_identity: /work/main/build/data/default-ensemble, 4500 samples, dataset.yaml crc32 4941c7bc
created: 2026-12-13T17:47:51Z
dropout_rate: 0
members:
  - file: member-0.tgm
    seed: 2022
    crc32: 2241837503
    val_position_mm: 23.348914116753473
    val_rotation_deg: 5.9832118560629102
  - file: member-1.tgm
    seed: 2023
    crc32: 2587574989
    val_position_mm: 23.369840630425347
    val_rotation_deg: 6.7123705621341703
  - file: member-2.tgm
    seed: 2024
    crc32: 3981263682
    val_position_mm: 24.182956848144531
    val_rotation_deg: 6.3818742353577687
  - file: member-3.tgm
    seed: 2025
    crc32: 3721345901
    val_position_mm: 23.078968065049914
    val_rotation_deg: 6.5959142961983384
  - file: member-4.tgm
    seed: 2026
    crc32: 2011242175
    val_position_mm: 22.973017340766059
    val_rotation_deg: 6.46089715435863
