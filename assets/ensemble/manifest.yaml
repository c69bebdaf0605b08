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
data_identity: 40000 samples of 256 points, content crc32 5807840d
created: 2026-12-22T02:53:49Z
dropout_rate: 0
members:
  - file: member-0.tgm
    seed: 2022
    crc32: 747841879
    val_position_mm: 1.6495070610046387
    val_rotation_deg: 4.5665908462161777
  - file: member-1.tgm
    seed: 2023
    crc32: 667848215
    val_position_mm: 1.6074725103378296
    val_rotation_deg: 4.5384049231343395
  - file: member-2.tgm
    seed: 2024
    crc32: 1559364746
    val_position_mm: 1.6885586576461793
    val_rotation_deg: 4.7348572658348749
  - file: member-3.tgm
    seed: 2025
    crc32: 1616243989
    val_position_mm: 1.8590506763458252
    val_rotation_deg: 4.3269246547879705
  - file: member-4.tgm
    seed: 2026
    crc32: 2964315445
    val_position_mm: 1.6131323652267455
    val_rotation_deg: 4.6225925336928793
validation:
  samples: 2000
  ensemble_position_mm: 1.4244084739685059
  ensemble_rotation_deg: 4.4552783775329594
  trivial_position_mm: 11.727449821472169
  trivial_rotation_deg: 5.015213954925537
  by_true_translation_mm:
    - {lo: 0, hi: 1, samples: 823, ensemble_position_mm: 0.38741571853618578, ensemble_rotation_deg: 2.2911583122730543, trivial_position_mm: 0.195872608404765, trivial_rotation_deg: 2.7635767520524173}
    - {lo: 1, hi: 3, samples: 233, ensemble_position_mm: 1.1098346839391111, ensemble_rotation_deg: 6.1088509968613858, trivial_position_mm: 1.7687589431525299, trivial_rotation_deg: 7.5325329657084437}
    - {lo: 3, hi: 10, samples: 389, ensemble_position_mm: 1.8708879694074469, ensemble_rotation_deg: 5.4614193346973865, trivial_position_mm: 5.6845969363166002, trivial_rotation_deg: 6.1791547070853508}
    - {lo: 10, hi: 30, samples: 234, ensemble_position_mm: 2.1643031880132155, ensemble_rotation_deg: 3.9416424412375841, trivial_position_mm: 17.446662487127842, trivial_rotation_deg: 4.1139310782090721}
    - {lo: 30, hi: .inf, samples: 321, ensemble_position_mm: 3.231028031708667, ensemble_rotation_deg: 7.9586750730361526, trivial_position_mm: 51.675228814098325, trivial_rotation_deg: 8.2073926603961223}
