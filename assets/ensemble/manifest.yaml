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
data_identity: /work/main/runs/data30k, 30000 samples, dataset.yaml crc32 0197ba78
created: 2026-12-15T07:36:43Z
dropout_rate: 0
members:
  - file: member-0.tgm
    seed: 2022
    crc32: 1891435706
    val_position_mm: 3.6212094217936199
    val_rotation_deg: 3.9216443632901306
  - file: member-1.tgm
    seed: 2023
    crc32: 3456838422
    val_position_mm: 3.2610316670735675
    val_rotation_deg: 3.9218009886347178
  - file: member-2.tgm
    seed: 2024
    crc32: 3968307178
    val_position_mm: 3.5876371103922526
    val_rotation_deg: 3.9221443012631618
  - file: member-3.tgm
    seed: 2025
    crc32: 3252599891
    val_position_mm: 3.6413004302978518
    val_rotation_deg: 3.9211211981204674
  - file: member-4.tgm
    seed: 2026
    crc32: 3620324179
    val_position_mm: 3.6789132792154948
    val_rotation_deg: 3.9187478485411291
validation:
  samples: 1500
  ensemble_position_mm: 2.9624457448323569
  ensemble_rotation_deg: 3.917585891723633
  trivial_position_mm: 17.657781555175781
  trivial_rotation_deg: 3.9203155161539716
  by_true_translation_mm:
    - {lo: 0, hi: 1, samples: 425, ensemble_position_mm: 1.0492178305107005, ensemble_rotation_deg: 0.32338199625996983, trivial_position_mm: 0.041113173840019633, trivial_rotation_deg: 0.32382326453924182}
    - {lo: 1, hi: 3, samples: 78, ensemble_position_mm: 1.8532027648045466, ensemble_rotation_deg: 3.4099719894046965, trivial_position_mm: 1.9932365753711798, trivial_rotation_deg: 3.4121406887395258}
    - {lo: 3, hi: 10, samples: 305, ensemble_position_mm: 3.9317517849265551, ensemble_rotation_deg: 3.0132876002886255, trivial_position_mm: 6.5972663300936336, trivial_rotation_deg: 3.0135175687856361}
    - {lo: 10, hi: 30, samples: 288, ensemble_position_mm: 3.6843207626500063, ensemble_rotation_deg: 4.1154114690143615, trivial_position_mm: 16.720117472940021, trivial_rotation_deg: 4.120139863186826}
    - {lo: 30, hi: .inf, samples: 404, ensemble_position_mm: 3.942902261815449, ensemble_rotation_deg: 8.3382980554632038, trivial_position_mm: 48.233085882545694, trivial_rotation_deg: 8.3440056002634293}
