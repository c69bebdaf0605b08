# The paper's experiments in simulation (docs/evaluation.md). Each trial runs with the policy
# alone and, when the meta-policy requests, with the simulated surgeon. Calibration groups
# are marked; `tissueguard calibrate --trials RUN` fits thresholds on them, and
# `tissueguard eval --rescore RUN --thresholds T.yaml --out RUN2` evaluates the held-out
# groups with those thresholds, never re-fitted (chicken and bovine included), from the
# same simulations (every trial has its surgeon run: system_runs: all).
name: paper                      # suite name [-]
config: ""                       # config file, empty: config/default.yaml
thresholds: ""                   # thresholds YAML from calibrate, empty: the config's
workers: 0                       # parallel trials, 0: all cores [-]
system_runs: all                 # surgeon run for every trial, so `eval --rescore` can apply calibrated thresholds exactly
mc_dropout_rates: [0.25, 0.5, 0.75]   # MC-dropout comparison rates on mc_groups [-]
mc_dropout_models: [../../assets/mc_dropout/p25, ../../assets/mc_dropout/p50, ../../assets/mc_dropout/p75]   # one network trained with each rate
mc_groups: [in-distribution, ood-misplaced-grasp]   # groups the MC-dropout comparison runs on (the misplaced grasps give it failures to rank)
targets:                         # what the held-out results are held to; the report shows them beside the paper's goals
  system_success: 0.95           # measured system success, with the simulated surgeon [-]
  autonomy: 0.6                  # TN / (TN + FP) [-]
  auroc_u1: 0.8                  # AUROC of u(1), position, and above the raw variance's [-]
  alone_group: in-distribution   # the group whose policy-alone success is held to alone_success
  alone_success: 0.85            # [-]
groups:
  - {name: calibration-in, scenario: ../scenarios/default.yaml, trials: 30, first_seed: 1001, calibration: true}
  - {name: calibration-ood, scenario: ../scenarios/suboptimal_grasp.yaml, trials: 30, first_seed: 1101, calibration: true}
  - {name: in-distribution, scenario: ../scenarios/default.yaml, trials: 20, first_seed: 2001}
  - {name: oracle, scenario: ../scenarios/default.yaml, trials: 20, first_seed: 2001, policy: oracle}   # the world's bound on the same trials (no network)
  - {name: ood-grasp, scenario: ../scenarios/suboptimal_grasp.yaml, trials: 5, first_seed: 3001}
  - {name: ood-misplaced-grasp, scenario: ../scenarios/misplaced_grasp.yaml, trials: 10, first_seed: 3301}   # the goal made by a grasp in the training region, the arm holding elsewhere (the paper's sub-optimal grasping point)
  - {name: ood-fold, scenario: ../scenarios/fold.yaml, trials: 5, first_seed: 3101}
  - {name: ood-geometry, scenario: ../scenarios/thick_slab.yaml, trials: 5, first_seed: 3201}
  - {name: chicken, scenario: ../scenarios/chicken.yaml, trials: 20, first_seed: 4001}
  - {name: bovine, scenario: ../scenarios/bovine.yaml, trials: 20, first_seed: 5001}
  - {name: bimanual, scenario: ../scenarios/bimanual.yaml, trials: 10, first_seed: 6001}
