# Camera drop-out: after two autonomous steps the camera delivers nothing for 5 s. The next
# tick finds no frame and holds the arm (HOLD "camera silent"); nothing more is commanded.
# An in-distribution trial that the shipped ensemble drives without asking for the surgeon,
# so that the fault meets an arm under autonomy.
scenario: config/scenarios/default.yaml
trial_seed: 2019
surgeon: none
max_ticks: 30
events:
  - {at_step: 2, action: fault, fault: camera_dropout, value: 5}
expect:
  final_state: HOLD
  hold_reason_contains: camera silent
