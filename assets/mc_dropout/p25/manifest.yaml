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
data_identity: 40000 samples of 256 points, content crc32 51e05ab8
created: 2026-12-22T06:35:13Z
dropout_rate: 0.25
members:
  - file: member-0.tgm
    seed: 2022
    crc32: 2634221725
    val_position_mm: 1.9892496967315674
    val_rotation_deg: 4.9757050834045904
validation:
  samples: 2000
  ensemble_position_mm: 1.9892496967315674
  ensemble_rotation_deg: 4.9757016754150394
  trivial_position_mm: 11.16402857208252
  trivial_rotation_deg: 4.9891582641601566
  by_true_translation_mm:
    - {lo: 0, hi: 1, samples: 812, ensemble_position_mm: 0.50513479335857514, ensemble_rotation_deg: 2.683985108454606, trivial_position_mm: 0.19325602158738914, trivial_rotation_deg: 2.7048900337440185}
    - {lo: 1, hi: 3, samples: 239, ensemble_position_mm: 1.4086393366049523, ensemble_rotation_deg: 7.7764465545760038, trivial_position_mm: 1.7956658407235246, trivial_rotation_deg: 7.8312305679630532}
    - {lo: 3, hi: 10, samples: 424, ensemble_position_mm: 2.2513911805273787, ensemble_rotation_deg: 5.8855263392071961, trivial_position_mm: 5.7393898463474127, trivial_rotation_deg: 5.8999865168248711}
    - {lo: 10, hi: 30, samples: 216, ensemble_position_mm: 2.6976639931952513, ensemble_rotation_deg: 4.6041639029841734, trivial_position_mm: 16.650385123712045, trivial_rotation_deg: 4.5359172640644294}
    - {lo: 30, hi: .inf, samples: 309, ensemble_position_mm: 5.4834298518483306, ensemble_rotation_deg: 7.84295861099916, trivial_position_mm: 50.847846546605183, trivial_rotation_deg: 7.8606122967976972}
