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
created: 2026-12-21T20:43:08Z
dropout_rate: 0
members:
  - file: member-0.tgm
    seed: 2022
    crc32: 334933134
    val_position_mm: 2.2717384007771808
    val_rotation_deg: 3.9214356827971515
  - file: member-1.tgm
    seed: 2023
    crc32: 1333267029
    val_position_mm: 2.0876710764567057
    val_rotation_deg: 3.9147940888105
  - file: member-2.tgm
    seed: 2024
    crc32: 504791878
    val_position_mm: 2.1961991043090818
    val_rotation_deg: 3.9149234298260853
  - file: member-3.tgm
    seed: 2025
    crc32: 139710636
    val_position_mm: 2.2680766042073568
    val_rotation_deg: 3.9182722852365179
  - file: member-4.tgm
    seed: 2026
    crc32: 1946711657
    val_position_mm: 2.1440486043294271
    val_rotation_deg: 3.9135153271337129
validation:
  samples: 1500
  ensemble_position_mm: 1.918508076985677
  ensemble_rotation_deg: 3.9136396280924477
  trivial_position_mm: 17.657781555175781
  trivial_rotation_deg: 3.9203155161539716
  by_true_translation_mm:
    - {lo: 0, hi: 1, samples: 425, ensemble_position_mm: 0.38113556074307248, ensemble_rotation_deg: 0.32340736045556912, trivial_position_mm: 0.041113173840019633, trivial_rotation_deg: 0.32382326453924182}
    - {lo: 1, hi: 3, samples: 78, ensemble_position_mm: 1.2471639840648725, ensemble_rotation_deg: 3.4067399844718285, trivial_position_mm: 1.9932365753711798, trivial_rotation_deg: 3.4121406887395258}
    - {lo: 3, hi: 10, samples: 305, ensemble_position_mm: 1.8893677630385415, ensemble_rotation_deg: 3.0113465216316162, trivial_position_mm: 6.5972663300936336, trivial_rotation_deg: 3.0135175687856361}
    - {lo: 10, hi: 30, samples: 288, ensemble_position_mm: 2.1386658445311091, ensemble_rotation_deg: 4.1138803609646857, trivial_position_mm: 16.720117472940021, trivial_rotation_deg: 4.120139863186826}
    - {lo: 30, hi: .inf, samples: 404, ensemble_position_mm: 3.5304647605534236, ensemble_rotation_deg: 8.3268001450428581, trivial_position_mm: 48.233085882545694, trivial_rotation_deg: 8.3440056002634293}
