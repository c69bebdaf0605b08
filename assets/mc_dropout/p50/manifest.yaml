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
created: 2026-12-22T05:45:38Z
dropout_rate: 0.5
members:
  - file: member-0.tgm
    seed: 2022
    crc32: 556295055
    val_position_mm: 3.0549615020751952
    val_rotation_deg: 5.0048346824976297
validation:
  samples: 2000
  ensemble_position_mm: 3.0549615020751952
  ensemble_rotation_deg: 5.0048477973937988
  trivial_position_mm: 11.727449821472169
  trivial_rotation_deg: 5.015213954925537
  by_true_translation_mm:
    - {lo: 0, hi: 1, samples: 823, ensemble_position_mm: 0.62143697673828313, ensemble_rotation_deg: 2.7567853696218818, trivial_position_mm: 0.195872608404765, trivial_rotation_deg: 2.7635767520524173}
    - {lo: 1, hi: 3, samples: 233, ensemble_position_mm: 1.4606811340274728, ensemble_rotation_deg: 7.5083440969750095, trivial_position_mm: 1.7687589431525299, trivial_rotation_deg: 7.5325329657084437}
    - {lo: 3, hi: 10, samples: 389, ensemble_position_mm: 2.6961703822974372, ensemble_rotation_deg: 6.1683951543122149, trivial_position_mm: 5.6845969363166002, trivial_rotation_deg: 6.1791547070853508}
    - {lo: 10, hi: 30, samples: 234, ensemble_position_mm: 4.2626873433080492, ensemble_rotation_deg: 4.0967776119135895, trivial_position_mm: 17.446662487127842, trivial_rotation_deg: 4.1139310782090721}
    - {lo: 30, hi: .inf, samples: 321, ensemble_position_mm: 10.00580233725432, ensemble_rotation_deg: 8.2033188438675477, trivial_position_mm: 51.675228814098325, trivial_rotation_deg: 8.2073926603961223}
