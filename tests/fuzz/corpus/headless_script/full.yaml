backend: sim
trial_seed: 3
surgeon: simulated
acknowledge_after_s: 0.5
hand_back_after_teleop: true
teleop_for_s: 2
meta_policy: {mode: both, position_threshold_mm2: -0.3, rotation_threshold_rad: -0.4}
events:
  - {at_time_s: 1.5, action: estop}
  - {at_step: 4, action: resume}
expect: {request: true, request_by_step: 1, final_state: DONE, success: true, max_steps_after_request: 0}
