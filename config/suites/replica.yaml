# The paper suite's held-out groups again, on seeds no other suite uses (7001-7810), with the
# thresholds as shipped (calibrated once, on the paper suite's calibration groups): whether
# the held-out figures hold on worlds nobody looked at before (docs/evaluation.md,
# "A replica on new seeds"). No calibration group and no MC-dropout comparison.
name: replica                    # suite name [-]
config: ""                       # config file, empty: config/default.yaml
thresholds: ""                   # thresholds YAML from calibrate, empty: the config's
workers: 0                       # parallel trials, 0: all cores [-]
system_runs: all                 # surgeon run for every trial, so `eval --rescore` applies other thresholds exactly
targets:                         # the paper suite's
  system_success: 0.95           # measured system success, with the simulated surgeon [-]
  autonomy: 0.6                  # TN / (TN + FP) [-]
  auroc_u1: 0.8                  # AUROC of u(1), position, and above the raw variance's [-]
  alone_group: in-distribution   # the group whose policy-alone success is held to alone_success
  alone_success: 0.85            # [-]
groups:
  - {name: in-distribution, scenario: ../scenarios/default.yaml, trials: 20, first_seed: 7001}
  - {name: oracle, scenario: ../scenarios/default.yaml, trials: 20, first_seed: 7001, policy: oracle}   # the world's bound on the same trials (no network)
  - {name: ood-grasp, scenario: ../scenarios/suboptimal_grasp.yaml, trials: 5, first_seed: 7101}
  - {name: ood-misplaced-grasp, scenario: ../scenarios/misplaced_grasp.yaml, trials: 10, first_seed: 7201}
  - {name: ood-fold, scenario: ../scenarios/fold.yaml, trials: 5, first_seed: 7401}
  - {name: ood-geometry, scenario: ../scenarios/thick_slab.yaml, trials: 5, first_seed: 7501}
  - {name: chicken, scenario: ../scenarios/chicken.yaml, trials: 20, first_seed: 7601}
  - {name: bovine, scenario: ../scenarios/bovine.yaml, trials: 20, first_seed: 7701}
  - {name: bimanual, scenario: ../scenarios/bimanual.yaml, trials: 10, first_seed: 7801}
