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
data_identity: 30000 samples of 256 points, content crc32 3d022baa
created: 2026-12-21T18:47:31Z
dropout_rate: 0.75
members:
  - file: member-0.tgm
    seed: 2022
    crc32: 663742715
    val_position_mm: 9.7861645202636716
    val_rotation_deg: 3.9202301635155612
validation:
  samples: 1500
  ensemble_position_mm: 9.7861645202636716
  ensemble_rotation_deg: 3.9202335205078125
  trivial_position_mm: 17.657781555175781
  trivial_rotation_deg: 3.9203155161539716
  by_true_translation_mm:
    - {lo: 0, hi: 1, samples: 425, ensemble_position_mm: 0.88167787100462347, ensemble_rotation_deg: 0.32359452023225671, trivial_position_mm: 0.041113173840019633, trivial_rotation_deg: 0.32382326453924182}
    - {lo: 1, hi: 3, samples: 78, ensemble_position_mm: 1.8930378181812091, ensemble_rotation_deg: 3.4138332262444191, trivial_position_mm: 1.9932365753711798, trivial_rotation_deg: 3.4121406887395258}
    - {lo: 3, hi: 10, samples: 305, ensemble_position_mm: 4.7427693348439011, ensemble_rotation_deg: 3.0137350062854953, trivial_position_mm: 6.5972663300936336, trivial_rotation_deg: 3.0135175687856361}
    - {lo: 10, hi: 30, samples: 288, ensemble_position_mm: 9.2993445851736602, ensemble_rotation_deg: 4.1198156225857225, trivial_position_mm: 16.720117472940021, trivial_rotation_deg: 4.120139863186826}
    - {lo: 30, hi: .inf, samples: 404, ensemble_position_mm: 24.831982598446384, ensemble_rotation_deg: 8.3436820801199953, trivial_position_mm: 48.233085882545694, trivial_rotation_deg: 8.3440056002634293}
