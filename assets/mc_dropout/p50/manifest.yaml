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
created: 2026-12-13T20:02:23Z
dropout_rate: 0.5
members:
  - file: member-0.tgm
    seed: 2022
    crc32: 1322161425
    val_position_mm: 8.7412429894341361
    val_rotation_deg: 5.8592441123546548
validation:
  samples: 225
  ensemble_position_mm: 8.7412429894341361
  ensemble_rotation_deg: 5.8592792043487902
  trivial_position_mm: 29.849970126681857
  trivial_rotation_deg: 5.790960734261728
