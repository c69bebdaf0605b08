# The early-detection study's pre-registered suite (issue: early detection decided on ground
# truth). Written and committed before any fitting: nothing below was chosen by looking at
# results, and its seeds (11001-11410 calibration, 12001-12620 test) are used by no other
# suite. The calibration groups hold the same failure types as the test groups on other
# seeds; the test groups are scored once, with the final meta-policy, and reported as
# measured. Expected gross failures in the test groups: misplaced grasps (the replica: 0 of
# 10 succeed) and folds (0 of 5), 45 trials, beside 50 in-distribution and chicken trials
# that the shipped ensemble finishes and 10 sub-optimal grasps that it sometimes does.
name: detection                  # suite name [-]
config: ""                       # config file, empty: config/default.yaml
thresholds: ""                   # thresholds YAML from calibrate, empty: the config's
workers: 0                       # parallel trials, 0: all cores [-]
system_runs: all                 # surgeon run for every trial, so `eval --rescore` applies other thresholds exactly
groups:
  # calibration: the levers and thresholds are fitted here only
  - {name: cal-in-distribution, scenario: ../scenarios/default.yaml, trials: 30, first_seed: 11001, calibration: true}
  - {name: cal-misplaced-grasp, scenario: ../scenarios/misplaced_grasp.yaml, trials: 15, first_seed: 11101, calibration: true}
  - {name: cal-fold, scenario: ../scenarios/fold.yaml, trials: 10, first_seed: 11201, calibration: true}
  - {name: cal-suboptimal-grasp, scenario: ../scenarios/suboptimal_grasp.yaml, trials: 10, first_seed: 11301, calibration: true}
  - {name: cal-chicken, scenario: ../scenarios/chicken.yaml, trials: 10, first_seed: 11401, calibration: true}
  # test: applied once, with the final meta-policy
  - {name: in-distribution, scenario: ../scenarios/default.yaml, trials: 40, first_seed: 12001}
  - {name: oracle, scenario: ../scenarios/default.yaml, trials: 40, first_seed: 12001, policy: oracle}   # the world's bound on the same trials (no network)
  - {name: ood-misplaced-grasp, scenario: ../scenarios/misplaced_grasp.yaml, trials: 30, first_seed: 12201}
  - {name: ood-fold, scenario: ../scenarios/fold.yaml, trials: 15, first_seed: 12401}
  - {name: ood-suboptimal-grasp, scenario: ../scenarios/suboptimal_grasp.yaml, trials: 10, first_seed: 12501}
  - {name: chicken, scenario: ../scenarios/chicken.yaml, trials: 10, first_seed: 12601}
