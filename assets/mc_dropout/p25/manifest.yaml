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
created: 2026-12-21T18:47:16Z
dropout_rate: 0.25
members:
  - file: member-0.tgm
    seed: 2022
    crc32: 89886536
    val_position_mm: 3.1613410797119141
    val_rotation_deg: 3.9176217780199662
validation:
  samples: 1500
  ensemble_position_mm: 3.1613410797119141
  ensemble_rotation_deg: 3.9176260579427082
  trivial_position_mm: 17.657781555175781
  trivial_rotation_deg: 3.9203155161539716
  by_true_translation_mm:
    - {lo: 0, hi: 1, samples: 425, ensemble_position_mm: 0.48365807292654234, ensemble_rotation_deg: 0.32368163543588974, trivial_position_mm: 0.041113173840019633, trivial_rotation_deg: 0.32382326453924182}
    - {lo: 1, hi: 3, samples: 78, ensemble_position_mm: 1.4583748494967437, ensemble_rotation_deg: 3.4089797040781913, trivial_position_mm: 1.9932365753711798, trivial_rotation_deg: 3.4121406887395258}
    - {lo: 3, hi: 10, samples: 305, ensemble_position_mm: 2.4996615736699495, ensemble_rotation_deg: 3.0135347292560044, trivial_position_mm: 6.5972663300936336, trivial_rotation_deg: 3.0135175687856361}
    - {lo: 10, hi: 30, samples: 288, ensemble_position_mm: 3.3342266793673239, ensemble_rotation_deg: 4.1163276670655859, trivial_position_mm: 16.720117472940021, trivial_rotation_deg: 4.120139863186826}
    - {lo: 30, hi: .inf, samples: 404, ensemble_position_mm: 6.6832912822097246, ensemble_rotation_deg: 8.3374839789317097, trivial_position_mm: 48.233085882545694, trivial_rotation_deg: 8.3440056002634293}
