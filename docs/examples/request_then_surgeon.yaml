# A sub-optimal grasp with a request forced at t = 1: the simulated surgeon acknowledges
# after 0.5 s, takes over and finishes the task (within servo.success_chamfer_mm of the goal).
scenario: config/scenarios/suboptimal_grasp.yaml
trial_seed: 3001
surgeon: simulated
acknowledge_after_s: 0.5
meta_policy: {mode: either, position_threshold_mm2: -1000000, rotation_threshold_rad: -10, steps: first}
expect:
  request: true
  request_by_step: 1
  final_state: DONE
  success: true
