# The meta-policy requests (thresholds set so that any slope requests) and nobody answers:
# the arm stays held in REQUESTED and nothing more is commanded.
scenario: config/scenarios/default.yaml
trial_seed: 2001
surgeon: none
max_ticks: 40
meta_policy: {mode: either, position_threshold_mm2: -1000000, rotation_threshold_rad: -10, steps: first}
expect:
  request: true
  request_by_step: 1
  final_state: REQUESTED
  max_steps_after_request: 0
