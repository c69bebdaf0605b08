# Choosing between trained ensembles without touching a held-out trial (docs/training.md):
# the policy alone on 70 default and 70 sub-optimal-grasp trials whose seeds sit beside the
# calibration groups' (1001-1030, 1101-1130) and are used by no held-out group of the paper
# suite. To judge another ensemble, point `config:` at a copy of config/default.yaml whose
# `policy.ensemble_dir` names it; `servo.meta_policy.requests: never` there skips the
# surgeon's runs, which this choice does not need.
name: selection                  # suite name [-]
config: ""                       # config file, empty: config/default.yaml
thresholds: ""                   # thresholds YAML from calibrate, empty: the config's
workers: 0                       # parallel trials, 0: all cores [-]
system_runs: requested           # a surgeon run only where the meta-policy requests
groups:
  - {name: selection-in, scenario: ../scenarios/default.yaml, trials: 70, first_seed: 1031, calibration: true}
  - {name: selection-ood, scenario: ../scenarios/suboptimal_grasp.yaml, trials: 70, first_seed: 1131, calibration: true}
