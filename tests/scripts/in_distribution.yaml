# An in-distribution trial: the ensemble should reach the goal without asking.
scenario: config/scenarios/default.yaml
trial_seed: 2001
surgeon: simulated
expect:
  final_state: DONE
