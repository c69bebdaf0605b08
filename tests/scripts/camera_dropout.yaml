# The camera goes silent after two steps: the next step must go to HOLD with the reason.
scenario: config/scenarios/default.yaml
trial_seed: 2002
surgeon: none
max_ticks: 30
events:
  - {at_step: 2, action: fault, fault: camera_dropout, value: 100}
expect:
  final_state: HOLD
  hold_reason_contains: camera
  max_steps_after_request: 0
