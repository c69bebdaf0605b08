# The paper's sub-optimal grasping point (config/scenarios/misplaced_grasp.yaml): the goal
# made by a grasp in the training region, the arm holding the tissue elsewhere. Its floor
# first: the oracle drives the held point to its place in the goal, the best this grasp can
# do; the simulated surgeon regrasps where the goal was made. Beside it the same number of
# in-distribution trials, so that u(1) has successes and failures to rank. Seeds 1201-1230
# sit beside the calibration and selection seeds and are used by no held-out group.
name: misplaced                  # suite name [-]
config: ""                       # config file, empty: config/default.yaml
thresholds: ""                   # thresholds YAML from calibrate, empty: the config's
workers: 0                       # parallel trials, 0: all cores [-]
system_runs: all                 # a surgeon run for every trial (the regrasping surgeon's floor)
groups:
  - {name: misplaced-in, scenario: ../scenarios/default.yaml, trials: 30, first_seed: 1201}
  - {name: misplaced-grasp, scenario: ../scenarios/misplaced_grasp.yaml, trials: 30, first_seed: 1201}
  - {name: misplaced-oracle, scenario: ../scenarios/misplaced_grasp.yaml, trials: 30, first_seed: 1201, policy: oracle}
