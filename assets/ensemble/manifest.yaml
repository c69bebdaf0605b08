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
created: 2026-12-22T06:13:56Z
dropout_rate: 0
members:
  - file: member-0.tgm
    seed: 2022
    crc32: 2492934246
    bytes: 1673598
    val_position_mm: 1.6911335544586181
    val_rotation_deg: 3.8932378763245206
  - file: member-1.tgm
    seed: 2023
    crc32: 2349547989
    bytes: 1673598
    val_position_mm: 1.5915890369415284
    val_rotation_deg: 3.2763242485259196
  - file: member-2.tgm
    seed: 2024
    crc32: 1779677673
    bytes: 1673598
    val_position_mm: 1.6755542831420898
    val_rotation_deg: 3.3438425348206859
  - file: member-3.tgm
    seed: 2025
    crc32: 3934600568
    bytes: 1673598
    val_position_mm: 1.6832378263473511
    val_rotation_deg: 3.2607553257940425
  - file: member-4.tgm
    seed: 2026
    crc32: 3379195729
    bytes: 1673598
    val_position_mm: 1.5943413438796996
    val_rotation_deg: 3.2505839310254654
probe_min_pairwise_mm: 1.382
validation:
  samples: 2000
  ensemble_position_mm: 1.3411995868682862
  ensemble_rotation_deg: 3.19394580078125
  trivial_position_mm: 11.16402857208252
  trivial_rotation_deg: 4.9891582641601566
  by_true_translation_mm:
    - {lo: 0, hi: 1, samples: 812, ensemble_position_mm: 0.34391309955877625, ensemble_rotation_deg: 1.204842211752029, trivial_position_mm: 0.19325602158738914, trivial_rotation_deg: 2.7048900337440185}
    - {lo: 1, hi: 3, samples: 239, ensemble_position_mm: 1.0514222990144746, ensemble_rotation_deg: 3.4067041872684927, trivial_position_mm: 1.7956658407235246, trivial_rotation_deg: 7.8312305679630532}
    - {lo: 3, hi: 10, samples: 424, ensemble_position_mm: 1.7910292023828007, ensemble_rotation_deg: 3.5320611565707707, trivial_position_mm: 5.7393898463474127, trivial_rotation_deg: 5.8999865168248711}
    - {lo: 10, hi: 30, samples: 216, ensemble_position_mm: 1.9954388216137886, ensemble_rotation_deg: 4.0725533431740821, trivial_position_mm: 16.650385123712045, trivial_rotation_deg: 4.5359172640644294}
    - {lo: 30, hi: .inf, samples: 309, ensemble_position_mm: 3.111458423261118, ensemble_rotation_deg: 7.1782909249796454, trivial_position_mm: 50.847846546605183, trivial_rotation_deg: 7.8606122967976972}
