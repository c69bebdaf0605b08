# A few trials per kind: checks that every output of `tissueguard eval` is produced and
# well-formed (tests/eval_test.cpp). Not for numbers.
name: smoke
workers: 2
mc_dropout_rates: [0.5]
mc_groups: [in-distribution]
groups:
  - {name: calibration-in, scenario: ../scenarios/default.yaml, trials: 2, first_seed: 11, calibration: true}
  - {name: in-distribution, scenario: ../scenarios/default.yaml, trials: 2, first_seed: 21}
  - {name: ood-grasp, scenario: ../scenarios/suboptimal_grasp.yaml, trials: 2, first_seed: 31}
