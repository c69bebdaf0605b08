# The detector's noise floor (docs/evaluation.md, "The detector's noise floor"): worlds of
# the detection suite's calibration groups (config/suites/detection.yaml, seeds 11001-11105),
# each run alone 5 times under other camera-noise and sampling draws (noise_draws). Nothing is
# fitted here: it measures how much Var(0), Var(1) and u(1) vary within one world against how
# much they differ between the worlds the policy alone finishes and those it fails.
name: noise                      # suite name [-]
config: ""                       # config file, empty: config/default.yaml
thresholds: ""                   # thresholds YAML from calibrate, empty: the config's
workers: 0                       # parallel trials, 0: all cores [-]
system_runs: requested           # the surgeon only where the meta-policy asks (repeats: never)
groups:
  - {name: cal-in-distribution, scenario: ../scenarios/default.yaml, trials: 6, first_seed: 11001, noise_draws: 5, calibration: true}
  - {name: cal-misplaced-grasp, scenario: ../scenarios/misplaced_grasp.yaml, trials: 5, first_seed: 11101, noise_draws: 5, calibration: true}
  - {name: cal-fold, scenario: ../scenarios/fold.yaml, trials: 3, first_seed: 11201, noise_draws: 5, calibration: true}
