# The world's upper bound and how accurate the network must be (docs/evaluation.md): the
# oracle policy drives the exact motion to the goal waypoints in the same servo loop (clamp,
# step limit, stopping rule), with Gaussian action noise per step and axis. No network runs.
name: oracle                     # suite name [-]
config: ""                       # config file, empty: config/default.yaml
workers: 0                       # parallel trials, 0: all cores [-]
policy: oracle                   # every group: the oracle (ensemble | oracle)
groups:
  - {name: oracle-exact, scenario: ../scenarios/default.yaml, trials: 20, first_seed: 2001}
  - {name: oracle-0.5mm, scenario: ../scenarios/default.yaml, trials: 20, first_seed: 2001, oracle_noise: {translation_mm: 0.5}}
  - {name: oracle-1mm, scenario: ../scenarios/default.yaml, trials: 20, first_seed: 2001, oracle_noise: {translation_mm: 1}}
  - {name: oracle-2mm, scenario: ../scenarios/default.yaml, trials: 20, first_seed: 2001, oracle_noise: {translation_mm: 2}}
  - {name: oracle-4mm, scenario: ../scenarios/default.yaml, trials: 20, first_seed: 2001, oracle_noise: {translation_mm: 4}}
  - {name: oracle-1deg, scenario: ../scenarios/default.yaml, trials: 20, first_seed: 2001, oracle_noise: {rotation_deg: 1}}
  - {name: oracle-2deg, scenario: ../scenarios/default.yaml, trials: 20, first_seed: 2001, oracle_noise: {rotation_deg: 2}}
  - {name: oracle-4deg, scenario: ../scenarios/default.yaml, trials: 20, first_seed: 2001, oracle_noise: {rotation_deg: 4}}
  # Rotation's share of the shape: the exact translation, never a rotation.
  - {name: oracle-no-rotation, scenario: ../scenarios/default.yaml, trials: 20, first_seed: 2001, oracle_noise: {translation_only: true}}
  - {name: oracle-no-rotation-ood, scenario: ../scenarios/suboptimal_grasp.yaml, trials: 20, first_seed: 3001, oracle_noise: {translation_only: true}}
  - {name: oracle-exact-ood, scenario: ../scenarios/suboptimal_grasp.yaml, trials: 20, first_seed: 3001}
