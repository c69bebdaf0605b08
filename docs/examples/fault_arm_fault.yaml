# Arm fault: after two steps the PSM goes to FAULT for 5 s. The arm check at the start of
# the next tick holds everything (HOLD "in FAULT") before any new command.
# An in-distribution trial that the shipped ensemble drives without asking for the surgeon,
# so that the fault meets an arm under autonomy.
scenario: config/scenarios/default.yaml
trial_seed: 2019
surgeon: none
max_ticks: 30
events:
  - {at_step: 2, action: fault, fault: arm_fault, value: 5}
expect:
  final_state: HOLD
  hold_reason_contains: in FAULT
