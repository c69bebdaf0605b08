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
created: 2026-12-21T18:19:51Z
dropout_rate: 0
members:
  - file: member-0.tgm
    seed: 2022
    crc32: 2192160119
    val_position_mm: 2.486784578959147
    val_rotation_deg: 3.9275547081173219
  - file: member-1.tgm
    seed: 2023
    crc32: 3226746056
    val_position_mm: 2.3515758794148764
    val_rotation_deg: 3.9184762210247559
  - file: member-2.tgm
    seed: 2024
    crc32: 804230584
    val_position_mm: 2.5623539861043296
    val_rotation_deg: 3.9137879746250013
  - file: member-3.tgm
    seed: 2025
    crc32: 1669636841
    val_position_mm: 2.5033191731770832
    val_rotation_deg: 3.9211519795063268
  - file: member-4.tgm
    seed: 2026
    crc32: 3028238873
    val_position_mm: 2.3734518966674805
    val_rotation_deg: 3.9158275237526796
validation:
  samples: 1500
  ensemble_position_mm: 2.1297309265136719
  ensemble_rotation_deg: 3.9143700510660806
  trivial_position_mm: 17.657781555175781
  trivial_rotation_deg: 3.9203155161539716
  by_true_translation_mm:
    - {lo: 0, hi: 1, samples: 425, ensemble_position_mm: 0.42379567306269617, ensemble_rotation_deg: 0.32365992018405126, trivial_position_mm: 0.041113173840019633, trivial_rotation_deg: 0.32382326453924182}
    - {lo: 1, hi: 3, samples: 78, ensemble_position_mm: 1.2647074581338809, ensemble_rotation_deg: 3.4034077029388685, trivial_position_mm: 1.9932365753711798, trivial_rotation_deg: 3.4121406887395258}
    - {lo: 3, hi: 10, samples: 305, ensemble_position_mm: 2.0103571589364382, ensemble_rotation_deg: 3.010451038059641, trivial_position_mm: 6.5972663300936336, trivial_rotation_deg: 3.0135175687856361}
    - {lo: 10, hi: 30, samples: 288, ensemble_position_mm: 2.3168784733861685, ensemble_rotation_deg: 4.115679398334275, trivial_position_mm: 16.720117472940021, trivial_rotation_deg: 4.120139863186826}
    - {lo: 30, hi: .inf, samples: 404, ensemble_position_mm: 4.0480597591636203, ensemble_rotation_deg: 8.329283564711119, trivial_position_mm: 48.233085882545694, trivial_rotation_deg: 8.3440056002634293}
