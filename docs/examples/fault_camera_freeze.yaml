# Frozen frames: after two steps the camera keeps handing out its last frame for 5 s. The
# next decision would be on a frame it has already decided on (HOLD "camera frozen"), or on
# one older than servo.max_frame_age_s (HOLD "camera stale"): nothing is commanded.
# An in-distribution trial that the shipped ensemble drives without asking for the surgeon,
# so that the fault meets an arm under autonomy.
scenario: config/scenarios/default.yaml
trial_seed: 2019
surgeon: none
max_ticks: 30
events:
  - {at_step: 2, action: fault, fault: camera_freeze, value: 5}
expect:
  final_state: HOLD
  hold_reason_contains: camera
