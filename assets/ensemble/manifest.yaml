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
created: 2026-12-13T19:11:50Z
dropout_rate: 0
members:
  - file: member-0.tgm
    seed: 2022
    crc32: 2963167357
    val_position_mm: 6.4951499176025393
    val_rotation_deg: 5.755213931787563
  - file: member-1.tgm
    seed: 2023
    crc32: 118290033
    val_position_mm: 6.5682325066460505
    val_rotation_deg: 5.8428396391109594
  - file: member-2.tgm
    seed: 2024
    crc32: 1814741543
    val_position_mm: 7.013329518636068
    val_rotation_deg: 5.8467008493988804
  - file: member-3.tgm
    seed: 2025
    crc32: 1567101825
    val_position_mm: 6.8651718054877389
    val_rotation_deg: 5.8015028713189984
  - file: member-4.tgm
    seed: 2026
    crc32: 1560127320
    val_position_mm: 7.779587190416124
    val_rotation_deg: 5.7665884924581041
validation:
  samples: 225
  ensemble_position_mm: 6.0976925150553383
  ensemble_rotation_deg: 5.7633029513834559
  trivial_position_mm: 29.849970126681857
  trivial_rotation_deg: 5.790960734261728
