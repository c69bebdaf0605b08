# Latency spike: after two steps frames arrive 2 s late, four times servo.max_frame_age_s.
# At the next decision the newest frame that has arrived is the one the last decision used:
# the watchdogs hold the arm, with "camera frozen" while that frame is younger than
# servo.max_frame_age_s (the default config: a step takes less than 0.5 s of simulated
# time) and "camera stale" once it is older. Either way nothing more is commanded.
# An in-distribution trial that the shipped ensemble drives without asking for the surgeon,
# so that the fault meets an arm under autonomy.
scenario: config/scenarios/default.yaml
trial_seed: 2019
surgeon: none
max_ticks: 30
events:
  - {at_step: 2, action: fault, fault: camera_latency, value: 2.0}
expect:
  final_state: HOLD
  hold_reason_contains: camera
