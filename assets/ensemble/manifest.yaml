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
data_identity: 40000 samples of 256 points, content crc32 08f9f55c
created: 2026-12-21T23:39:23Z
dropout_rate: 0
members:
  - file: member-0.tgm
    seed: 2022
    crc32: 3817212631
    val_position_mm: 1.7854849920272826
    val_rotation_deg: 3.9025343545962716
  - file: member-1.tgm
    seed: 2023
    crc32: 81637423
    val_position_mm: 1.7052371311187744
    val_rotation_deg: 3.9029196916711282
  - file: member-2.tgm
    seed: 2024
    crc32: 3527190435
    val_position_mm: 1.7506787071228027
    val_rotation_deg: 3.9022288948762114
  - file: member-3.tgm
    seed: 2025
    crc32: 2926672924
    val_position_mm: 1.8555831985473632
    val_rotation_deg: 3.9024168992482111
  - file: member-4.tgm
    seed: 2026
    crc32: 948178609
    val_position_mm: 1.7423710575103759
    val_rotation_deg: 3.9033343302575267
validation:
  samples: 2000
  ensemble_position_mm: 1.5349338383674622
  ensemble_rotation_deg: 3.9020360813140869
  trivial_position_mm: 13.926677604675293
  trivial_rotation_deg: 3.9061258201599123
  by_true_translation_mm:
    - {lo: 0, hi: 1, samples: 714, ensemble_position_mm: 0.39931264723173709, ensemble_rotation_deg: 1.9019457506908088, trivial_position_mm: 0.13218731342368767, trivial_rotation_deg: 1.9028166520411895}
    - {lo: 1, hi: 3, samples: 147, ensemble_position_mm: 1.1909847484559428, ensemble_rotation_deg: 5.6444187890104693, trivial_position_mm: 1.7738785735603904, trivial_rotation_deg: 5.6463357394649867}
    - {lo: 3, hi: 10, samples: 421, ensemble_position_mm: 1.7480717816007392, ensemble_rotation_deg: 3.0597794055938721, trivial_position_mm: 6.5233412400560535, trivial_rotation_deg: 3.0586951737803121}
    - {lo: 10, hi: 30, samples: 335, ensemble_position_mm: 1.963498520673211, ensemble_rotation_deg: 4.0357811635777132, trivial_position_mm: 16.511808073698585, trivial_rotation_deg: 4.0404426928109194}
    - {lo: 30, hi: .inf, samples: 383, ensemble_position_mm: 3.1748654183301852, ensemble_rotation_deg: 7.7707556440803778, trivial_position_mm: 50.183892357131519, trivial_rotation_deg: 7.7868674386963832}
