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
created: 2026-12-13T19:58:49Z
dropout_rate: 0
members:
  - file: member-0.tgm
    seed: 2022
    crc32: 2252206360
    val_position_mm: 4.2666915893554691
    val_rotation_deg: 5.7597017834727113
  - file: member-1.tgm
    seed: 2023
    crc32: 1694255168
    val_position_mm: 4.1333239067925351
    val_rotation_deg: 5.7975814396326202
  - file: member-2.tgm
    seed: 2024
    crc32: 3187910768
    val_position_mm: 4.2438236490885419
    val_rotation_deg: 5.7998960920840501
  - file: member-3.tgm
    seed: 2025
    crc32: 160824712
    val_position_mm: 4.2108559460110131
    val_rotation_deg: 5.785135047732024
  - file: member-4.tgm
    seed: 2026
    crc32: 261889045
    val_position_mm: 4.5165375688340932
    val_rotation_deg: 5.7656717786186515
validation:
  samples: 225
  ensemble_position_mm: 3.5489957767062719
  ensemble_rotation_deg: 5.7610769889383988
  trivial_position_mm: 29.849970126681857
  trivial_rotation_deg: 5.790960734261728
