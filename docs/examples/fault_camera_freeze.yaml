# Frozen frames: after two steps the camera keeps handing out its last frame for 5 s. The
# next decision would be on a frame it has already decided on (HOLD "camera frozen"), or on
# one older than servo.max_frame_age_s (HOLD "camera stale"): nothing is commanded.
surgeon: none
max_ticks: 30
events:
  - {at_step: 2, action: fault, fault: camera_freeze, value: 5}
expect:
  final_state: HOLD
  hold_reason_contains: camera
