# Arm disconnect: after two steps the PSM stops answering for 5 s (no state updates). The
# next tick sees it disconnected (or its heartbeat older than servo.arm_heartbeat_s): HOLD.
# An in-distribution trial that the shipped ensemble drives without asking for the surgeon,
# so that the fault meets an arm under autonomy.
scenario: config/scenarios/default.yaml
trial_seed: 2019
surgeon: none
max_ticks: 30
events:
  - {at_step: 2, action: fault, fault: arm_disconnect, value: 5}
expect:
  final_state: HOLD
  hold_reason_contains: disconnected
