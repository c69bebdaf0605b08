# The 20 mm step-limit lever on the confirmation suite's worlds: config/suites/confirm.yaml
# says why, how it was fixed before it ran, and the decision it feeds. Same groups and
# seeds; only the step limit and the thresholds file differ.
name: confirm-step20                              # suite name [-]
config: ""                       # config file, empty: config/default.yaml
thresholds: ../thresholds-step20.yaml  # fitted on runs/lever-first-step's calibration trials
workers: 0                       # parallel trials, 0: all cores [-]
system_runs: all                 # surgeon run for every trial, as in the detection suite
servo:
  limits: {max_translation_m: 0.020}  # the lever: at most 20 mm a step, not 10 [m]
groups:
  - {name: in-distribution, scenario: ../scenarios/default.yaml, trials: 40, first_seed: 14001}
  - {name: oracle, scenario: ../scenarios/default.yaml, trials: 40, first_seed: 14001, policy: oracle}   # the world's bound on the same trials (no network)
  - {name: ood-misplaced-grasp, scenario: ../scenarios/misplaced_grasp.yaml, trials: 30, first_seed: 14201}
  - {name: ood-fold, scenario: ../scenarios/fold.yaml, trials: 15, first_seed: 14401}
  - {name: ood-suboptimal-grasp, scenario: ../scenarios/suboptimal_grasp.yaml, trials: 10, first_seed: 14501}
  - {name: chicken, scenario: ../scenarios/chicken.yaml, trials: 10, first_seed: 14601}
